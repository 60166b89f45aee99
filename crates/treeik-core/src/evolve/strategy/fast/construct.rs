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
//! Sets are bounded; a subtree that exceeds the bounds (or has a joint with a
//! single child below the root, whose positions form a continuum) is left to
//! the evolution and the local refinement.

use crate::evaluate::Evaluator;
use crate::geometry::grid::IndexScratch;
use crate::geometry::{Point, Segment};
use crate::tree::{Edge, Tree};

/// Most candidates kept for one joint.
pub const MAX_CANDIDATES: usize = 200_000;
/// Most candidate pairs examined in one construction.
pub const MAX_PAIRS: u64 = 4_000_000;
/// Directions sampled around a joint with a single child (its positions form a circle).
pub const CIRCLE_SAMPLES: usize = 32;
/// Candidates kept for a joint whose subtree holds sampled joints (a beam).
pub const BEAM: usize = 400;
/// Nearest angle matches tried at a root edge whose subtree was sampled.
pub const ROOT_TRIES: usize = 400;
/// Approximate matches kept per such root (each a start for the refinement).
pub const ALTERNATIVES: usize = 6;

const NONE: u32 = u32::MAX;

/// What the construction produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// A full pose: constructed subtrees, the fallback's angles elsewhere.
    pub angles: Vec<f64>,
    /// Paths of the root edges whose subtrees were constructed exactly.
    pub solved_roots: Vec<String>,
    /// Paths of the root edges whose subtrees were built approximately (sampled
    /// joints matched to the start circle within a tolerance): a starting point
    /// for the refinement, not an exact pose.
    pub approximate_roots: Vec<String>,
    /// Further full poses from other approximate matches at those roots.
    pub alternatives: Vec<Vec<f64>>,
    /// Candidates generated.
    pub candidates: u64,
}

#[derive(Clone, Copy)]
struct Cand {
    p: Point,
    kids: [u32; 2],
    dirs: [f64; 2],
}

/// Direction (degrees) of the edge from `a` to `b`: `(sin d, cos d)` points along it.
#[inline]
pub fn direction(a: Point, b: Point) -> f64 {
    (b.x - a.x).atan2(b.y - a.y).to_degrees()
}

/// `angle` moved by whole turns into the joint's range, if it fits (within a
/// small tolerance; the result is clamped into the range).
pub fn fit_angle(e: &Edge, angle: f64) -> Option<f64> {
    fit_angle_within(e, angle, EXACT_TOL)
}

/// Tolerance (degrees) of the joint-limit checks of exact constructions.
pub const EXACT_TOL: f64 = 1e-7;

/// As [`fit_angle`], accepting angles up to `tol` degrees outside the range
/// (clamped onto it): sampled joints are only accurate to their sampling step,
/// and the refinement closes the gap.
pub fn fit_angle_within(e: &Edge, angle: f64, tol: f64) -> Option<f64> {
    if e.is_free() {
        return Some(e.clamp_angle(angle));
    }
    let k = ((e.min - tol - angle) / 360.0).ceil();
    let a = angle + 360.0 * k;
    (a <= e.max + tol).then(|| a.clamp(e.min, e.max))
}

