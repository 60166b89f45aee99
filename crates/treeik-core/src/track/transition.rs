//! Planned transitions: when the limb's configuration can no longer reach
//! the targets and the construction finds an exact pose in another one that a
//! straight move cannot reach (it would sweep through an obstacle, or turn a
//! joint further than a frame allows), the tracker plans a path of poses from
//! where the limb is to that pose, around the obstacles, and then moves along
//! it at the frame's speed limit.
//!
//! The path is found by RRT-Connect in joint space (two trees of poses, one
//! grown from each end, each new pose feasible and joined to its tree by a
//! straight move of at most [`EXTEND_DEGREES`]). Edges are checked lazily:
//! the swept test runs only on the moves of a path once the trees meet; a
//! move that fails it cuts its pose (and every pose grown from it) out of its
//! tree, and the trees grow on. So the swept test is paid only on the moves a
//! path might use, and every move of a path returned has passed it. Only the
//! joints that differ between the two ends are sampled; the others follow the
//! straight line. Planning spends what
//! a frame's budget leaves and goes on in the next frames; while it runs the
//! limb keeps following the targets in its own configuration.

use super::continuity::{interpolate, joint_change, step, Sweep};
use crate::evolve::problem::Problem;
use crate::rng::Rng;
use crate::tree::Edge;
use serde::{Deserialize, Serialize};

/// Largest joint turn of one move between two poses of a plan, degrees.
pub const EXTEND_DEGREES: f64 = 10.0;
/// Most poses both trees hold together before a plan is given up.
pub const MAX_NODES: usize = 2_000;
/// Frames to wait after a plan is given up before the construction is asked again.
pub const RETRY_FRAMES: u64 = 15;
/// How far beyond the two ends a sampled joint may go, degrees.
pub const SAMPLE_MARGIN: f64 = 90.0;
/// A joint that differs by less than this between the two ends is not sampled.
pub const MOVING_JOINT: f64 = 0.5;

/// A transition being carried out: the poses still to reach, in order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transition {
    /// Waypoints still to reach; the last one is the exact pose planned for.
    pub waypoints: Vec<Vec<f64>>,
}

/// A plan under way: two trees of poses.
#[derive(Debug, Clone)]
pub struct Planning {
    nodes: [Vec<Vec<f64>>; 2],
    parents: [Vec<usize>; 2],
    /// Whether the move from a pose's parent to it passed the swept test.
    checked: [Vec<bool>; 2],
    /// Poses cut out of their tree (a move on their way failed the test).
    dead: [Vec<bool>; 2],
    /// The joints sampled.
    joints: Vec<usize>,
    /// Per joint, the range sampled `[low, high]`.
    range: Vec<[f64; 2]>,
    /// The limb's answers since the plan's start (the limb keeps moving).
    pub history: Vec<Vec<f64>>,
}

impl Planning {
    /// A plan from `from` (a pose of the limb) to `goal`.
    pub fn new(edges: &[Edge], from: Vec<f64>, goal: Vec<f64>) -> Planning {
        let mut joints = Vec::new();
        let mut range = Vec::with_capacity(edges.len());
        for (j, e) in edges.iter().enumerate() {
            let d = joint_change(e, from[j], goal[j]);
            let (lo, hi) = (from[j].min(from[j] + d), from[j].max(from[j] + d));
            let r = if e.is_free() {
                [lo - SAMPLE_MARGIN, hi + SAMPLE_MARGIN]
            } else {
                [
                    (lo - SAMPLE_MARGIN).max(e.min),
                    (hi + SAMPLE_MARGIN).min(e.max),
                ]
            };
            range.push(r);
            if d.abs() >= MOVING_JOINT {
                joints.push(j);
            }
        }
        Planning {
            nodes: [vec![from], vec![goal]],
            parents: [vec![usize::MAX], vec![usize::MAX]],
            checked: [vec![true], vec![true]],
            dead: [vec![false], vec![false]],
            joints,
            range,
            history: Vec::new(),
        }
    }

    /// Poses in both trees.
    pub fn size(&self) -> usize {
        self.nodes[0].len() + self.nodes[1].len()
    }

    fn sample(&self, edges: &[Edge], rng: &mut Rng) -> Vec<f64> {
        let (a, b) = (&self.nodes[0][0], &self.nodes[1][0]);
        let u = rng.unit();
        let mut q = interpolate(edges, a, b, u);
        for &j in &self.joints {
            q[j] = edges[j].clamp_angle(rng.uniform(self.range[j][0], self.range[j][1]));
        }
        q
    }

