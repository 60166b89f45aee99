//! Exact construction of a pose, bottom-up over candidate joint positions.
//!
//! A joint whose two child edges end at known points (targets, or candidate
//! positions of deeper joints) lies on one of at most two intersections of the
//! circles around those points, with the child edges' lengths as radii. Going
//! up the tree, each joint's candidates come from pairs of its children's
//! candidates; a root edge's end must in addition lie on the circle around the
//! start point, which is matched by angle on that circle rather than by pairs.
//! Candidates are pruned by reach from the start, the board, the joint limits of
//! every edge whose direction is already fixed, and obstacle crossings. The
//! subtrees hanging from the start point are independent and built separately.
//!
//! The work is bounded whatever the tree: a joint pairs at most a budget of its
//! children's candidates (subsamples spread over the plane when there are more)
//! and keeps at most [`KEEP`]; the joints just below a root edge are built in
//! rounds of growing subsamples until the two sides meet on the start circle
//! closely enough (a full tree has far more near-exact poses than the one it was
//! made from, so a subsample finds one). Joints with a single child (their
//! positions form a continuum) are sampled; such subtrees are built
//! approximately and left to the local refinement.

use crate::angle::{direction, fit_angle, fit_angle_within, EXACT_TOL};
use crate::evaluate::Evaluator;
use crate::geometry::grid::IndexScratch;
use crate::geometry::{circle_intersections, Point, Segment};
use crate::tree::Tree;

/// Pairs of candidates (circle intersections) one construction examines at most.
pub const MAX_PAIRS: u64 = 40_000_000;
/// Pairs shared out among the joints below the roots' children (each gets this
/// divided by the number of inner joints, within the two bounds below).
pub const LOW_PAIRS: u64 = 16_000_000;
/// Most pairs one joint below a root's children examines.
pub const JOINT_PAIRS: u64 = 262_144;
/// Fewest pairs one joint may examine, however large the tree.
pub const MIN_JOINT_PAIRS: u64 = 1_024;
/// Candidates a joint below a root's children should have before its budget
/// stops growing (up to [`JOINT_PAIRS`]).
pub const WANT: usize = 256;
/// Most candidates kept for one joint below a root's children (spread over the plane).
pub const KEEP: usize = 4_096;
/// Candidates kept at once below the roots' children: a joint keeps at most
/// this divided by the number of inner joints (within [`WANT`] and [`KEEP`]).
pub const MAX_STORED: u64 = 8_000_000;
/// Most candidates of one root's child joint.
pub const MAX_TOP: usize = 1_000_000;
/// Options per child paired in the first round at a root's child joint; each
/// further round doubles it, up to [`TOP_LAST`].
pub const TOP_FIRST: usize = 64;
/// Options per child paired in the last round at a root's child joint.
pub const TOP_LAST: usize = 2_048;
/// Directions sampled around a joint with a single child (its positions form a circle).
pub const CIRCLE_SAMPLES: usize = 32;
/// Candidates kept for a joint whose subtree holds sampled joints (a beam):
/// a subtree is tried with each beam in turn until it is built.
pub const BEAMS: [usize; 3] = [25, 100, 400];
/// Most candidates one try of a subtree with sampled joints may generate (its
/// edges times the beam times [`CIRCLE_SAMPLES`]): a larger beam is tried only
/// within it, the first always. It keeps a failing construction of a huge
/// chain linear (beam 400 on 1,000 edges cost 0.6 s a try), and leaves every
/// beam to subtrees of up to 625 edges.
pub const BEAM_CANDIDATES: u64 = 8_000_000;
/// Nearest start-circle matches tried at a root edge.
pub const ROOT_TRIES: usize = 400;
/// Matches kept per approximately matched root (each a start for the refinement).
pub const ALTERNATIVES: usize = 6;
/// How often (in pairs) the cancel callback is asked.
const CANCEL_EVERY: u64 = 1 << 14;

