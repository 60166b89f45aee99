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

/// The Jacobian of leaf positions with respect to joint angles (radians per
/// degree folded in): `jac[(2 * leaf + k) * n + j]` is d(leaf.xy[k]) / d(angle j),
/// nonzero only when edge `j` lies on the leaf's path. Rotating joint `j` by
/// `da` degrees moves every point `q` beyond it by `da * pi/180 * (q.y - o.y, -(q.x - o.x))`
/// where `o` is the joint's position.
pub fn leaf_jacobian(tree: &Tree, start: Point, ends: &[Point], jac: &mut [f64]) {
    let n = tree.len();
    let k = tree.leaves().len();
    debug_assert_eq!(jac.len(), 2 * k * n);
    jac.iter_mut().for_each(|v| *v = 0.0);
    let rad = std::f64::consts::PI / 180.0;
    for (li, &leaf) in tree.leaves().iter().enumerate() {
        let q = ends[leaf as usize];
        let mut j = Some(leaf as usize);
        while let Some(e) = j {
            let o = edge_origin(tree, start, ends, e);
            jac[(2 * li) * n + e] = rad * (q.y - o.y);
            jac[(2 * li + 1) * n + e] = -rad * (q.x - o.x);
            j = tree.parent(e);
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
