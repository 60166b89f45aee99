//! The continuity contract's geometry: how far a joint turns from one frame
//! to the next (the **step**), the box a frame's answer must stay in (the
//! speed limit), and the **swept test**: whether the straight joint-space move
//! from one pose to the next stays clear of the obstacles all the way.
//!
//! The swept test is sampled, not exact: the move is cut into sub-steps so
//! that no point of the limb moves further than [`SWEEP_RESOLUTION`] of the
//! board's larger side between two of them (and never fewer than
//! [`MIN_SUBSTEPS`]), and every intermediate pose is evaluated with the
//! obstacles where they are at its time (moving obstacles interpolated
//! linearly between the two frames' positions). Every sub-step evaluation is
//! counted by the frame's problem.

use crate::angle::shortest_difference;
use crate::evaluate::{Evaluation, Evaluator};
use crate::evolve::problem::Problem;
use crate::geometry::{Point, Segment};
use crate::scenario::Scenario;
use crate::tree::{Edge, Tree};
use std::sync::Arc;

/// Fewest pieces a move is cut into (so at least one pose between its ends is
/// checked; the ends are evaluated as answers anyway).
pub const MIN_SUBSTEPS: usize = 2;
/// Most sub-steps a move is checked at (a move that would need more is cut
/// into shorter moves by whoever makes it: transitions move at most
/// [`super::transition::EXTEND_DEGREES`] per piece).
pub const MAX_SUBSTEPS: usize = 4096;
/// Largest distance any point of the limb moves between two sub-steps, as a
/// share of the board's larger side.
pub const SWEEP_RESOLUTION: f64 = 0.01;

/// The change of joint `e` from `from` to `to`, degrees: on the circle (the
/// shortest way) for a free joint.
pub fn joint_change(e: &Edge, from: f64, to: f64) -> f64 {
    if e.is_free() {
        shortest_difference(from, to)
    } else {
        to - from
    }
}

/// The largest joint change from `from` to `to`, degrees: a frame's **step**.
pub fn step(edges: &[Edge], from: &[f64], to: &[f64]) -> f64 {
    edges
        .iter()
        .zip(from.iter().zip(to))
        .map(|(e, (&a, &b))| joint_change(e, a, b).abs())
        .fold(0.0, f64::max)
}

/// The pose a share `t` of the way from `from` to `to` (free joints the
/// shortest way round), in the joints' ranges.
pub fn interpolate(edges: &[Edge], from: &[f64], to: &[f64], t: f64) -> Vec<f64> {
    edges
        .iter()
        .zip(from.iter().zip(to))
        .map(|(e, (&a, &b))| e.clamp_angle(a + t * joint_change(e, a, b)))
        .collect()
}

/// `to` moved towards `from` until no joint turns by more than `most`
/// degrees: each joint's change is cut to `most` (a box, not a scaling, so
/// joints that move little are not slowed by those that move much).
pub fn within(edges: &[Edge], from: &[f64], to: &[f64], most: f64) -> Vec<f64> {
    edges
        .iter()
        .zip(from.iter().zip(to))
        .map(|(e, (&a, &b))| e.clamp_angle(a + joint_change(e, a, b).clamp(-most, most)))
        .collect()
}

/// The box of joint angles within `most` degrees of `pose`, inside the joints'
/// limits: `[low, high]` per joint for a bounded polish. A free joint's box is
/// centred on its angle and may run past 0 or 360; with `most` of 180 or more
/// a free joint is free.
pub fn bounds(edges: &[Edge], pose: &[f64], most: f64) -> Vec<[f64; 2]> {
    edges
        .iter()
        .zip(pose)
        .map(|(e, &a)| {
            if e.is_free() {
                if most >= 180.0 {
                    [a - 180.0, a + 180.0]
                } else {
                    [a - most, a + most]
                }
            } else {
                [(a - most).max(e.min), (a + most).min(e.max)]
            }
        })
        .collect()
}

/// `pose` written in the coordinates of `bounds` (a free joint unwrapped next
/// to its box's centre) and clamped into them: a seed for a bounded polish.
pub fn into_bounds(edges: &[Edge], pose: &[f64], bounds: &[[f64; 2]]) -> Vec<f64> {
    edges
        .iter()
        .zip(pose.iter().zip(bounds))
        .map(|(e, (&a, b))| {
            let centre = 0.5 * (b[0] + b[1]);
            let a = if e.is_free() {
                centre + shortest_difference(centre, a)
            } else {
                a
            };
            a.clamp(b[0], b[1])
        })
        .collect()
}

/// Per edge, how far a point of its subtree can be from the edge's origin:
/// the longest path down from it.
pub fn reach_down(tree: &Tree) -> Vec<f64> {
    let n = tree.len();
    let mut down = vec![0.0; n];
    for i in (0..n).rev() {
        let below = tree
            .children(i)
            .into_iter()
            .flatten()
            .map(|c| down[c])
            .fold(0.0, f64::max);
        down[i] = tree.edges()[i].length + below;
    }
    down
}

/// A bound on how far any point of the limb moves on the straight move from
/// `from` to `to`: along every path from the start, the sum of each joint's
/// turn (radians) times how far its subtree reaches.
pub fn displacement(tree: &Tree, down: &[f64], from: &[f64], to: &[f64]) -> f64 {
    let edges = tree.edges();
    let mut along = vec![0.0; tree.len()];
    let mut most: f64 = 0.0;
    for i in 0..tree.len() {
        let turn = joint_change(&edges[i], from[i], to[i]).abs().to_radians() * down[i];
        along[i] = tree.parent(i).map_or(0.0, |p| along[p]) + turn;
        most = most.max(along[i]);
    }
    most
}

