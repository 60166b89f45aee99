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
//! and keeps at most `LIMITS.keep`; the joints just below a root edge are built in
//! rounds of growing subsamples until the two sides meet on the start circle
//! closely enough (a full tree has far more near-exact poses than the one it was
//! made from, so a subsample finds one). Joints with a single child (their
//! positions form a continuum) are sampled; such subtrees are built
//! approximately and left to the local refinement.
//!
//! The stages, each in its own file: [`candidates`] (pairing the children's
//! options into a joint's candidates, sampling single-child joints),
//! [`order`] (the spread order in which a beam or a budget keeps them),
//! [`prune`] (reach, board, joint limits, obstacles: what a candidate must
//! pass), [`roots`] (matching a root's children on the start circle),
//! [`extract`] (from the chosen candidates to joint angles and full poses);
//! [`budget`] holds the work and memory arithmetic. This file drives them.

mod budget;
mod candidates;
mod extract;
mod order;
mod prune;
mod roots;

pub use budget::memory_bound;

use super::limits::LIMITS;
use crate::angle::EXACT_TOL;
use crate::evaluate::Scene;
use crate::geometry::grid::IndexScratch;
use crate::geometry::Point;
use crate::tree::Tree;
use budget::{beam_fits, keep_per_joint};
use extract::{alternatives, subtree_angles};
use roots::Circle;

/// No option: a leaf's target, or a joint's missing second child.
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

struct Builder<'a> {
    scene: Scene<'a>,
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
    /// Whether every child edge of an edge is free (no joint limit to check).
    free_kids: Vec<bool>,
    /// The board's width and height when the walls count, else None.
    board: Option<(f64, f64)>,
    /// Whether an edge's joint candidates still need their child edges checked
    /// for obstacles (a root's child joints, checked only when matched).
    unchecked: Vec<bool>,
    /// Candidates kept for a joint whose subtree holds sampled joints.
    beam: usize,
    /// Whether the last root was matched only approximately.
    approximate: bool,
    /// Tolerance of the joint-limit checks for the current root's subtree.
    limit_tol: f64,
    /// How far apart two circles may miss and still give a candidate (on the
    /// line through their centres): 0, except in the last try of a subtree
    /// with sampled joints (`LIMITS.meet_slack`).
    slack: f64,
    /// Joints widened in the current try (`Builder::widen`).
    widened: usize,
    /// Further approximate matches of the last root (edge end points).
    alternatives: Vec<Vec<(usize, Point)>>,
    cancel: &'a (dyn Fn() -> bool + Sync),
    cancelled: bool,
    /// Start-circle points of the current root's two children.
    circle: [Circle; 2],
}

impl<'a> Builder<'a> {
    /// Count `count` pairs against the budget, asking the cancel callback now
    /// and then; false when the construction must stop.
    pub(super) fn spend(&mut self, count: u64) -> bool {
        let before = self.pairs;
        self.pairs += count;
        if before / LIMITS.cancel_every != self.pairs / LIMITS.cancel_every && (self.cancel)() {
            self.cancelled = true;
        }
        !self.cancelled && self.pairs <= self.budget
    }

    /// The tolerance within which two circles meet: the construction's own,
    /// plus the slack of an approximate try.
    #[inline]
    pub(super) fn meet_tol(&self) -> f64 {
        self.tol + self.slack
    }

    /// Number of options of child edge `c`: 1 for a leaf, else its candidates.
    pub(super) fn option_count(&self, c: usize) -> usize {
        match self.tree.leaf_index(c) {
            Some(_) => 1,
            None => self.cands[c].len(),
        }
    }

    /// Option `i` of child edge `c`: its target (leaf) or its joint's candidate.
    #[inline]
    pub(super) fn option(&self, c: usize, i: usize) -> (Point, u32) {
        match self.tree.leaf_index(c) {
            Some(l) => (self.targets[l], NONE),
            None => (self.cands[c][i].p, i as u32),
        }
    }
}

/// The tries of root `r`'s subtree, in order, as (joint-limit tolerance, beam,
/// slack): the strict limits with each beam; for a subtree with sampled joints
/// the limits checked only to the sampling step with each beam (clamped onto
/// the limits; the refinement closes the gap), and last, with the first beam,
/// circles that miss by up to `LIMITS.meet_slack` of the subtree's mean edge
/// length taken to meet where they come closest (a start for the refinement).
fn tries(tree: &Tree, r: usize, sampled: bool, beams: &[usize]) -> Vec<(f64, usize, f64)> {
    let strict = beams.iter().map(|&b| (EXACT_TOL, b, 0.0));
    if !sampled {
        return strict.collect();
    }
    let loose = 360.0 / LIMITS.circle_samples as f64;
    let edges = tree.subtree(r);
    let mean_edge = edges.clone().map(|e| tree.edges()[e].length).sum::<f64>() / edges.len() as f64;
    strict
        .chain(beams.iter().map(|&b| (loose, b, 0.0)))
        .chain([(loose, beams[0], LIMITS.meet_slack * mean_edge)])
        .collect()
}

/// Construct exact subtrees where possible; `fallback` supplies the angles of
/// the subtrees that could not be constructed. `cancel` is asked now and then
/// (every few thousand pairs and at every joint): when it says yes, the
/// construction stops and returns the subtrees finished so far.
pub fn construct(
    scene: Scene<'_>,
    fallback: &[f64],
    cancel: &(dyn Fn() -> bool + Sync),
) -> Outcome {
    let sc = scene.scenario();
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
    let scale = sc.scale();
    let mut b = Builder {
        scene,
        tree,
        start: sc.start,
        targets: &sc.targets,
        cands: vec![Vec::new(); n],
        reach_max,
        reach_min,
        tol: 1e-7 * scale,
        pairs: 0,
        budget: LIMITS.max_pairs,
        joint_pairs: (LIMITS.low_pairs / inner.max(1))
            .clamp(LIMITS.min_joint_pairs, LIMITS.joint_pairs),
        keep: keep_per_joint(inner),
        out_limit: usize::MAX,
        generated: 0,
        scratch: scene.index().scratch(),
        sampled: vec![false; n],
        unchecked: vec![false; n],
        need_dirs,
        free_kids: (0..n)
            .map(|e| tree.children(e).into_iter().flatten().all(|c| !limited(c)))
            .collect(),
        board: scene.walls().then_some((sc.width, sc.height)),
        beam: LIMITS.beams[LIMITS.beams.len() - 1],
        approximate: false,
        limit_tol: EXACT_TOL,
        slack: 0.0,
        widened: 0,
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
        // Strict joint limits first, with growing beams, then looser tries
        // (`tries`) for a subtree with sampled joints.
        let sampled = tree
            .subtree(r)
            .any(|e| e != r && tree.children(e).iter().flatten().count() == 1);
        let beams: &[usize] = if sampled {
            let edges = tree.subtree(r).len();
            let fit = LIMITS
                .beams
                .iter()
                .take_while(|&&b| beam_fits(edges, b))
                .count();
            &LIMITS.beams[..fit.max(1)]
        } else {
            &LIMITS.beams[LIMITS.beams.len() - 1..]
        };
        let mut built = None;
        for (limit_tol, beam, slack) in tries(tree, r, sampled, beams) {
            b.beam = beam;
            b.limit_tol = limit_tol;
            b.slack = slack;
            b.approximate = false;
            b.alternatives.clear();
            built = b.root(r);
            if built.is_some() || b.cancelled {
                break;
            }
        }
        b.slack = 0.0;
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
    let alternatives = alternatives(&angles, &alt_subtrees, tree);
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
