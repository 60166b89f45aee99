//! Candidates of a joint: the circle intersections of pairs of its children's
//! options (through a grid over one side's options), in rounds of growing
//! subsamples at a root's child joints, and sampled directions around a joint
//! with a single child; every prefix of the kept candidates spread over the plane.

use super::budget::subsample;
use super::{Builder, Cand, NONE};
use crate::angle::direction;
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::geometry::{circle_intersections, Point};

/// Directions (degrees) of a child edge of length `lc` ending at `p` to sample:
/// `LIMITS.circle_samples` evenly around the circle, or, when only the joint
/// positions at a distance in `[near, far]` of a point are usable (`ring`: a
/// leaf sibling's target, or the start point and the joint's reach) and they
/// make up less than `arcs.0` degrees of the circle, `arcs.1` directions
/// evenly within the one or two arcs of the circle that lie in that ring (a
/// uniform sampling can miss a narrow arc altogether). Returns whether the
/// directions are the even ones around the whole circle.
pub(super) fn sample_directions(
    p: Point,
    lc: f64,
    ring: Option<(Point, f64, f64)>,
    arcs: (f64, usize),
    offset: f64,
    out: &mut Vec<f64>,
) -> bool {
    out.clear();
    if let Some((t, near, far)) = ring {
        // The joint v = p − lc·u(d); |v − t|² = |w|² + lc² − 2·lc·|w|·cos φ with
        // w = p − t and φ the angle between u(d) and w.
        let w = Point::new(p.x - t.x, p.y - t.y);
        let wn = w.x.hypot(w.y);
        if wn > 1e-12 {
            let c_lo = (wn * wn + lc * lc - far * far) / (2.0 * lc * wn);
            let c_hi = (wn * wn + lc * lc - near * near) / (2.0 * lc * wn);
            if c_lo > 1.0 || c_hi < -1.0 {
                return false; // no position lies in the ring
            }
            let partial = c_lo > -1.0 || c_hi < 1.0;
            let (a, b) = if partial {
                (
                    c_hi.min(1.0).acos().to_degrees(),
                    c_lo.max(-1.0).acos().to_degrees(),
                )
            } else {
                (0.0, 180.0)
            };
            if partial && 2.0 * (b - a) < arcs.0 {
                let base = direction(Point::default(), w);
                let half = arcs.1 / 2;
                for k in 0..half {
                    let phi = a + (k as f64 + 0.5) * (b - a) / half as f64;
                    out.push(base + phi);
                    out.push(base - phi);
                }
                return false;
            }
        }
    }
    out.extend(
        (0..LIMITS.circle_samples)
            .map(|k| offset + 360.0 * k as f64 / LIMITS.circle_samples as f64),
    );
    true
}

