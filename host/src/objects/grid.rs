//! The mesh broad phase: a uniform grid per mesh, in its rest frame, built once.
//!
//! Without it every particle tests every triangle and edge row of every mesh each step,
//! O(particles x triangles), which a CAD mesh of thousands of triangles makes the whole
//! cost of a step. Meshes do not deform and move only by their pose, so a grid over the
//! rest frame never changes: each cell lists (CSR, ascending) every triangle and edge row
//! within `reach` of the cell's box, `reach` being the farthest a particle centre can be
//! from a triangle it touches. A particle then looks up the one cell holding its centre
//! (`blaze_kernels::objects::mesh_cell`) and tests only that list: no deduplication, and
//! since only triangles that cannot touch are left out and the order is kept, the contacts
//! are bitwise those of the full loop.
//!
//! Layout in the cell table (`ObjectTable::cells`), from the mesh row's `cells`:
//! `2 n_cells + 1` offsets (cell c: triangles from `[2c]`, edges from `[2c + 1]` to
//! `[2c + 2]`, all indices into the table itself), then the lists, cell after cell.

use blaze_kernels::math::Real;
use blaze_kernels::objects::{MeshTriangle, WallObject};

/// Most cells of one mesh's grid. The cell is the reach (below); a mesh that would need
/// more cells than this gets larger ones. 2^18 cells are 2 MiB of offsets, and cover a
/// box 64 reaches wide on every side (a 0.45 m drum for beads of 7 mm radius), past which
/// a cell lists more triangles but the table stays bounded.
pub const MAX_GRID_CELLS: usize = 1 << 18;

/// Grid entries above this (over all meshes) are refused: the table is indexed by u32,
/// and 2^28 entries (1 GiB) are far beyond any sensible mesh.
const MAX_TABLE: usize = 1 << 28;

/// Relative margin on the reach: a polyhedron's vertex may lie a little beyond its
/// bounding radius (rounding of the shape), and the kernels' edge test allows 1.001 r.
const REACH_MARGIN: f64 = 0.01;

/// Absolute margin, as a fraction of the largest coordinate of the grid: covers the
/// kernels' rounding of the cell index and of the distances they test (about 100 ulps
/// in f32).
const ROUNDING_MARGIN: f64 = 1e-5;

/// The grid of a mesh could not be built (the table would be too large).
#[derive(Debug, thiserror::Error)]
#[error("the mesh broad-phase table would need {entries} entries, more than {MAX_TABLE} (a mesh of very long thin triangles?)")]
pub struct GridTooLarge {
    /// Entries it would need.
    pub entries: usize,
}

