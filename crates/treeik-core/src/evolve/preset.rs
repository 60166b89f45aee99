//! The preset registry: a preset is a name that gives a configuration and a
//! strategy together. This is the only place that knows which strategy and
//! which defaults a preset stands for.

use super::config::Config;
use super::registry::{self, Entry};
use super::strategy::{self, Strategy};
use crate::error::Result;
use crate::evaluate::Objective;

/// What a preset stands for.
pub struct Spec {
    /// The strategy it runs (a name of [`strategy::REGISTRY`]).
    pub strategy: &'static str,
    /// Its parameters.
    pub config: fn() -> Config,
}

/// Every preset; the first is the default.
pub const REGISTRY: &[Entry<Spec>] = &[
    Entry {
        name: "fast",
        aliases: &[],
        help: "exact construction plus memetic refinement (the default)",
        build: Spec {
            strategy: "fast",
            config: fast,
        },
    },
    Entry {
        name: "report",
        aliases: &["seed"],
        help: "the 2012 report's algorithm with the original program's defaults ('seed' is an older name)",
        build: Spec {
            strategy: "report",
            config: report,
        },
    },
];

/// The name of the default preset.
pub const DEFAULT: &str = "fast";

/// The report's algorithm with the original program's defaults.
fn report() -> Config {
    Config {
        preset: "report".into(),
        population: 500,
        infeasible_share: 0.1,
        mutation: "one-depth".into(),
        mutation_chance: 0.5,
        mutation_angle: 36.0,
        generations_per_level: 100,
        crossover: "random-child".into(),
        crossover_paths: None,
        tournament: 20,
        direct_inheritance: 0.4,
        objective: Objective::Linear,
        selection: "idea".into(),
        walls: true,
        threads: None,
    }
}

/// The `fast` preset's parameters.
fn fast() -> Config {
    Config {
        preset: "fast".into(),
        population: 60,
        infeasible_share: 0.2,
        mutation: "random-subtree".into(),
        mutation_chance: 0.9,
        mutation_angle: 20.0,
        tournament: 4,
        direct_inheritance: 0.4,
        objective: Objective::Squared,
        ..report()
    }
}

impl Default for Config {
    /// The original program's defaults (the `report` preset).
    fn default() -> Self {
        report()
    }
}

impl Config {
    /// The parameters of the preset called `name` (or an alias of it).
    pub fn of_preset(name: &str) -> Result<Config> {
        config(name)
    }
}

/// Every preset's name.
pub fn names() -> Vec<&'static str> {
    registry::names(REGISTRY)
}

/// The preset called `name` (or an alias), or an error listing the valid names.
pub fn find(name: &str) -> Result<&'static Entry<Spec>> {
    registry::find(REGISTRY, "preset", "preset", name)
}

/// The parameters of the preset called `name`.
pub fn config(name: &str) -> Result<Config> {
    Ok((find(name)?.build.config)())
}

/// The configuration and a fresh strategy of the preset called `name`.
pub fn build(name: &str) -> Result<(Config, Box<dyn Strategy>)> {
    let entry = find(name)?;
    Ok((
        (entry.build.config)(),
        strategy::by_name(entry.build.strategy)?,
    ))
}

/// A fresh instance of the strategy the preset called `name` runs.
pub fn strategy(name: &str) -> Result<Box<dyn Strategy>> {
    strategy::by_name(find(name)?.build.strategy)
}
