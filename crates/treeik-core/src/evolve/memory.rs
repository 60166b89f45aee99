//! The memory a run needs, estimated before it starts: a population and a tree
//! too large for the machine are refused up front with a message that names
//! them, instead of aborting on a failed allocation in the middle of a step.
//!
//! The estimate counts what grows with the population and the tree: every
//! individual alive at once (the population and the children of a generation,
//! each with its angles, subtree scores and subtree violations), the
//! evaluation buffers and refinement workspaces of the worker threads, the
//! scenario, and what the strategy holds besides
//! ([`crate::evolve::strategy::Strategy::memory_bound`]: for `fast`, the
//! construction's bound). docs/performance.md gives the formula and measured
//! peaks.

use super::config::{config_error, Config};
use crate::error::Result;
use crate::scenario::Scenario;

/// Most bytes a run may be estimated to need: 4 GiB. Runs beyond it are
/// refused when the engine is created (and when a checkpoint is resumed).
pub const MAX_MEMORY: u64 = 4 << 30;

/// Worker threads assumed when the configuration leaves the number to the
/// machine (so the estimate, and the refusal, do not depend on the machine).
pub const ASSUMED_THREADS: u64 = 8;

/// Bytes of one individual of a tree with `edges` edges: one angle, one
/// subtree score and one subtree violation count per edge, and the fixed part.
fn individual_bytes(edges: u64) -> u64 {
    edges * (8 + 8 + 4) + 128
}

/// Estimated peak bytes of a run of `config` on `scenario` whose strategy holds
/// `strategy` bytes besides, split into the part that grows with the population
/// (per individual) and the rest.
fn parts(config: &Config, scenario: &Scenario, strategy: u64) -> (u64, u64) {
    let n = scenario.tree.len() as u64;
    let k = scenario.tree.leaves().len() as u64;
    let m = scenario.obstacles.len() as u64 + 4;
    let threads = config.threads.map_or(ASSUMED_THREADS, |t| t as u64);
    // Parents and children of one generation are alive together.
    let per_individual = 2 * individual_bytes(n);
    // Per evaluation buffer: directions, ends, edge violations, subtree scores
    // and violations, leaf distances, the obstacle stamps.
    let buffer = n * (8 + 16 + 4 + 8 + 4) + k * 8 + m * 4;
    // Per refinement: the tree solver (ten numbers and a few points per edge,
    // and each edge's own and contact terms), the pose, trial, step and fixed
    // flags, the ends and edge violations, a copy of the individual.
    let workspace = n * (6 * 8 * 2 + 3 * 8 * 2 + 8 + 16 + 3 * 8 + 24 + 8 + 8 + 8 + 1 + 16)
        + n * (2 * (6 * 8 + 3 * 8) + 4)
        + individual_bytes(n);
    // The scenario and the evaluator: edges with their paths, the flat tree,
    // targets, obstacles and their grid.
    let depth = scenario.tree.depth() as u64;
    let scene = n * (24 + 24 + depth + 4 * 5) + k * 16 + m * (32 + 64);
    let rest = 2 * threads * buffer + threads * workspace + 2 * scene + strategy;
    // The allocator's slack on top of what is counted, a tenth, and 128 MiB for
    // the process itself (a Python interpreter with numpy takes about 55 MB).
    (
        per_individual + per_individual / 10,
        rest + rest / 10 + (128 << 20),
    )
}

/// Estimated peak bytes of a run of `config` on `scenario` whose strategy holds
/// `strategy` bytes besides the population and the buffers.
pub fn estimate(config: &Config, scenario: &Scenario, strategy: u64) -> u64 {
    let (per, rest) = parts(config, scenario, strategy);
    (config.population as u64)
        .saturating_mul(per)
        .saturating_add(rest)
}

/// Refuse a run whose estimate exceeds [`MAX_MEMORY`], naming the population,
/// the tree's size and the largest population that would fit.
pub fn check(config: &Config, scenario: &Scenario, strategy: u64) -> Result<()> {
    let need = estimate(config, scenario, strategy);
    if need <= MAX_MEMORY {
        return Ok(());
    }
    let (per, rest) = parts(config, scenario, strategy);
    let fits = MAX_MEMORY.saturating_sub(rest) / per.max(1);
    let advice = if fits >= 2 {
        format!("a population of at most {fits} fits")
    } else {
        "no population fits: use a smaller tree".to_string()
    };
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    Err(config_error(
        "population",
        format!(
            "a population of {} on a tree of {} edges ({} leaves) would need about {:.1} GiB, \
             more than the {:.0} GiB a run may use; {advice}",
            config.population,
            scenario.tree.len(),
            scenario.tree.leaves().len(),
            gib(need),
            gib(MAX_MEMORY),
        ),
    ))
}
