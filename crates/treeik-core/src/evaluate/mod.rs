//! Evaluating poses: leaf distances, the objective, obstacle violations, and
//! every node's subtree score and violation count, in one pass and without
//! allocating per evaluation (the buffers live in an [`Evaluation`]).

use crate::error::{Error, Result};
use crate::geometry::grid::IndexScratch;
use crate::geometry::{ObstacleIndex, Point, Segment, DEFAULT_EPSILON};
use crate::kinematics::{edge_origin, forward_into};
use crate::scenario::Scenario;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

mod batch;
mod scene;
pub use batch::{Block, LANES};
pub use scene::Scene;

/// Largest magnitude (degrees) of an angle in a pose, unless the joint's own
/// limits reach farther ([`angle_bound`]; limits lie within ±1e9): every reader
/// of a pose (solution, frames, checkpoint, the Python API) refuses one beyond,
/// so directions, ends and scores stay finite.
pub const MAX_ANGLE: f64 = 1e6;

/// The largest magnitude an angle of `edge` may have in a pose: [`MAX_ANGLE`],
/// or the magnitude of the joint's limits if larger.
pub fn angle_bound(edge: &crate::tree::Edge) -> f64 {
    MAX_ANGLE.max(edge.min.abs()).max(edge.max.abs())
}

/// The score (and leaf distance) an evaluation whose score is not finite gets
/// instead: above any finite pose's (at most about 1e33 with coordinates and
/// lengths within ±1e9 and 65,536 leaves), and small enough that sums, means
/// and variances of a population's scores stay finite.
pub const NON_FINITE_SCORE: f64 = 1e150;

/// The one verdict on an evaluation's figures: a score that is not finite (NaN
/// or an infinity, from ends that overflowed) makes the pose infeasible by
/// definition, with at least one violation and [`NON_FINITE_SCORE`]. Finite
/// scores are left exactly as they are.
#[inline]
pub fn verdict(score: &mut f64, violations: &mut u32) {
    if !score.is_finite() {
        *score = NON_FINITE_SCORE;
        *violations = (*violations).max(1);
    }
}

/// How a leaf's distance to its target enters the score.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Objective {
    /// Sum of distances.
    #[default]
    Linear,
    /// Sum of squared distances.
    Squared,
}

impl Objective {
    /// Every objective's name, as the CLI, config JSON and GUI spell it.
    pub const NAMES: [&'static str; 2] = ["linear", "squared"];

    /// The name of this objective.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Linear => "linear",
            Objective::Squared => "squared",
        }
    }

    /// The objective called `name`, or an error listing the valid names.
    pub fn from_name(name: &str) -> Result<Objective> {
        match name {
            "linear" => Ok(Objective::Linear),
            "squared" => Ok(Objective::Squared),
            _ => Err(Error::Config {
                field: "objective".into(),
                message: format!(
                    "unknown objective \"{name}\"; choose one of: {}",
                    Objective::NAMES.join(", ")
                ),
            }),
        }
    }

    /// A leaf's contribution for distance `d`.
    #[inline]
    pub fn leaf_score(self, d: f64) -> f64 {
        match self {
            Objective::Linear => d,
            Objective::Squared => d * d,
        }
    }
}

/// Evaluates poses of one scenario. Immutable and shareable between threads;
/// each thread brings its own [`Evaluation`] buffer.
#[derive(Debug, Clone)]
pub struct Evaluator {
    scenario: Arc<Scenario>,
    objective: Objective,
    walls: bool,
    index: ObstacleIndex,
}

/// The result of evaluating one pose, and the buffers reused for the next.
#[derive(Debug, Clone, Default)]
pub struct Evaluation {
    /// Absolute direction of every edge, degrees (not wrapped).
    pub dirs: Vec<f64>,
    /// End point of every edge.
    pub ends: Vec<Point>,
    /// Obstacle segments (walls included when on) each edge meets.
    pub edge_violations: Vec<u32>,
    /// Distance of each leaf to its target, left to right.
    pub leaf_distances: Vec<f64>,
    /// Score of the subtree rooted at each edge (the sum over its leaves).
    pub subtree_score: Vec<f64>,
    /// Violations of the subtree rooted at each edge.
    pub subtree_violations: Vec<u32>,
    /// Score of the whole pose.
    pub score: f64,
    /// Violations of the whole pose.
    pub violations: u32,
    scratch: IndexScratch,
}

impl Evaluation {
    /// Largest leaf distance.
    pub fn max_distance(&self) -> f64 {
        self.leaf_distances.iter().copied().fold(0.0, f64::max)
    }

    /// No violations.
    pub fn feasible(&self) -> bool {
        self.violations == 0
    }
}

