//! Closed-form checks of the shapes and their mass properties. Tolerances: 1e-12 relative
//! for closed forms (the integration is exact up to rounding), 1e-3 for the independent
//! grid estimate.

use super::mass::{jacobi_eigen, principal_frame};
use super::*;

const RHO: f64 = 2500.0;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

#[track_caller]
fn assert_close(a: f64, b: f64, rel: f64, what: &str) {
    assert!(close(a, b, rel), "{what}: {a:e} vs {b:e} (rel {:e})", (a - b).abs() / b.abs());
}

/// Inertia tensor equals `diag(ix, iy, iz)` to `rel` of its largest entry.
#[track_caller]
fn assert_diag(i: &[[f64; 3]; 3], d: [f64; 3], rel: f64) {
    let big = d.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for j in 0..3 {
        for k in 0..3 {
            let want = if j == k { d[j] } else { 0.0 };
            assert!((i[j][k] - want).abs() <= rel * big, "I[{j}][{k}] = {:e}, want {want:e}; I = {i:?}", i[j][k]);
        }
    }
}

fn rotation(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let u = scale(axis, 1.0 / norm(axis));
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + u[0] * u[0] * t, u[0] * u[1] * t - u[2] * s, u[0] * u[2] * t + u[1] * s],
        [u[1] * u[0] * t + u[2] * s, c + u[1] * u[1] * t, u[1] * u[2] * t - u[0] * s],
        [u[2] * u[0] * t - u[1] * s, u[2] * u[1] * t + u[0] * s, c + u[2] * u[2] * t],
    ]
}

/// Deterministic xorshift in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn face_sizes(s: &ConvexShape) -> Vec<usize> {
    let mut v: Vec<usize> = s.faces().iter().map(|f| f.vertices.len()).collect();
    v.sort();
    v
}

/// Structural invariants every shape must satisfy.
#[track_caller]
fn check_invariants(s: &ConvexShape) {
    let tol = 1e-9 * bbox_diagonal(s.vertices());
    for f in s.faces() {
        assert!((norm(f.normal) - 1.0).abs() < 1e-12);
        for &v in &f.vertices {
            assert!((dot(f.normal, s.vertices()[v]) - f.offset).abs() <= 2.0 * tol);
        }
        for p in s.vertices() {
            assert!(dot(f.normal, *p) - f.offset <= 2.0 * tol);
        }
        // CCW seen from outside: Newell normal agrees with the stored normal.
        assert!(dot(newell(s.vertices(), &f.vertices), f.normal) > 0.0);
    }
    assert_eq!(s.vertices().len() as i64 - s.edges().len() as i64 + s.faces().len() as i64, 2);
}

#[test]
fn shape_cube_topology_and_mass() {
    let a = 0.3;
    let s = ConvexShape::cube(a).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (8, 12, 6));
    assert_eq!(face_sizes(&s), vec![4; 6]);
    let mp = s.mass_properties(RHO);
    assert_close(mp.volume, a * a * a, 1e-12, "cube volume");
    assert_close(mp.mass, RHO * a * a * a, 1e-12, "cube mass");
    let i = mp.mass * a * a / 6.0;
    assert_diag(&mp.inertia_about_com, [i; 3], 1e-12);
    for k in 0..3 {
        assert!(mp.centre_of_mass[k].abs() < 1e-15);
        assert_close(mp.principal_moments[k], i, 1e-12, "cube principal moment");
    }
    assert_eq!(mp.principal_axes, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    assert_close(s.bounding_radius(), a * 3f64.sqrt() / 2.0, 1e-12, "cube bounding radius");
    assert!(s.fits_constant_memory());
}

#[test]
fn shape_cube_hull_ignores_interior_edge_and_face_points() {
    // Cube corners plus the centre, edge midpoints and face centres: the hull keeps only
    // the 8 corners and 6 quads.
    let mut p = Vec::new();
    for x in [-1.0, 0.0, 1.0] {
        for y in [-1.0, 0.0, 1.0] {
            for z in [-1.0, 0.0, 1.0] {
                p.push([x, y, z]);
            }
        }
    }
    let s = ConvexShape::from_vertices(&p).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (8, 12, 6));
    assert_close(s.mass_properties(1.0).volume, 8.0, 1e-12, "volume");
}