    fn nearest(&self, edges: &[Edge], side: usize, q: &[f64]) -> usize {
        let mut best = (f64::INFINITY, 0);
        for (i, n) in self.nodes[side].iter().enumerate() {
            if self.dead[side][i] {
                continue;
            }
            let d = step(edges, n, q);
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    }

    /// Grow tree `side` from its pose nearest `q` towards `q` by one move to a
    /// feasible pose (the move itself is checked later, if a path uses it);
    /// the new pose's index, `Ok(None)` if that pose meets an obstacle,
    /// `Err(())` if the budget does not allow its evaluation.
    fn extend(
        &mut self,
        problem: &Problem,
        most: u64,
        side: usize,
        q: &[f64],
    ) -> Result<Option<usize>, ()> {
        let edges = problem.tree().edges();
        let near = self.nearest(edges, side, q);
        let from = &self.nodes[side][near];
        let d = step(edges, from, q);
        let to = if d <= EXTEND_DEGREES {
            q.to_vec()
        } else {
            interpolate(edges, from, q, EXTEND_DEGREES / d)
        };
        if problem.evaluations() >= most {
            return Err(());
        }
        let mut buf = problem.buffer();
        problem.evaluate(&to, &mut buf);
        if buf.violations > 0 {
            return Ok(None);
        }
        self.nodes[side].push(to);
        self.parents[side].push(near);
        self.checked[side].push(false);
        self.dead[side].push(false);
        Ok(Some(self.nodes[side].len() - 1))
    }

    /// Check the unchecked moves from tree `side`'s root to pose `i`:
    /// `Ok(true)` if all pass, `Ok(false)` if one failed (its pose and every
    /// pose grown from it are cut out), `Err(())` if the budget ran out.
    fn verify(
        &mut self,
        sweep: &Sweep<'_>,
        problem: &Problem,
        most: u64,
        side: usize,
        mut i: usize,
    ) -> Result<bool, ()> {
        while i != 0 {
            let parent = self.parents[side][i];
            if !self.checked[side][i] {
                if problem.evaluations() >= most || sweep.cancelled() {
                    return Err(());
                }
                let (a, b) = (&self.nodes[side][parent], &self.nodes[side][i]);
                match sweep.first_blocked(a, b, false) {
                    None => self.checked[side][i] = true,
                    Some(_) if problem.evaluations() >= most || sweep.cancelled() => return Err(()),
                    Some(_) => {
                        self.cut(side, i);
                        return Ok(false);
                    }
                }
            }
            i = parent;
        }
        Ok(true)
    }

    /// Cut pose `i` and every pose grown from it out of tree `side`.
    fn cut(&mut self, side: usize, i: usize) {
        self.dead[side][i] = true;
        // Parents come before their children.
        for k in i + 1..self.nodes[side].len() {
            let p = self.parents[side][k];
            if self.dead[side][p] {
                self.dead[side][k] = true;
            }
        }
    }

    fn branch(&self, side: usize, mut i: usize) -> Vec<Vec<f64>> {
        let mut out = Vec::new();
        while i != usize::MAX {
            out.push(self.nodes[side][i].clone());
            i = self.parents[side][i];
        }
        out
    }

    /// Plan while the problem's evaluations stay within `most`: the path from
    /// the plan's start to its goal (both included) once the trees meet.
    pub fn run(
        &mut self,
        sweep: &Sweep<'_>,
        problem: &Problem,
        most: u64,
        rng: &mut Rng,
        cancel: &dyn Fn() -> bool,
    ) -> Option<Vec<Vec<f64>>> {
        let edges = problem.tree().edges();
        let mut side = 0;
        while self.size() < MAX_NODES && problem.evaluations() < most && !cancel() {
            let q = if rng.chance(0.1) {
                self.nodes[1 - side][0].clone()
            } else {
                self.sample(edges, rng)
            };
            let Ok(grown) = self.extend(problem, most, side, &q) else {
                break;
            };
            if let Some(new) = grown {
                let target = self.nodes[side][new].clone();
                // Connect: grow the other tree towards the new pose while it can.
                loop {
                    match self.extend(problem, most, 1 - side, &target) {
                        Ok(Some(k)) if step(edges, &self.nodes[1 - side][k], &target) <= 1e-12 => {
                            let (n0, n1) = if side == 0 { (new, k) } else { (k, new) };
                            // The trees meet: check the path's moves.
                            match (
                                self.verify(sweep, problem, most, 0, n0),
                                self.verify(sweep, problem, most, 1, n1),
                            ) {
                                (Ok(true), Ok(true)) => {
                                    let mut a = self.branch(0, n0);
                                    a.reverse();
                                    a.extend(self.branch(1, n1).into_iter().skip(1));
                                    return Some(a);
                                }
                                (Err(()), _) | (_, Err(())) => return None,
                                _ => break,
                            }
                        }
                        Ok(Some(_)) if !cancel() => continue,
                        Ok(Some(_)) => break,
                        Ok(None) | Err(()) => break,
                    }
                }
            }
            side = 1 - side;
        }
        None
    }

    /// Whether the plan has grown as far as it may.
    pub fn exhausted(&self) -> bool {
        self.size() >= MAX_NODES
    }
}