const NONE: u32 = u32::MAX;

/// What the construction produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// A full pose: constructed subtrees, the fallback's angles elsewhere.
    pub angles: Vec<f64>,
    /// Paths of the root edges whose subtrees were constructed exactly.
    pub solved_roots: Vec<String>,
    /// Paths of the root edges whose subtrees were built approximately (sampled
    /// joints, or two sides that met on the start circle only within a
    /// tolerance): a starting point for the refinement, not an exact pose.
    pub approximate_roots: Vec<String>,
    /// Further full poses from other approximate matches at those roots.
    pub alternatives: Vec<Vec<f64>>,
    /// Candidates generated.
    pub candidates: u64,
    /// Pairs of candidates (and sampled directions) examined: the work done.
    pub pairs: u64,
    /// Whether the cancel callback stopped the construction early.
    pub cancelled: bool,
}

#[derive(Clone, Copy)]
struct Cand {
    p: Point,
    kids: [u32; 2],
    dirs: [f64; 2],
}

/// The points where a root's child's options meet the start circle.
#[derive(Default)]
struct Circle {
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

/// Directions (degrees) of a child edge of length `lc` ending at `p` to sample:
/// `CIRCLE_SAMPLES` evenly around the circle, or, when the joint's sibling is a
/// leaf whose target lies at a distance in `[near, far]` of the joint's usable
/// positions (`ring`), evenly within the one or two arcs of the circle that
/// lie in that ring (a uniform sampling can miss a narrow arc altogether).
fn sample_directions(
    p: Point,
    lc: f64,
    ring: Option<(Point, f64, f64)>,
    offset: f64,
    out: &mut Vec<f64>,
) {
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
                return; // no position meets the sibling
            }
            if c_lo > -1.0 || c_hi < 1.0 {
                let (a, b) = (
                    c_hi.min(1.0).acos().to_degrees(),
                    c_lo.max(-1.0).acos().to_degrees(),
                );
                let base = direction(Point::default(), w);
                let half = CIRCLE_SAMPLES / 2;
                for k in 0..half {
                    let phi = a + (k as f64 + 0.5) * (b - a) / half as f64;
                    out.push(base + phi);
                    out.push(base - phi);
                }
                return;
            }
        }
    }
    out.extend((0..CIRCLE_SAMPLES).map(|k| offset + 360.0 * k as f64 / CIRCLE_SAMPLES as f64));
}