#[test]
fn shape_box_inertia() {
    let (a, b, c) = (0.01, 0.02, 0.035);
    let s = ConvexShape::box_shape([a, b, c]).unwrap();
    check_invariants(&s);
    let mp = s.mass_properties(RHO);
    let m = RHO * a * b * c;
    assert_close(mp.volume, a * b * c, 1e-12, "box volume");
    let d = [m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0];
    assert_diag(&mp.inertia_about_com, d, 1e-12);
    // Ascending: I_zz < I_yy < I_xx, axes z, y, x (right-handed).
    assert_close(mp.principal_moments[0], d[2], 1e-12, "I0");
    assert_close(mp.principal_moments[1], d[1], 1e-12, "I1");
    assert_close(mp.principal_moments[2], d[0], 1e-12, "I2");
    let ax = mp.principal_axes;
    assert!(
        (ax[0][2] - 1.0).abs() < 1e-12 && (ax[1][1] - 1.0).abs() < 1e-12 && (ax[2][0] + 1.0).abs() < 1e-12,
        "{ax:?}"
    );
}

#[test]
fn shape_tetrahedron_closed_form() {
    let a = 0.02;
    let s = ConvexShape::tetrahedron(a).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (4, 6, 4));
    for e in s.edges() {
        assert_close(norm(sub(s.vertices()[e[0]], s.vertices()[e[1]])), a, 1e-12, "edge");
    }
    let mp = s.mass_properties(RHO);
    let v = a * a * a / (6.0 * 2f64.sqrt());
    assert_close(mp.volume, v, 1e-12, "tetra volume");
    let i = mp.mass * a * a / 20.0;
    assert_diag(&mp.inertia_about_com, [i; 3], 1e-12);
}

#[test]
fn shape_octahedron_closed_form() {
    let a = 1.5;
    let s = ConvexShape::octahedron(a).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (6, 12, 8));
    let mp = s.mass_properties(1.0);
    assert_close(mp.volume, 2f64.sqrt() / 3.0 * a * a * a, 1e-12, "octa volume");
    assert_diag(&mp.inertia_about_com, [mp.mass * a * a / 10.0; 3], 1e-12);
}

#[test]
fn shape_dodecahedron_closed_form() {
    let a = 0.0035;
    let s = ConvexShape::dodecahedron(a).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (20, 30, 12));
    assert_eq!(face_sizes(&s), vec![5; 12]);
    for e in s.edges() {
        assert_close(norm(sub(s.vertices()[e[0]], s.vertices()[e[1]])), a, 1e-12, "edge");
    }
    let r5 = 5f64.sqrt();
    let mp = s.mass_properties(RHO);
    assert_close(mp.volume, (15.0 + 7.0 * r5) / 4.0 * a * a * a, 1e-12, "dodeca volume");
    // I = m a^2 (95 + 39 sqrt 5) / 300 = m a^2 (39 phi + 28) / 150 (checked against the
    // grid estimate below).
    let i = mp.mass * a * a * (95.0 + 39.0 * r5) / 300.0;
    assert_diag(&mp.inertia_about_com, [i; 3], 1e-12);
    assert_eq!(mp.principal_axes, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    // Circumradius a sqrt3 phi / 2.
    let phi = (1.0 + r5) / 2.0;
    assert_close(s.bounding_radius(), a * 3f64.sqrt() * phi / 2.0, 1e-12, "circumradius");
}

#[test]
fn shape_icosahedron_closed_form() {
    let a = 0.01;
    let s = ConvexShape::icosahedron(a).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (12, 30, 20));
    let r5 = 5f64.sqrt();
    let mp = s.mass_properties(RHO);
    assert_close(mp.volume, 5.0 * (3.0 + r5) / 12.0 * a * a * a, 1e-12, "icosa volume");
    // I = m a^2 phi^2 / 10 = m a^2 (3 + sqrt 5) / 20.
    assert_diag(&mp.inertia_about_com, [mp.mass * a * a * (3.0 + r5) / 20.0; 3], 1e-12);
}

