//! Sinks of a scene (`"sinks"`): regions that remove the particles whose centres enter
//! them, counting the mass removed (a silo's discharge). See docs/SCENES.md#sinks.

use serde::Serialize;

use super::{fv, fv3, SceneError};

/// The region of a sink. JSON: `"kind": "box"` or `"kind": "plane"` and its fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SinkShape {
    /// An axis-aligned box: a particle whose centre is inside (`min <= x <= max` on every
    /// axis) is removed.
    Box {
        /// Lower corner (m), finite.
        min: [f64; 3],
        /// Upper corner (m), finite, > `min` on every axis.
        max: [f64; 3],
    },
    /// A plane: a particle whose centre is behind it (`(x - point) . normal < 0`) is
    /// removed. The normal points into the domain, as for walls.
    Plane {
        /// A point of the plane (m), finite.
        point: [f64; 3],
        /// Normal pointing into the domain, finite and nonzero (normalised by the loader).
        normal: [f64; 3],
    },
}

/// One sink.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sink {
    /// Name used in output columns (optional; default `sink<i>`); letters, digits, `_`, `-`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Region.
    #[serde(flatten)]
    pub shape: SinkShape,
}

impl Sink {
    /// Whether a particle centred at `x` (scene coordinates) is removed by this sink.
    pub fn contains(&self, x: [f64; 3]) -> bool {
        match &self.shape {
            SinkShape::Box { min, max } => (0..3).all(|d| min[d] <= x[d] && x[d] <= max[d]),
            SinkShape::Plane { point, normal } => {
                (x[0] - point[0]) * normal[0] + (x[1] - point[1]) * normal[1] + (x[2] - point[2]) * normal[2] < 0.0
            }
        }
    }
}

/// Checks an output name (objects and sinks): non-empty, `[A-Za-z0-9_-]` only, so that
/// it can head a CSV column and name a plot file.
pub(super) fn check_name(path: &str, name: &str) -> Result<(), SceneError> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(SceneError::invalid(
            path,
            format!("must be a non-empty name of letters, digits, '_' and '-', got {name:?}"),
        ));
    }
    Ok(())
}

/// Range checks of sinks and of `monitor_interval`.
pub(super) fn validate_sinks(sinks: &[Sink]) -> Result<(), SceneError> {
    let finite3 = |path: String, v: [f64; 3]| -> Result<(), SceneError> {
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(SceneError::invalid(format!("{path}[{i}]"), format!("must be finite, got {}", fv(*x))));
            }
        }
        Ok(())
    };
    let mut names: Vec<String> = Vec::new();
    for (i, s) in sinks.iter().enumerate() {
        let p = format!("sinks[{i}]");
        if let Some(name) = &s.name {
            check_name(&format!("{p}.name"), name)?;
        }
        let name = s.name.clone().unwrap_or_else(|| format!("sink{i}"));
        if names.contains(&name) {
            return Err(SceneError::invalid(format!("{p}.name"), format!("duplicate sink name {name:?}")));
        }
        names.push(name);
        match &s.shape {
            SinkShape::Box { min, max } => {
                finite3(format!("{p}.min"), *min)?;
                finite3(format!("{p}.max"), *max)?;
                for d in 0..3 {
                    if max[d] <= min[d] {
                        return Err(SceneError::invalid(
                            format!("{p}.max[{d}]"),
                            format!("must be > min[{d}] = {}, got {}", fv(min[d]), fv(max[d])),
                        ));
                    }
                }
            }
            SinkShape::Plane { point, normal } => {
                finite3(format!("{p}.point"), *point)?;
                finite3(format!("{p}.normal"), *normal)?;
                if normal.iter().all(|x| *x == 0.0) {
                    return Err(SceneError::invalid(
                        format!("{p}.normal"),
                        format!("must be nonzero, got {}", fv3(*normal)),
                    ));
                }
            }
        }
    }
    Ok(())
}
