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