/// Independent check of the closed forms above (and of the method): midpoint-rule
/// integration over a grid of 160^3 cells with an inside test on the face planes (it
/// agrees to about 1e-4; the tolerance is 1e-3, far below the gap to any other formula).
#[test]
fn shape_inertia_matches_grid_estimate() {
    // The shapes are turned by a generic rotation first, so that no face normal is a
    // lattice direction (the tetrahedron's (1,1,1) faces would line up with cell centres);
    // their inertia is isotropic, so I_zz is the same in any orientation.
    let rot = rotation([0.37, -0.81, 0.45], 0.93);
    for s in [
        ConvexShape::dodecahedron(1.0).unwrap(),
        ConvexShape::icosahedron(1.0).unwrap(),
        ConvexShape::tetrahedron(1.0).unwrap(),
    ] {
        let mp = s.mass_properties(1.0);
        let turned: Vec<[f64; 3]> = s.vertices().iter().map(|v| mat_vec(&rot, *v)).collect();
        let s = ConvexShape::from_vertices(&turned).unwrap();
        // A grid one cell wider than the bounding box and shifted by an irrational
        // fraction of a cell, so that no face plane lines up with the cell centres.
        let (lo, hi) = bbox(s.vertices());
        let n = 160;
        let h = [0, 1, 2].map(|k| (hi[k] - lo[k]) / (n - 1) as f64);
        #[allow(clippy::approx_constant)] // 0.318 is a fraction of a cell, not 1/pi
        let lo = [0, 1, 2].map(|k| lo[k] - h[k] * [0.318, 0.271, 0.141][k]);
        let dv = h[0] * h[1] * h[2];
        let (mut v, mut m1, mut izz) = (0.0, [0.0; 3], 0.0);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let p = [
                        lo[0] + (i as f64 + 0.5) * h[0],
                        lo[1] + (j as f64 + 0.5) * h[1],
                        lo[2] + (k as f64 + 0.5) * h[2],
                    ];
                    if s.faces().iter().all(|f| dot(f.normal, p) <= f.offset) {
                        v += dv;
                        m1 = add(m1, scale(p, dv));
                        izz += dv * (p[0] * p[0] + p[1] * p[1]);
                    }
                }
            }
        }
        let c = scale(m1, 1.0 / v);
        izz -= v * (c[0] * c[0] + c[1] * c[1]);
        assert_close(v, mp.volume, 1e-3, "grid volume");
        assert_close(izz, mp.principal_moments[2], 1e-3, "grid inertia");
    }
}

#[test]
fn shape_off_origin_rotated_cube_and_box() {
    let rot = rotation([1.0, 2.0, -0.5], 0.7);
    let t = [1.0, 2.0, 3.0];
    let a = 0.5;
    let place = |s: &ConvexShape| -> Vec<[f64; 3]> { s.vertices().iter().map(|v| add(mat_vec(&rot, *v), t)).collect() };
    let cube = ConvexShape::from_vertices(&place(&ConvexShape::cube(a).unwrap())).unwrap();
    check_invariants(&cube);
    assert_eq!((cube.vertices().len(), cube.edges().len(), cube.faces().len()), (8, 12, 6));
    let mp = cube.mass_properties(RHO);
    for k in 0..3 {
        assert!((mp.centre_of_mass[k] - t[k]).abs() < 1e-14, "{:?}", mp.centre_of_mass);
        assert_close(mp.principal_moments[k], mp.mass * a * a / 6.0, 1e-12, "moment");
    }
    assert_close(mp.volume, a * a * a, 1e-12, "volume");

    // A box: same moments, axes = the rotated box axes (up to sign).
    let b0 = ConvexShape::box_shape([0.1, 0.2, 0.3]).unwrap();
    let m0 = b0.mass_properties(RHO);
    let b = ConvexShape::from_vertices(&place(&b0)).unwrap();
    let mp = b.mass_properties(RHO);
    for k in 0..3 {
        assert!((mp.centre_of_mass[k] - t[k]).abs() < 1e-14);
        assert_close(mp.principal_moments[k], m0.principal_moments[k], 1e-12, "box moment");
        let want = mat_vec(&rot, m0.principal_axes[k]);
        assert!((dot(want, mp.principal_axes[k]).abs() - 1.0).abs() < 1e-12, "axis {k}");
    }
    // Centred: COM at the origin, diagonal inertia, ascending, and the frame maps back.
    let (c, frame) = b.centred();
    check_invariants(&c);
    let mc = c.mass_properties(RHO);
    for k in 0..3 {
        assert!(mc.centre_of_mass[k].abs() < 1e-14);
    }
    assert_diag(&mc.inertia_about_com, m0.principal_moments, 1e-12);
    for (p, q) in b.vertices().iter().zip(c.vertices()) {
        let back = frame.to_input(*q);
        assert!(norm(sub(back, *p)) < 1e-14);
        assert!(norm(sub(frame.to_body(*p), *q)) < 1e-15);
    }
    let det = dot(frame.rotation[0], cross(frame.rotation[1], frame.rotation[2]));
    assert!((det - 1.0).abs() < 1e-12);
}