impl Evaluator {
    /// An evaluator for `scenario` with the given objective; `walls` adds the four
    /// borders of the board as obstacles (the original program's behaviour).
    pub fn new(scenario: Arc<Scenario>, objective: Objective, walls: bool) -> Evaluator {
        Self::with_epsilon(scenario, objective, walls, DEFAULT_EPSILON)
    }

    /// As [`Evaluator::new`], with an explicit tolerance for when an edge touching an obstacle counts as a violation.
    pub fn with_epsilon(
        scenario: Arc<Scenario>,
        objective: Objective,
        walls: bool,
        epsilon: f64,
    ) -> Evaluator {
        let mut segments: Vec<Segment> = scenario.obstacles.clone();
        if walls {
            segments.extend_from_slice(&scenario.walls());
        }
        let index = ObstacleIndex::new(segments, epsilon);
        Evaluator {
            scenario,
            objective,
            walls,
            index,
        }
    }

    /// The same evaluator (objective, walls, obstacle index) for another
    /// scenario with the same board and obstacles (a relaxed problem).
    pub fn with_scenario(&self, scenario: Scenario) -> Evaluator {
        debug_assert_eq!(scenario.obstacles, self.scenario.obstacles);
        Evaluator {
            scenario: Arc::new(scenario),
            objective: self.objective,
            walls: self.walls,
            index: self.index.clone(),
        }
    }