/// The obstacles a share `t` of the way from `before` to `after`.
fn obstacles_between(before: &[Segment], after: &[Segment], t: f64) -> Vec<Segment> {
    let lerp = |a: Point, b: Point| Point::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y));
    before
        .iter()
        .zip(after)
        .map(|(s, u)| Segment::new(lerp(s.a, u.a), lerp(s.b, u.b)))
        .collect()
}

/// The swept test of one frame: the previous frame's obstacles and start
/// point (if they moved) and the frame's problem.
pub struct Sweep<'a> {
    problem: &'a Problem,
    down: Vec<f64>,
    resolution: f64,
    /// The previous frame's scenario, when its obstacles or start differ.
    before: Option<Arc<Scenario>>,
    limit: u64,
}

impl<'a> Sweep<'a> {
    /// The swept test on `problem` (this frame) from a frame whose scenario was
    /// `before` (None: the first frame, or nothing but the targets moved).
    pub fn new(problem: &'a Problem, before: Option<Arc<Scenario>>, limit: u64) -> Sweep<'a> {
        let sc = problem.scenario();
        let before = before.filter(|b| b.obstacles != sc.obstacles || b.start != sc.start);
        Sweep {
            problem,
            down: reach_down(&sc.tree),
            resolution: SWEEP_RESOLUTION * sc.width.max(sc.height).max(1e-9),
            before,
            limit,
        }
    }

    /// Sub-steps the move from `from` to `to` is checked at.
    pub fn substeps(&self, from: &[f64], to: &[f64]) -> usize {
        let d = displacement(self.problem.tree(), &self.down, from, to);
        let moved = self.before.is_some();
        if d <= 0.0 && !moved {
            return 0;
        }
        ((d / self.resolution).ceil() as usize).clamp(MIN_SUBSTEPS, MAX_SUBSTEPS)
    }

    /// Whether every intermediate pose of the straight move from `from`
    /// (feasible at the previous frame) to `to` (evaluated at this one) is
    /// free of violations; with `geometry_moves` false the move is taken to be
    /// within this frame (the obstacles stay where they are now).
    pub fn clear(&self, from: &[f64], to: &[f64], geometry_moves: bool) -> bool {
        self.first_blocked(from, to, geometry_moves).is_none()
    }

    /// The first intermediate share of the move (of `substeps`) with a
    /// violation, or None if the whole move is clear.
    pub fn first_blocked(&self, from: &[f64], to: &[f64], geometry_moves: bool) -> Option<f64> {
        let n = self.substeps(from, to);
        if n == 0 {
            return None;
        }
        if self.problem.evaluations().saturating_add(n as u64 - 1) > self.limit {
            // Not enough budget left to check the move: it does not pass.
            return Some(0.0);
        }
        let edges = self.problem.tree().edges();
        let mut buf = self.problem.buffer();
        for k in 1..n {
            let t = k as f64 / n as f64;
            let pose = interpolate(edges, from, to, t);
            let violations = match (&self.before, geometry_moves) {
                (Some(before), true) => self.evaluate_between(before, t, &pose, &mut buf),
                _ => {
                    self.problem.evaluate(&pose, &mut buf);
                    buf.violations
                }
            };
            if violations > 0 {
                return Some(t);
            }
        }
        None
    }

    fn evaluate_between(
        &self,
        before: &Scenario,
        t: f64,
        pose: &[f64],
        buf: &mut Evaluation,
    ) -> u32 {
        let now = self.problem.evaluator();
        let sc = now.scenario();
        let mut mid = (**sc).clone();
        mid.obstacles = obstacles_between(&before.obstacles, &sc.obstacles, t);
        mid.start = Point::new(
            before.start.x + t * (sc.start.x - before.start.x),
            before.start.y + t * (sc.start.y - before.start.y),
        );
        let ev = Evaluator::new(Arc::new(mid), now.objective(), now.walls());
        self.problem.record(1);
        ev.evaluate(pose, buf);
        buf.violations
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge(path: &str, min: f64, max: f64) -> Edge {
        Edge {
            path: path.into(),
            length: 1.0,
            min,
            max,
        }
    }

    #[test]
    fn steps_are_taken_the_short_way_round_on_free_joints() {
        let e = [edge("L", 0.0, 360.0), edge("R", -90.0, 90.0)];
        assert_eq!(step(&e, &[359.0, 10.0], &[1.0, 12.0]), 2.0);
        assert_eq!(step(&e, &[10.0, -80.0], &[11.0, 80.0]), 160.0);
        let mid = interpolate(&e, &[350.0, 0.0], &[10.0, 10.0], 0.5);
        assert!((mid[0] - 0.0).abs() < 1e-12 || (mid[0] - 360.0).abs() < 1e-12);
        assert_eq!(mid[1], 5.0);
    }

    #[test]
    fn within_cuts_each_joint_to_the_limit() {
        let e = [edge("L", 0.0, 360.0), edge("R", -90.0, 90.0)];
        let p = within(&e, &[350.0, 0.0], &[30.0, 3.0], 5.0);
        assert!((p[0] - 355.0).abs() < 1e-12);
        assert_eq!(p[1], 3.0);
    }

    #[test]
    fn bounds_respect_limits_and_unwrap_free_joints() {
        let e = [edge("L", 0.0, 360.0), edge("R", -90.0, 90.0)];
        let b = bounds(&e, &[355.0, 85.0], 10.0);
        assert_eq!(b, vec![[345.0, 365.0], [75.0, 90.0]]);
        let seed = into_bounds(&e, &[2.0, 0.0], &b);
        assert_eq!(seed, vec![362.0, 75.0]);
    }
}
