//! 3-D convex hull: quickhull with a distance tolerance, then coplanar triangles merged
//! into polygons and points on edges removed.
//!
//! Robustness: a point is "outside" a face only if it is more than `tol` above its plane,
//! so points on a face (a cube's fourth corner) never create slivers; the visible region
//! is grown from the face that sees the point best, so it is connected; its horizon must be
//! one simple cycle, else the construction stops with an error instead of producing a
//! non-manifold surface. Points left without a face are checked against every face
//! before they are dropped. Deterministic: no randomness, ties broken by index.

use std::collections::HashMap;

use super::{cross, dot, norm, scale, sub, ShapeError};

struct Tri {
    v: [usize; 3],
    n: [f64; 3],
    d: f64,
    outside: Vec<usize>,
    alive: bool,
}

fn plane(p: &[[f64; 3]], a: usize, b: usize, c: usize) -> Option<([f64; 3], f64)> {
    let n = cross(sub(p[b], p[a]), sub(p[c], p[a]));
    let len = norm(n);
    if len.is_nan() || len <= 0.0 {
        return None;
    }
    let n = scale(n, 1.0 / len);
    let d = (dot(n, p[a]) + dot(n, p[b]) + dot(n, p[c])) / 3.0;
    Some((n, d))
}

/// Faces of the hull of `p` as vertex loops (indices into `p`, counter-clockwise seen from
/// outside). `p` is finite, has at least 4 points and no duplicates within `tol`.
pub(crate) fn hull_faces(p: &[[f64; 3]], tol: f64) -> Result<Vec<Vec<usize>>, ShapeError> {
    let tris = quickhull(p, tol)?;
    merge_coplanar(p, &tris, tol)
}

fn initial_simplex(p: &[[f64; 3]], tol: f64) -> Result<[usize; 4], ShapeError> {
    // The most distant pair among the axis extremes.
    let mut ext = [0usize; 6];
    for (i, q) in p.iter().enumerate() {
        for k in 0..3 {
            if q[k] < p[ext[2 * k]][k] {
                ext[2 * k] = i;
            }
            if q[k] > p[ext[2 * k + 1]][k] {
                ext[2 * k + 1] = i;
            }
        }
    }
    let (mut i0, mut i1, mut best) = (0, 0, -1.0);
    for a in 0..6 {
        for b in a + 1..6 {
            let d = norm(sub(p[ext[a]], p[ext[b]]));
            if d > best {
                (i0, i1, best) = (ext[a], ext[b], d);
            }
        }
    }
    // Farthest from the line i0-i1.
    let u = scale(sub(p[i1], p[i0]), 1.0 / best);
    let (mut i2, mut dmax) = (usize::MAX, -1.0);
    for (i, q) in p.iter().enumerate() {
        let w = sub(*q, p[i0]);
        let d = norm(cross(w, u));
        if d > dmax {
            (i2, dmax) = (i, d);
        }
    }
    if dmax <= tol {
        return Err(ShapeError::Degenerate(format!(
            "all points are collinear (largest distance from the line through vertices[{i0}] and vertices[{i1}] is \
             {dmax:e} m, tolerance {tol:e} m)"
        )));
    }
    let (n, d0) = plane(p, i0, i1, i2).ok_or_else(|| ShapeError::Hull("initial triangle has no normal".into()))?;
    let (mut i3, mut hmax) = (usize::MAX, -1.0);
    for (i, q) in p.iter().enumerate() {
        let h = (dot(n, *q) - d0).abs();
        if h > hmax {
            (i3, hmax) = (i, h);
        }
    }
    if hmax <= tol {
        return Err(ShapeError::Degenerate(format!(
            "all points are coplanar (largest distance from the plane through vertices[{i0}], vertices[{i1}] and \
             vertices[{i2}] is {hmax:e} m, tolerance {tol:e} m)"
        )));
    }
    Ok([i0, i1, i2, i3])
}