#[test]
fn shape_mass_properties_independent_of_vertex_clustering() {
    // A cube whose top face carries many extra (coplanar) points given explicitly: the
    // vertex mean moves up, the centre of mass must not.
    let mut v = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    // Split the top edge (4,5) with points on it: the top face and front face carry them.
    let extra: Vec<usize> = (1..10)
        .map(|k| {
            v.push([k as f64 / 10.0, 0.0, 1.0]);
            v.len() - 1
        })
        .collect();
    let mut top = vec![4];
    top.extend(&extra);
    top.extend([5, 6, 7]);
    let mut front = vec![0, 1, 5];
    front.extend(extra.iter().rev());
    front.push(4);
    let faces = vec![vec![0, 3, 2, 1], top, front, vec![1, 2, 6, 5], vec![2, 3, 7, 6], vec![3, 0, 4, 7]];
    let s = ConvexShape::from_faces(&v, &faces).unwrap();
    let mp = s.mass_properties(1.0);
    for k in 0..3 {
        assert!((mp.centre_of_mass[k] - 0.5).abs() < 1e-14);
    }
    assert_diag(&mp.inertia_about_com, [1.0 / 6.0; 3], 1e-12);
}

#[test]
fn shape_prism_and_scaling() {
    let (n, r, h) = (6, 0.01, 0.03);
    let s = ConvexShape::prism(n, r, h).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (12, 18, 8));
    let area = 0.5 * n as f64 * r * r * (2.0 * std::f64::consts::PI / n as f64).sin();
    let mp = s.mass_properties(1.0);
    assert_close(mp.volume, area * h, 1e-12, "prism volume");
    // Hexagonal prism: I_zz = m (5/12) r^2 for a regular hexagon of side r.
    assert_close(mp.inertia_about_com[2][2], mp.mass * 5.0 / 12.0 * r * r, 1e-12, "hex prism I_zz");

    let d = ConvexShape::dodecahedron(1.0).unwrap().scaled_to_bounding_radius(4.95e-3).unwrap();
    check_invariants(&d);
    assert_close(d.bounding_radius(), 4.95e-3, 1e-12, "scaled bounding radius");
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let edge = 4.95e-3 * 2.0 / (3f64.sqrt() * phi);
    for e in d.edges() {
        assert_close(norm(sub(d.vertices()[e[0]], d.vertices()[e[1]])), edge, 1e-12, "scaled edge");
    }
    assert!(ConvexShape::cube(1.0).unwrap().scaled_to_bounding_radius(-1.0).is_err());
    assert!(ConvexShape::prism(2, 1.0, 1.0).is_err());
    assert!(ConvexShape::cube(f64::NAN).is_err());
    assert!(ConvexShape::prism(64, 1.0, 1.0).unwrap().vertices().len() == 128);
    assert!(!ConvexShape::prism(64, 1.0, 1.0).unwrap().fits_constant_memory());
}

