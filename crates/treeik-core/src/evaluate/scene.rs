//! What a pose is evaluated against, without evaluating it: the scenario, the
//! objective, whether the walls count, and the obstacle index. The fast
//! strategy's construction, grid programme and polish read it to test single
//! segments; evaluating a pose goes through [`crate::evolve::Problem`], which
//! counts every evaluation.

use super::{Evaluation, Objective};
use crate::geometry::{ObstacleIndex, Segment};
use crate::kinematics::edge_origin;
use crate::scenario::Scenario;

/// A read-only view of an evaluator's scenario and obstacles (it cannot evaluate a pose).
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    pub(super) scenario: &'a Scenario,
    pub(super) objective: Objective,
    pub(super) walls: bool,
    pub(super) index: &'a ObstacleIndex,
}

impl<'a> Scene<'a> {
    /// The scenario.
    pub fn scenario(&self) -> &'a Scenario {
        self.scenario
    }

    /// The objective.
    pub fn objective(&self) -> Objective {
        self.objective
    }

    /// Whether the walls count as obstacles.
    pub fn walls(&self) -> bool {
        self.walls
    }

    /// The obstacle index (walls included when on), for testing single segments.
    pub fn index(&self) -> &'a ObstacleIndex {
        self.index
    }

    /// The same objective, walls and obstacles for another scenario with the
    /// same board and obstacles (a relaxed problem, a split subtree).
    pub fn with_scenario<'b>(&self, scenario: &'b Scenario) -> Scene<'b>
    where
        'a: 'b,
    {
        debug_assert_eq!(scenario.obstacles, self.scenario.obstacles);
        Scene {
            scenario,
            objective: self.objective,
            walls: self.walls,
            index: self.index,
        }
    }

    /// Edge `i`'s segment in an evaluated pose.
    pub fn edge_segment(&self, eval: &Evaluation, i: usize) -> Segment {
        Segment::new(
            edge_origin(&self.scenario.tree, self.scenario.start, &eval.ends, i),
            eval.ends[i],
        )
    }
}
