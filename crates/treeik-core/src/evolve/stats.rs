//! Per-generation statistics: the report's list and more.

use super::individual::Individual;
use crate::tree::Tree;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// Statistics of one generation's population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Statistics {
    /// Generation number (0 = the initial population).
    pub generation: u64,
    /// Evaluations made so far.
    pub evaluations: u64,
    /// Seconds spent stepping so far (excludes start-up).
    pub seconds: f64,
    /// Score of the best individual (lowest score).
    pub best_score: f64,
    /// Violations of that individual.
    pub best_violations: u32,
    /// Score of the best feasible individual, if any.
    pub best_feasible_score: Option<f64>,
    /// Largest leaf distance of the best feasible individual (else of the best).
    pub best_max_distance: f64,
    /// Mean score.
    pub mean_score: f64,
    /// Mean violations.
    pub mean_violations: f64,
    /// Variance of the scores.
    pub var_score: f64,
    /// Variance of the violation counts.
    pub var_violations: f64,
    /// Share of distinct individuals (angles equal to 1e-9 degrees count as one).
    pub originality: f64,
    /// Mean circular spread (1 - mean resultant length) of each joint's angles, 0..1.
    pub diversity: f64,
}

/// Angles are compared after rounding to this many degrees when deciding originality.
pub const ORIGINALITY_RESOLUTION: f64 = 1e-9;

impl Statistics {
    /// Statistics of `population` (sorted best first).
    pub fn of(
        population: &[Individual],
        tree: &Tree,
        generation: u64,
        evaluations: u64,
        seconds: f64,
    ) -> Statistics {
        let n = population.len().max(1) as f64;
        let best = &population[0];
        let best_feasible = population.iter().find(|i| i.feasible());
        let mean_score = population.iter().map(|i| i.score).sum::<f64>() / n;
        let mean_violations = population.iter().map(|i| i.violations as f64).sum::<f64>() / n;
        let var_score = population
            .iter()
            .map(|i| (i.score - mean_score).powi(2))
            .sum::<f64>()
            / n;
        let var_violations = population
            .iter()
            .map(|i| (i.violations as f64 - mean_violations).powi(2))
            .sum::<f64>()
            / n;
        // Per individual (keys) and per block of joints (sums), in parallel: on a huge
        // tree these loops are the slowest part of a step after a cancel. The sums
        // over the population keep their order, so the figures do not change.
        let keys: Vec<Vec<i64>> = population
            .par_iter()
            .map(|ind| {
                ind.angles
                    .iter()
                    .map(|a| (a / ORIGINALITY_RESOLUTION).round() as i64)
                    .collect()
            })
            .collect();
        let mut distinct: HashSet<&[i64]> = HashSet::with_capacity(population.len());
        for k in &keys {
            distinct.insert(k);
        }
        let originality = distinct.len() as f64 / n;
        let dof = tree.len();
        const BLOCK: usize = 1024;
        let spreads: Vec<f64> = (0..dof.div_ceil(BLOCK))
            .into_par_iter()
            .flat_map_iter(|b| {
                let js = b * BLOCK..((b + 1) * BLOCK).min(dof);
                let mut s = vec![0.0; js.len()];
                let mut c = vec![0.0; js.len()];
                for ind in population {
                    for (k, j) in js.clone().enumerate() {
                        let (sj, cj) = crate::angle::sin_cos_deg(ind.angles[j]);
                        s[k] += sj;
                        c[k] += cj;
                    }
                }
                s.into_iter()
                    .zip(c)
                    .map(|(s, c)| 1.0 - (s.hypot(c) / n).min(1.0))
            })
            .collect();
        let mut spread = 0.0;
        for v in spreads {
            spread += v;
        }
        let diversity = if dof > 0 { spread / dof as f64 } else { 0.0 };
        Statistics {
            generation,
            evaluations,
            seconds,
            best_score: best.score,
            best_violations: best.violations,
            best_feasible_score: best_feasible.map(|i| i.score),
            best_max_distance: best_feasible.unwrap_or(best).max_distance,
            mean_score,
            mean_violations,
            var_score,
            var_violations,
            originality,
            diversity,
        }
    }
}

impl Statistics {
    /// Statistics of a population given as poses (for strategies written
    /// elsewhere): each pose is checked and evaluated, the population sorted
    /// best first, and the statistics computed as the engine computes them.
    pub fn of_poses(
        evaluator: &crate::evaluate::Evaluator,
        poses: Vec<Vec<f64>>,
        generation: u64,
        evaluations: u64,
        seconds: f64,
    ) -> crate::Result<Statistics> {
        if poses.is_empty() {
            return Err(crate::Error::AngleCount {
                expected: evaluator.scenario().dof(),
                found: 0,
            });
        }
        let mut buf = evaluator.buffer();
        let mut population = Vec::with_capacity(poses.len());
        for angles in poses {
            evaluator.check_pose(&angles)?;
            population.push(Individual::evaluated(angles, evaluator, &mut buf));
        }
        population.sort_by(|a, b| a.cmp_score(b));
        Ok(Statistics::of(
            &population,
            &evaluator.scenario().tree,
            generation,
            evaluations,
            seconds,
        ))
    }
}