fn quickhull(p: &[[f64; 3]], tol: f64) -> Result<Vec<[usize; 3]>, ShapeError> {
    let s = initial_simplex(p, tol)?;
    let centre = scale([0, 1, 2].map(|k| p[s[0]][k] + p[s[1]][k] + p[s[2]][k] + p[s[3]][k]), 0.25);
    let mut tris: Vec<Tri> = Vec::new();
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();

    let make =
        |tris: &mut Vec<Tri>, edges: &mut HashMap<(usize, usize), usize>, v: [usize; 3]| -> Result<usize, ShapeError> {
            let (n, d) = plane(p, v[0], v[1], v[2])
                .ok_or_else(|| ShapeError::Hull(format!("degenerate hull triangle {v:?} (numerical trouble)")))?;
            let id = tris.len();
            for k in 0..3 {
                if edges.insert((v[k], v[(k + 1) % 3]), id).is_some() {
                    return Err(ShapeError::Hull(format!(
                        "edge ({}, {}) used twice in one direction (numerical trouble; try a larger tolerance)",
                        v[k],
                        v[(k + 1) % 3]
                    )));
                }
            }
            tris.push(Tri { v, n, d, outside: Vec::new(), alive: true });
            Ok(id)
        };

    for t in [[s[0], s[1], s[2]], [s[0], s[1], s[3]], [s[0], s[2], s[3]], [s[1], s[2], s[3]]] {
        let (n, d) = plane(p, t[0], t[1], t[2]).ok_or_else(|| ShapeError::Hull("degenerate initial simplex".into()))?;
        let t = if dot(n, centre) - d > 0.0 { [t[0], t[2], t[1]] } else { t };
        make(&mut tris, &mut edges, t)?;
    }
    let in_simplex = |i: usize| s.contains(&i);
    for i in 0..p.len() {
        if in_simplex(i) {
            continue;
        }
        assign(p, &mut tris, 0..4, i, tol);
    }

    let mut visible: Vec<bool> = Vec::new();
    // The first live face with outside points (deterministic order).
    while let Some(f0) = (0..tris.len()).find(|&f| tris[f].alive && !tris[f].outside.is_empty()) {
        let eye = *tris[f0]
            .outside
            .iter()
            .max_by(|&&a, &&b| {
                let (ha, hb) = (dot(tris[f0].n, p[a]), dot(tris[f0].n, p[b]));
                ha.total_cmp(&hb).then(b.cmp(&a))
            })
            .expect("non-empty");
        let e = p[eye];
        // Visible region, grown from f0 across edges.
        visible.clear();
        visible.resize(tris.len(), false);
        visible[f0] = true;
        let mut stack = vec![f0];
        let mut vis_list = vec![f0];
        while let Some(f) = stack.pop() {
            let v = tris[f].v;
            for k in 0..3 {
                let g = *edges.get(&(v[(k + 1) % 3], v[k])).ok_or_else(|| ShapeError::Hull("open surface".into()))?;
                if !visible[g] && dot(tris[g].n, e) - tris[g].d > tol {
                    visible[g] = true;
                    stack.push(g);
                    vis_list.push(g);
                }
            }
        }
        // Horizon: edges of visible faces whose twin is not visible.
        let mut horizon: HashMap<usize, usize> = HashMap::new();
        let mut horizon_order = Vec::new();
        for &f in &vis_list {
            let v = tris[f].v;
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                let g = edges[&(b, a)];
                if !visible[g] {
                    if horizon.insert(a, b).is_some() {
                        return Err(ShapeError::Hull(format!(
                            "the horizon seen from point {eye} is not a simple cycle (numerical trouble; try a larger \
                             tolerance)"
                        )));
                    }
                    horizon_order.push(a);
                }
            }
        }
        // One cycle through all horizon edges.
        let start = *horizon_order.iter().min().expect("a visible region has a horizon");
        let mut cycle = vec![start];
        let mut cur = horizon[&start];
        while cur != start {
            if cycle.len() > horizon.len() {
                break;
            }
            cycle.push(cur);
            cur = *horizon.get(&cur).ok_or_else(|| {
                ShapeError::Hull(format!("the horizon seen from point {eye} is open (numerical trouble)"))
            })?;
        }
        if cycle.len() != horizon.len() {
            return Err(ShapeError::Hull(format!(
                "the horizon seen from point {eye} is not one cycle (numerical trouble; try a larger tolerance)"
            )));
        }
        // Remove the visible faces, keep their outside points.
        let mut orphans = Vec::new();
        for &f in &vis_list {
            tris[f].alive = false;
            orphans.append(&mut tris[f].outside);
            let v = tris[f].v;
            for k in 0..3 {
                edges.remove(&(v[k], v[(k + 1) % 3]));
            }
        }
        orphans.sort_unstable();
        orphans.retain(|&q| q != eye);
        // The cone from the eye to the horizon.
        let first_new = tris.len();
        for (k, &a) in cycle.iter().enumerate() {
            let b = cycle[(k + 1) % cycle.len()];
            make(&mut tris, &mut edges, [a, b, eye])?;
        }
        let last = tris.len();
        for q in orphans {
            if !assign(p, &mut tris, first_new..last, q, tol) {
                // Not above a new face: above an old one, or inside.
                assign(p, &mut tris, 0..first_new, q, tol);
            }
        }
    }
    Ok(tris.iter().filter(|t| t.alive).map(|t| t.v).collect())
}