impl<'a> Builder<'a> {
    /// Candidates of the joint at the end of `e` from the pairs of options
    /// `(i, j)` of children `c1` and `c2` with `i < s1`, `j < s2`, except those
    /// with `i < p1` and `j < p2` (made by an earlier round), appended to `out`,
    /// with the cheap checks (reach, board, joint limits) but not the obstacles.
    /// False when the budget runs out or the construction is cancelled.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn pair_candidates(
        &mut self,
        e: usize,
        c1: usize,
        c2: usize,
        (s1, s2): (usize, usize),
        (p1, p2): (usize, usize),
        out: &mut Vec<Cand>,
    ) -> bool {
        let before = out.len();
        let ok = self.pair_block(e, c1, c2, 0..p1.min(s1), p2.min(s2)..s2, out)
            && self.pair_block(e, c1, c2, p1.min(s1)..s1, 0..s2, out);
        self.generated += (out.len() - before) as u64;
        ok
    }

    /// The pairs of options `is` of `c1` and `js` of `c2` whose circles meet,
    /// found through a grid over `c2`'s options with cells as wide as the two
    /// edges together.
    pub(super) fn pair_block(
        &mut self,
        e: usize,
        c1: usize,
        c2: usize,
        is: std::ops::Range<usize>,
        js: std::ops::Range<usize>,
        out: &mut Vec<Cand>,
    ) -> bool {
        if is.is_empty() || js.is_empty() {
            return true;
        }
        let (l1, l2) = (self.tree.edges()[c1].length, self.tree.edges()[c2].length);
        let tol = self.meet_tol();
        let far = l1 + l2 + tol;
        let near = ((l1 - l2).abs() - tol).max(0.0);
        let (far2, near2) = (far * far, near * near);
        let need_dirs = self.need_dirs[e];
        let cell = far.max(1e-9);
        // Cells clamped far inside i64, so that the neighbours' keys cannot overflow.
        let cell_of = |v: f64| (v / cell).floor().clamp(-1e15, 1e15) as i64;
        let key = |p: Point| (cell_of(p.x), cell_of(p.y));
        let mut grid: Vec<(i64, i64, u32)> = js
            .map(|j| {
                let (k0, k1) = key(self.option(c2, j).0);
                (k0, k1, j as u32)
            })
            .collect();
        grid.sort_unstable();
        for i in is {
            let (p1, i1) = self.option(c1, i);
            let (cx, cy) = key(p1);
            let mut examined = 0;
            for x in cx - 1..=cx + 1 {
                let lo = grid.partition_point(|g| (g.0, g.1) < (x, cy - 1));
                for &(gx, gy, j) in &grid[lo..] {
                    if gx != x || gy > cy + 1 {
                        break;
                    }
                    let (p2, i2) = self.option(c2, j as usize);
                    let d2 = (p1.x - p2.x).powi(2) + (p1.y - p2.y).powi(2);
                    if d2 > far2 || d2 < near2 {
                        continue;
                    }
                    examined += 1;
                    let (pts, m) = circle_intersections(p1, l1, p2, l2, tol);
                    for &v in &pts[..m] {
                        if !self.reachable(e, v) {
                            continue;
                        }
                        // Directions matter only where a joint limit will be checked.
                        let dirs = if need_dirs {
                            let (d1, d2) = (direction(v, p1), direction(v, p2));
                            if !self.siblings_ok(c1, d1, c2, d2)
                                || !self.kids_ok(c1, i1, d1)
                                || !self.kids_ok(c2, i2, d2)
                            {
                                continue;
                            }
                            [d1, d2]
                        } else {
                            [f64::NAN; 2]
                        };
                        out.push(Cand {
                            p: v,
                            kids: [i1, i2],
                            dirs,
                        });
                        if out.len() >= self.out_limit {
                            return self.spend(examined + 1);
                        }
                    }
                }
            }
            if !self.spend(examined + 1) {
                return false;
            }
        }
        true
    }

    /// Candidates of the joint at the end of inner, non-root edge `e` (below a
    /// root's children): pairs within the joint's budget, at most `LIMITS.keep` kept.
    pub(super) fn joint(&mut self, e: usize) -> bool {
        if (self.cancel)() {
            self.cancelled = true;
            return false;
        }
        let kids: Vec<usize> = self.tree.children(e).into_iter().flatten().collect();
        if kids.len() == 1 {
            return self.sampled_joint(e, kids[0]);
        }
        let (c1, c2) = (kids[0], kids[1]);
        let sampled = self.sampled[c1] || self.sampled[c2];
        self.sampled[e] = sampled;
        let (n1, n2) = (self.option_count(c1), self.option_count(c2));
        let keep = if sampled { self.beam } else { self.keep };
        // Subsamples that happen to lie too far apart may pair into nothing: grow
        // the budget until enough candidates come out.
        let mut budget = self.joint_pairs;
        let mut used = (0, 0);
        let mut raw = Vec::new();
        loop {
            let sizes = subsample(n1, n2, budget);
            let sizes = (sizes.0.max(used.0), sizes.1.max(used.1));
            if !self.pair_candidates(e, c1, c2, sizes, used, &mut raw) {
                return false;
            }
            used = sizes;
            let more = used != (n1, n2) && budget < LIMITS.joint_pairs;
            if raw.len() < LIMITS.want && more {
                budget = budget.saturating_mul(4);
                continue;
            }
            let kept = self.keep_free(e, &raw, keep);
            if kept.is_empty() && more {
                budget = budget.saturating_mul(4);
                continue;
            }
            self.cands[e] = kept;
            break;
        }
        self.unchecked[e] = false;
        !self.cands[e].is_empty()
    }

    /// Candidates of a root's child joint `e` (two children) from the first
    /// `round` options of each child (or more of one if the other has fewer),
    /// obstacles left unchecked until matched; the pairs of earlier rounds are
    /// kept, not made again. Returns whether every pair of options has been used,
    /// or None when the construction must stop.
    pub(super) fn top_joint(
        &mut self,
        e: usize,
        round: usize,
        used: &mut (usize, usize),
    ) -> Option<bool> {
        let kids: Vec<usize> = self.tree.children(e).into_iter().flatten().collect();
        let (c1, c2) = (kids[0], kids[1]);
        self.sampled[e] = self.sampled[c1] || self.sampled[c2];
        let (n1, n2) = (self.option_count(c1), self.option_count(c2));
        let sizes = subsample(n1, n2, (round * round) as u64);
        let sizes = (sizes.0.max(used.0), sizes.1.max(used.1));
        if *used == (0, 0) {
            self.cands[e].clear();
        }
        let mut out = std::mem::take(&mut self.cands[e]);
        self.out_limit = LIMITS.max_top;
        let ok = self.pair_candidates(e, c1, c2, sizes, *used, &mut out);
        self.out_limit = usize::MAX;
        let full = out.len() >= LIMITS.max_top;
        self.cands[e] = out;
        self.unchecked[e] = true;
        *used = sizes;
        ok.then_some(sizes == (n1, n2) || full)
    }

    /// A joint with a single child `c`: its positions form a circle around each
    /// of `c`'s candidate ends; sample directions of `c` evenly and keep a beam.
    pub(super) fn sampled_joint(&mut self, e: usize, c: usize) -> bool {
        self.sampled[e] = true;
        let lc = self.tree.edges()[c].length;
        let offset = (e as f64 * 0.618_033_988_75).fract() * 360.0 / LIMITS.circle_samples as f64;
        let (count, _) = subsample(
            self.option_count(c),
            LIMITS.circle_samples,
            self.joint_pairs.max(LIMITS.circle_samples as u64),
        );
        // Where the sibling is a leaf, the joint must meet it; else it must lie
        // within its reach of the start (near the edge of that reach, as on a
        // nearly stretched chain, only a narrow arc of each circle does).
        let (ring, arcs) = match self.sibling_ring(e) {
            Some(ring) => (Some(ring), (360.0, LIMITS.circle_samples)),
            None => (self.reach_ring(e), LIMITS.reach_arcs),
        };
        let reach = arcs.0 < 360.0;
        let (ring_near, ring_far) = ring.map_or((0.0, f64::INFINITY), |r| (r.1, r.2));
        let mut raw = Vec::with_capacity(count * LIMITS.circle_samples);
        let mut dirs = Vec::with_capacity(LIMITS.circle_samples);
        // The even directions around a whole circle are the same for every
        // option: their sines and cosines are computed once.
        let sines = |dirs: &[f64]| -> Vec<(f64, f64, f64)> {
            dirs.iter()
                .map(|&d| {
                    let (sn, cs) = crate::angle::sin_cos_deg(d);
                    (d, sn, cs)
                })
                .collect()
        };
        sample_directions(Point::default(), lc, None, (360.0, 0), offset, &mut dirs);
        let even = sines(&dirs);
        let mut turns: Vec<(f64, f64, f64)> = Vec::with_capacity(LIMITS.circle_samples);
        for o in 0..count {
            let (p, i) = self.option(c, o);
            // A circle all within the reach is sampled evenly (a cheap look
            // before the arcs are worked out).
            let whole = reach && {
                let (s, (near, far)) = (self.start, (ring_near, ring_far));
                let wn = ((p.x - s.x).powi(2) + (p.y - s.y).powi(2)).sqrt();
                wn + lc < far && (wn - lc).abs() > near
            };
            let turns: &[(f64, f64, f64)] =
                if whole || sample_directions(p, lc, ring, arcs, offset, &mut dirs) {
                    &even
                } else {
                    turns.clear();
                    turns.extend(sines(&dirs));
                    &turns
                };
            for &(d, sn, cs) in turns {
                let v = Point::new(p.x - lc * sn, p.y - lc * cs);
                if !self.reachable(e, v) || (!self.free_kids[c] && !self.kids_ok(c, i, d)) {
                    continue;
                }
                raw.push(Cand {
                    p: v,
                    kids: [i, NONE],
                    dirs: [d, 0.0],
                });
            }
            if !self.spend(LIMITS.circle_samples as u64) {
                return false;
            }
        }
        self.generated += raw.len() as u64;
        self.cands[e] = self.keep_free(e, &raw, self.beam);
        self.unchecked[e] = false;
        !self.cands[e].is_empty()
    }
}
