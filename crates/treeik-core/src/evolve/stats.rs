//! Per-generation statistics: the report's list and more.

use super::individual::Individual;
use super::problem::Cancel;
use crate::tree::Tree;
use rayon::prelude::*;
use serde::{Deserialize, Deserializer, Serialize};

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
    /// Share of distinct individuals (angles equal to 1e-9 degrees count as one);
    /// NaN if a cancel cut the statistics short (null in JSON).
    #[serde(deserialize_with = "nan_if_null")]
    pub originality: f64,
    /// Mean circular spread (1 - mean resultant length) of each joint's angles, 0..1;
    /// NaN if a cancel cut the statistics short (null in JSON).
    #[serde(deserialize_with = "nan_if_null")]
    pub diversity: f64,
}

/// A number, or null (which JSON writes for NaN) read back as NaN.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Angles are compared after rounding to this many degrees when deciding originality.
pub const ORIGINALITY_RESOLUTION: f64 = 1e-9;

/// Angles read (population size x edges) above which originality and diversity
/// are computed in blocks that look at the cancel token: about 20 ms of work.
/// Below it they are always computed in full.
pub const CANCELLABLE_WORK: usize = 1 << 20;

/// Joints per block of the diversity sums (one look at the cancel token each).
const BLOCK: usize = 1024;

/// Angles read (population size x edges) below which originality and diversity
/// are computed on the caller's thread: handing so little to worker threads
/// costs more than the work (the figures are the same either way).
pub const PARALLEL_WORK: usize = 1 << 15;

/// The key originality compares an angle by.
#[inline]
fn key(a: f64) -> i64 {
    (a / ORIGINALITY_RESOLUTION).round() as i64
}

/// A hash of an individual's keys (equal keys, equal hashes).
fn key_hash(angles: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &a in angles {
        h = (h.rotate_left(5) ^ key(a) as u64).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    h
}

/// Whether two individuals have the same keys.
fn same_keys(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(&x, &y)| key(x) == key(y))
}

/// The number of distinct individuals (equal keys count once), or None if `stop`
/// said so. The keys are never stored: individuals are grouped by a hash of
/// them and compared key by key only within a group, so the count is exact.
fn distinct(
    population: &[Individual],
    parallel: bool,
    stop: &(dyn Fn() -> bool + Sync),
) -> Option<usize> {
    let hash = |ind: &Individual| (!stop()).then(|| key_hash(&ind.angles));
    let hashes: Vec<Option<u64>> = if parallel {
        population.par_iter().map(hash).collect()
    } else {
        population.iter().map(hash).collect()
    };
    let mut order: Vec<(u64, usize)> = Vec::with_capacity(population.len());
    for (i, h) in hashes.into_iter().enumerate() {
        order.push((h?, i));
    }
    order.sort_unstable();
    let mut count = 0;
    let mut group: Vec<usize> = Vec::new();
    for (k, &(h, i)) in order.iter().enumerate() {
        if k > 0 && order[k - 1].0 != h {
            group.clear();
        }
        let angles = &population[i].angles;
        let mut seen = false;
        for &r in &group {
            if stop() {
                return None;
            }
            if same_keys(&population[r].angles, angles) {
                seen = true;
                break;
            }
        }
        if !seen {
            group.push(i);
            count += 1;
        }
    }
    Some(count)
}

/// The diversity (mean over joints of 1 - mean resultant length), or None if
/// `stop` said so. Blocks of joints in parallel, each summed over the population
/// in order and added up in joint order, so the figure never depends on threads.
fn diversity(
    population: &[Individual],
    dof: usize,
    parallel: bool,
    stop: &(dyn Fn() -> bool + Sync),
) -> Option<f64> {
    let n = population.len().max(1) as f64;
    let block = |b: usize| {
        if stop() {
            return None;
        }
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
        Some(
            s.into_iter()
                .zip(c)
                .map(|(s, c)| 1.0 - (s.hypot(c) / n).min(1.0))
                .collect(),
        )
    };
    let blocks: Vec<Option<Vec<f64>>> = if parallel {
        (0..dof.div_ceil(BLOCK))
            .into_par_iter()
            .map(block)
            .collect()
    } else {
        (0..dof.div_ceil(BLOCK)).map(block).collect()
    };
    let mut spread = 0.0;
    for block in blocks {
        for v in block? {
            spread += v;
        }
    }
    Some(if dof > 0 { spread / dof as f64 } else { 0.0 })
}

impl Statistics {
    /// The fields' names in declaration order: the statistics CSV's columns, the JSON's keys, and
    /// `treeik.Statistics.FIELDS` (the binding and the stubs are checked against this list).
    pub const FIELDS: [&'static str; 13] = [
        "generation",
        "evaluations",
        "seconds",
        "best_score",
        "best_violations",
        "best_feasible_score",
        "best_max_distance",
        "mean_score",
        "mean_violations",
        "var_score",
        "var_violations",
        "originality",
        "diversity",
    ];

    /// Statistics of `population` (sorted best first).
    pub fn of(
        population: &[Individual],
        tree: &Tree,
        generation: u64,
        evaluations: u64,
        seconds: f64,
    ) -> Statistics {
        Self::of_cancellable(
            population,
            tree,
            generation,
            evaluations,
            seconds,
            &Cancel::new(),
        )
    }

    /// As [`Statistics::of`], but on a population of more than [`CANCELLABLE_WORK`]
    /// angles originality and diversity look at `cancel` between blocks of work:
    /// once it has fired, whichever of the two is not finished is NaN (not
    /// computed; an empty cell in a statistics file, null in JSON). Every other
    /// field costs O(population) and is always computed; when `cancel` does not
    /// fire, every figure is the one [`Statistics::of`] gives.
    pub fn of_cancellable(
        population: &[Individual],
        tree: &Tree,
        generation: u64,
        evaluations: u64,
        seconds: f64,
        cancel: &Cancel,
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
        let dof = tree.len();
        let work = population.len().saturating_mul(dof);
        let cancellable = work > CANCELLABLE_WORK;
        let parallel = work >= PARALLEL_WORK;
        let stop = || cancellable && cancel.is_cancelled();
        let originality = distinct(population, parallel, &stop).map_or(f64::NAN, |d| d as f64 / n);
        let diversity = diversity(population, dof, parallel, &stop).unwrap_or(f64::NAN);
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

    /// Whether originality and diversity were computed (a step cut short by the
    /// cancel token during its statistics leaves them NaN).
    pub fn complete(&self) -> bool {
        !(self.originality.is_nan() || self.diversity.is_nan())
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

#[cfg(test)]
mod fields {
    use super::Statistics;

    #[test]
    fn the_field_list_is_the_struct_in_declaration_order() {
        let s = Statistics {
            generation: 1,
            evaluations: 2,
            seconds: 3.0,
            best_score: 4.0,
            best_violations: 5,
            best_feasible_score: Some(6.0),
            best_max_distance: 7.0,
            mean_score: 8.0,
            mean_violations: 9.0,
            var_score: 10.0,
            var_violations: 11.0,
            originality: 0.5,
            diversity: 0.25,
        };
        // serde writes the fields in declaration order: the keys of the JSON object, in order
        let text = serde_json::to_string(&s).unwrap();
        let keys: Vec<&str> = text
            .trim_matches(|c| c == '{' || c == '}')
            .split(',')
            .map(|kv| kv.split(':').next().unwrap().trim_matches('"'))
            .collect();
        assert_eq!(keys, Statistics::FIELDS);
    }
}