/// Intersections of two circles (at most two), tolerating a gap of `tol`
/// (near-tangent circles give their tangent point).
pub fn circle_intersections(
    c1: Point,
    r1: f64,
    c2: Point,
    r2: f64,
    tol: f64,
) -> ([Point; 2], usize) {
    let (dx, dy) = (c2.x - c1.x, c2.y - c1.y);
    let d = dx.hypot(dy);
    let none = ([Point::default(); 2], 0);
    if d < 1e-15 || d > r1 + r2 + tol || d < (r1 - r2).abs() - tol {
        return none;
    }
    let a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
    let h2 = r1 * r1 - a * a;
    let (ux, uy) = (dx / d, dy / d);
    let base = Point::new(c1.x + a * ux, c1.y + a * uy);
    if h2 <= 0.0 {
        return ([base, base], 1);
    }
    let h = h2.sqrt();
    if h < 1e-14 {
        return ([base, base], 1);
    }
    (
        [
            Point::new(base.x - h * uy, base.y + h * ux),
            Point::new(base.x + h * uy, base.y - h * ux),
        ],
        2,
    )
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
    pairs: u64,
    generated: u64,
    scratch: IndexScratch,
    /// Whether an edge's joint candidates sample a continuum (approximate).
    sampled: Vec<bool>,
    /// Whether the last root was matched only approximately.
    approximate: bool,
    /// Tolerance of the joint-limit checks for the current root's subtree.
    limit_tol: f64,
    /// Further approximate matches of the last root (edge end points).
    alternatives: Vec<Vec<(usize, Point)>>,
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

    /// Options for child edge `c`: its target (leaf) or its joint's candidates.
    fn options(&self, c: usize) -> Vec<(Point, u32)> {
        match self.tree.leaf_index(c) {
            Some(l) => vec![(self.targets[l], NONE)],
            None => self.cands[c]
                .iter()
                .enumerate()
                .map(|(i, k)| (k.p, i as u32))
                .collect(),
        }
    }

    /// The limits of `c`'s own children hold once `c` points along `dir_c`.
    fn kids_ok(&self, c: usize, i: u32, dir_c: f64) -> bool {
        if i == NONE {
            return true;
        }
        let cand = &self.cands[c][i as usize];
        let kids: Vec<usize> = self.tree.children(c).into_iter().flatten().collect();
        kids.iter().enumerate().all(|(k, &g)| {
            fit_angle_within(&self.tree.edges()[g], cand.dirs[k] - dir_c, self.limit_tol).is_some()
        })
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

    /// Candidates of the joint at the end of inner, non-root edge `e`.
    fn joint(&mut self, e: usize) -> bool {
        let kids: Vec<usize> = self.tree.children(e).into_iter().flatten().collect();
        if kids.len() == 1 {
            return self.sampled_joint(e, kids[0]);
        }
        let (c1, c2) = (kids[0], kids[1]);
        let sampled = self.sampled[c1] || self.sampled[c2];
        self.sampled[e] = sampled;
        let (l1, l2) = (self.tree.edges()[c1].length, self.tree.edges()[c2].length);
        let (o1, o2) = (self.options(c1), self.options(c2));
        let mut out = Vec::new();
        for &(p1, i1) in &o1 {
            for &(p2, i2) in &o2 {
                self.pairs += 1;
                if self.pairs > MAX_PAIRS {
                    return false;
                }
                let (pts, m) = circle_intersections(p1, l1, p2, l2, self.tol);
                for &v in &pts[..m] {
                    let r = v.distance(self.start);
                    if r > self.reach_max[e] + self.tol
                        || r < self.reach_min[e] - self.tol
                        || !self.inside(v)
                    {
                        continue;
                    }
                    let (d1, d2) = (direction(v, p1), direction(v, p2));
                    if !self.siblings_ok(c1, d1, c2, d2)
                        || !self.kids_ok(c1, i1, d1)
                        || !self.kids_ok(c2, i2, d2)
                    {
                        continue;
                    }
                    if !self.edge_free(v, p1) || !self.edge_free(v, p2) {
                        continue;
                    }
                    out.push(Cand {
                        p: v,
                        kids: [i1, i2],
                        dirs: [d1, d2],
                    });
                    if out.len() > MAX_CANDIDATES {
                        if !sampled {
                            return false;
                        }
                        break;
                    }
                }
            }
        }
        self.generated += out.len() as u64;
        if sampled {
            self.keep_beam(&mut out);
        }
        self.cands[e] = out;
        true
    }

    /// A joint with a single child `c`: its positions form a circle around each
    /// of `c`'s candidate ends; sample directions of `c` evenly and keep a beam.
    fn sampled_joint(&mut self, e: usize, c: usize) -> bool {
        self.sampled[e] = true;
        let lc = self.tree.edges()[c].length;
        let offset = (e as f64 * 0.618_033_988_75).fract() * 360.0 / CIRCLE_SAMPLES as f64;
        let mut out = Vec::new();
        for (p, i) in self.options(c) {
            for k in 0..CIRCLE_SAMPLES {
                let d = offset + 360.0 * k as f64 / CIRCLE_SAMPLES as f64;
                let (sn, cs) = crate::angle::sin_cos_deg(d);
                let v = Point::new(p.x - lc * sn, p.y - lc * cs);
                let r = v.distance(self.start);
                if r > self.reach_max[e] + self.tol
                    || r < self.reach_min[e] - self.tol
                    || !self.inside(v)
                {
                    continue;
                }
                if !self.kids_ok(c, i, d) || !self.edge_free(v, p) {
                    continue;
                }
                out.push(Cand {
                    p: v,
                    kids: [i, NONE],
                    dirs: [d, 0.0],
                });
            }
            self.pairs += CIRCLE_SAMPLES as u64;
            if self.pairs > MAX_PAIRS {
                return false;
            }
        }
        self.generated += out.len() as u64;
        self.keep_beam(&mut out);
        self.cands[e] = out;
        !self.cands[e].is_empty()
    }

    /// Keep `BEAM` candidates spread over the plane: the candidates' bounding box
    /// is cut into about `BEAM` cells and the cells are visited round-robin, so
    /// stretched and folded configurations both survive (a beam that kept only the
    /// most comfortable reach lost the nearly straight chains).
    fn keep_beam(&self, out: &mut Vec<Cand>) {
        if out.len() <= BEAM {
            return;
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for c in out.iter() {
            x0 = x0.min(c.p.x);
            y0 = y0.min(c.p.y);
            x1 = x1.max(c.p.x);
            y1 = y1.max(c.p.y);
        }
        let h = (((x1 - x0).max(1e-9) * (y1 - y0).max(1e-9)) / BEAM as f64)
            .sqrt()
            .max(1e-12);
        let mut cells: std::collections::BTreeMap<(i64, i64), Vec<usize>> =
            std::collections::BTreeMap::new();
        for (i, c) in out.iter().enumerate() {
            let key = (((c.p.x - x0) / h) as i64, ((c.p.y - y0) / h) as i64);
            cells.entry(key).or_default().push(i);
        }
        let mut keep = Vec::with_capacity(BEAM);
        let mut round = 0;
        while keep.len() < BEAM {
            let before = keep.len();
            for members in cells.values() {
                if let Some(&i) = members.get(round) {
                    keep.push(out[i]);
                    if keep.len() == BEAM {
                        break;
                    }
                }
            }
            if keep.len() == before {
                break;
            }
            round += 1;
        }
        *out = keep;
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
        for &(_, p, _) in kids {
            if !self.edge_free(v, p) {
                return None;
            }
        }
        Some(c)
    }

    /// Construct the subtree of root edge `r`; returns end points of its edges.
    fn root(&mut self, r: usize) -> Option<Vec<(usize, Point)>> {
        let range = self.tree.subtree(r);
        for e in range.clone().rev() {
            if e != r && self.tree.leaf_index(e).is_none() && !self.joint(e) {
                return None;
            }
        }
        let lr = self.tree.edges()[r].length;
        let s = self.start;
        let kids: Vec<usize> = self.tree.children(r).into_iter().flatten().collect();
        let found: Option<Cand> = match kids.len() {
            0 => {
                let t = self.targets[self.tree.leaf_index(r).expect("a childless edge is a leaf")];
                if (t.distance(s) - lr).abs() > self.tol {
                    return None;
                }
                self.root_fits(r, t, &[])
            }
            1 => {
                let c = kids[0];
                let lc = self.tree.edges()[c].length;
                let mut hit = None;
                'outer: for (p, i) in self.options(c) {
                    let (pts, m) = circle_intersections(s, lr, p, lc, self.tol);
                    for &v in &pts[..m] {
                        if let Some(cand) = self.root_fits(r, v, &[(c, p, i)]) {
                            hit = Some(cand);
                            break 'outer;
                        }
                    }
                }
                hit
            }
            _ => {
                let (c1, c2) = (kids[0], kids[1]);
                let (l1, l2) = (self.tree.edges()[c1].length, self.tree.edges()[c2].length);
                // Points of the start circle reachable from each child's options, by angle.
                let on_circle = |opts: &[(Point, u32)], l: f64, tol: f64| {
                    let mut out: Vec<(f64, Point, Point, u32)> = Vec::new();
                    for &(p, i) in opts {
                        let (pts, m) = circle_intersections(s, lr, p, l, tol);
                        for &v in &pts[..m] {
                            out.push(((v.x - s.x).atan2(v.y - s.y), v, p, i));
                        }
                    }
                    out
                };
                let a = on_circle(&self.options(c1), l1, self.tol);
                let mut b = on_circle(&self.options(c2), l2, self.tol);
                b.sort_by(|x, y| x.0.total_cmp(&y.0));
                let dtheta = (self.tol / lr).max(1e-12) * 4.0;
                let mut hit = None;
                if self.sampled[c1] || self.sampled[c2] {
                    // Sampled subtrees meet the start circle only approximately: try the
                    // nearest angle matches; the local refinement closes the gap.
                    let mut near: Vec<(f64, usize, usize)> = Vec::new();
                    for (ai, &(ta, ..)) in a.iter().enumerate() {
                        for shift in [0.0, std::f64::consts::TAU, -std::f64::consts::TAU] {
                            let at = b.partition_point(|x| x.0 < ta + shift);
                            for bi in [at.wrapping_sub(1), at] {
                                if let Some(&(tb, ..)) = b.get(bi) {
                                    near.push(((ta + shift - tb).abs(), ai, bi));
                                }
                            }
                        }
                    }
                    near.sort_by(|x, y| x.0.total_cmp(&y.0));
                    for &(_, ai, bi) in near.iter().take(ROOT_TRIES) {
                        let (ta, _, pa, ia) = a[ai];
                        let (tb, _, pb, ib) = b[bi];
                        let mut t = 0.5 * (ta + tb);
                        if (ta - tb).abs() > std::f64::consts::PI {
                            t += std::f64::consts::PI;
                        }
                        let v = Point::new(s.x + lr * t.sin(), s.y + lr * t.cos());
                        self.pairs += 1;
                        if let Some(cand) = self.root_fits(r, v, &[(c1, pa, ia), (c2, pb, ib)]) {
                            if hit.is_none() {
                                hit = Some(cand);
                            } else {
                                let ends = self.walk(r, cand);
                                self.alternatives.push(ends);
                                if self.alternatives.len() + 1 >= ALTERNATIVES {
                                    break;
                                }
                            }
                        }
                    }
                    self.approximate = hit.is_some();
                    return hit.map(|root| self.walk(r, root));
                }
                'pairs: for &(ta, va, pa, ia) in &a {
                    for shift in [0.0, std::f64::consts::TAU, -std::f64::consts::TAU] {
                        let lo = b.partition_point(|x| x.0 < ta + shift - dtheta);
                        for &(tb, _vb, pb, ib) in &b[lo..] {
                            if tb > ta + shift + dtheta {
                                break;
                            }
                            self.pairs += 1;
                            if let Some(cand) = self.root_fits(r, va, &[(c1, pa, ia), (c2, pb, ib)])
                            {
                                hit = Some(cand);
                                break 'pairs;
                            }
                        }
                    }
                }
                hit
            }
        };
        let root = found?;
        Some(self.walk(r, root))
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
/// the subtrees that could not be constructed.
pub fn construct(ev: &Evaluator, fallback: &[f64]) -> Outcome {
    let sc = ev.scenario();
    let tree = &sc.tree;
    let n = tree.len();
    let mut reach_max = vec![0.0; n];
    let mut reach_min = vec![0.0; n];
    let mut longest = vec![0.0f64; n];
    for i in 0..n {
        let l = tree.edges()[i].length;
        let (sum, mx) = match tree.parent(i) {
            Some(p) => (reach_max[p] + l, longest[p].max(l)),
            None => (l, l),
        };
        reach_max[i] = sum;
        longest[i] = mx;
        reach_min[i] = (2.0 * mx - sum).max(0.0);
    }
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
        generated: 0,
        scratch: ev.index().scratch(),
        sampled: vec![false; n],
        approximate: false,
        limit_tol: EXACT_TOL,
        alternatives: Vec::new(),
    };
    let mut angles = fallback.to_vec();
    let mut solved_roots = Vec::new();
    let mut approximate_roots = Vec::new();
    // Per approximately matched root: the angles of its subtree in further matches.
    let mut alt_subtrees: Vec<(usize, Vec<Vec<f64>>)> = Vec::new();
    for &r in tree.roots() {
        let r = r as usize;
        b.approximate = false;
        b.alternatives.clear();
        // Strict joint limits first; a subtree with sampled joints that fails is
        // tried again with the limits checked only to the sampling step (clamped
        // onto the limits; the refinement closes the gap).
        b.limit_tol = EXACT_TOL;
        let mut built = b.root(r);
        let sampled = tree
            .subtree(r)
            .any(|e| e != r && tree.children(e).iter().flatten().count() == 1);
        if built.is_none() && sampled {
            b.limit_tol = 360.0 / CIRCLE_SAMPLES as f64;
            b.approximate = false;
            b.alternatives.clear();
            built = b.root(r);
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
    }
}
