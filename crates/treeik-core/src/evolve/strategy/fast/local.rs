//! The fast strategy's parts that other solvers use (the tracker): its
//! Levenberg-Marquardt polish and its construction, each on a [`Problem`],
//! which counts every evaluation. This is the public interface; the modules
//! behind it (`polish`, `construct`) are the strategy's own.

use super::limits::LIMITS;
use super::{construct, polish as lm};
use crate::evaluate::Evaluation;
use crate::evolve::individual::Individual;
use crate::evolve::problem::{Cancel, Problem};

/// How far a polish may go.
#[derive(Debug, Clone, Copy)]
pub struct Polish<'a> {
    /// Levenberg-Marquardt steps tried at most.
    pub iterations: usize,
    /// Evaluations at most (at least 2 are needed: the start and the result).
    pub most: u64,
    /// Per joint, `[low, high]` degrees the polish stays within (a box around a
    /// previous pose; see [`lm::refine_bounded`]), or none.
    pub bounds: Option<&'a [[f64; 2]]>,
    /// Stop once the pose is feasible with every leaf within this distance of
    /// its target (0: go on while the score improves).
    pub settle: f64,
    /// The first step's damping (the fast strategy's: [`DAMPING`]).
    pub damping: f64,
}

/// The fast strategy's first damping (`LIMITS.damping`).
pub const DAMPING: f64 = LIMITS.damping;

impl Polish<'static> {
    /// `iterations` steps, no other limit.
    pub fn iterations(iterations: usize) -> Polish<'static> {
        Polish {
            iterations,
            most: u64::MAX,
            bounds: None,
            settle: 0.0,
            damping: DAMPING,
        }
    }
}

/// `ind` polished within `limits` (never worse than `ind`); `cancel` is asked
/// before every step. The evaluations are counted by `problem`.
pub fn polish(
    problem: &Problem,
    ind: &Individual,
    limits: Polish<'_>,
    buf: &mut Evaluation,
    cancel: &Cancel,
) -> Individual {
    let stop = || cancel.is_cancelled();
    problem.counting(|counted| {
        let (out, _) = lm::refine_bounded(
            counted,
            ind,
            limits.iterations,
            limits.most,
            limits.bounds,
            limits.settle,
            limits.damping,
            buf,
            &stop,
        );
        out
    })
}

/// The construction from circle intersections (geometry only: no
/// evaluations), with `fallback`'s angles for the subtrees it cannot build.
pub fn construct(problem: &Problem, fallback: &[f64], cancel: &Cancel) -> construct::Outcome {
    construct::construct(problem.scene(), fallback, &|| cancel.is_cancelled())
}
