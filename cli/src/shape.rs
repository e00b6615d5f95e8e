//! `blaze shape`: mass properties of a convex polyhedral particle shape, as JSON on stdout.
//! See `docs/SHAPES.md`.

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use blaze_dem::shape::{self, ConvexShape, MAX_VERTICES};
use clap::Args;
use serde::Serialize;

/// Arguments of `blaze shape`.
#[derive(Args)]
pub struct ShapeArgs {
    /// A JSON file (`{"vertices": [[x,y,z],...]}` for the convex hull, plus `"faces":
    /// [[i,j,k,...],...]` for explicit faces) or a name: tetrahedron, cube, octahedron,
    /// dodecahedron, icosahedron, box:AxBxC, prism:N:R:H (lengths in m).
    pub shape: String,
    /// Density [kg/m^3].
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    pub density: f64,
    /// Edge length of a named regular solid [m] (default 1).
    #[arg(long, conflicts_with = "bounding_radius", allow_negative_numbers = true)]
    pub edge: Option<f64>,
    /// Scale the shape about its centre of mass to this bounding radius [m].
    #[arg(long, allow_negative_numbers = true)]
    pub bounding_radius: Option<f64>,
    /// Geometric tolerance for a shape file, relative to its bounding-box diagonal: points
    /// this close are duplicates, this close to a plane are on it (e.g. 1e-6 for
    /// coordinates written with 7 digits).
    #[arg(long, default_value_t = shape::DEFAULT_TOLERANCE, allow_negative_numbers = true)]
    pub tolerance: f64,
    /// Also print the vertices and face loops (input frame).
    #[arg(long)]
    pub geometry: bool,
}

#[derive(Serialize)]
struct ShapeReport {
    source: String,
    density: f64,
    volume: f64,
    mass: f64,
    centre_of_mass: [f64; 3],
    inertia_about_com: [[f64; 3]; 3],
    principal_moments: [f64; 3],
    principal_axes: [[f64; 3]; 3],
    bounding_radius: f64,
    n_vertices: usize,
    n_faces: usize,
    n_edges: usize,
    max_vertices: usize,
    fits_constant_memory: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    vertices: Option<Vec<[f64; 3]>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    faces: Option<Vec<Vec<usize>>>,
}

/// Builds the shape named or stored in `args.shape`, prints its mass properties as JSON.
pub fn run_shape(args: ShapeArgs) -> anyhow::Result<()> {
    if !(args.density.is_finite() && args.density > 0.0) {
        anyhow::bail!("--density: must be a finite number > 0, got {}", args.density);
    }
    if let Some(r) = args.bounding_radius {
        if !(r.is_finite() && r > 0.0) {
            anyhow::bail!("--bounding-radius: must be a finite number > 0, got {r}");
        }
    }
    if let Some(e) = args.edge {
        if !(e.is_finite() && e > 0.0) {
            anyhow::bail!("--edge: must be a finite number > 0, got {e}");
        }
    }
    if !(args.tolerance.is_finite() && args.tolerance > 0.0 && args.tolerance < 0.1) {
        anyhow::bail!("--tolerance: must be in (0, 0.1), got {}", args.tolerance);
    }
    let path = Path::new(&args.shape);
    let (mut s, source) = if path.is_file() {
        if args.edge.is_some() {
            anyhow::bail!(
                "--edge: applies to the named regular solids only, not to a shape file (use --bounding-radius)"
            );
        }
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read shape file {}", path.display()))?;
        let (s, notes) = ConvexShape::from_json_str_report(&text, args.tolerance)
            .with_context(|| format!("shape file {}", path.display()))?;
        for note in notes {
            eprintln!("note: {}: {note}", path.display());
        }
        (s, path.display().to_string())
    } else if args.shape.ends_with(".json") || args.shape.contains(['/', '\\']) {
        anyhow::bail!(
            "shape: no such file {:?} (a shape is a JSON file or one of tetrahedron, cube, octahedron, dodecahedron, \
             icosahedron, box:AxBxC, prism:N:R:H)",
            args.shape
        );
    } else {
        (shape::named(&args.shape, args.edge)?, args.shape.clone())
    };
    if let Some(r) = args.bounding_radius {
        s = s.scaled_to_bounding_radius(r)?;
    }
    let mp = s.mass_properties(args.density);
    let report = ShapeReport {
        source,
        density: args.density,
        volume: mp.volume,
        mass: mp.mass,
        centre_of_mass: mp.centre_of_mass,
        inertia_about_com: mp.inertia_about_com,
        principal_moments: mp.principal_moments,
        principal_axes: mp.principal_axes,
        bounding_radius: s.bounding_radius(),
        n_vertices: s.vertices().len(),
        n_faces: s.faces().len(),
        n_edges: s.edges().len(),
        max_vertices: MAX_VERTICES,
        fits_constant_memory: s.fits_constant_memory(),
        vertices: args.geometry.then(|| s.vertices().to_vec()),
        faces: args.geometry.then(|| s.faces().iter().map(|f| f.vertices.clone()).collect()),
    };
    let text = serde_json::to_string_pretty(&report)?;
    // A closed pipe (`blaze shape cube | head`) is not an error.
    match writeln!(std::io::stdout().lock(), "{text}") {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context("writing to stdout"),
        _ => Ok(()),
    }
}
