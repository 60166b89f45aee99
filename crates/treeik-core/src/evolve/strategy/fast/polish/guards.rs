//! Guards: where a trial step makes an edge meet an obstacle it did not meet
//! before, the polish holds the edge's point closest to that obstacle off it
//! (one more row of the least-squares problem, [`TreeSolver::add_guard`]) and
//! solves again, so the pose slides along the obstacle instead of stopping at
//! it. A guard is the solver's constraint, not a violation (docs/algorithm.md,
//! glossary).

use super::jacobian::TreeSolver;
use crate::evaluate::{Evaluation, Scene};
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::geometry::{closest_points, segments_meet, IndexScratch, Point, Segment};
use crate::tree::NONE;

/// A guard: edge `edge` may approach obstacle `obstacle`, `gap` away, by a
/// share of the gap (its motion along `row` is held at minus that, to first
/// order).
#[derive(Debug, Clone, Copy)]
struct Guard {
    edge: usize,
    obstacle: usize,
    row: [f64; 3],
    gap: f64,
}

/// The guards of the LM iterations: (edge, obstacle) pairs where a trial step
/// met an obstacle that the edge did not meet before. The edge's point closest
/// to the obstacle may approach it by `LIMITS.guard_approach` of the gap (a
/// quarter of that after each rejected step of the iteration, as the damping
/// grows), may slide along it, and is let go when a solve moves it away. They
/// are kept from one iteration to the next while the edge stays near the
/// obstacle.
pub(super) struct Guards {
    held: Vec<Guard>,
    met: Vec<usize>,
    scratch: IndexScratch,
    weight: f64,
    approach: f64,
}

impl Guards {
    pub(super) fn new(scene: Scene<'_>) -> Guards {
        Guards {
            held: Vec::new(),
            met: Vec::new(),
            scratch: scene.index().scratch(),
            weight: 0.0,
            approach: LIMITS.guard_approach,
        }
    }

    /// A new iteration at the pose whose edge ends are `ends`; `heaviest` is the
    /// largest leaf weight. The guards whose edge is still within
    /// `LIMITS.guard_near` of its length from the obstacle are made again with the
    /// new geometry; the others are dropped.
    pub(super) fn begin(
        &mut self,
        scene: Scene<'_>,
        ends: &[Point],
        heaviest: f64,
        solver: &mut TreeSolver,
    ) {
        self.weight = LIMITS.guard_weight * heaviest.max(1e-300);
        self.approach = LIMITS.guard_approach;
        let mut held = std::mem::take(&mut self.held);
        held.retain_mut(|c| match guard_row(scene, ends, c.edge, c.obstacle, true) {
            Some((row, gap)) => {
                c.row = row;
                c.gap = gap;
                true
            }
            None => false,
        });
        self.held = held;
        self.apply(solver);
    }

    /// The motion along its row that guard `c` is held at, with `approach`
    /// the share of its gap it may close.
    fn target(approach: f64, c: &Guard) -> f64 {
        -approach * c.gap
    }

    /// Give the solver the held guards (and no others).
    fn apply(&self, solver: &mut TreeSolver) {
        solver.clear_guards();
        for c in &self.held {
            solver.add_guard(c.edge, c.row, Self::target(self.approach, c), self.weight);
        }
    }

    /// A step was rejected and the damping grows: let the guards approach
    /// their obstacles by a quarter of the share they had.
    pub(super) fn damp(&mut self, solver: &mut TreeSolver) {
        self.approach *= 0.25;
        if !self.held.is_empty() {
            self.apply(solver);
        }
    }

    /// Release the guards that the last solve moves away from their obstacle
    /// by more than they are held at (the obstacle does not hold them back);
    /// returns whether any was, so the step is solved again without them.
    pub(super) fn release(&mut self, solver: &mut TreeSolver) -> bool {
        let before = self.held.len();
        let approach = self.approach;
        self.held
            .retain(|c| solver.motion(c.edge, c.row) <= Self::target(approach, c));
        if self.held.len() == before {
            return false;
        }
        self.apply(solver);
        true
    }

    /// Make a guard for every obstacle that the trial pose in `trial` meets
    /// and the pose whose edge ends are `ends` (with `edge_violations`) does
    /// not. Returns whether any was made.
    pub(super) fn add(
        &mut self,
        scene: Scene<'_>,
        ends: &[Point],
        edge_violations: &[u32],
        trial: &Evaluation,
        solver: &mut TreeSolver,
    ) -> bool {
        let index = scene.index();
        let mut added = false;
        for (j, (&tried, &before)) in trial
            .edge_violations
            .iter()
            .zip(edge_violations)
            .enumerate()
        {
            if tried <= before {
                continue;
            }
            let tried = scene.edge_segment(trial, j);
            self.met.clear();
            index.meeting(&tried, &mut self.scratch, &mut self.met);
            for &o in &self.met {
                if self.held.len() >= LIMITS.max_guards {
                    return added;
                }
                if self.held.iter().any(|c| c.edge == j && c.obstacle == o) {
                    continue;
                }
                if let Some((row, gap)) = guard_row(scene, ends, j, o, false) {
                    let c = Guard {
                        edge: j,
                        obstacle: o,
                        row,
                        gap,
                    };
                    solver.add_guard(j, row, Self::target(self.approach, &c), self.weight);
                    self.held.push(c);
                    added = true;
                }
            }
        }
        added
    }
}

/// The guard row ([`TreeSolver::guard_row`]) of edge `j` and obstacle `o`
/// in the pose whose edge ends are `ends`, and their gap: at the edge's point
/// closest to the obstacle, along the normal away from it. `None` where they
/// meet (or touch), and, if `near`, where they are further apart than
/// `LIMITS.guard_near` of the edge's length.
fn guard_row(
    scene: Scene<'_>,
    ends: &[Point],
    j: usize,
    o: usize,
    near: bool,
) -> Option<([f64; 3], f64)> {
    let sc = scene.scenario();
    let parent = sc.tree.parents_raw()[j];
    let origin = if parent == NONE {
        sc.start
    } else {
        ends[parent as usize]
    };
    let now = Segment::new(origin, ends[j]);
    let obstacle = &scene.index().segments()[o];
    if segments_meet(&now, obstacle, scene.index().epsilon()) {
        return None;
    }
    let (on_edge, on_obstacle) = closest_points(&now, obstacle);
    let dist = on_edge.distance(on_obstacle);
    if dist.is_nan() || dist <= 0.0 || (near && dist > LIMITS.guard_near * now.length()) {
        return None;
    }
    let normal = Point::new(
        (on_edge.x - on_obstacle.x) / dist,
        (on_edge.y - on_obstacle.y) / dist,
    );
    let d = Point::new(on_edge.x - origin.x, on_edge.y - origin.y);
    Some((TreeSolver::guard_row(d, normal), dist))
}
