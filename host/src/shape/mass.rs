//! Volume, centre of mass and inertia tensor by integration over the faces, and the
//! principal frame (Jacobi eigen-decomposition of the symmetric inertia tensor).
//!
//! Method: each face loop `v0 v1 ... vk` is fanned into triangles `(v0, vi, vi+1)`, and each
//! triangle with a reference point `r` (the bounding box centre, for accuracy) forms a
//! tetrahedron with signed volume `a . (b x c) / 6` (`a, b, c` relative to `r`). By the
//! divergence theorem the signed tetrahedra sum to the solid exactly, wherever `r` is. For
//! one tetrahedron with vertices `0, a, b, c`:
//! `int x dV = V (a + b + c) / 4` and
//! `int x x^T dV = V/20 (a a^T + b b^T + c c^T + s s^T)`, `s = a + b + c`.
//! The inertia tensor about the centre of mass `c` is `rho (tr(C) E - C)` with
//! `C = int (x - c)(x - c)^T dV`. The vertex mean is never used: it is not the centre of
//! mass unless the vertices happen to be spread evenly.

use serde::Serialize;

use super::{add, bbox, cross, dot, mat_vec, norm, scale, sub, ConvexShape};

/// Mass properties of a homogeneous [`ConvexShape`], in the shape's own (input) axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MassProperties {
    /// Volume [m^3].
    pub volume: f64,
    /// Mass = density x volume [kg].
    pub mass: f64,
    /// Centre of mass [m] in the input frame.
    pub centre_of_mass: [f64; 3],
    /// Full inertia tensor about the centre of mass, input frame axes [kg m^2]:
    /// `I_xx = int rho (y^2 + z^2) dV`, `I_xy = -int rho x y dV`, ...
    pub inertia_about_com: [[f64; 3]; 3],
    /// Principal moments, ascending [kg m^2].
    pub principal_moments: [f64; 3],
    /// Principal axes as rows (unit vectors in the input frame, row `k` belongs to
    /// `principal_moments[k]`), right-handed: `axes[2] = axes[0] x axes[1]`. Where moments
    /// are equal (within 1e-9 relative) the axes are chosen closest to the input axes, so a
    /// cube's or a dodecahedron's axes are the identity.
    pub principal_axes: [[f64; 3]; 3],
}

/// A rigid frame: `body = rotation (input - origin)`, `input = origin + rotation^T body`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BodyFrame {
    /// The body origin (centre of mass) in input coordinates.
    pub origin: [f64; 3],
    /// Rows are the body axes (principal axes) in input coordinates.
    pub rotation: [[f64; 3]; 3],
}

impl BodyFrame {
    /// Input coordinates -> body coordinates.
    pub fn to_body(&self, p: [f64; 3]) -> [f64; 3] {
        mat_vec(&self.rotation, sub(p, self.origin))
    }
    /// Body coordinates -> input coordinates.
    pub fn to_input(&self, q: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        add(self.origin, [0, 1, 2].map(|k| r[0][k] * q[0] + r[1][k] * q[1] + r[2][k] * q[2]))
    }
}

impl ConvexShape {
    /// Volume, mass, centre of mass, inertia tensor about it and the principal frame, for a
    /// uniform `density` [kg/m^3].
    pub fn mass_properties(&self, density: f64) -> MassProperties {
        let (lo, hi) = bbox(&self.vertices);
        let r = scale(add(lo, hi), 0.5);
        let mut vol = 0.0;
        let mut m1 = [0.0; 3];
        let mut c2 = [[0.0; 3]; 3];
        for face in &self.faces {
            let lp = &face.vertices;
            let a = sub(self.vertices[lp[0]], r);
            for i in 1..lp.len() - 1 {
                let b = sub(self.vertices[lp[i]], r);
                let c = sub(self.vertices[lp[i + 1]], r);
                let v = dot(a, cross(b, c)) / 6.0;
                let s = add(add(a, b), c);
                vol += v;
                m1 = add(m1, scale(s, v / 4.0));
                for j in 0..3 {
                    for k in 0..3 {
                        c2[j][k] += v / 20.0 * (a[j] * a[k] + b[j] * b[k] + c[j] * c[k] + s[j] * s[k]);
                    }
                }
            }
        }
        let com_rel = scale(m1, 1.0 / vol);
        let mut cc = [[0.0; 3]; 3];
        for j in 0..3 {
            for k in 0..3 {
                cc[j][k] = c2[j][k] - vol * com_rel[j] * com_rel[k];
            }
        }
        // Exact symmetry.
        for (j, k) in [(0, 1), (0, 2), (1, 2)] {
            let m = 0.5 * (cc[j][k] + cc[k][j]);
            cc[j][k] = m;
            cc[k][j] = m;
        }
        let tr = cc[0][0] + cc[1][1] + cc[2][2];
        let mut inertia = [[0.0; 3]; 3];
        for j in 0..3 {
            for k in 0..3 {
                inertia[j][k] = density * (if j == k { tr } else { 0.0 } - cc[j][k]);
            }
        }
        let (principal_moments, principal_axes) = principal_frame(&inertia);
        MassProperties {
            volume: vol,
            mass: density * vol,
            centre_of_mass: add(r, com_rel),
            inertia_about_com: inertia,
            principal_moments,
            principal_axes,
        }
    }