/// Puts point `q` on the outside list of the face in `range` it is farthest above (by more
/// than `tol`); false if none.
fn assign(p: &[[f64; 3]], tris: &mut [Tri], range: std::ops::Range<usize>, q: usize, tol: f64) -> bool {
    let mut best = None;
    let mut hbest = tol;
    for f in range {
        if !tris[f].alive {
            continue;
        }
        let h = dot(tris[f].n, p[q]) - tris[f].d;
        if h > hbest {
            hbest = h;
            best = Some(f);
        }
    }
    match best {
        Some(f) => {
            tris[f].outside.push(q);
            true
        }
        None => false,
    }
}

/// Groups hull triangles into planar polygons: a neighbour joins a group when all its
/// vertices are within `tol` of the group's seed plane. Each group's boundary is walked
/// into a loop; vertices left on exactly two faces (points on an edge) are removed.
fn merge_coplanar(p: &[[f64; 3]], tris: &[[usize; 3]], tol: f64) -> Result<Vec<Vec<usize>>, ShapeError> {
    let mut edge: HashMap<(usize, usize), usize> = HashMap::new();
    for (t, v) in tris.iter().enumerate() {
        for k in 0..3 {
            edge.insert((v[k], v[(k + 1) % 3]), t);
        }
    }
    let planes: Vec<([f64; 3], f64)> = tris
        .iter()
        .map(|v| plane(p, v[0], v[1], v[2]).ok_or_else(|| ShapeError::Hull("degenerate hull triangle".into())))
        .collect::<Result<_, _>>()?;
    let mut group = vec![usize::MAX; tris.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for seed in 0..tris.len() {
        if group[seed] != usize::MAX {
            continue;
        }
        let g = groups.len();
        let (n, d) = planes[seed];
        group[seed] = g;
        let mut members = vec![seed];
        let mut stack = vec![seed];
        while let Some(t) = stack.pop() {
            let v = tris[t];
            for k in 0..3 {
                let Some(&u) = edge.get(&(v[(k + 1) % 3], v[k])) else {
                    return Err(ShapeError::Hull("open surface".into()));
                };
                if group[u] != usize::MAX || dot(planes[u].0, n) <= 0.0 {
                    continue;
                }
                if tris[u].iter().all(|&w| (dot(n, p[w]) - d).abs() <= tol) {
                    group[u] = g;
                    members.push(u);
                    stack.push(u);
                }
            }
        }
        groups.push(members);
    }
    // Boundary loops.
    let mut loops = Vec::with_capacity(groups.len());
    for (g, members) in groups.iter().enumerate() {
        let mut next: HashMap<usize, usize> = HashMap::new();
        for &t in members {
            let v = tris[t];
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                if group[edge[&(b, a)]] != g && next.insert(a, b).is_some() {
                    return Err(ShapeError::Hull(
                        "a merged face touches itself at a vertex (numerical trouble)".into(),
                    ));
                }
            }
        }
        let start = *next.keys().min().ok_or_else(|| ShapeError::Hull("a merged face has no boundary".into()))?;
        let mut lp = vec![start];
        let mut cur = next[&start];
        while cur != start && lp.len() <= next.len() {
            lp.push(cur);
            cur = *next.get(&cur).ok_or_else(|| ShapeError::Hull("a merged face's boundary is open".into()))?;
        }
        if lp.len() != next.len() {
            return Err(ShapeError::Hull("a merged face has a hole (numerical trouble)".into()));
        }
        loops.push(lp);
    }
    // Vertices on exactly two faces lie on the straight edge between them: drop them.
    let mut count: HashMap<usize, usize> = HashMap::new();
    for lp in &loops {
        for &v in lp {
            *count.entry(v).or_default() += 1;
        }
    }
    for lp in &mut loops {
        lp.retain(|v| count[v] >= 3);
        if lp.len() < 3 {
            return Err(ShapeError::Hull("a merged face lost its corners (numerical trouble)".into()));
        }
    }
    // Start each loop at its smallest index (deterministic, independent of hash order).
    for lp in &mut loops {
        let k = (0..lp.len()).min_by_key(|&k| lp[k]).expect("non-empty");
        lp.rotate_left(k);
    }
    Ok(loops)
}
