//! Helpers shared by the integration tests.

use treeik_core::Engine;

/// What two runs must agree on to be the same run, generation by generation:
/// the counters and the bits of the best and mean scores (not the seconds).
pub fn trace(e: &Engine) -> Vec<(u64, u64, u64, u64)> {
    e.history()
        .iter()
        .map(|s| {
            (
                s.generation,
                s.evaluations,
                s.best_score.to_bits(),
                s.mean_score.to_bits(),
            )
        })
        .collect()
}
