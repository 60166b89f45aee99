//! The continuity contract's geometry: how far a joint turns from one frame
//! to the next (the **step**), the box a frame's answer must stay in (the
//! speed limit), and the **swept test**: whether the straight joint-space move
//! from one pose to the next stays clear of the obstacles all the way.
//!
//! The swept test advances along the move by **conservative advancement**,
//! exact where the limb keeps clear of the obstacles and sampled at 64
//! sub-steps a frame where it passes close to one. At a pose on the way, every edge's
//! clearance (its distance to the nearest obstacle, the board's walls
//! included when they count) is compared with a bound on how far that edge
//! can move over the rest of the move (for the edge and each of its
//! ancestors, the joint's turn times the tree path's length from the joint to
//! the edge's end, plus how far the obstacles and the start point move). The move is clear up to the share at which some edge
//! could first touch an obstacle; the test evaluates the pose there and goes
//! on, until the whole move is covered (clear) or a pose on the way meets an
//! obstacle (blocked). Where the advance would be shorter than
//! [`MIN_ADVANCE`] (a limb resting on an obstacle, or passing very close), it
//! steps by that share instead: there the test is a sampled one, at 64
//! sub-steps of the move (eight times as fine as eight), and a crossing
//! shorter than that share of a move that grazes an obstacle can be missed. Elsewhere a move that passes
//! has no intermediate pose that meets an obstacle, however thin the obstacle
//! or short the crossing. Every
//! pose evaluated is counted by the frame's problem; a move far from the
//! obstacles costs one evaluation (its start).

use crate::angle::shortest_difference;
use crate::evaluate::Evaluation;
use crate::evolve::problem::{Cancel, Problem};
use crate::geometry::{segment_distance, Point, Segment};
use crate::scenario::Scenario;
use crate::tree::{Edge, Tree};
use std::borrow::Cow;
use std::sync::Arc;

/// Evaluations a swept test is expected to need when the limb stays clear of
/// the obstacles (its start pose and one pose on the way): what a frame keeps
/// back for it.
pub const MIN_SUBSTEPS: usize = 2;
/// Most poses one swept test evaluates; a move that needs more (it grazes an
/// obstacle all the way) does not pass.
pub const MAX_SUBSTEPS: usize = 4096;
/// The smallest share of a move the advancement takes: where clearances
/// would allow less, the move is sampled at this spacing instead.
pub const MIN_ADVANCE: f64 = 1.0 / 64.0;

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

/// A bound on how far any point of the limb moves on the straight move from
/// `from` to `to` (the largest of [`edge_displacements`]).
pub fn displacement(tree: &Tree, from: &[f64], to: &[f64]) -> f64 {
    edge_displacements(tree, from, to)
        .into_iter()
        .fold(0.0, f64::max)
}

/// Per edge, a bound on how far any point of it moves on the straight move
/// from `from` to `to`. Turning joint `j` by `θ` radians moves a point by at
/// most `θ` times its distance from the joint, which is at most the length of
/// the tree path between them; so a point of edge `i` moves by at most the
/// sum, over `i` and its ancestors `j`, of `θ_j` times the path length from
/// `j` to the end of `i`. A share `t` of the move moves it by at most `t`
/// times as much.
pub fn edge_displacements(tree: &Tree, from: &[f64], to: &[f64]) -> Vec<f64> {
    let edges = tree.edges();
    let n = tree.len();
    let mut along = vec![0.0; n];
    let mut turns = vec![0.0; n];
    for i in 0..n {
        let turn = joint_change(&edges[i], from[i], to[i]).abs().to_radians();
        let (a, t) = tree.parent(i).map_or((0.0, 0.0), |p| (along[p], turns[p]));
        turns[i] = t + turn;
        along[i] = a + turns[i] * edges[i].length;
    }
    along
}

