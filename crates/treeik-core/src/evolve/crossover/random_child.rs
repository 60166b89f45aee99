//! `random-child`: direct inheritance of the best subtree with probability
//! p_direct, otherwise one of the two blends c1, c2 with 50% each.

use super::{blend, Crossover, Parents};
use crate::evolve::OperatorContext;
use crate::rng::Rng;
use std::ops::Range;

/// The report's "losowy potomek" (random child).
#[derive(Debug, Clone)]
pub struct RandomChild {
    /// Probability that a crossed subtree is copied whole from the sample's best
    /// member on that subtree instead of blended.
    pub direct_inheritance: f64,
}

impl RandomChild {
    /// Built from the run's `direct_inheritance`.
    pub fn new(config: &crate::evolve::Config) -> RandomChild {
        RandomChild {
            direct_inheritance: config.direct_inheritance,
        }
    }
}

impl Crossover for RandomChild {
    fn name(&self) -> &'static str {
        "random-child"
    }

    fn subtree(
        &self,
        child: &mut Vec<f64>,
        parents: &Parents<'_>,
        range: Range<usize>,
        rng: &mut Rng,
        ctx: &mut OperatorContext<'_>,
    ) {
        if rng.chance(self.direct_inheritance) {
            let best = &parents.population[parents.best].angles;
            child[range.clone()].copy_from_slice(&best[range]);
            return;
        }
        let (a1, a2, beta) = parents.blend_pair(rng);
        let first = rng.chance(0.5);
        blend(
            child,
            a1,
            a2,
            beta,
            first,
            ctx.problem.tree().edges(),
            range,
        );
    }
}