    /// The shape moved into its principal frame: centre of mass at the origin, principal
    /// axes along x, y, z (ascending moments), and the frame that maps input coordinates to
    /// the new ones ([`BodyFrame::to_body`]). The inertia tensor of the result is diagonal.
    pub fn centred(&self) -> (ConvexShape, BodyFrame) {
        let mp = self.mass_properties(1.0);
        let frame = BodyFrame { origin: mp.centre_of_mass, rotation: mp.principal_axes };
        let shape = self.map_points(|p| frame.to_body(p), |n| mat_vec(&frame.rotation, n));
        (shape, frame)
    }
}

/// Eigenvalues (unsorted) and eigenvectors (columns of the returned matrix) of a
/// symmetric 3x3 matrix by cyclic Jacobi rotations.
pub(crate) fn jacobi_eigen(m: &[[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut a = *m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale2: f64 = a.iter().flatten().map(|x| x * x).sum();
    for _sweep in 0..64 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if off <= 1e-36 * scale2 || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            // Rotation P (P_pp = P_qq = c, P_pq = s, P_qp = -s) zeroing a_pq in P^T A P.
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = if theta.abs() > 1e150 {
                0.5 / theta
            } else {
                theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
            };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            let mut pm = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            pm[p][p] = c;
            pm[q][q] = c;
            pm[p][q] = s;
            pm[q][p] = -s;
            a = mul(&transpose(&pm), &mul(&a, &pm));
            a[p][q] = 0.0;
            a[q][p] = 0.0;
            v = mul(&v, &pm);
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

fn mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

fn transpose(a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    [[a[0][0], a[1][0], a[2][0]], [a[0][1], a[1][1], a[2][1]], [a[0][2], a[1][2], a[2][2]]]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / norm(a))
}

/// Makes the largest-magnitude component positive (first one on ties).
fn canonical_sign(a: [f64; 3]) -> [f64; 3] {
    let mut k = 0;
    for j in 1..3 {
        if a[j].abs() > a[k].abs() {
            k = j;
        }
    }
    if a[k] < 0.0 {
        scale(a, -1.0)
    } else {
        a
    }
}

/// The input axis most nearly perpendicular to `u`, with the `u` component removed.
fn perpendicular_input_axis(u: [f64; 3]) -> [f64; 3] {
    let mut k = 0;
    for j in 1..3 {
        if u[j].abs() < u[k].abs() {
            k = j;
        }
    }
    let mut e = [0.0; 3];
    e[k] = 1.0;
    canonical_sign(normalize(sub(e, scale(u, dot(e, u)))))
}

/// Ascending principal moments and right-handed unit axes (rows). Equal moments (within
/// 1e-9 relative) get axes nearest the input axes.
pub(crate) fn principal_frame(m: &[[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let (vals, vecs) = jacobi_eigen(m);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
    let l = idx.map(|i| vals[i]);
    let col = |i: usize| [vecs[0][i], vecs[1][i], vecs[2][i]];
    let e = idx.map(col);
    let big = l.iter().fold(0.0f64, |x, y| x.max(y.abs()));
    let eq = |a: f64, b: f64| (a - b).abs() <= 1e-9 * big;
    let (e01, e12) = (eq(l[0], l[1]), eq(l[1], l[2]));
    let axes = if e01 && e12 {
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    } else if e12 {
        // Distinct smallest axis; the pair spans its perpendicular plane.
        let u = canonical_sign(e[0]);
        let v = perpendicular_input_axis(u);
        [u, v, cross(u, v)]
    } else if e01 {
        // Distinct largest axis u: rows 0, 1 span its perpendicular plane, row 2 = +-u.
        let u = canonical_sign(e[2]);
        let a0 = perpendicular_input_axis(u);
        let a1 = cross(u, a0);
        [a0, a1, cross(a0, a1)]
    } else {
        let a0 = canonical_sign(e[0]);
        let a1 = canonical_sign(normalize(sub(e[1], scale(a0, dot(a0, e[1])))));
        [a0, a1, cross(a0, a1)]
    };
    (l, axes)
}
