//! `uniform` (from IDEA): each angle, with probability p_mut, is redrawn
//! uniformly within its joint's limits.

use super::Mutation;
use crate::evolve::individual::Individual;
use crate::evolve::OperatorContext;
use crate::rng::Rng;

/// Uniform redraw of single angles.
#[derive(Debug, Clone)]
pub struct Uniform {
    /// Probability that an angle is redrawn.
    pub chance: f64,
}

impl Uniform {
    /// Built from the run's `mutation_chance`.
    pub fn new(config: &crate::evolve::Config) -> Uniform {
        Uniform {
            chance: config.mutation_chance,
        }
    }
}

/// A uniform angle within the joint's range (`[min, min + 360)` for a free joint).
pub fn uniform_draw(e: &crate::tree::Edge, rng: &mut Rng) -> f64 {
    if e.is_free() {
        e.clamp_angle(rng.uniform(e.min, e.min + 360.0))
    } else {
        rng.uniform(e.min, e.max).clamp(e.min, e.max)
    }
}

impl Mutation for Uniform {
    fn name(&self) -> &'static str {
        "uniform"
    }

    fn mutate(&self, child: &mut Individual, rng: &mut Rng, ctx: &mut OperatorContext<'_>) -> bool {
        let mut changed = false;
        for (a, e) in child.angles.iter_mut().zip(ctx.problem.tree().edges()) {
            if rng.chance(self.chance) {
                *a = uniform_draw(e, rng);
                changed = true;
            }
        }
        changed
    }
}
