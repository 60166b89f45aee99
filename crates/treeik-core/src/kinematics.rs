//! Forward kinematics: joint angles to absolute directions and edge end points.
//!
//! Convention (the original program's): an edge's absolute direction is its
//! parent's direction plus its own joint angle (0 for a root edge's parent);
//! direction `d` degrees points along `(sin d, cos d)`, so 0 is +y and 90 is +x.

use crate::angle::sin_cos_deg;
use crate::geometry::Point;
use crate::tree::{Tree, NONE};

/// Absolute directions (degrees, unwrapped) and end points of every edge.
///
/// `dirs` and `ends` must have one slot per edge; `angles` one angle per edge in
/// depth-first order. Parents precede children in that order, so one pass suffices.
#[inline]
pub fn forward_into(
    tree: &Tree,
    start: Point,
    angles: &[f64],
    dirs: &mut [f64],
    ends: &mut [Point],
) {
    let parents = tree.parents_raw();
    let edges = tree.edges();
    for i in 0..edges.len() {
        let p = parents[i];
        let (base_dir, origin) = if p == NONE {
            (0.0, start)
        } else {
            (dirs[p as usize], ends[p as usize])
        };
        let d = base_dir + angles[i];
        dirs[i] = d;
        let (s, c) = sin_cos_deg(d);
        let len = edges[i].length;
        ends[i] = Point::new(origin.x + len * s, origin.y + len * c);
    }
}

/// Start point of edge `i`: the start of the limb or the parent's end.
#[inline]
pub fn edge_origin(tree: &Tree, start: Point, ends: &[Point], i: usize) -> Point {
    tree.parent(i).map_or(start, |p| ends[p])
}

/// Jacobian product `J v`: how far every edge end moves, to first order, when
/// the joint angles change by `dangles` (degrees), in O(edges).
///
/// Rotating joint `j` by `da` degrees moves every point `q` beyond it by
/// `da · π/180 · (q.y − o.y, −(q.x − o.x))`, `o` the joint's position; the
/// motions add up along the path from the start. `ends` are the pose's edge
/// ends; `moves` gets one displacement per edge (a leaf's is its row pair of `J v`).
pub fn jacobian_product(
    tree: &Tree,
    start: Point,
    ends: &[Point],
    dangles: &[f64],
    moves: &mut [Point],
) {
    let rad = std::f64::consts::PI / 180.0;
    let parents = tree.parents_raw();
    // Per edge: the accumulated rotation rate of its body.
    let mut omega = vec![0.0; tree.len()];
    for i in 0..tree.len() {
        let p = parents[i];
        let (w0, u0, o) = if p == NONE {
            (0.0, Point::default(), start)
        } else {
            (omega[p as usize], moves[p as usize], ends[p as usize])
        };
        let w = w0 + rad * dangles[i];
        omega[i] = w;
        let q = ends[i];
        moves[i] = Point::new(u0.x + w * (q.y - o.y), u0.y - w * (q.x - o.x));
    }
}

/// Transposed Jacobian product `Jᵀ f`: for a vector `forces[l]` per leaf (left
/// to right), `out[j] = Σ_{leaves l below j} f_l · ∂(leaf l)/∂(angle j)`, in
/// O(edges): the forces and their moments are summed from the leaves to the root.
pub fn jacobian_transpose_product(
    tree: &Tree,
    start: Point,
    ends: &[Point],
    forces: &[Point],
    out: &mut [f64],
) {
    let rad = std::f64::consts::PI / 180.0;
    let n = tree.len();
    let parents = tree.parents_raw();
    // Per inner edge: the total force beyond its end and its moment about the end.
    let mut force = vec![Point::default(); n];
    let mut moment = vec![0.0; n];
    for j in (0..n).rev() {
        let o = edge_origin(tree, start, ends, j);
        let b = Point::new(ends[j].x - o.x, ends[j].y - o.y);
        // Moment about o of the forces acting beyond j's end: m_end + f · R(b).
        let (f, m_end) = match tree.leaf_index(j) {
            Some(l) => (forces[l], 0.0),
            None => (force[j], moment[j]),
        };
        let m = m_end + f.x * b.y - f.y * b.x;
        out[j] = rad * m;
        if parents[j] != NONE {
            let p = parents[j] as usize;
            force[p].x += f.x;
            force[p].y += f.y;
            // j's joint is p's end: its moment is already taken about p's end.
            moment[p] += m;
        }
    }
}

/// Edge segments (in the order given) of a limb given as edge paths and
/// lengths, posed by `angles` from `start`: forward kinematics without a
/// scenario (the generator builds one from the result). The paths must form a
/// binary tree (only `L`/`R`, no duplicates, every parent present).
pub fn forward_segments(
    paths: &[String],
    lengths: &[f64],
    angles: &[f64],
    start: Point,
) -> crate::Result<Vec<crate::geometry::Segment>> {
    let bad = |m: String| crate::Error::Config {
        field: "paths".into(),
        message: m,
    };
    if lengths.len() != paths.len() || angles.len() != paths.len() {
        return Err(bad(format!(
            "{} paths, {} lengths and {} angles: one of each per edge",
            paths.len(),
            lengths.len(),
            angles.len()
        )));
    }
    let known: std::collections::HashSet<&str> = paths.iter().map(String::as_str).collect();
    if known.len() != paths.len() {
        return Err(bad("a path is listed twice".into()));
    }
    for p in paths {
        if p.is_empty() || !p.bytes().all(|b| b == b'L' || b == b'R') {
            return Err(bad(format!("\"{p}\" is not a path of L and R")));
        }
        if p.len() > 1 && !known.contains(&p[..p.len() - 1]) {
            return Err(bad(format!("\"{p}\" has no parent edge")));
        }
    }
    let edges = paths
        .iter()
        .zip(lengths)
        .map(|(p, &length)| crate::tree::Edge {
            path: p.clone(),
            length,
            min: 0.0,
            max: 360.0,
        })
        .collect();
    let tree = Tree::from_edges(edges);
    let order: Vec<usize> = paths
        .iter()
        .map(|p| tree.find(p).expect("every path is an edge"))
        .collect();
    let mut sorted = vec![0.0; angles.len()];
    for (k, &i) in order.iter().enumerate() {
        sorted[i] = angles[k];
    }
    let mut dirs = vec![0.0; paths.len()];
    let mut ends = vec![Point::default(); paths.len()];
    forward_into(&tree, start, &sorted, &mut dirs, &mut ends);
    Ok(order
        .iter()
        .map(|&i| crate::geometry::Segment {
            a: edge_origin(&tree, start, &ends, i),
            b: ends[i],
        })
        .collect())
}
