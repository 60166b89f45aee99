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

/// A splitmix64 step: a deterministic scramble of grid cells.
#[inline]
fn scramble(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// An order of `points` in which every prefix is spread over the plane: the
/// points' bounding box is cut into about `cells` cells, visited round-robin
/// in a scrambled (deterministic) order, so stretched and folded
/// configurations both survive any cut. (A beam that kept only the most
/// comfortable reach lost the nearly straight chains.)
///
/// The order is by (member number within the cell, scrambled cell, index).
/// Where the box's grid of cells is small (it is, unless the box is degenerate),
/// the members are counted into that grid and only the occupied cells are
/// sorted; otherwise the points are sorted by cell ([`spread_order_sorted`]).
/// Both give the same order.
pub(super) fn spread_order(points: impl Iterator<Item = Point> + Clone, cells: usize) -> Vec<u32> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut n = 0;
    for p in points.clone() {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
        n += 1;
    }
    if n == 0 {
        return Vec::new();
    }
    let h = (((x1 - x0).max(1e-9) * (y1 - y0).max(1e-9)) / cells.max(1) as f64)
        .sqrt()
        .max(1e-12);
    let (nx, ny) = (((x1 - x0) / h) as u64 + 1, ((y1 - y0) / h) as u64 + 1);
    if nx.saturating_mul(ny) > 4 * n as u64 + 1024 {
        return spread_order_sorted(points, (x0, y0), h);
    }
    let (nx, ny) = (nx as usize, ny as usize);
    // The cell of every point (row-major in the grid), and each cell's members.
    let cell: Vec<u32> = points
        .map(|p| {
            let kx = (((p.x - x0) / h) as usize).min(nx - 1);
            let ky = (((p.y - y0) / h) as usize).min(ny - 1);
            (kx * ny + ky) as u32
        })
        .collect();
    let mut count = vec![0u32; nx * ny];
    for &c in &cell {
        count[c as usize] += 1;
    }
    // Occupied cells by scrambled key (distinct cells have distinct keys, as
    // their coordinates are below 2^32): the round-robin's order of cells.
    let mut occupied: Vec<(u64, u32)> = count
        .iter()
        .enumerate()
        .filter(|(_, &k)| k > 0)
        .map(|(c, _)| {
            let (kx, ky) = ((c / ny) as u64, (c % ny) as u64);
            (scramble(kx.wrapping_mul(0x1_0000_0001) ^ ky), c as u32)
        })
        .collect();
    occupied.sort_unstable();
    // Each cell's members in index order, cells in that order.
    let mut first = vec![0u32; nx * ny];
    let mut at = 0u32;
    for &(_, c) in &occupied {
        first[c as usize] = at;
        at += count[c as usize];
    }
    let starts: Vec<u32> = occupied.iter().map(|&(_, c)| first[c as usize]).collect();
    let mut members = vec![0u32; n];
    for (i, &c) in cell.iter().enumerate() {
        let slot = &mut first[c as usize];
        members[*slot as usize] = i as u32;
        *slot += 1;
    }
    // Round-robin: member 0 of every cell in order, then member 1, ...
    let mut out = Vec::with_capacity(n);
    let mut live: Vec<(u32, u32)> = occupied
        .iter()
        .zip(&starts)
        .map(|(&(_, c), &s)| (s, s + count[c as usize]))
        .collect();
    while !live.is_empty() {
        live.retain_mut(|(next, end)| {
            out.push(members[*next as usize]);
            *next += 1;
            next < end
        });
    }
    out
}

