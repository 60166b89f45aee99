//! Run parameters. What each means, its bounds and its help line live in the
//! parameter table ([`super::params`], which also holds [`Config::validate`]);
//! the values of each preset in the preset registry ([`super::preset`], which
//! also holds [`Config::of_preset`] and `Config::default`). This module is a
//! leaf: the operators, the problem and the strategies read a `Config`
//! without depending on the registries.

use crate::error::Error;
use crate::evaluate::Objective;
use serde::{Deserialize, Serialize};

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
    /// The preset the defaults came from; it also names the strategy.
    pub preset: String,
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

impl Config {
    /// The configuration as a JSON object.
    pub fn to_json_map(&self) -> serde_json::Map<String, serde_json::Value> {
        match serde_json::to_value(self).expect("config serialises") {
            serde_json::Value::Object(m) => m,
            _ => unreachable!("a config serialises as an object"),
        }
    }
}
