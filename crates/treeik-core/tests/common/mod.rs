//! Helpers shared by the integration tests.

use std::sync::Arc;
use treeik_core::{Config, Engine, Scenario};

/// A scenario parsed from bundled text.
#[allow(dead_code)] // not every test crate uses every helper
pub fn scenario(text: &str) -> Arc<Scenario> {
    Arc::new(Scenario::parse(text, "test").unwrap())
}

/// A preset's configuration with a small population, for quick runs.
#[allow(dead_code)]
pub fn small(preset: &str) -> Config {
    Config {
        population: 40,
        tournament: 4,
        ..Config::of_preset(preset).unwrap()
    }
}

/// What two runs must agree on to be the same run, generation by generation:
/// the counters and the bits of the best and mean scores (not the seconds).
#[allow(dead_code)]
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
