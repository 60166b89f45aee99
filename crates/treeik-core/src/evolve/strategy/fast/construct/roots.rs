//! A root edge's subtree: its children's candidates matched on the circle
//! around the start point (by angle on that circle, not by pairs), in rounds
//! of growing subsamples until the two sides meet closely enough.

use super::budget::beam_fits;
use super::{Builder, Cand, NONE};
use crate::angle::{direction, fit_angle_within};
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::geometry::{circle_intersections, Point};

/// The points where a root's child's options meet the start circle.
#[derive(Default)]
pub(super) struct Circle {
    /// Point and the option it comes from.
    points: Vec<(Point, u32)>,
    /// (pseudo-angle bits, point index, point), sorted by angle (the point kept
    /// here too, so that the walk over the order reads memory in sequence).
    order: Vec<(u64, u32, Point)>,
    /// Options covered so far.
    options: usize,
}

/// Two sorted lists merged into one.
fn merge(a: &[(u64, u32, Point)], b: &[(u64, u32, Point)]) -> Vec<(u64, u32, Point)> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if (a[i].0, a[i].1) <= (b[j].0, b[j].1) {
            out.push(a[i]);
            i += 1;
        } else {
            out.push(b[j]);
            j += 1;
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

/// A verified start-circle match: the mismatch (board units) and the root's candidate.
type Match = (f64, Cand);

/// A number in `[0, 4)` that grows with the polar angle of `(x, y)` (cheaper
/// than `atan2`, and enough to sort points around a circle).
#[inline]
fn pseudo_angle(x: f64, y: f64) -> f64 {
    let t = x.abs() + y.abs();
    if t == 0.0 {
        return 0.0;
    }
    let (x, y) = (x / t, y / t);
    if y >= 0.0 {
        if x >= 0.0 {
            y
        } else {
            1.0 - x
        }
    } else if x < 0.0 {
        2.0 - y
    } else {
        3.0 + x
    }
}

impl<'a> Builder<'a> {
    /// Check a root edge ending at `v` with children options; returns the root's
    /// candidate if the whole subtree fits.
    pub(super) fn root_fits(
        &mut self,
        r: usize,
        v: Point,
        kids: &[(usize, Point, u32)],
    ) -> Option<Cand> {
        let dir_r = direction(self.start, v);
        fit_angle_within(&self.tree.edges()[r], dir_r, self.limit_tol)?;
        let mut c = Cand {
            p: v,
            kids: [NONE; 2],
            dirs: [0.0; 2],
        };
        for (k, &(ch, p, i)) in kids.iter().enumerate() {
            let d = direction(v, p);
            fit_angle_within(&self.tree.edges()[ch], d - dir_r, self.limit_tol)?;
            if !self.kids_ok(ch, i, d) {
                return None;
            }
            c.kids[k] = i;
            c.dirs[k] = d;
        }
        if !self.edge_free(self.start, v) {
            return None;
        }
        for &(ch, p, i) in kids {
            if !self.edge_free(v, p) || !self.kids_free(ch, i) {
                return None;
            }
        }
        Some(c)
    }

    /// Whether child `c` of a root edge is built in rounds (two children).
    pub(super) fn is_top(&self, c: usize) -> bool {
        self.tree.children(c).iter().flatten().count() == 2
    }

    /// Matches of a root edge `r` with one child `c`: the start circle meets each
    /// of the child's options in at most two points, exactly.
    pub(super) fn match_one(&mut self, r: usize, c: usize) -> Vec<Match> {
        let s = self.start;
        let lr = self.tree.edges()[r].length;
        let lc = self.tree.edges()[c].length;
        for o in 0..self.option_count(c) {
            let (p, i) = self.option(c, o);
            let (pts, m) = circle_intersections(s, lr, p, lc, self.meet_tol());
            for &v in &pts[..m] {
                if let Some(cand) = self.root_fits(r, v, &[(c, p, i)]) {
                    return vec![(0.0, cand)];
                }
            }
            if !self.spend(1) {
                break;
            }
        }
        Vec::new()
    }

    /// Matches of a root edge `r` with children `c1`, `c2`, best first: each
    /// child's options are intersected with the start circle, the points sorted
    /// by polar angle, and the nearest pairs of the two sides (at most
    /// `LIMITS.root_tries`, by the distance between the two points) tried with their
    /// midpoint on the circle; up to `LIMITS.alternatives` that fit.
    pub(super) fn match_two(&mut self, r: usize, c1: usize, c2: usize) -> Vec<Match> {
        for (side, c) in [c1, c2].into_iter().enumerate() {
            if !self.circle_points(r, side, c) {
                return Vec::new();
            }
        }
        let near = self.nearest_across();
        self.verify_matches(r, (c1, c2), near)
    }

    /// Add the start-circle points of child `c`'s new options to side `side`,
    /// in the order of their polar angle; a round only adds options, so only
    /// theirs are computed, sorted and merged in. False when the construction
    /// must stop.
    fn circle_points(&mut self, r: usize, side: usize, c: usize) -> bool {
        let s = self.start;
        let lr = self.tree.edges()[r].length;
        let l = self.tree.edges()[c].length;
        let mut circle = std::mem::take(&mut self.circle[side]);
        let count = self.option_count(c);
        let first = circle.points.len() as u32;
        for o in circle.options..count {
            let (p, _) = self.option(c, o);
            let (pts, m) = circle_intersections(s, lr, p, l, self.meet_tol());
            for &v in &pts[..m] {
                circle.points.push((v, o as u32));
            }
        }
        if !self.spend((count - circle.options) as u64) {
            return false;
        }
        // Pseudo-angles are in [0, 4): their bits order like the numbers.
        let mut fresh: Vec<(u64, u32, Point)> = (first..circle.points.len() as u32)
            .map(|i| {
                let v = circle.points[i as usize].0;
                (pseudo_angle(v.x - s.x, v.y - s.y).to_bits(), i, v)
            })
            .collect();
        fresh.sort_unstable_by_key(|x| (x.0, x.1));
        circle.order = merge(&circle.order, &fresh);
        circle.options = count;
        self.circle[side] = circle;
        true
    }

    /// For every start-circle point of one side, the nearest of the other on
    /// either side around the circle (both sorted: one walk): the
    /// `LIMITS.root_tries` closest pairs, as (gap, point on side 0, its option,
    /// point on side 1, its option), closest first.
    fn nearest_across(&self) -> Vec<(f64, Point, u32, Point, u32)> {
        let (a, b) = (&self.circle[0], &self.circle[1]);
        if a.order.is_empty() || b.order.is_empty() {
            return Vec::new();
        }
        let nb = b.order.len();
        let mut near: Vec<(f64, u32, u32)> = Vec::with_capacity(2 * a.order.len());
        let mut at = 0;
        for &(ka, ai, va) in &a.order {
            while at < nb && b.order[at].0 < ka {
                at += 1;
            }
            for k in [(at + nb - 1) % nb, at % nb] {
                let (_, bi, vb) = b.order[k];
                let d2 = (va.x - vb.x).powi(2) + (va.y - vb.y).powi(2);
                near.push((d2, ai, bi));
            }
        }
        let cmp = |x: &(f64, u32, u32), y: &(f64, u32, u32)| {
            x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2))
        };
        if near.len() > LIMITS.root_tries {
            near.select_nth_unstable_by(LIMITS.root_tries, cmp);
            near.truncate(LIMITS.root_tries);
        }
        near.sort_by(cmp);
        near.dedup_by(|x, y| x.1 == y.1 && x.2 == y.2);
        near.iter()
            .map(|&(d2, ai, bi)| {
                let (va, oa) = a.points[ai as usize];
                let (vb, ob) = b.points[bi as usize];
                (d2.sqrt(), va, oa, vb, ob)
            })
            .collect()
    }

    /// The root edge's candidates from the nearest pairs: the root joint where
    /// the middle of the pair's two points projects onto the start circle,
    /// kept if the whole subtree fits there; the first `LIMITS.alternatives`.
    fn verify_matches(
        &mut self,
        r: usize,
        (c1, c2): (usize, usize),
        pairs: Vec<(f64, Point, u32, Point, u32)>,
    ) -> Vec<Match> {
        let s = self.start;
        let lr = self.tree.edges()[r].length;
        let mut found = Vec::new();
        for (gap, va, oa, vb, ob) in pairs {
            let (mx, my) = (0.5 * (va.x + vb.x) - s.x, 0.5 * (va.y + vb.y) - s.y);
            let m = mx.hypot(my);
            if m < 1e-12 * lr {
                continue;
            }
            let v = Point::new(s.x + lr * mx / m, s.y + lr * my / m);
            let (pa, ia) = self.option(c1, oa as usize);
            let (pb, ib) = self.option(c2, ob as usize);
            if let Some(cand) = self.root_fits(r, v, &[(c1, pa, ia), (c2, pb, ib)]) {
                found.push((gap, cand));
                if found.len() >= LIMITS.alternatives {
                    break;
                }
            }
        }
        found
    }

    /// A joint `e` whose subtree holds sampled joints and that kept no
    /// candidate: its subtree built again with each larger beam (`LIMITS.beams`)
    /// until it keeps some; the joints above it go on with the beam they had.
    /// (A thin set of positions that the beam's spread missed is usually found
    /// by a larger one below the joint, at a fraction of the cost of building
    /// the whole root's subtree with it.) At most `LIMITS.widen_most` times a
    /// try, so a try's work stays within that many times the larger beams'
    /// bound (`LIMITS.beam_candidates`) beyond its own. False if none does.
    fn widen(&mut self, e: usize) -> bool {
        if self.cancelled || !self.sampled[e] || self.widened >= LIMITS.widen_most {
            return false;
        }
        self.widened += 1;
        let beam = self.beam;
        let sub = self.tree.subtree(e);
        let mut ok = false;
        for &wider in LIMITS.beams.iter().filter(|&&b| b > beam) {
            if !beam_fits(sub.len(), wider) {
                break;
            }
            self.beam = wider;
            ok = sub
                .clone()
                .rev()
                .filter(|&j| self.tree.leaf_index(j).is_none())
                .all(|j| self.joint(j));
            if ok || self.cancelled {
                break;
            }
        }
        self.beam = beam;
        ok
    }

    /// Construct the subtree of root edge `r`; returns end points of its edges.
    pub(super) fn root(&mut self, r: usize) -> Option<Vec<(usize, Point)>> {
        self.circle = Default::default();
        self.widened = 0;
        let kids: Vec<usize> = self.tree.children(r).into_iter().flatten().collect();
        let tops: Vec<usize> = kids.iter().copied().filter(|&c| self.is_top(c)).collect();
        let range = self.tree.subtree(r);
        for e in range.clone().rev() {
            if e != r
                && self.tree.leaf_index(e).is_none()
                && !tops.contains(&e)
                && !self.joint(e)
                && !self.widen(e)
            {
                return None;
            }
        }
        let lr = self.tree.edges()[r].length;
        if kids.is_empty() {
            let t = self.targets[self.tree.leaf_index(r).expect("a childless edge is a leaf")];
            if (t.distance(self.start) - lr).abs() > self.tol {
                return None;
            }
            let root = self.root_fits(r, t, &[])?;
            return Some(self.walk(r, root));
        }
        // Rounds of growing subsamples at the children that pair options, until
        // the sides meet closely enough or every pair has been used.
        let good = 1e-2 * self.tol;
        let mut round = LIMITS.top_first;
        let mut best_err = f64::INFINITY;
        let mut best_ends = None;
        let mut used = vec![(0, 0); tops.len()];
        loop {
            let mut complete = true;
            for (k, &c) in tops.iter().enumerate() {
                complete &= self.top_joint(c, round, &mut used[k])?;
            }
            let found = if kids.len() == 1 {
                self.match_one(r, kids[0])
            } else {
                self.match_two(r, kids[0], kids[1])
            };
            if self.cancelled {
                return None;
            }
            // This round's candidates are replaced by the next: keep the end points.
            if let Some(&(err, cand)) = found.first() {
                if err < best_err {
                    best_err = err;
                    best_ends = Some(self.walk(r, cand));
                    self.alternatives = found[1..].iter().map(|m| self.walk(r, m.1)).collect();
                }
            }
            if best_err <= good || complete || round >= LIMITS.top_last {
                break;
            }
            round *= 2;
        }
        let ends = best_ends?;
        let sampled = kids.iter().any(|&c| self.sampled[c]);
        self.approximate = sampled || best_err > self.tol || self.slack > 0.0;
        Some(ends)
    }
}