/// Builds the grid of one mesh and writes its fields into `row` (`cells`, `grid_dims`,
/// `grid_origin`, `grid_inv_cell`), appending it to `table`.
///
/// `tris` and `edges` are the mesh's triangles and edge rows (rest frame, device
/// coordinates); `reach` is the farthest a particle centre can be from a triangle or edge
/// it touches (a sphere's radius; twice a polyhedron's bounding radius, since a vertex up to
/// `r` from the centre is tested up to `r` behind a face). `max_cells` bounds the cells
/// ([`MAX_GRID_CELLS`]; 1 gives one cell listing everything: the full loop).
///
/// Cell size: `reach` (with margins), the smallest size at which a cell's list is not
/// dominated by the reach around it: a particle tests the triangles within `reach` of a box
/// of side `h`, about `(h + 2 reach)^2` of surface, 9 reach^2 at `h = reach`; halving `h`
/// would save under a third of that for 8 times the cells, doubling it would cost 1.8
/// times the tests. Larger when the mesh would need more than `max_cells` cells.
pub fn build_grid(
    row: &mut WallObject,
    tris: &[MeshTriangle],
    edges: &[MeshTriangle],
    reach: f64,
    max_cells: usize,
    table: &mut Vec<u32>,
) -> Result<(), GridTooLarge> {
    let corner = |c: [Real; 4]| [c[0] as f64, c[1] as f64, c[2] as f64];
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for t in tris {
        for c in t {
            let p = corner(*c);
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
    }
    let big = (0..3).map(|d| lo[d].abs().max(hi[d].abs())).fold(0.0, f64::max) + reach;
    let dist = reach * (1.0 + REACH_MARGIN) + ROUNDING_MARGIN * big;
    for d in 0..3 {
        lo[d] -= dist;
        hi[d] += dist;
    }
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let dims_for = |h: f64| ext.map(|e| ((e / h).ceil() as usize).max(1));
    let mut h = dist.max((ext[0] * ext[1] * ext[2] / max_cells.max(1) as f64).cbrt());
    let mut dims = dims_for(h);
    while dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]) > max_cells.max(1) {
        h *= 1.05;
        dims = dims_for(h);
    }
    // What the kernels use: the rounded origin and inverse size; the cell boxes are taken
    // from these same values.
    let origin = lo.map(|x| x as Real);
    let inv = (1.0 / h) as Real;
    let (o, hc) = (origin.map(f64::from), 1.0 / f64::from(inv));
    let n_cells = dims[0] * dims[1] * dims[2];

    // (cell, index) pairs, generated in ascending index order per kind: a stable counting
    // sort by cell then leaves every list ascending.
    let mut pairs: [Vec<(u32, u32)>; 2] = [Vec::new(), Vec::new()];
    let segments: Vec<MeshTriangle> = edges.iter().map(|e| [e[0], e[1], e[1]]).collect();
    for (kind, rows) in [tris, &segments[..]].into_iter().enumerate() {
        for (i, t) in rows.iter().enumerate() {
            let v = t.map(corner);
            let range = |d: usize| {
                let a = v.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min) - dist;
                let b = v.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max) + dist;
                let cell = |x: f64| (((x - o[d]) / hc).floor().max(0.0) as usize).min(dims[d] - 1);
                cell(a)..=cell(b)
            };
            for z in range(2) {
                for y in range(1) {
                    for x in range(0) {
                        let centre =
                            [o[0] + (x as f64 + 0.5) * hc, o[1] + (y as f64 + 0.5) * hc, o[2] + (z as f64 + 0.5) * hc];
                        if triangle_touches_box(&v, centre, 0.5 * hc + dist) {
                            pairs[kind].push(((x + dims[0] * (y + dims[1] * z)) as u32, i as u32));
                        }
                    }
                }
            }
        }
    }
    let base = table.len();
    let entries = base + 2 * n_cells + 1 + pairs[0].len() + pairs[1].len();
    if entries > MAX_TABLE {
        return Err(GridTooLarge { entries });
    }
    // Offsets: count per (cell, kind) slot, then an exclusive scan from the lists' start.
    let mut offsets = vec![0u32; 2 * n_cells + 1];
    for (kind, list) in pairs.iter().enumerate() {
        for &(c, _) in list {
            offsets[2 * c as usize + kind + 1] += 1;
        }
    }
    offsets[0] = (base + 2 * n_cells + 1) as u32;
    for k in 1..offsets.len() {
        offsets[k] += offsets[k - 1];
    }
    table.extend_from_slice(&offsets);
    table.resize(entries, 0);
    let mut next: Vec<u32> = offsets[..2 * n_cells].to_vec();
    for (kind, list) in pairs.iter().enumerate() {
        for &(c, i) in list {
            let slot = &mut next[2 * c as usize + kind];
            table[*slot as usize] = i;
            *slot += 1;
        }
    }
    row.cells = base as u32;
    row.grid_dims = dims.map(|n| n as u32);
    row.grid_origin = origin;
    row.grid_inv_cell = inv;
    Ok(())
}