#[test]
fn shape_random_cloud_hull_contains_all_points() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for (trial, n) in [(0, 10usize), (1, 50), (2, 300), (3, 1000)] {
        let mut p: Vec<[f64; 3]> =
            (0..n).map(|_| [rng.next() * 2.0 - 1.0, rng.next() * 3.0 + 5.0, rng.next() - 0.5]).collect();
        if trial == 3 {
            // Points on a sphere: nearly all on the hull.
            for q in &mut p {
                let d = norm(sub(*q, [0.0, 6.5, 0.0]));
                *q = add([0.0, 6.5, 0.0], scale(sub(*q, [0.0, 6.5, 0.0]), 1.0 / d));
            }
        }
        let s = ConvexShape::from_vertices(&p).unwrap();
        check_invariants(&s);
        let tol = 1e-9 * bbox_diagonal(&p);
        for q in &p {
            for f in s.faces() {
                assert!(dot(f.normal, *q) - f.offset <= 2.0 * tol);
            }
        }
        // Every hull vertex is an input point.
        for v in s.vertices() {
            assert!(p.contains(v));
        }
        // Explicit faces of the hull are accepted back and give the same volume.
        let faces: Vec<Vec<usize>> = s.faces().iter().map(|f| f.vertices.clone()).collect();
        let again = ConvexShape::from_faces(s.vertices(), &faces).unwrap();
        assert_close(again.mass_properties(1.0).volume, s.mass_properties(1.0).volume, 1e-14, "volume");
        // Volume of the hull is at least the volume of any tetrahedron of input points.
        let v = s.mass_properties(1.0).volume;
        let t = dot(sub(p[1], p[0]), cross(sub(p[2], p[0]), sub(p[3], p[0]))).abs() / 6.0;
        assert!(v >= t);
        // Deterministic.
        assert_eq!(ConvexShape::from_vertices(&p).unwrap(), s);
    }
}

#[test]
fn shape_from_faces_fixes_orientation_and_rejects_bad_input() {
    let v = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    let good = vec![
        vec![0, 3, 2, 1],
        vec![4, 5, 6, 7],
        vec![0, 1, 5, 4],
        vec![1, 2, 6, 5],
        vec![2, 3, 7, 6],
        vec![3, 0, 4, 7],
    ];
    let (s, rev) = ConvexShape::from_faces_report(&v, &good, DEFAULT_TOLERANCE).unwrap();
    assert!(rev.is_empty());
    check_invariants(&s);
    // Face 1 given clockwise: fixed and reported.
    let mut flipped = good.clone();
    flipped[1].reverse();
    let (s2, rev) = ConvexShape::from_faces_report(&v, &flipped, DEFAULT_TOLERANCE).unwrap();
    assert_eq!(rev, vec![1]);
    assert_close(s2.mass_properties(1.0).volume, 1.0, 1e-12, "volume");

    let err = |v: &[[f64; 3]], f: &[Vec<usize>]| ConvexShape::from_faces(v, f).unwrap_err().to_string();
    // Non-convex: push vertex 6 inwards (the top face stays planar? no: it becomes non-planar,
    // so move the whole top-right edge in and keep faces planar: a notch).
    let mut nc = v.clone();
    nc[6] = [0.5, 0.5, 0.5];
    let e = err(&nc, &good);
    assert!(e.contains("faces[") && (e.contains("not planar") || e.contains("not convex")), "{e}");
    // A genuinely non-convex but closed, planar-faced shape: a dented cube (vertex 6 pulled
    // along the diagonal, faces triangulated around it).
    let mut dent = v.clone();
    dent[6] = [0.7, 0.7, 0.7];
    let tri = vec![
        vec![0, 3, 2, 1],
        vec![0, 1, 5, 4],
        vec![3, 0, 4, 7],
        vec![4, 5, 6],
        vec![4, 6, 7],
        vec![1, 2, 6],
        vec![1, 6, 5],
        vec![2, 3, 7],
        vec![2, 7, 6],
    ];
    let e = err(&dent, &tri);
    assert!(e.contains("not convex"), "{e}");
    assert!(e.starts_with("faces["), "{e}");
    // Open: a face missing.
    let e = err(&v, &good[..5]);
    assert!(e.contains("shared by 1 face"), "{e}");
    // Non-planar face.
    let mut np = v.clone();
    np[6] = [1.0, 1.0, 1.2];
    let e = err(&np, &good);
    assert!(e.contains("not planar"), "{e}");
    // Index out of range, repeated index, too few vertices in a face.
    let mut bad = good.clone();
    bad[2] = vec![0, 1, 9, 4];
    assert!(err(&v, &bad).starts_with("faces[2]: vertex index 9 out of range"));
    bad[2] = vec![0, 1, 1, 4];
    assert!(err(&v, &bad).contains("appears twice"));
    bad[2] = vec![0, 1];
    assert!(err(&v, &bad).contains("at least 3"));
    // Unused vertex.
    let mut extra = v.clone();
    extra.push([0.5, 0.5, 0.5]);
    assert_eq!(err(&extra, &good), "vertices[8]: not used by any face");
    // Non-convex polygon face is caught even if the solid test would pass: a square face
    // given in bow-tie order.
    let mut bow = good.clone();
    bow[1] = vec![4, 6, 5, 7];
    assert!(err(&v, &bow).starts_with("faces["));
}

