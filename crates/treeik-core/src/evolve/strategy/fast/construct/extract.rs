//! From the chosen candidates to a pose: the edges' end points walked down
//! from a root's candidate, the joint angles they give (within the limits),
//! and the full poses of the other approximate matches.

use super::{Builder, Cand};
use crate::angle::{direction, fit_angle, fit_angle_within};
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::geometry::Point;

impl<'a> Builder<'a> {
    /// Walk down the chosen candidates from root edge `r` to every edge's end point.
    pub(super) fn walk(&self, r: usize, root: Cand) -> Vec<(usize, Point)> {
        let mut ends = vec![(r, root.p)];
        let mut stack = vec![(r, root)];
        while let Some((e, cand)) = stack.pop() {
            for (k, ch) in self.tree.children(e).into_iter().flatten().enumerate() {
                match self.tree.leaf_index(ch) {
                    Some(l) => ends.push((ch, self.targets[l])),
                    None => {
                        let sub = self.cands[ch][cand.kids[k] as usize];
                        ends.push((ch, sub.p));
                        stack.push((ch, sub));
                    }
                }
            }
        }
        ends
    }
}

/// Joint angles of root `r`'s subtree from its edges' end points, written into
/// `angles`; false if some joint limit cannot be met.
pub(super) fn subtree_angles(
    sc: &crate::scenario::Scenario,
    r: usize,
    ends: &[(usize, Point)],
    angles: &mut [f64],
    tol: f64,
    clamped: &mut bool,
) -> bool {
    let tree = &sc.tree;
    let n = tree.len();
    let mut end_of = vec![Point::default(); n];
    for (e, p) in ends {
        end_of[*e] = *p;
    }
    let mut dirs = vec![0.0; n];
    for e in tree.subtree(r) {
        let (origin, parent_dir) = match tree.parent(e) {
            Some(p) => (end_of[p], dirs[p]),
            None => (sc.start, 0.0),
        };
        dirs[e] = direction(origin, end_of[e]);
        let raw = dirs[e] - parent_dir;
        match fit_angle_within(&tree.edges()[e], raw, tol) {
            Some(a) => {
                if fit_angle(&tree.edges()[e], raw).is_none() {
                    *clamped = true;
                }
                angles[e] = a;
            }
            None => return false,
        }
    }
    true
}

/// Further full poses from the other approximate matches: the `k`-th holds
/// each approximately matched root's `k`-th other match (where it has one) in
/// `angles`.
pub(super) fn alternatives(
    angles: &[f64],
    alt_subtrees: &[(usize, Vec<Vec<f64>>)],
    tree: &crate::tree::Tree,
) -> Vec<Vec<f64>> {
    let mut alternatives = Vec::new();
    for k in 0..LIMITS.alternatives.saturating_sub(1) {
        let mut pose = angles.to_vec();
        let mut changed = false;
        for (r, alts) in alt_subtrees {
            if let Some(sub) = alts.get(k) {
                pose[tree.subtree(*r)].copy_from_slice(sub);
                changed = true;
            }
        }
        if changed {
            alternatives.push(pose);
        }
    }
    alternatives
}