/// `true` unless a separating axis shows the triangle (or segment `[a, b, b]`) outside the
/// cube of half-width `half` around `centre` (Akenine-Moeller's 13 axes, f64, touching
/// counts as inside). A cube grown by the reach contains every point within the reach of
/// the cell, so this lists a superset of the triangles that can touch: some near the
/// cube's corners cannot, none is missed.
fn triangle_touches_box(t: &[[f64; 3]; 3], centre: [f64; 3], half: f64) -> bool {
    let v = t.map(|p| [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]]);
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let separates = |axis: [f64; 3]| {
        let p = v.map(|q| dot(q, axis));
        let r = half * (axis[0].abs() + axis[1].abs() + axis[2].abs());
        p.iter().copied().fold(f64::INFINITY, f64::min) > r || p.iter().copied().fold(f64::NEG_INFINITY, f64::max) < -r
    };
    let units = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    if units.iter().any(|&u| separates(u)) {
        return false;
    }
    let e = [sub(v[1], v[0]), sub(v[2], v[1]), sub(v[0], v[2])];
    if separates(cross(e[0], e[1])) {
        return false;
    }
    !e.iter().any(|&f| units.iter().any(|&u| separates(cross(u, f))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use blaze_kernels::math::Vec3;
    use blaze_kernels::objects::{kind, mesh_cell};

    fn tri(a: [Real; 3], b: [Real; 3], c: [Real; 3]) -> MeshTriangle {
        [[a[0], a[1], a[2], 0.0], [b[0], b[1], b[2], 0.0], [c[0], c[1], c[2], 0.0]]
    }

    #[test]
    fn box_test_separates_and_touches() {
        let t = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        // The triangle's plane is z = 0: a cube of half-width 0.5 at z = 0.6 misses it,
        // at z = 0.5 touches it.
        assert!(!triangle_touches_box(&t, [0.2, 0.2, 0.6], 0.5));
        assert!(triangle_touches_box(&t, [0.2, 0.2, 0.5], 0.5));
        // Beyond the hypotenuse x + y = 1: only the edge axis separates.
        assert!(!triangle_touches_box(&t, [0.9, 0.9, 0.0], 0.1));
        assert!(triangle_touches_box(&t, [0.55, 0.55, 0.0], 0.1));
        // A segment as [a, b, b].
        let s = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        assert!(!triangle_touches_box(&s, [0.8, 0.2, 0.0], 0.2));
        assert!(triangle_touches_box(&s, [0.6, 0.4, 0.0], 0.2));
    }

    /// A floor of 2 n^2 triangles over [0, 1]^2 at z = 0.
    fn floor(n: usize) -> Vec<MeshTriangle> {
        let p = |i: usize, j: usize| [i as Real / n as Real, j as Real / n as Real, 0.0];
        let mut t = Vec::new();
        for j in 0..n {
            for i in 0..n {
                t.push(tri(p(i, j), p(i + 1, j), p(i + 1, j + 1)));
                t.push(tri(p(i, j), p(i + 1, j + 1), p(i, j + 1)));
            }
        }
        t
    }

    #[test]
    fn cells_list_every_triangle_within_reach_in_ascending_order() {
        let tris = floor(20);
        let reach = 0.03;
        let mut row = WallObject::still(kind::MESH, 0);
        let mut table = vec![7, 7]; // something before: offsets are into the whole table
        build_grid(&mut row, &tris, &[], reach, MAX_GRID_CELLS, &mut table).unwrap();
        assert_eq!(row.cells, 2);
        // Cells of about the reach: (1 + 2 * 0.0303) / 0.0303 = 35 across, 2 high.
        assert!(row.grid_dims[0] >= 30 && row.grid_dims[2] == 2, "{:?}", row.grid_dims);
        let dist2 = |x: Vec3, t: &MeshTriangle| {
            let (q, _) = blaze_kernels::narrow_phase::closest_point_triangle(
                x,
                Vec3::from4(t[0]),
                Vec3::from4(t[1]),
                Vec3::from4(t[2]),
            );
            (q - x).length_squared()
        };
        // Probe points over and beside the floor: every triangle within reach is listed,
        // the list ascends, and it is far shorter than the mesh.
        let mut longest = 0;
        for k in 0..2000 {
            let f = |m: usize| ((k * m) % 997) as Real / 997.0;
            let x = Vec3::new(1.1 * f(13) - 0.05, 1.1 * f(31) - 0.05, 0.07 * f(7) - 0.035);
            let cell = mesh_cell(&row, &table, x);
            assert!(cell.tris.windows(2).all(|w| w[0] < w[1]));
            for (i, t) in tris.iter().enumerate() {
                if (dist2(x, t) as f64) < reach * reach {
                    assert!(cell.tris.contains(&(i as u32)), "triangle {i} missing at {x:?}");
                }
            }
            longest = longest.max(cell.tris.len());
        }
        assert!(longest > 0 && longest < tris.len() / 10, "longest list {longest} of {}", tris.len());
        // Outside the grown box: nothing.
        assert!(mesh_cell(&row, &table, Vec3::new(0.5, 0.5, 0.05)).tris.is_empty());
        assert!(mesh_cell(&row, &table, Vec3::new(-0.05, 0.5, 0.0)).tris.is_empty());
    }

    #[test]
    fn one_cell_lists_everything() {
        let tris = floor(4);
        let edges: Vec<MeshTriangle> = super::super::edges::mesh_edges(&tris, false);
        let mut row = WallObject::still(kind::MESH, 0);
        let mut table = Vec::new();
        build_grid(&mut row, &tris, &edges, 0.01, 1, &mut table).unwrap();
        assert_eq!(row.grid_dims, [1, 1, 1]);
        let cell = mesh_cell(&row, &table, Vec3::new(0.5, 0.5, 0.0));
        assert_eq!(cell.tris, (0..tris.len() as u32).collect::<Vec<_>>());
        assert_eq!(cell.edges, (0..edges.len() as u32).collect::<Vec<_>>());
    }
}
