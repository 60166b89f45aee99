//! `one-depth`: the generation number picks a tree depth (one level deeper
//! every `generations_per_level` generations), shifted by -1, 0 or +1 and
//! clamped to the tree; every subtree rooted at that depth is, with probability
//! p_mut, rotated by a uniform angle in [-alpha, alpha]. Optimal subtrees (score
//! 0, no violations) are left alone. (The original's step formula pinned most
//! mutated angles to the lower limit; this one is uniform, then clamped.)

use super::{Mutation, OPTIMAL_SCORE};
use crate::evolve::individual::Individual;
use crate::evolve::OperatorContext;
use crate::rng::Rng;

/// Level-by-level rotation of subtrees.
#[derive(Debug, Clone)]
pub struct OneDepth {
    /// Probability that a subtree at the chosen depth turns.
    pub chance: f64,
    /// Largest turn, degrees.
    pub angle: f64,
    /// Generations per tree level.
    pub generations_per_level: u32,
}

impl OneDepth {
    /// Built from the run's `mutation_chance`, `mutation_angle` and `generations_per_level`.
    pub fn new(config: &crate::evolve::Config) -> OneDepth {
        OneDepth {
            chance: config.mutation_chance,
            angle: config.mutation_angle,
            generations_per_level: config.generations_per_level,
        }
    }
}

/// The depth `one-depth` mutates at `generation`, before the random shift.
pub fn base_depth(generation: u64, generations_per_level: u32, tree_depth: usize) -> usize {
    let d = 1 + (generation / generations_per_level.max(1) as u64) as usize;
    d.clamp(1, tree_depth.max(1))
}

impl Mutation for OneDepth {
    fn name(&self) -> &'static str {
        "one-depth"
    }

    fn needs_evaluation(&self) -> bool {
        true
    }

    fn mutate(&self, child: &mut Individual, rng: &mut Rng, ctx: &mut OperatorContext<'_>) -> bool {
        let tree = ctx.problem.tree();
        let depth = base_depth(ctx.generation, self.generations_per_level, tree.depth()) as i64;
        let shifted =
            (depth + rng.below(3) as i64 - 1).clamp(1, tree.depth().max(1) as i64) as usize;
        let alpha = self.angle;
        let mut changed = false;
        for i in tree.at_depth(shifted) {
            if child.subtree_violations[i] == 0 && child.subtree_score[i] <= OPTIMAL_SCORE {
                continue;
            }
            if rng.chance(self.chance) {
                let e = &tree.edges()[i];
                child.angles[i] = e.clamp_angle(child.angles[i] + rng.uniform(-alpha, alpha));
                changed = true;
            }
        }
        changed
    }
}
