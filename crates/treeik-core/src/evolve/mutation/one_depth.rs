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
pub struct OneDepth;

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
        let tree = ctx.tree;
        let depth = base_depth(
            ctx.generation,
            ctx.config.generations_per_level,
            tree.depth(),
        ) as i64;
        let shifted =
            (depth + rng.below(3) as i64 - 1).clamp(1, tree.depth().max(1) as i64) as usize;
        let alpha = ctx.config.mutation_angle;
        let mut changed = false;
        for i in tree.at_depth(shifted) {
            if child.subtree_violations[i] == 0 && child.subtree_score[i] <= OPTIMAL_SCORE {
                continue;
            }
            if rng.chance(ctx.config.mutation_chance) {
                let e = &tree.edges()[i];
                child.angles[i] = e.clamp_angle(child.angles[i] + rng.uniform(-alpha, alpha));
                changed = true;
            }
        }
        changed
    }
}