/// Each joint's turn on the straight move from `from` to `to`, radians.
fn edges_turns(tree: &Tree, from: &[f64], to: &[f64]) -> Vec<f64> {
    tree.edges()
        .iter()
        .zip(from.iter().zip(to))
        .map(|(e, (&a, &b))| joint_change(e, a, b).abs().to_radians())
        .collect()
}

/// The smallest distance between the axis-aligned boxes of `s` and `t`: a
/// lower bound on their distance.
fn box_gap(s: &Segment, t: &Segment) -> f64 {
    let gap = |a0: f64, a1: f64, b0: f64, b1: f64| {
        let (lo_a, hi_a) = (a0.min(a1), a0.max(a1));
        let (lo_b, hi_b) = (b0.min(b1), b0.max(b1));
        (lo_b - hi_a).max(lo_a - hi_b).max(0.0)
    };
    norm(
        gap(s.a.x, s.b.x, t.a.x, t.b.x),
        gap(s.a.y, s.b.y, t.a.y, t.b.y),
    )
}

/// The length of `(x, y)`, by a square root: the swept test's bounds need no
/// more than that (libm's `hypot`, exact to the last bit, is several times
/// slower, and the test computes one per edge and ancestor at every pose).
#[inline]
fn norm(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// The distance from `a` to `b` (see [`norm`]).
#[inline]
fn dist(a: Point, b: Point) -> f64 {
    norm(a.x - b.x, a.y - b.y)
}

/// How far the points of `before` (obstacles) move to `after`, at most.
fn obstacle_travel(before: &[Segment], after: &[Segment]) -> f64 {
    before
        .iter()
        .zip(after)
        .map(|(s, u)| {
            let da = dist(u.a, s.a);
            let db = dist(u.b, s.b);
            da.max(db)
        })
        .fold(0.0, f64::max)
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
    /// The previous frame's scenario, when its obstacles or start differ.
    before: Option<Arc<Scenario>>,
    limit: u64,
    /// Looked at before every pose the test evaluates (a fired token ends it, blocked).
    cancel: Option<&'a Cancel>,
}

impl<'a> Sweep<'a> {
    /// The swept test on `problem` (this frame) from a frame whose scenario was
    /// `before` (None: the first frame, or nothing but the targets moved).
    pub fn new(problem: &'a Problem, before: Option<Arc<Scenario>>, limit: u64) -> Sweep<'a> {
        let sc = problem.scenario();
        let before = before.filter(|b| b.obstacles != sc.obstacles || b.start != sc.start);
        Sweep {
            problem,
            before,
            limit,
            cancel: None,
        }
    }

    /// The same test, looking at `cancel` before every pose it evaluates: a
    /// fired token ends a test at once, as not covered (blocked at 0).
    pub fn with_cancel(mut self, cancel: &'a Cancel) -> Sweep<'a> {
        self.cancel = Some(cancel);
        self
    }

    /// Whether the cancel token the test looks at has fired.
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.is_cancelled())
    }

    /// Evaluations to keep back for the swept test of a move like the one
    /// from `from` to `to` when the limb stays clear of the obstacles: 0 for no
    /// move at all, else [`MIN_SUBSTEPS`].
    pub fn substeps(&self, from: &[f64], to: &[f64]) -> usize {
        let d = displacement(self.problem.tree(), from, to);
        if d <= 0.0 && self.before.is_none() {
            0
        } else {
            MIN_SUBSTEPS
        }
    }

    /// Whether no pose of the straight move from `from` (feasible at the
    /// previous frame) to `to` (evaluated at this one) meets an obstacle; with
    /// `geometry_moves` false the move is taken to be within this frame (the
    /// obstacles stay where they are now).
    pub fn clear(&self, from: &[f64], to: &[f64], geometry_moves: bool) -> bool {
        self.first_blocked(from, to, geometry_moves).is_none()
    }

    /// The share of the move at which it is first found blocked (a pose there
    /// meets or grazes an obstacle, or the budget ran out before the move was
    /// covered: 0), or None if the whole move is clear. Conservative
    /// advancement, see the module's description.
    pub fn first_blocked(&self, from: &[f64], to: &[f64], geometry_moves: bool) -> Option<f64> {
        let tree = self.problem.tree();
        let moving = if geometry_moves {
            self.before.as_deref()
        } else {
            None
        };
        let along = edge_displacements(tree, from, to);
        let turns: Vec<f64> = edges_turns(tree, from, to);
        let now = self.problem.scenario();
        let extra = match moving {
            Some(b) => obstacle_travel(&b.obstacles, &now.obstacles) + dist(now.start, b.start),
            None => 0.0,
        };
        if along.iter().all(|&a| a <= 0.0) && extra <= 0.0 {
            return None;
        }
        let edges = tree.edges();
        let walls = if self.problem.walls() {
            now.walls().to_vec()
        } else {
            Vec::new()
        };
        let mut buf = self.problem.buffer();
        let mut t = 0.0;
        for _ in 0..MAX_SUBSTEPS {
            if self.problem.evaluations() >= self.limit || self.cancelled() {
                return Some(0.0); // not enough budget (or time) left to cover the move
            }
            let pose = interpolate(edges, from, to, t);
            let (obstacles, start) = match moving {
                Some(before) => {
                    let violations = self.evaluate_between(before, t, &pose, &mut buf);
                    if violations > 0 {
                        return Some(t);
                    }
                    let o = obstacles_between(&before.obstacles, &now.obstacles, t);
                    let s = Point::new(
                        before.start.x + t * (now.start.x - before.start.x),
                        before.start.y + t * (now.start.y - before.start.y),
                    );
                    (Cow::Owned(o), s)
                }
                None => {
                    self.problem.evaluate(&pose, &mut buf);
                    if buf.violations > 0 {
                        return Some(t);
                    }
                    (Cow::Borrowed(now.obstacles.as_slice()), now.start)
                }
            };
            // The largest share of the rest of the move no edge can use up
            // its clearance in.
            let rest = 1.0 - t;
            let mut advance = rest;
            for (i, &moved) in along.iter().enumerate() {
                if moved + extra <= 0.0 {
                    continue;
                }
                let origin = tree.parent(i).map_or(start, |p| buf.ends[p]);
                // Tighter where the limb is folded: each joint's turn times the
                // point's present distance from the joint, which can grow by
                // at most twice the edge's own bound over the rest of the move.
                let mut near = 0.0;
                let mut j = Some(i);
                while let Some(k) = j {
                    let at = tree.parent(k).map_or(start, |p| buf.ends[p]);
                    let r = dist(at, origin).max(dist(at, buf.ends[i]));
                    near += turns[k] * (r + 2.0 * rest * moved);
                    j = tree.parent(k);
                }
                let bound = moved.min(near) + extra;
                if bound <= 0.0 {
                    continue;
                }
                let edge = Segment::new(origin, buf.ends[i]);
                let need = bound * advance;
                for o in obstacles.iter().chain(&walls) {
                    if box_gap(&edge, o) >= need {
                        continue;
                    }
                    advance = advance.min(segment_distance(&edge, o) / bound);
                }
            }
            if advance >= rest {
                return None;
            }
            // Near an obstacle (a limb resting on one, or passing close) the
            // advance would crawl: it is never less than a 64th of the move
            // there, which then is sampled at 64 sub-steps a frame.
            t += advance.max(MIN_ADVANCE);
            if t >= 1.0 {
                return None;
            }
        }
        Some(t)
    }

    fn evaluate_between(
        &self,
        before: &Scenario,
        t: f64,
        pose: &[f64],
        buf: &mut Evaluation,
    ) -> u32 {
        let sc = self.problem.scenario();
        let mut mid = (**sc).clone();
        mid.obstacles = obstacles_between(&before.obstacles, &sc.obstacles, t);
        mid.start = Point::new(
            before.start.x + t * (sc.start.x - before.start.x),
            before.start.y + t * (sc.start.y - before.start.y),
        );
        self.problem.evaluate_in(Arc::new(mid), pose, buf);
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
