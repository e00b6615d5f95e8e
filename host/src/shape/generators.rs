//! Standard shapes, centred on the origin, built through the convex hull (so every
//! generator also exercises [`ConvexShape::from_vertices`]).

use super::{ConvexShape, ShapeError};

/// Golden ratio.
const PHI: f64 = 1.618_033_988_749_895;

/// Default edge length of the named regular solids in [`named`] [m]: a unit solid, whose
/// printed mass properties are then the shape's dimensionless factors times the density.
pub const DEFAULT_EDGE: f64 = 1.0;

fn positive(field: &str, x: f64) -> Result<f64, ShapeError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(ShapeError::invalid(field, format!("must be a finite number > 0, got {x}")))
    }
}

fn scaled(points: &[[f64; 3]], s: f64) -> Vec<[f64; 3]> {
    points.iter().map(|p| [p[0] * s, p[1] * s, p[2] * s]).collect()
}

impl ConvexShape {
    /// Regular tetrahedron of edge `edge`, centroid at the origin (vertices at alternate
    /// corners of a cube).
    pub fn tetrahedron(edge: f64) -> Result<ConvexShape, ShapeError> {
        let a = positive("edge", edge)?;
        let v = [[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]];
        ConvexShape::from_vertices(&scaled(&v, a / (2.0 * 2f64.sqrt())))
    }

    /// Cube of edge `edge`, axis-aligned, centred on the origin.
    pub fn cube(edge: f64) -> Result<ConvexShape, ShapeError> {
        let a = positive("edge", edge)?;
        ConvexShape::box_shape([a, a, a])
    }

    /// Regular octahedron of edge `edge`, vertices on the axes.
    pub fn octahedron(edge: f64) -> Result<ConvexShape, ShapeError> {
        let a = positive("edge", edge)?;
        let r = a / 2f64.sqrt();
        let v = [[r, 0.0, 0.0], [-r, 0.0, 0.0], [0.0, r, 0.0], [0.0, -r, 0.0], [0.0, 0.0, r], [0.0, 0.0, -r]];
        ConvexShape::from_vertices(&v)
    }

    /// Regular dodecahedron of edge `edge` (20 vertices, 12 pentagons): `(+-1, +-1, +-1)`
    /// and the cyclic permutations of `(0, +-1/phi, +-phi)`, scaled.
    pub fn dodecahedron(edge: f64) -> Result<ConvexShape, ShapeError> {
        let a = positive("edge", edge)?;
        let mut v = Vec::with_capacity(20);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    v.push([sx, sy, sz]);
                }
            }
        }
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                let (p, q) = (s1 / PHI, s2 * PHI);
                v.push([0.0, p, q]);
                v.push([p, q, 0.0]);
                v.push([q, 0.0, p]);
            }
        }
        // Edge of this set is 2/phi.
        ConvexShape::from_vertices(&scaled(&v, a * PHI / 2.0))
    }

    /// Regular icosahedron of edge `edge` (12 vertices, 20 triangles): cyclic permutations
    /// of `(0, +-1, +-phi)`, scaled.
    pub fn icosahedron(edge: f64) -> Result<ConvexShape, ShapeError> {
        let a = positive("edge", edge)?;
        let mut v = Vec::with_capacity(12);
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                let (p, q) = (s1, s2 * PHI);
                v.push([0.0, p, q]);
                v.push([p, q, 0.0]);
                v.push([q, 0.0, p]);
            }
        }
        // Edge of this set is 2.
        ConvexShape::from_vertices(&scaled(&v, a / 2.0))
    }

    /// Axis-aligned box with edge lengths `[a, b, c]` along x, y, z, centred on the origin.
    pub fn box_shape(size: [f64; 3]) -> Result<ConvexShape, ShapeError> {
        let h = [
            positive("size[0]", size[0])? / 2.0,
            positive("size[1]", size[1])? / 2.0,
            positive("size[2]", size[2])? / 2.0,
        ];
        let mut v = Vec::with_capacity(8);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    v.push([sx * h[0], sy * h[1], sz * h[2]]);
                }
            }
        }
        ConvexShape::from_vertices(&v)
    }

    /// Right prism over a regular `n_sides`-gon of circumradius `circumradius` in the xy
    /// plane (a vertex on +x), from `z = -height/2` to `z = height/2`.
    pub fn prism(n_sides: usize, circumradius: f64, height: f64) -> Result<ConvexShape, ShapeError> {
        if !(3..=100_000).contains(&n_sides) {
            return Err(ShapeError::invalid("n_sides", format!("must be in 3..=100000, got {n_sides}")));
        }
        let r = positive("circumradius", circumradius)?;
        let h = positive("height", height)? / 2.0;
        let mut v = Vec::with_capacity(2 * n_sides);
        for z in [-h, h] {
            for k in 0..n_sides {
                let t = 2.0 * std::f64::consts::PI * k as f64 / n_sides as f64;
                v.push([r * t.cos(), r * t.sin(), z]);
            }
        }
        ConvexShape::from_vertices(&v)
    }
}