    /// The scenario, objective, walls and obstacle index as a read-only view
    /// (for code that tests single segments and must not evaluate poses).
    pub fn scene(&self) -> Scene<'_> {
        Scene {
            scenario: &self.scenario,
            objective: self.objective,
            walls: self.walls,
            index: &self.index,
        }
    }

    /// The scenario evaluated.
    pub fn scenario(&self) -> &Arc<Scenario> {
        &self.scenario
    }

    /// The objective.
    pub fn objective(&self) -> Objective {
        self.objective
    }

    /// Whether the walls count as obstacles.
    pub fn walls(&self) -> bool {
        self.walls
    }

    /// All obstacle segments that count, walls included when on.
    pub fn obstacle_segments(&self) -> &[Segment] {
        self.index.segments()
    }

    /// The obstacle index (for callers that test single segments).
    pub fn index(&self) -> &ObstacleIndex {
        &self.index
    }

    /// A buffer sized for this scenario.
    pub fn buffer(&self) -> Evaluation {
        let n = self.scenario.tree.len();
        let k = self.scenario.tree.leaves().len();
        Evaluation {
            dirs: vec![0.0; n],
            ends: vec![Point::default(); n],
            edge_violations: vec![0; n],
            leaf_distances: vec![0.0; k],
            subtree_score: vec![0.0; n],
            subtree_violations: vec![0; n],
            score: 0.0,
            violations: 0,
            scratch: self.index.scratch(),
        }
    }

    /// Check that `angles` is a pose of this scenario: one finite angle per edge,
    /// each within its joint's limits and within ±[`angle_bound`].
    pub fn check_pose(&self, angles: &[f64]) -> Result<()> {
        let edges = self.scenario.tree.edges();
        if angles.len() != edges.len() {
            return Err(Error::AngleCount {
                expected: edges.len(),
                found: angles.len(),
            });
        }
        for (a, e) in angles.iter().zip(edges) {
            if !a.is_finite() {
                return Err(Error::NonFiniteAngle {
                    path: e.path.clone(),
                });
            }
            if !e.admits(*a) {
                return Err(Error::AngleOutsideLimits {
                    path: e.path.clone(),
                    angle: *a,
                    min: e.min,
                    max: e.max,
                });
            }
            if a.abs() > angle_bound(e) {
                return Err(Error::AngleOutOfRange {
                    path: e.path.clone(),
                    angle: *a,
                    bound: angle_bound(e),
                });
            }
        }
        Ok(())
    }

    /// Evaluate one pose into `out` (resized if needed). `angles` must have one
    /// entry per edge (see [`Evaluator::check_pose`]).
    pub fn evaluate(&self, angles: &[f64], out: &mut Evaluation) {
        let tree = &self.scenario.tree;
        let n = tree.len();
        if out.dirs.len() != n || out.leaf_distances.len() != tree.leaves().len() {
            *out = self.buffer();
        }
        forward_into(
            tree,
            self.scenario.start,
            angles,
            &mut out.dirs,
            &mut out.ends,
        );
        self.score_into(out);
    }

    /// Everything after the forward kinematics: distances, violations, sums.
    fn score_into(&self, out: &mut Evaluation) {
        let tree = &self.scenario.tree;
        let n = tree.len();
        let start = self.scenario.start;
        let mut total_v = 0;
        for i in 0..n {
            let seg = Segment::new(edge_origin(tree, start, &out.ends, i), out.ends[i]);
            let v = self.index.count_meeting(&seg, &mut out.scratch);
            out.edge_violations[i] = v;
            out.subtree_violations[i] = v;
            out.subtree_score[i] = 0.0;
            total_v += v;
        }
        let mut total = 0.0;
        for (li, &leaf) in tree.leaves().iter().enumerate() {
            let d = out.ends[leaf as usize].distance(self.scenario.targets[li]);
            out.leaf_distances[li] = d;
            let s = self.objective.leaf_score(d);
            out.subtree_score[leaf as usize] = s;
            total += s;
        }
        let parents = tree.parents_raw();
        for i in (0..n).rev() {
            let p = parents[i];
            if p != crate::tree::NONE {
                out.subtree_score[p as usize] += out.subtree_score[i];
                out.subtree_violations[p as usize] += out.subtree_violations[i];
            }
        }
        out.score = total;
        out.violations = total_v;
        if !total.is_finite() {
            self.non_finite(out);
        }
    }

    /// An evaluation whose score is not finite: infeasible ([`verdict`]), and
    /// no NaN or infinity left in its distances or subtree scores.
    #[cold]
    fn non_finite(&self, out: &mut Evaluation) {
        verdict(&mut out.score, &mut out.violations);
        for v in out.leaf_distances.iter_mut().chain(&mut out.subtree_score) {
            if !v.is_finite() {
                *v = NON_FINITE_SCORE;
            }
        }
        if let Some(&root) = self.scenario.tree.roots().first() {
            let v = &mut out.subtree_violations[root as usize];
            *v = (*v).max(1);
        }
    }

    /// Evaluate one pose into a fresh buffer, checking it first.
    pub fn try_evaluate(&self, angles: &[f64]) -> Result<Evaluation> {
        self.check_pose(angles)?;
        let mut out = self.buffer();
        self.evaluate(angles, &mut out);
        Ok(out)
    }

    /// Evaluate a population stored row-major (`rows x edges`) into `scores` and
    /// `violations`, in parallel, in blocks of poses side by side (equal to
    /// [`Evaluator::evaluate`] pose by pose, to the last bit). Each pose is
    /// evaluated independently, so the result does not depend on the number of threads.
    /// On an error (a pose with a non-finite angle, which the error names) the
    /// contents of `scores` and `violations` are unspecified.
    pub fn evaluate_many(
        &self,
        angles: &[f64],
        scores: &mut [f64],
        violations: &mut [u32],
    ) -> Result<()> {
        let n = self.scenario.tree.len();
        if n == 0
            || !angles.len().is_multiple_of(n)
            || angles.len() / n != scores.len()
            || scores.len() != violations.len()
        {
            return Err(Error::AngleCount {
                expected: n * scores.len(),
                found: angles.len(),
            });
        }
        let edges = self.scenario.tree.edges();
        let bound: Vec<f64> = edges.iter().map(angle_bound).collect();
        // Within range: finite and no larger than its joint's bound (NaN fails the
        // comparison too). Written as a fold so that it vectorises.
        let in_range = |a: &[f64]| {
            a.chunks_exact(n).fold(true, |ok, pose| {
                pose.iter()
                    .zip(&bound)
                    .fold(ok, |ok, (x, b)| ok & (x.abs() <= *b))
            })
        };
        // Blocks of poses evaluated side by side (batch.rs); each pose's result is
        // independent of the block it falls in, so of the number of threads too.
        // Each block's angles are checked just before it is evaluated (while they
        // are in the cache); an angle out of range is then located in order.
        let lanes = self.block_lanes();
        let all_in_range = angles
            .par_chunks(n * lanes)
            .zip(scores.par_chunks_mut(lanes))
            .zip(violations.par_chunks_mut(lanes))
            .map_init(
                || self.block(),
                |block, ((a, s), v)| {
                    let ok = in_range(a);
                    if ok {
                        self.evaluate_block(a, s, v, block);
                        for (s, v) in s.iter_mut().zip(v.iter_mut()) {
                            verdict(s, v);
                        }
                    }
                    ok
                },
            )
            .reduce(|| true, |a, b| a & b);
        if !all_in_range {
            let outside = angles.chunks_exact(n).enumerate().find_map(|(k, pose)| {
                pose.iter()
                    .zip(&bound)
                    .position(|(a, b)| a.is_nan() || a.abs() > *b)
                    .map(|i| (k * n + i, i))
            });
            let (at, i) = outside.unwrap_or((0, 0));
            let (path, angle) = (edges[i].path.clone(), angles[at]);
            return Err(if angle.is_finite() {
                Error::AngleOutOfRange {
                    path,
                    angle,
                    bound: bound[i],
                }
            } else {
                Error::NonFiniteAngle { path }
            });
        }
        Ok(())
    }

    /// The segment of edge `i` in an evaluated pose.
    pub fn edge_segment(&self, eval: &Evaluation, i: usize) -> Segment {
        Segment::new(
            edge_origin(&self.scenario.tree, self.scenario.start, &eval.ends, i),
            eval.ends[i],
        )
    }
}
