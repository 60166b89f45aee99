//! An individual: a pose (one joint angle per edge) with its evaluation,
//! including every node's subtree score and violations (the operators use them).

use crate::evaluate::{Evaluation, Evaluator};
use serde::{Deserialize, Serialize};

/// A pose and its evaluation (docs/algorithm.md, "Glossary").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    /// Joint angles, degrees, depth-first edge order.
    pub angles: Vec<f64>,
    /// Objective value of the whole pose.
    pub score: f64,
    /// Violations of the whole pose: crossings of an edge with an obstacle (or a wall).
    pub violations: u32,
    /// Largest leaf-to-target distance.
    pub max_distance: f64,
    /// Score of the subtree rooted at each edge.
    pub subtree_score: Vec<f64>,
    /// Violations of the subtree rooted at each edge.
    pub subtree_violations: Vec<u32>,
}

impl Individual {
    /// Evaluate `angles` into a new individual, using `buf` as scratch.
    pub fn evaluated(angles: Vec<f64>, evaluator: &Evaluator, buf: &mut Evaluation) -> Individual {
        evaluator.evaluate(&angles, buf);
        Individual {
            angles,
            score: buf.score,
            violations: buf.violations,
            max_distance: buf.max_distance(),
            subtree_score: buf.subtree_score.clone(),
            subtree_violations: buf.subtree_violations.clone(),
        }
    }

    /// Re-evaluate after the angles changed.
    pub fn reevaluate(&mut self, evaluator: &Evaluator, buf: &mut Evaluation) {
        evaluator.evaluate(&self.angles, buf);
        self.score = buf.score;
        self.violations = buf.violations;
        self.max_distance = buf.max_distance();
        self.subtree_score.clear();
        self.subtree_score.extend_from_slice(&buf.subtree_score);
        self.subtree_violations.clear();
        self.subtree_violations
            .extend_from_slice(&buf.subtree_violations);
    }

    /// No violations.
    pub fn feasible(&self) -> bool {
        self.violations == 0
    }

    /// The order individuals are ranked in: lower score first, then fewer violations.
    pub fn cmp_score(&self, other: &Individual) -> std::cmp::Ordering {
        self.score
            .total_cmp(&other.score)
            .then(self.violations.cmp(&other.violations))
    }

    /// Ranking on the subtree rooted at edge `r`: fewer violations first, then lower score.
    pub fn cmp_subtree(&self, other: &Individual, r: usize) -> std::cmp::Ordering {
        self.subtree_violations[r]
            .cmp(&other.subtree_violations[r])
            .then(self.subtree_score[r].total_cmp(&other.subtree_score[r]))
    }
}