#[test]
fn shape_degenerate_inputs_rejected() {
    let e = |p: &[[f64; 3]]| ConvexShape::from_vertices(p).unwrap_err();
    assert!(matches!(e(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), ShapeError::TooFew { got: 3, .. }));
    let coplanar: Vec<[f64; 3]> = (0..10).map(|k| [k as f64, (k * k) as f64, 2.0]).collect();
    let m = e(&coplanar).to_string();
    assert!(m.contains("coplanar"), "{m}");
    let collinear: Vec<[f64; 3]> = (0..10).map(|k| [k as f64, 2.0 * k as f64, 1.0]).collect();
    assert!(e(&collinear).to_string().contains("collinear"));
    let mut dup = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    dup.push([1.0 + 1e-13, 0.0, 0.0]);
    assert!(matches!(e(&dup), ShapeError::Duplicate { first: 1, second: 4, .. }), "{}", e(&dup));
    let mut nan = dup.clone();
    nan[4] = [0.3, f64::NAN, 0.1];
    assert!(e(&nan).to_string().starts_with("vertices[4]: coordinates must be finite"));
    let mut inf = dup.clone();
    inf[2] = [f64::INFINITY, 0.0, 0.0];
    assert!(matches!(e(&inf), ShapeError::NotFinite { vertex: 2, .. }));
    // Nearly coplanar within the tolerance.
    let flat = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1e-12]];
    assert!(e(&flat).to_string().contains("coplanar"));
    assert!(ConvexShape::from_vertices_with_tolerance(&flat, 0.0).is_err());
}

