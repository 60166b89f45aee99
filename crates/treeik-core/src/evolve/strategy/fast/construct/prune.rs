//! What a candidate must pass: within reach of the start and on the board,
//! joint limits of every edge whose direction is already fixed, and child
//! edges clear of the obstacles (kept candidates spread over the plane).

use super::order::spread_order;
use super::{Builder, Cand, NONE};
use crate::angle::fit_angle_within;
use crate::geometry::{Point, Segment};

impl<'a> Builder<'a> {
    pub(super) fn edge_free(&mut self, a: Point, b: Point) -> bool {
        self.scene
            .index()
            .count_meeting(&Segment::new(a, b), &mut self.scratch)
            == 0
    }

    #[inline]
    pub(super) fn inside(&self, p: Point) -> bool {
        match self.board {
            None => true,
            Some((w, h)) => p.x > 0.0 && p.y > 0.0 && p.x < w && p.y < h,
        }
    }

    /// The limits of `c`'s own children hold once `c` points along `dir_c`.
    #[inline]
    pub(super) fn kids_ok(&self, c: usize, i: u32, dir_c: f64) -> bool {
        if i == NONE || self.free_kids[c] {
            return true;
        }
        let cand = &self.cands[c][i as usize];
        self.tree
            .children(c)
            .into_iter()
            .flatten()
            .enumerate()
            .all(|(k, g)| {
                let edge = &self.tree.edges()[g];
                edge.is_free()
                    || fit_angle_within(edge, cand.dirs[k] - dir_c, self.limit_tol).is_some()
            })
    }

    /// The child edges of candidate `i` of `c` (if `c`'s candidates are still
    /// unchecked) meet no obstacle.
    pub(super) fn kids_free(&mut self, c: usize, i: u32) -> bool {
        if i == NONE || !self.unchecked[c] {
            return true;
        }
        let cand = self.cands[c][i as usize];
        let kids: [Option<usize>; 2] = self.tree.children(c);
        for (k, g) in kids.into_iter().flatten().enumerate() {
            let (p, _) = self.option(g, cand.kids[k] as usize);
            if !self.edge_free(cand.p, p) {
                return false;
            }
        }
        true
    }

    /// Some parent direction admits both children's joint angles.
    pub(super) fn siblings_ok(&self, c1: usize, d1: f64, c2: usize, d2: f64) -> bool {
        let (e1, e2) = (&self.tree.edges()[c1], &self.tree.edges()[c2]);
        if e1.is_free() || e2.is_free() {
            return true;
        }
        let (a0, a1) = (d1 - e1.max, d1 - e1.min);
        let (b0, b1) = (d2 - e2.max, d2 - e2.min);
        let k0 = ((a0 - b1) / 360.0).floor() as i64 - 1;
        let k1 = ((a1 - b0) / 360.0).ceil() as i64 + 1;
        (k0..=k1).any(|k| {
            let s = 360.0 * k as f64;
            a0 <= b1 + s + 1e-7 && b0 + s <= a1 + 1e-7
        })
    }

    /// Whether `v` is a possible position of the joint at the end of `e`: within
    /// reach of the start point and on the board.
    #[inline]
    pub(super) fn reachable(&self, e: usize, v: Point) -> bool {
        let r2 = (v.x - self.start.x).powi(2) + (v.y - self.start.y).powi(2);
        let hi = self.reach_max[e] + self.tol;
        let lo = (self.reach_min[e] - self.tol).max(0.0);
        r2 <= hi * hi && r2 >= lo * lo && self.inside(v)
    }

    /// Keep at most `keep` of the raw candidates of joint `e` whose child edges
    /// meet no obstacle, in an order whose every prefix is spread over the plane.
    pub(super) fn keep_free(&mut self, e: usize, raw: &[Cand], keep: usize) -> Vec<Cand> {
        // A candidate its parent cannot pair with a leaf sibling is of no use.
        let useful: Vec<Cand>;
        let raw = match self.sibling_ring(e) {
            Some((t, near, far)) => {
                useful = raw
                    .iter()
                    .filter(|c| {
                        let d2 = (c.p.x - t.x).powi(2) + (c.p.y - t.y).powi(2);
                        d2 >= near * near && d2 <= far * far
                    })
                    .copied()
                    .collect();
                &useful[..]
            }
            None => raw,
        };
        let order = spread_order(raw.iter().map(|c| c.p), keep);
        let kids: Vec<usize> = self.tree.children(e).into_iter().flatten().collect();
        let mut out = Vec::with_capacity(keep.min(raw.len()));
        for i in order {
            let c = raw[i as usize];
            let free = kids.iter().enumerate().all(|(k, &g)| {
                let (p, _) = self.option(g, c.kids[k] as usize);
                self.edge_free(c.p, p)
            });
            if free {
                out.push(c);
                if out.len() == keep {
                    break;
                }
            }
        }
        out
    }

    /// The start point and the distances from it within which the joint at
    /// the end of `e` can lie (its reach, as [`Builder::reachable`] checks it).
    pub(super) fn reach_ring(&self, e: usize) -> Option<(Point, f64, f64)> {
        let near = (self.reach_min[e] - self.tol).max(0.0);
        Some((self.start, near, self.reach_max[e] + self.tol))
    }

    /// If `e`'s sibling is a leaf: its target and the distances from it between
    /// which `e`'s candidates can meet it at their common joint (two circles).
    pub(super) fn sibling_ring(&self, e: usize) -> Option<(Point, f64, f64)> {
        let p = self.tree.parent(e)?;
        let mut siblings = self
            .tree
            .children(p)
            .into_iter()
            .flatten()
            .filter(|&c| c != e);
        let s = siblings.next()?;
        let l = self.tree.leaf_index(s)?;
        let (le, ls) = (self.tree.edges()[e].length, self.tree.edges()[s].length);
        let tol = self.meet_tol();
        let near = ((le - ls).abs() - tol).max(0.0);
        Some((self.targets[l], near, le + ls + tol))
    }
}
