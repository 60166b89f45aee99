//! `random-subtree`: with probability p_mut, pick a random node that has
//! outgoing edges (the start point or an inner joint) and turn each edge
//! leaving it by a log-uniform amount: |delta| = alpha * 10^(-4u), u ~ U[0, 1),
//! random sign. The density falls as 1/|delta| between alpha/10^4 and alpha, so
//! small changes are far more likely than large ones, across four decades.

use super::Mutation;
use crate::evolve::individual::Individual;
use crate::evolve::OperatorContext;
use crate::rng::Rng;

/// Small-step perturbation of one node's outgoing edges.
#[derive(Debug, Clone)]
pub struct RandomSubtree {
    /// Probability that a child is mutated at all.
    pub chance: f64,
    /// Largest step, degrees.
    pub angle: f64,
}

impl RandomSubtree {
    /// Built from the run's `mutation_chance` and `mutation_angle`.
    pub fn new(config: &crate::evolve::Config) -> RandomSubtree {
        RandomSubtree {
            chance: config.mutation_chance,
            angle: config.mutation_angle,
        }
    }
}

/// Decades covered by the log-uniform step.
pub const DECADES: f64 = 4.0;

/// A log-uniform signed step of at most `alpha`.
pub fn log_uniform_step(alpha: f64, rng: &mut Rng) -> f64 {
    let magnitude = alpha * 10f64.powf(-DECADES * rng.unit());
    if rng.chance(0.5) {
        magnitude
    } else {
        -magnitude
    }
}

impl Mutation for RandomSubtree {
    fn name(&self) -> &'static str {
        "random-subtree"
    }

    fn mutate(&self, child: &mut Individual, rng: &mut Rng, ctx: &mut OperatorContext<'_>) -> bool {
        if !rng.chance(self.chance) {
            return false;
        }
        let tree = ctx.problem.tree();
        // Nodes: 0 = the start point, then 1 + i for every inner edge i.
        let inner = || (0..tree.len()).filter(|&i| tree.leaf_index(i).is_none());
        let pick = rng.below(inner().count() + 1);
        let outgoing: Vec<usize> = if pick == 0 {
            tree.roots().iter().map(|&r| r as usize).collect()
        } else {
            let i = inner().nth(pick - 1).expect("in range");
            tree.children(i).into_iter().flatten().collect()
        };
        let alpha = self.angle;
        for j in outgoing {
            let e = &tree.edges()[j];
            child.angles[j] = e.clamp_angle(child.angles[j] + log_uniform_step(alpha, rng));
        }
        true
    }
}