#[test]
fn shape_json_and_names() {
    let s = ConvexShape::from_json_str(
        r#"{"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1],[0.1,0.1,0.1]]}"#,
        DEFAULT_TOLERANCE,
    )
    .unwrap();
    assert_eq!(s.vertices().len(), 4);
    assert_close(s.mass_properties(1.0).volume, 1.0 / 6.0, 1e-12, "json tet");
    let s = ConvexShape::from_json_str(
        r#"{"name": "t", "vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], "faces": [[0,2,1],[0,1,3],[0,3,2],[1,2,3]]}"#,
        DEFAULT_TOLERANCE,
    )
    .unwrap();
    assert_eq!(s.faces().len(), 4);
    let err = |t: &str| ConvexShape::from_json_str(t, DEFAULT_TOLERANCE).unwrap_err().to_string();
    assert_eq!(err(r#"{"vertices": [[0,0,0],[1,0]]}"#), "vertices[1]: expected 3 numbers, got 2");
    assert!(err(r#"{"vertices": [[0,0,0],[1,0,"a"]]}"#).starts_with("vertices[1][2]: must be a finite number"));
    assert!(err(r#"{"vertex": []}"#).starts_with("vertex: unknown field"));
    assert!(err(r#"{}"#).starts_with("vertices: missing field"));
    assert!(err(r#"{"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], "faces": [[0,-1,2]]}"#)
        .starts_with("faces[0][1]: must be a non-negative integer"));
    assert!(err("[1, 2]").starts_with("(document): must be a JSON object"));

    assert_eq!(named("dodecahedron", None).unwrap().vertices().len(), 20);
    assert_close(named("cube", Some(2.0)).unwrap().mass_properties(1.0).volume, 8.0, 1e-12, "named cube");
    assert_close(named("box:1x2x3", None).unwrap().mass_properties(1.0).volume, 6.0, 1e-12, "named box");
    assert_eq!(named("prism:5:1:1", None).unwrap().faces().len(), 7);
    assert!(named("box:1x2x3", Some(1.0)).unwrap_err().to_string().starts_with("edge: does not apply"));
    assert!(named("box:1x2", None).is_err());
    assert!(named("box:1x-2x3", None).unwrap_err().to_string().starts_with("size[1]: must be"));
    assert!(named("prism:x:1:1", None).unwrap_err().to_string().starts_with("prism N"));
    assert!(named("sphere", None).unwrap_err().to_string().contains("unknown shape"));
    assert!(named("cube", Some(0.0)).unwrap_err().to_string().starts_with("edge: must be"));
}

#[test]
fn shape_json_says_what_it_changed() {
    let report = |t: &str| ConvexShape::from_json_str_report(t, DEFAULT_TOLERANCE).unwrap();
    // An interior point and a point on an edge are dropped, and the note names both.
    let (s, notes) = report(r#"{"vertices": [[0,0,0],[1,0,0],[0.2,0.2,0.2],[0,1,0],[0.5,0,0],[0,0,1]]}"#);
    assert_eq!(s.vertices().len(), 4);
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].starts_with("vertices[2], vertices[4]: 2 of the 6 listed points are not a corner"),
        "{}",
        notes[0]
    );
    // Faces 0 and 3 written clockwise seen from outside: reversed, and said.
    let (s, notes) =
        report(r#"{"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], "faces": [[0,1,2],[0,1,3],[0,3,2],[1,3,2]]}"#);
    assert_eq!(s.faces().len(), 4);
    assert_eq!(
        notes,
        vec!["faces[0], faces[3]: wound clockwise seen from outside (back-facing); reversed to face outward"]
    );
    // Exactly what was written: no note.
    let (_, notes) =
        report(r#"{"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], "faces": [[0,2,1],[0,1,3],[0,3,2],[1,2,3]]}"#);
    assert!(notes.is_empty(), "{notes:?}");
}

#[test]
fn shape_jacobi_eigen_random_symmetric() {
    let mut rng = Rng(12345);
    for _ in 0..200 {
        let mut m = [[0.0; 3]; 3];
        for j in 0..3 {
            for k in j..3 {
                let x = rng.next() * 2.0 - 1.0;
                m[j][k] = x;
                m[k][j] = x;
            }
        }
        let (l, v) = jacobi_eigen(&m);
        for i in 0..3 {
            let x = [v[0][i], v[1][i], v[2][i]];
            let mx = mat_vec(&m, x);
            for k in 0..3 {
                assert!((mx[k] - l[i] * x[k]).abs() < 1e-13, "{m:?}");
            }
        }
        let (l, ax) = principal_frame(&m);
        assert!(l[0] <= l[1] && l[1] <= l[2]);
        for i in 0..3 {
            let mx = mat_vec(&m, ax[i]);
            for k in 0..3 {
                assert!((mx[k] - l[i] * ax[i][k]).abs() < 1e-12);
            }
            assert!((norm(ax[i]) - 1.0).abs() < 1e-13);
        }
        assert!((dot(ax[0], cross(ax[1], ax[2])) - 1.0).abs() < 1e-12);
    }
    // Two equal eigenvalues: axes still orthonormal eigenvectors, right-handed.
    let rot = rotation([0.3, -1.0, 0.2], 1.1);
    let d = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]];
    let rt = [[rot[0][0], rot[1][0], rot[2][0]], [rot[0][1], rot[1][1], rot[2][1]], [rot[0][2], rot[1][2], rot[2][2]]];
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                m[i][j] += rot[i][k] * d[k][k] * rt[k][j];
            }
        }
    }
    let (l, ax) = principal_frame(&m);
    assert!((l[0] - 1.0).abs() < 1e-12 && (l[1] - 1.0).abs() < 1e-12 && (l[2] - 3.0).abs() < 1e-12);
    for i in 0..3 {
        let mx = mat_vec(&m, ax[i]);
        for k in 0..3 {
            assert!((mx[k] - l[i] * ax[i][k]).abs() < 1e-12);
        }
    }
    assert!((dot(ax[0], cross(ax[1], ax[2])) - 1.0).abs() < 1e-12);
}

#[test]
fn shape_hull_merges_coplanar_points_robustly() {
    let rot = rotation([-0.2, 0.9, 0.4], 2.3);
    let t = [0.3, -7.0, 12.0];
    let place = |p: [f64; 3]| add(mat_vec(&rot, p), t);
    // A rotated 5x5x5 lattice (points on faces, edges and inside): a cube.
    let mut p = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            for k in 0..5 {
                p.push(place([i as f64 * 0.25, j as f64 * 0.25, k as f64 * 0.25]));
            }
        }
    }
    let s = ConvexShape::from_vertices(&p).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (8, 12, 6));
    assert_close(s.mass_properties(1.0).volume, 1.0, 1e-12, "lattice cube");

    // Random points on the faces of a box plus its corners: still 6 quads.
    let mut rng = Rng(77);
    let b = [0.2, 0.5, 0.9];
    let mut p: Vec<[f64; 3]> = Vec::new();
    for _ in 0..400 {
        let mut q = [rng.next() * b[0], rng.next() * b[1], rng.next() * b[2]];
        let axis = (rng.next() * 3.0) as usize;
        q[axis] = if rng.next() < 0.5 { 0.0 } else { b[axis] };
        p.push(place(q));
    }
    for c in 0..8 {
        p.push(place([[0.0, b[0]][c & 1], [0.0, b[1]][(c >> 1) & 1], [0.0, b[2]][c >> 2]]));
    }
    let s = ConvexShape::from_vertices(&p).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (8, 12, 6));
    assert_close(s.mass_properties(1.0).volume, b[0] * b[1] * b[2], 1e-12, "box from surface points");

    // A rotated, translated dodecahedron with interior points: 20 vertices, 12 pentagons,
    // the same mass properties as the generator's.
    let d = ConvexShape::dodecahedron(0.01).unwrap();
    let md = d.mass_properties(RHO);
    let mut p: Vec<[f64; 3]> = Vec::new();
    for _ in 0..300 {
        let (i, j) = ((rng.next() * 20.0) as usize, (rng.next() * 20.0) as usize);
        let w = rng.next();
        if i == j {
            continue;
        }
        p.push(place(add(scale(d.vertices()[i], w * 0.9), scale(d.vertices()[j], (1.0 - w) * 0.9))));
    }
    p.extend(d.vertices().iter().map(|v| place(*v)));
    let s = ConvexShape::from_vertices(&p).unwrap();
    check_invariants(&s);
    assert_eq!((s.vertices().len(), s.edges().len(), s.faces().len()), (20, 30, 12));
    assert_eq!(face_sizes(&s), vec![5; 12]);
    let ms = s.mass_properties(RHO);
    assert_close(ms.volume, md.volume, 1e-12, "volume");
    for k in 0..3 {
        assert_close(ms.principal_moments[k], md.principal_moments[k], 1e-12, "moment");
        assert!((ms.centre_of_mass[k] - t[k]).abs() < 1e-13);
    }
}

/// Heavily degenerate inputs (random subsets of a small integer lattice, so many points are
/// coplanar and collinear): the hull never panics and, when the points span a volume,
/// never fails; the result contains every point and passes the invariants.
#[test]
fn shape_hull_fuzz_lattice_subsets() {
    let mut rng = Rng(2024);
    let mut ok = 0;
    for trial in 0..400 {
        let n = 4 + (rng.next() * 40.0) as usize;
        let mut p: Vec<[f64; 3]> = Vec::new();
        while p.len() < n {
            let q = [(rng.next() * 4.0).floor(), (rng.next() * 4.0).floor(), (rng.next() * 4.0).floor()];
            if !p.contains(&q) {
                p.push(q);
            }
        }
        match ConvexShape::from_vertices(&p) {
            Ok(s) => {
                check_invariants(&s);
                for q in &p {
                    for f in s.faces() {
                        assert!(dot(f.normal, *q) - f.offset <= 1e-9, "trial {trial}");
                    }
                }
                ok += 1;
            }
            Err(ShapeError::Degenerate(_)) => {}
            Err(e) => panic!("trial {trial}: {e}; points {p:?}"),
        }
    }
    assert!(ok > 300, "{ok}");
}