/// The number of vertices [`named`] would give `spec`, read from the name alone (a
/// prism's N gives 2N): so that a limit on vertices can be checked before the hull is
/// built. `None` for a name that [`named`] would refuse.
pub fn named_vertex_count(spec: &str) -> Option<usize> {
    match spec.trim() {
        "tetrahedron" => Some(4),
        "cube" => Some(8),
        "octahedron" => Some(6),
        "dodecahedron" => Some(20),
        "icosahedron" => Some(12),
        s if s.starts_with("box:") => Some(8),
        s => s.strip_prefix("prism:")?.split(':').next()?.trim().parse::<usize>().ok()?.checked_mul(2),
    }
}

fn parse_num(field: &str, s: &str) -> Result<f64, ShapeError> {
    s.trim().parse::<f64>().map_err(|_| ShapeError::invalid(field, format!("not a number: {s:?}")))
}

/// A shape by name: `tetrahedron`, `cube`, `octahedron`, `dodecahedron`, `icosahedron`
/// (edge `edge`, default [`DEFAULT_EDGE`]), `box:AxBxC` (edge lengths along x, y, z) or
/// `prism:N:R:H` (sides, circumradius, height). `edge` is an error for box and prism,
/// whose sizes are in the name. Lengths in metres.
pub fn named(spec: &str, edge: Option<f64>) -> Result<ConvexShape, ShapeError> {
    let spec = spec.trim();
    let e = edge.unwrap_or(DEFAULT_EDGE);
    let no_edge = |what: &str| -> Result<(), ShapeError> {
        match edge {
            Some(_) => Err(ShapeError::invalid("edge", format!("does not apply to {what}: its sizes are in the name"))),
            None => Ok(()),
        }
    };
    match spec {
        "tetrahedron" => ConvexShape::tetrahedron(e),
        "cube" => ConvexShape::cube(e),
        "octahedron" => ConvexShape::octahedron(e),
        "dodecahedron" => ConvexShape::dodecahedron(e),
        "icosahedron" => ConvexShape::icosahedron(e),
        _ => {
            if let Some(rest) = spec.strip_prefix("box:") {
                no_edge("box")?;
                let parts: Vec<&str> = rest.split(['x', 'X']).collect();
                if parts.len() != 3 {
                    return Err(ShapeError::invalid("box", format!("expected box:AxBxC, got {spec:?}")));
                }
                ConvexShape::box_shape([
                    parse_num("box A", parts[0])?,
                    parse_num("box B", parts[1])?,
                    parse_num("box C", parts[2])?,
                ])
            } else if let Some(rest) = spec.strip_prefix("prism:") {
                no_edge("prism")?;
                let parts: Vec<&str> = rest.split(':').collect();
                if parts.len() != 3 {
                    return Err(ShapeError::invalid("prism", format!("expected prism:N:R:H, got {spec:?}")));
                }
                let n: usize = parts[0]
                    .trim()
                    .parse()
                    .map_err(|_| ShapeError::invalid("prism N", format!("not a whole number: {:?}", parts[0])))?;
                ConvexShape::prism(n, parse_num("prism R", parts[1])?, parse_num("prism H", parts[2])?)
            } else {
                Err(ShapeError::invalid(
                    "shape",
                    format!(
                        "unknown shape {spec:?}; expected tetrahedron, cube, octahedron, dodecahedron, icosahedron, \
                         box:AxBxC or prism:N:R:H"
                    ),
                ))
            }
        }
    }
}
