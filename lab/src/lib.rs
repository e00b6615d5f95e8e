//! The harnesses of Blaze-DEM: the validation suite against published and analytic results
//! ([`validate`], `blaze validate`), the numerical stress tests ([`stress`], `blaze
//! stress`) and the run-time-against-error sweep ([`accuracy`], `blaze bench accuracy`).
//! They build their cases from the engine's public API, so the engine carries none of them.
#![warn(missing_docs)]

pub mod accuracy;
pub mod stress;
pub mod validate;