/// [`spread_order`] by sorting the points by cell (any box): cells of side `h`
/// from `origin`.
fn spread_order_sorted(
    points: impl Iterator<Item = Point>,
    (x0, y0): (f64, f64),
    h: f64,
) -> Vec<u32> {
    // (cell rank, scrambled cell, index): sort by cell, number the members, then
    // sort by (member number, cell) for the round-robin.
    let mut keyed: Vec<(u64, u32, u32)> = points
        .enumerate()
        .map(|(i, p)| {
            let kx = ((p.x - x0) / h) as u64;
            let ky = ((p.y - y0) / h) as u64;
            (scramble(kx.wrapping_mul(0x1_0000_0001) ^ ky), 0, i as u32)
        })
        .collect();
    keyed.sort_unstable_by_key(|k| (k.0, k.2));
    let mut rank = 0;
    let mut per_rank: Vec<u32> = Vec::new();
    for i in 0..keyed.len() {
        rank = if i > 0 && keyed[i].0 == keyed[i - 1].0 {
            rank + 1
        } else {
            0
        };
        keyed[i].1 = rank;
        if per_rank.len() <= rank as usize {
            per_rank.push(0);
        }
        per_rank[rank as usize] += 1;
    }
    // The order by (member number, cell, index): a counting sort by member number,
    // as the members of each number already come in (cell, index) order.
    let mut start: Vec<u32> = Vec::with_capacity(per_rank.len());
    let mut at = 0;
    for &c in &per_rank {
        start.push(at);
        at += c;
    }
    let mut out = vec![0u32; keyed.len()];
    for k in &keyed {
        let slot = &mut start[k.1 as usize];
        out[*slot as usize] = k.2;
        *slot += 1;
    }
    out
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
        let far = l1 + l2 + self.tol;
        let near = ((l1 - l2).abs() - self.tol).max(0.0);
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
                    let (pts, m) = circle_intersections(p1, l1, p2, l2, self.tol);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The order as the two sorts gave it before the counting sort replaced the second.
    fn two_sorts(points: &[Point], cells: usize) -> Vec<u32> {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in points {
            (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
        }
        let h = (((x1 - x0).max(1e-9) * (y1 - y0).max(1e-9)) / cells.max(1) as f64)
            .sqrt()
            .max(1e-12);
        let mut keyed: Vec<(u64, u32, u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (kx, ky) = (((p.x - x0) / h) as u64, ((p.y - y0) / h) as u64);
                (scramble(kx.wrapping_mul(0x1_0000_0001) ^ ky), 0, i as u32)
            })
            .collect();
        keyed.sort_unstable_by_key(|k| (k.0, k.2));
        for i in 0..keyed.len() {
            keyed[i].1 = if i > 0 && keyed[i].0 == keyed[i - 1].0 {
                keyed[i - 1].1 + 1
            } else {
                0
            };
        }
        keyed.sort_unstable_by_key(|k| (k.1, k.0, k.2));
        keyed.into_iter().map(|k| k.2).collect()
    }

    #[test]
    fn spread_order_is_the_round_robin_over_cells() {
        let mut r = crate::rng::Rng::new(11);
        for n in [0usize, 1, 2, 7, 100, 2_000] {
            for cells in [1usize, 3, 16, 500] {
                // Clustered points, so cells hold many members and some hold one.
                let points: Vec<Point> = (0..n)
                    .map(|i| {
                        let c = (i % 5) as f64 * 10.0;
                        Point::new(c + r.uniform(0.0, 2.0), c * 0.5 + r.uniform(0.0, 0.5))
                    })
                    .collect();
                let fast = spread_order(points.iter().copied(), cells);
                assert_eq!(fast, two_sorts(&points, cells), "{n} points, {cells} cells");
                let mut seen = fast.clone();
                seen.sort_unstable();
                assert_eq!(seen, (0..n as u32).collect::<Vec<_>>());
            }
        }
    }

    /// Points on a line (a box of zero height: far more cells than points,
    /// sorted instead of counted), on a line but one, and repeated points:
    /// the same order as the two sorts.
    #[test]
    fn spread_order_of_degenerate_boxes_is_the_round_robin_too() {
        let mut r = crate::rng::Rng::new(5);
        for n in [1usize, 2, 50, 3_000] {
            let line: Vec<Point> = (0..n)
                .map(|_| Point::new(r.uniform(0.0, 100.0), 7.0))
                .collect();
            let mut nearly = line.clone();
            nearly[n / 2].y += 1e-6;
            let same: Vec<Point> = (0..n).map(|i| Point::new((i % 3) as f64, 1.0)).collect();
            for points in [&line, &nearly, &same] {
                for cells in [1usize, 25, 400] {
                    let order = spread_order(points.iter().copied(), cells);
                    assert_eq!(order, two_sorts(points, cells), "{n} points, {cells} cells");
                }
            }
        }
    }
}
