#!/usr/bin/env bash
# The work-precision sweep in both precisions: `blaze bench accuracy` of the default (f32)
# build, then of the f64 build, into one folder; the second run merges both into
# accuracy.csv, orders.json and the plots. Arguments go to both runs (e.g. --device cuda
# --out DIR; default folder: accuracy).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cargo build --release --quiet --manifest-path "$root/Cargo.toml" -p blaze-cli
"${CARGO_TARGET_DIR:-$root/target}/release/blaze" bench accuracy "$@"
"$root/scripts/blaze-f64" bench accuracy "$@"
