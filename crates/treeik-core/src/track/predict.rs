//! `predict`: Filipiak-style prediction in angle space. The last two frames'
//! answers are extrapolated at constant joint speed; the predicted pose and
//! the last answer are evaluated and the better is polished, and the previous
//! population, shifted by the predicted step, is what the evolution continues
//! from. Free joints are differenced on the circle, so a joint turning through
//! 0/360 degrees is predicted to keep turning; limited joints are clamped to
//! their limits.
//!
//! A second-order (constant acceleration) predictor was tried and dropped: on
//! redundant limbs it amplifies the answers' drift along the null space from
//! frame to frame (a 30-link chain's largest step grew from 0.9 to 3.3 degrees
//! while its reference turned 0.1 degrees a frame).

use super::continuity::joint_change as step;
use super::planner::{Memory, Plan, Planner};
use crate::evolve::problem::Problem;
use crate::evolve::state::State;
use crate::tree::Edge;

/// Predict each frame's pose from the last ones.
pub struct Predict;

/// Constant speed: `a1 + (a1 - a2)`, with `a1` the latest answer.
pub fn linear(edges: &[Edge], a1: &[f64], a2: &[f64]) -> Vec<f64> {
    edges
        .iter()
        .enumerate()
        .map(|(i, e)| e.clamp_angle(a1[i] + step(e, a2[i], a1[i])))
        .collect()
}

impl Planner for Predict {
    fn name(&self) -> &'static str {
        "predict"
    }

    fn plan(&self, memory: &Memory, state: &State, problem: &Problem, fresh: Vec<f64>) -> Plan {
        let edges = problem.tree().edges();
        let a = &memory.answers;
        let n = a.len();
        if n == 0 {
            return Plan {
                seeds: vec![fresh],
                construct_first: true,
                carried: Vec::new(),
            };
        }
        let last = &a[n - 1];
        let mut seeds = Vec::new();
        let mut carried: Vec<Vec<f64>> =
            state.population.iter().map(|i| i.angles.clone()).collect();
        if n >= 2 {
            seeds.push(linear(edges, last, &a[n - 2]));
            // The population follows the predicted step.
            for pose in &mut carried {
                for (i, e) in edges.iter().enumerate() {
                    pose[i] = e.clamp_angle(pose[i] + step(e, a[n - 2][i], last[i]));
                }
            }
        }
        seeds.push(last.clone());
        Plan {
            seeds,
            construct_first: false,
            carried,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free() -> Edge {
        Edge {
            path: "L".into(),
            length: 1.0,
            min: 0.0,
            max: 360.0,
        }
    }

    fn limited() -> Edge {
        Edge {
            path: "R".into(),
            length: 1.0,
            min: -90.0,
            max: 90.0,
        }
    }

    #[test]
    fn free_joints_are_extrapolated_through_zero() {
        let e = [free()];
        assert_eq!(linear(&e, &[2.0], &[356.0]), vec![8.0]);
        assert_eq!(linear(&e, &[358.0], &[2.0]), vec![354.0]);
    }

    #[test]
    fn limited_joints_are_clamped() {
        let e = [limited()];
        assert_eq!(linear(&e, &[80.0], &[60.0]), vec![90.0]);
    }
}