/// A splitmix64 step: a deterministic scramble of grid cells.
#[inline]
fn scramble(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Candidates one joint below the roots' children keeps, in a tree with `inner`
/// inner joints.
fn keep_per_joint(inner: u64) -> usize {
    ((MAX_STORED / inner.max(1)) as usize).clamp(WANT, KEEP)
}

/// An upper bound of the bytes [`construct`] holds at once for `tree`: the
/// candidates of one root's subtree (kept below its children, and its
/// children's rounds), their start-circle matching, and the transient buffers
/// of one joint. A joint has at most two candidates per pair of its children's
/// options (32 per option for a joint with a single child), within the caps.
pub fn memory_bound(tree: &Tree) -> u64 {
    let n = tree.len();
    let inner = (0..n).filter(|&i| tree.leaf_index(i).is_none()).count() as u64;
    let keep = keep_per_joint(inner) as u64;
    let beam = BEAMS[BEAMS.len() - 1] as u64;
    let cand = std::mem::size_of::<Cand>() as u64;
    // Options of every edge's joint (1 for a leaf), children before parents.
    let mut options = vec![1u64; n];
    let mut stored = vec![0u64; n];
    let mut transient = 0u64;
    for e in (0..n).rev() {
        let kids: Vec<usize> = tree.children(e).into_iter().flatten().collect();
        let below: u64 = kids.iter().map(|&c| stored[c]).sum();
        let Some(parent) = tree.parent(e) else {
            // A root edge: its subtree's candidates, matched below.
            stored[e] = below;
            continue;
        };
        let top = tree.parent(parent).is_none();
        let (raw, cap) = match kids.as_slice() {
            [] => continue,
            [c] => (options[*c].saturating_mul(CIRCLE_SAMPLES as u64), beam),
            [c1, c2, ..] => {
                let raw = options[*c1].saturating_mul(options[*c2]).saturating_mul(2);
                (raw, if top { MAX_TOP as u64 } else { keep })
            }
        };
        let raw = raw.min(if top { MAX_TOP as u64 } else { 2 * JOINT_PAIRS });
        options[e] = raw.min(cap);
        transient = transient.max(raw * (cand + 16));
        stored[e] = options[e] * cand + below;
    }
    let per_root = tree
        .roots()
        .iter()
        .map(|&r| {
            let r = r as usize;
            // Matching: two start-circle points per option of each child, and their pairs.
            let matching: u64 = tree
                .children(r)
                .into_iter()
                .flatten()
                .map(|c| 2 * options[c] * (32 + 16))
                .sum();
            stored[r] + matching
        })
        .max()
        .unwrap_or(0);
    per_root + transient
}

/// Subsample sizes for pairing `n1` with `n2` options within `budget` pairs.
fn subsample(n1: usize, n2: usize, budget: u64) -> (usize, usize) {
    if (n1 as u64) * (n2 as u64) <= budget {
        return (n1, n2);
    }
    let root = (budget as f64).sqrt() as usize;
    let (small, large) = (n1.min(n2), n1.max(n2));
    let (s_small, s_large) = if small <= root {
        (small, ((budget / small.max(1) as u64) as usize).min(large))
    } else {
        (root, root)
    };
    if n1 <= n2 {
        (s_small.max(1), s_large.max(1))
    } else {
        (s_large.max(1), s_small.max(1))
    }
}

/// An order of `points` in which every prefix is spread over the plane: the
/// points' bounding box is cut into about `cells` cells, visited round-robin
/// in a scrambled (deterministic) order, so stretched and folded
/// configurations both survive any cut. (A beam that kept only the most
/// comfortable reach lost the nearly straight chains.)
fn spread_order(points: impl Iterator<Item = Point> + Clone, cells: usize) -> Vec<u32> {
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

struct Builder<'a> {
    ev: &'a Evaluator,
    tree: &'a Tree,
    start: Point,
    targets: &'a [Point],
    cands: Vec<Vec<Cand>>,
    reach_max: Vec<f64>,
    reach_min: Vec<f64>,
    tol: f64,
    /// Pairs examined so far, and the most allowed.
    pairs: u64,
    budget: u64,
    /// Pairs one joint below the roots' children may examine.
    joint_pairs: u64,
    /// Candidates one joint below the roots' children keeps.
    keep: usize,
    /// Candidates one call of `pair_candidates` may return in all.
    out_limit: usize,
    generated: u64,
    scratch: IndexScratch,
    /// Whether an edge's joint candidates sample a continuum (approximate).
    sampled: Vec<bool>,
    /// Whether an edge's candidates need their child edges' directions (some
    /// joint limit among its children or grandchildren is checked with them).
    need_dirs: Vec<bool>,
    /// Whether an edge's joint candidates still need their child edges checked
    /// for obstacles (a root's child joints, checked only when matched).
    unchecked: Vec<bool>,
    /// Candidates kept for a joint whose subtree holds sampled joints.
    beam: usize,
    /// Whether the last root was matched only approximately.
    approximate: bool,
    /// Tolerance of the joint-limit checks for the current root's subtree.
    limit_tol: f64,
    /// Further approximate matches of the last root (edge end points).
    alternatives: Vec<Vec<(usize, Point)>>,
    cancel: &'a (dyn Fn() -> bool + Sync),
    cancelled: bool,
    /// Start-circle points of the current root's two children.
    circle: [Circle; 2],
}

impl<'a> Builder<'a> {
    fn edge_free(&mut self, a: Point, b: Point) -> bool {
        self.ev
            .index()
            .count_meeting(&Segment::new(a, b), &mut self.scratch)
            == 0
    }

    fn inside(&self, p: Point) -> bool {
        if !self.ev.walls() {
            return true;
        }
        let sc = self.ev.scenario();
        p.x > 0.0 && p.y > 0.0 && p.x < sc.width && p.y < sc.height
    }

    /// Count `count` pairs against the budget, asking the cancel callback now
    /// and then; false when the construction must stop.
    fn spend(&mut self, count: u64) -> bool {
        let before = self.pairs;
        self.pairs += count;
        if before / CANCEL_EVERY != self.pairs / CANCEL_EVERY && (self.cancel)() {
            self.cancelled = true;
        }
        !self.cancelled && self.pairs <= self.budget
    }

    /// Number of options of child edge `c`: 1 for a leaf, else its candidates.
    fn option_count(&self, c: usize) -> usize {
        match self.tree.leaf_index(c) {
            Some(_) => 1,
            None => self.cands[c].len(),
        }
    }

    /// Option `i` of child edge `c`: its target (leaf) or its joint's candidate.
    #[inline]
    fn option(&self, c: usize, i: usize) -> (Point, u32) {
        match self.tree.leaf_index(c) {
            Some(l) => (self.targets[l], NONE),
            None => (self.cands[c][i].p, i as u32),
        }
    }

    /// The limits of `c`'s own children hold once `c` points along `dir_c`.
    fn kids_ok(&self, c: usize, i: u32, dir_c: f64) -> bool {
        if i == NONE {
            return true;
        }
        let cand = &self.cands[c][i as usize];
        self.tree
            .children(c)
            .into_iter()
            .flatten()
            .enumerate()
            .all(|(k, g)| {
                fit_angle_within(&self.tree.edges()[g], cand.dirs[k] - dir_c, self.limit_tol)
                    .is_some()
            })
    }

    /// The child edges of candidate `i` of `c` (if `c`'s candidates are still
    /// unchecked) meet no obstacle.
    fn kids_free(&mut self, c: usize, i: u32) -> bool {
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
    fn siblings_ok(&self, c1: usize, d1: f64, c2: usize, d2: f64) -> bool {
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
    fn reachable(&self, e: usize, v: Point) -> bool {
        let r2 = (v.x - self.start.x).powi(2) + (v.y - self.start.y).powi(2);
        let hi = self.reach_max[e] + self.tol;
        let lo = (self.reach_min[e] - self.tol).max(0.0);
        r2 <= hi * hi && r2 >= lo * lo && self.inside(v)
    }

    /// Candidates of the joint at the end of `e` from the pairs of options
    /// `(i, j)` of children `c1` and `c2` with `i < s1`, `j < s2`, except those
    /// with `i < p1` and `j < p2` (made by an earlier round), appended to `out`,
    /// with the cheap checks (reach, board, joint limits) but not the obstacles.
    /// False when the budget runs out or the construction is cancelled.
    #[allow(clippy::too_many_arguments)]
    fn pair_candidates(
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
    fn pair_block(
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

    /// Keep at most `keep` of the raw candidates of joint `e` whose child edges
    /// meet no obstacle, in an order whose every prefix is spread over the plane.
    fn keep_free(&mut self, e: usize, raw: &[Cand], keep: usize) -> Vec<Cand> {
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

    /// If `e`'s sibling is a leaf: its target and the distances from it between
    /// which `e`'s candidates can meet it at their common joint (two circles).
    fn sibling_ring(&self, e: usize) -> Option<(Point, f64, f64)> {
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
        let near = ((le - ls).abs() - self.tol).max(0.0);
        Some((self.targets[l], near, le + ls + self.tol))
    }

    /// Candidates of the joint at the end of inner, non-root edge `e` (below a
    /// root's children): pairs within the joint's budget, at most `KEEP` kept.
    fn joint(&mut self, e: usize) -> bool {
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
            let more = used != (n1, n2) && budget < JOINT_PAIRS;
            if raw.len() < WANT && more {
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
    fn top_joint(&mut self, e: usize, round: usize, used: &mut (usize, usize)) -> Option<bool> {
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
        self.out_limit = MAX_TOP;
        let ok = self.pair_candidates(e, c1, c2, sizes, *used, &mut out);
        self.out_limit = usize::MAX;
        let full = out.len() >= MAX_TOP;
        self.cands[e] = out;
        self.unchecked[e] = true;
        *used = sizes;
        ok.then_some(sizes == (n1, n2) || full)
    }

    /// A joint with a single child `c`: its positions form a circle around each
    /// of `c`'s candidate ends; sample directions of `c` evenly and keep a beam.
    fn sampled_joint(&mut self, e: usize, c: usize) -> bool {
        self.sampled[e] = true;
        let lc = self.tree.edges()[c].length;
        let offset = (e as f64 * 0.618_033_988_75).fract() * 360.0 / CIRCLE_SAMPLES as f64;
        let (count, _) = subsample(
            self.option_count(c),
            CIRCLE_SAMPLES,
            self.joint_pairs.max(CIRCLE_SAMPLES as u64),
        );
        let ring = self.sibling_ring(e);
        let mut raw = Vec::new();
        let mut dirs = Vec::with_capacity(CIRCLE_SAMPLES);
        for o in 0..count {
            let (p, i) = self.option(c, o);
            sample_directions(p, lc, ring, offset, &mut dirs);
            for &d in &dirs {
                let (sn, cs) = crate::angle::sin_cos_deg(d);
                let v = Point::new(p.x - lc * sn, p.y - lc * cs);
                if !self.reachable(e, v) || !self.kids_ok(c, i, d) {
                    continue;
                }
                raw.push(Cand {
                    p: v,
                    kids: [i, NONE],
                    dirs: [d, 0.0],
                });
            }
            if !self.spend(CIRCLE_SAMPLES as u64) {
                return false;
            }
        }
        self.generated += raw.len() as u64;
        self.cands[e] = self.keep_free(e, &raw, self.beam);
        self.unchecked[e] = false;
        !self.cands[e].is_empty()
    }

    /// Check a root edge ending at `v` with children options; returns the root's
    /// candidate if the whole subtree fits.
    fn root_fits(&mut self, r: usize, v: Point, kids: &[(usize, Point, u32)]) -> Option<Cand> {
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
    fn is_top(&self, c: usize) -> bool {
        self.tree.children(c).iter().flatten().count() == 2
    }

    /// Matches of a root edge `r` with one child `c`: the start circle meets each
    /// of the child's options in at most two points, exactly.
    fn match_one(&mut self, r: usize, c: usize) -> Vec<Match> {
        let s = self.start;
        let lr = self.tree.edges()[r].length;
        let lc = self.tree.edges()[c].length;
        for o in 0..self.option_count(c) {
            let (p, i) = self.option(c, o);
            let (pts, m) = circle_intersections(s, lr, p, lc, self.tol);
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
    /// `ROOT_TRIES`, by the distance between the two points) tried with their
    /// midpoint on the circle; up to `ALTERNATIVES` that fit.
    fn match_two(&mut self, r: usize, c1: usize, c2: usize) -> Vec<Match> {
        let s = self.start;
        let lr = self.tree.edges()[r].length;
        // Start-circle points of each child's options, in the order of their polar
        // angle; a round only adds options, so only theirs are computed, sorted
        // and merged in.
        for (side, c) in [c1, c2].into_iter().enumerate() {
            let l = self.tree.edges()[c].length;
            let mut circle = std::mem::take(&mut self.circle[side]);
            let count = self.option_count(c);
            let first = circle.points.len() as u32;
            for o in circle.options..count {
                let (p, _) = self.option(c, o);
                let (pts, m) = circle_intersections(s, lr, p, l, self.tol);
                for &v in &pts[..m] {
                    circle.points.push((v, o as u32));
                }
            }
            if !self.spend((count - circle.options) as u64) {
                return Vec::new();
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
        }
        let (a, b) = (&self.circle[0], &self.circle[1]);
        if a.order.is_empty() || b.order.is_empty() {
            return Vec::new();
        }
        // For every point of one side, the nearest of the other on either side around
        // the circle (both sorted: one walk), by squared distance.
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
        if near.len() > ROOT_TRIES {
            near.select_nth_unstable_by(ROOT_TRIES, cmp);
            near.truncate(ROOT_TRIES);
        }
        near.sort_by(cmp);
        near.dedup_by(|x, y| x.1 == y.1 && x.2 == y.2);
        let pairs: Vec<(f64, Point, u32, Point, u32)> = near
            .iter()
            .map(|&(d2, ai, bi)| {
                let (va, oa) = a.points[ai as usize];
                let (vb, ob) = b.points[bi as usize];
                (d2.sqrt(), va, oa, vb, ob)
            })
            .collect();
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
                if found.len() >= ALTERNATIVES {
                    break;
                }
            }
        }
        found
    }

    /// Construct the subtree of root edge `r`; returns end points of its edges.
    fn root(&mut self, r: usize) -> Option<Vec<(usize, Point)>> {
        self.circle = Default::default();
        let kids: Vec<usize> = self.tree.children(r).into_iter().flatten().collect();
        let tops: Vec<usize> = kids.iter().copied().filter(|&c| self.is_top(c)).collect();
        let range = self.tree.subtree(r);
        for e in range.clone().rev() {
            if e != r && self.tree.leaf_index(e).is_none() && !tops.contains(&e) && !self.joint(e) {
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
        let mut round = TOP_FIRST;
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
            if best_err <= good || complete || round >= TOP_LAST {
                break;
            }
            round *= 2;
        }
        let ends = best_ends?;
        let sampled = kids.iter().any(|&c| self.sampled[c]);
        self.approximate = sampled || best_err > self.tol;
        Some(ends)
    }

    /// Walk down the chosen candidates from root edge `r` to every edge's end point.
    fn walk(&self, r: usize, root: Cand) -> Vec<(usize, Point)> {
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
fn subtree_angles(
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

/// Construct exact subtrees where possible; `fallback` supplies the angles of
/// the subtrees that could not be constructed. `cancel` is asked now and then
/// (every few thousand pairs and at every joint): when it says yes, the
/// construction stops and returns the subtrees finished so far.
pub fn construct(ev: &Evaluator, fallback: &[f64], cancel: &(dyn Fn() -> bool + Sync)) -> Outcome {
    let sc = ev.scenario();
    let tree = &sc.tree;
    let n = tree.len();
    let (reach_max, longest) = tree.path_reach();
    let reach_min: Vec<f64> = reach_max
        .iter()
        .zip(&longest)
        .map(|(&sum, &mx)| (2.0 * mx - sum).max(0.0))
        .collect();
    let inner = (0..n).filter(|&i| tree.leaf_index(i).is_none()).count() as u64;
    let limited = |i: usize| !tree.edges()[i].is_free();
    let need_dirs: Vec<bool> = (0..n)
        .map(|e| {
            tree.children(e)
                .into_iter()
                .flatten()
                .any(|c| limited(c) || tree.children(c).into_iter().flatten().any(limited))
        })
        .collect();
    let scale = sc
        .width
        .max(sc.height)
        .max(reach_max.iter().copied().fold(0.0, f64::max))
        .max(1.0);
    let mut b = Builder {
        ev,
        tree,
        start: sc.start,
        targets: &sc.targets,
        cands: vec![Vec::new(); n],
        reach_max,
        reach_min,
        tol: 1e-7 * scale,
        pairs: 0,
        budget: MAX_PAIRS,
        joint_pairs: (LOW_PAIRS / inner.max(1)).clamp(MIN_JOINT_PAIRS, JOINT_PAIRS),
        keep: keep_per_joint(inner),
        out_limit: usize::MAX,
        generated: 0,
        scratch: ev.index().scratch(),
        sampled: vec![false; n],
        unchecked: vec![false; n],
        need_dirs,
        beam: BEAMS[BEAMS.len() - 1],
        approximate: false,
        limit_tol: EXACT_TOL,
        alternatives: Vec::new(),
        cancel,
        cancelled: false,
        circle: Default::default(),
    };
    let mut angles = fallback.to_vec();
    let mut solved_roots = Vec::new();
    let mut approximate_roots = Vec::new();
    // Per approximately matched root: the angles of its subtree in further matches.
    let mut alt_subtrees: Vec<(usize, Vec<Vec<f64>>)> = Vec::new();
    for &r in tree.roots() {
        let r = r as usize;
        if b.cancelled {
            break;
        }
        // Strict joint limits first, with growing beams; a subtree with sampled
        // joints that fails is tried again with the limits checked only to the
        // sampling step (clamped onto the limits; the refinement closes the gap).
        let sampled = tree
            .subtree(r)
            .any(|e| e != r && tree.children(e).iter().flatten().count() == 1);
        let beams: &[usize] = if sampled {
            let edges = tree.subtree(r).len() as u64;
            let fit = BEAMS
                .iter()
                .take_while(|&&b| edges * b as u64 * CIRCLE_SAMPLES as u64 <= BEAM_CANDIDATES)
                .count();
            &BEAMS[..fit.max(1)]
        } else {
            &BEAMS[BEAMS.len() - 1..]
        };
        let mut built = None;
        'tries: for limit_tol in [EXACT_TOL, 360.0 / CIRCLE_SAMPLES as f64] {
            if limit_tol != EXACT_TOL && !sampled {
                break;
            }
            for &beam in beams {
                b.beam = beam;
                b.limit_tol = limit_tol;
                b.approximate = false;
                b.alternatives.clear();
                built = b.root(r);
                if built.is_some() || b.cancelled {
                    break 'tries;
                }
            }
        }
        // The candidates are not needed once the root is decided.
        for e in tree.subtree(r) {
            b.cands[e] = Vec::new();
        }
        let Some(ends) = built else { continue };
        let mut clamped = false;
        if !subtree_angles(sc, r, &ends, &mut angles, b.limit_tol, &mut clamped) {
            angles[tree.subtree(r)].copy_from_slice(&fallback[tree.subtree(r)]);
            continue;
        }
        if b.approximate || clamped {
            approximate_roots.push(tree.edges()[r].path.clone());
            let mut alts = Vec::new();
            for alt in std::mem::take(&mut b.alternatives) {
                let mut pose = fallback.to_vec();
                let mut alt_clamped = false;
                if subtree_angles(sc, r, &alt, &mut pose, b.limit_tol, &mut alt_clamped) {
                    alts.push(pose[tree.subtree(r)].to_vec());
                }
            }
            alt_subtrees.push((r, alts));
        } else {
            solved_roots.push(tree.edges()[r].path.clone());
        }
    }
    let mut alternatives = Vec::new();
    for k in 0..ALTERNATIVES.saturating_sub(1) {
        let mut pose = angles.clone();
        let mut changed = false;
        for (r, alts) in &alt_subtrees {
            if let Some(sub) = alts.get(k) {
                pose[tree.subtree(*r)].copy_from_slice(sub);
                changed = true;
            }
        }
        if changed {
            alternatives.push(pose);
        }
    }
    Outcome {
        angles,
        solved_roots,
        approximate_roots,
        alternatives,
        candidates: b.generated,
        pairs: b.pairs,
        cancelled: b.cancelled,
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
}
