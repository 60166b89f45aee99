//! Run parameters, their validation, and the presets.

use crate::error::{Error, Result};
use crate::evaluate::Objective;
use serde::{Deserialize, Serialize};

/// A named set of defaults (and, for `fast`, a different stepping strategy).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The report's algorithm with the original program's defaults.
    Seed,
    /// Exact construction plus memetic refinement (the default).
    Fast,
}

impl Preset {
    /// Every preset's name.
    pub const NAMES: [&'static str; 2] = ["fast", "seed"];

    /// The preset's name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Seed => "seed",
            Preset::Fast => "fast",
        }
    }

    /// The preset called `name`, or an error listing the valid names.
    pub fn from_name(name: &str) -> Result<Preset> {
        match name {
            "seed" => Ok(Preset::Seed),
            "fast" => Ok(Preset::Fast),
            _ => Err(config_error(
                "preset",
                format!(
                    "unknown preset \"{name}\"; choose one of: {}",
                    Preset::NAMES.join(", ")
                ),
            )),
        }
    }

    /// The preset's parameters.
    pub fn config(self) -> Config {
        match self {
            Preset::Seed => Config::default(),
            Preset::Fast => Config {
                preset: Preset::Fast,
                population: 60,
                infeasible_share: 0.2,
                mutation: "random-subtree".into(),
                mutation_chance: 0.9,
                mutation_angle: 20.0,
                tournament: 4,
                direct_inheritance: 0.4,
                objective: Objective::Squared,
                ..Config::default()
            },
        }
    }
}

pub(crate) fn config_error(field: &str, message: impl Into<String>) -> Error {
    Error::Config {
        field: field.into(),
        message: message.into(),
    }
}

/// Every parameter of a run. Field names are the keys of the configuration JSON
/// and, with `-` for `_`, the CLI flags.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Preset the defaults came from, and the stepping strategy.
    pub preset: Preset,
    /// Population size N.
    pub population: usize,
    /// Share of the population kept for infeasible individuals (IDEA's alpha).
    pub infeasible_share: f64,
    /// Mutation operator name.
    pub mutation: String,
    /// Mutation chance p_mut.
    pub mutation_chance: f64,
    /// Mutation angle alpha, degrees.
    pub mutation_angle: f64,
    /// Generations per tree level for `one-depth`.
    pub generations_per_level: u32,
    /// Crossover operator name.
    pub crossover: String,
    /// Subtrees crossed (default: the first branching level, `L` and `R`).
    pub crossover_paths: Option<Vec<String>>,
    /// Tournament (sample) size T.
    pub tournament: usize,
    /// Direct inheritance probability p_direct (random-child).
    pub direct_inheritance: f64,
    /// Objective.
    pub objective: Objective,
    /// Selection name.
    pub selection: String,
    /// Whether the board's borders count as obstacles.
    pub walls: bool,
    /// Worker threads (None: all cores). Results do not depend on it.
    pub threads: Option<usize>,
}

impl Default for Config {
    /// The original program's defaults (the `seed` preset).
    fn default() -> Self {
        Config {
            preset: Preset::Seed,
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
            selection: "seed".into(),
            walls: true,
            threads: None,
        }
    }
}

/// Largest population accepted.
pub const MAX_POPULATION: usize = 1_000_000;

impl Config {
    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let unit = |field: &str, v: f64| {
            if v.is_finite() && (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(config_error(
                    field,
                    format!("must be between 0 and 1, got {v}"),
                ))
            }
        };
        if self.population < 2 || self.population > MAX_POPULATION {
            return Err(config_error(
                "population",
                format!(
                    "must be between 2 and {MAX_POPULATION}, got {}",
                    self.population
                ),
            ));
        }
        unit("infeasible_share", self.infeasible_share)?;
        unit("mutation_chance", self.mutation_chance)?;
        unit("direct_inheritance", self.direct_inheritance)?;
        if !(self.mutation_angle.is_finite()
            && self.mutation_angle > 0.0
            && self.mutation_angle <= 360.0)
        {
            return Err(config_error(
                "mutation_angle",
                format!("must be in (0, 360] degrees, got {}", self.mutation_angle),
            ));
        }
        if self.generations_per_level == 0 {
            return Err(config_error("generations_per_level", "must be at least 1"));
        }
        if self.tournament < 2 {
            return Err(config_error(
                "tournament",
                format!("must be at least 2, got {}", self.tournament),
            ));
        }
        if self.tournament > self.population {
            return Err(config_error(
                "tournament",
                format!(
                    "tournament size {} is larger than the population {}",
                    self.tournament, self.population
                ),
            ));
        }
        if let Some(t) = self.threads {
            if t == 0 || t > 1024 {
                return Err(config_error(
                    "threads",
                    format!("must be between 1 and 1024, got {t}"),
                ));
            }
        }
        super::crossover::by_name(&self.crossover)?;
        super::mutation::by_name(&self.mutation)?;
        super::selection::by_name(&self.selection)?;
        Ok(())
    }
}
