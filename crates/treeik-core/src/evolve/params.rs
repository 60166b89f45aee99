//! The parameter table: every run parameter's name, type, bounds and help line,
//! in one place. Config validation is driven by it, the binding exports it to
//! Python (where the CLI flags, the workbench's form and the sweep spec are
//! generated from it) and docs/algorithm.md's table is generated from it. The
//! defaults come from the presets ([`super::preset`]).

use super::config::{config_error, Config};
use super::preset;
use super::{crossover, mutation, selection};
use crate::error::Result;
use crate::error::{cut, num};
use crate::evaluate::Objective;
use serde_json::{Map, Value};

/// The type of a parameter's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A whole number.
    Int,
    /// A number (whole numbers accepted).
    Float,
    /// `true` or `false`.
    Bool,
    /// One of the names of a registry (aliases accepted and replaced by the name).
    Choice(Registry),
    /// A list of subtree paths.
    Paths,
}

impl Kind {
    /// The type's name in the exported table.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Int => "int",
            Kind::Float => "float",
            Kind::Bool => "bool",
            Kind::Choice(_) => "choice",
            Kind::Paths => "paths",
        }
    }
}

/// The registry a choice parameter's names come from. A new choice parameter names its
/// registry here, so the checks below cannot fall back to another registry's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Registry {
    /// The mutation operators ([`mutation::names`]).
    Mutation,
    /// The crossover operators ([`crossover::names`]).
    Crossover,
    /// The survivor selections ([`selection::names`]).
    Selection,
    /// The score functions ([`Objective::NAMES`]).
    Objective,
    /// The tracker's planners ([`crate::track::registry::names`]).
    Planner,
    /// The presets ([`preset::names`]).
    Preset,
}

impl Registry {
    /// The names this registry accepts, in order.
    pub fn names(self) -> Vec<&'static str> {
        match self {
            Registry::Mutation => mutation::names(),
            Registry::Crossover => crossover::names(),
            Registry::Selection => selection::names(),
            Registry::Objective => Objective::NAMES.to_vec(),
            Registry::Planner => crate::track::registry::names(),
            Registry::Preset => preset::names(),
        }
    }

    /// The name this registry stores for `name` (aliases replaced); an unknown name is refused
    /// with the valid list.
    pub fn canonical(self, name: &str) -> Result<&'static str> {
        match self {
            Registry::Mutation => mutation::canonical(name),
            Registry::Crossover => crossover::canonical(name),
            Registry::Selection => selection::canonical(name),
            Registry::Objective => Objective::from_name(name).map(Objective::name),
            Registry::Planner => Ok(crate::track::registry::planner(name)?.name()),
            Registry::Preset => Ok(preset::find(name)?.name),
        }
    }
}

/// One run parameter.
#[derive(Debug, Clone, Copy)]
pub struct Parameter {
    /// Key of the configuration JSON; the CLI flag is `--name-with-dashes`.
    pub name: &'static str,
    /// Type of the value.
    pub kind: Kind,
    /// Whether `null` (none) is a valid value.
    pub optional: bool,
    /// Smallest value (numbers).
    pub minimum: Option<f64>,
    /// Largest value (numbers).
    pub maximum: Option<f64>,
    /// Whether the minimum itself is excluded.
    pub exclusive_minimum: bool,
    /// One line on what it does.
    pub help: &'static str,
}

/// Largest population accepted.
pub const MAX_POPULATION: usize = 1_000_000;
/// Most worker threads accepted.
pub const MAX_THREADS: usize = 1024;

const fn param(name: &'static str, kind: Kind, help: &'static str) -> Parameter {
    Parameter {
        name,
        kind,
        optional: false,
        minimum: None,
        maximum: None,
        exclusive_minimum: false,
        help,
    }
}

const fn number(
    name: &'static str,
    kind: Kind,
    minimum: f64,
    maximum: f64,
    help: &'static str,
) -> Parameter {
    Parameter {
        minimum: Some(minimum),
        maximum: Some(maximum),
        ..param(name, kind, help)
    }
}

/// Every parameter, in the documented order (the order of the config JSON).
pub const PARAMETERS: &[Parameter] = &[
    number("population", Kind::Int, 2.0, MAX_POPULATION as f64,
        "population size N: individuals kept each generation, and children bred per generation"),
    number("infeasible_share", Kind::Float, 0.0, 1.0,
        "share of the N places reserved for infeasible individuals (IDEA's alpha); either group fills in if the other runs short"),
    param("mutation", Kind::Choice(Registry::Mutation),
        "mutation operator applied to every child after crossover"),
    number("mutation_chance", Kind::Float, 0.0, 1.0,
        "mutation probability p_mut: per angle (uniform), per subtree at the chosen depth (one-depth), per child (random-subtree)"),
    Parameter {
        exclusive_minimum: true,
        ..number("mutation_angle", Kind::Float, 0.0, 360.0,
            "largest turn alpha, degrees: one-depth turns by U[-alpha, alpha], random-subtree by a log-uniform step up to alpha; uniform ignores it")
    },
    number("generations_per_level", Kind::Int, 1.0, u32::MAX as f64,
        "one-depth: generations before the mutated depth moves one tree level deeper (other mutations ignore it)"),
    param("crossover", Kind::Choice(Registry::Crossover),
        "crossover operator: how each crossed subtree of a child is rebuilt from a sample of tournament parents"),
    Parameter {
        optional: true,
        ..param("crossover_paths", Kind::Paths,
            "subtrees crossover rebuilds, named by their root edge's path (none: the first branching level, the root edges L and R)")
    },
    number("tournament", Kind::Int, 2.0, MAX_POPULATION as f64,
        "sample size T drawn for each child (at most the population); its best member on a subtree is the first parent"),
    number("direct_inheritance", Kind::Float, 0.0, 1.0,
        "random-child: probability that a crossed subtree is copied whole from the sample's best on it instead of blended (best-child ignores it)"),
    param("objective", Kind::Choice(Registry::Objective),
        "score of a pose: linear (sum of leaf-to-target distances) or squared (sum of their squares)"),
    param("selection", Kind::Choice(Registry::Selection),
        "survivor selection: how the infeasible survivors are ranked ('seed' is an older name of idea)"),
    param("walls", Kind::Bool, "whether the board's four borders count as obstacles"),
    Parameter {
        optional: true,
        ..number("threads", Kind::Int, 1.0, MAX_THREADS as f64,
            "worker threads (none: all cores); results do not depend on it")
    },
];

/// Most evaluations a tracker's frame may be given.
pub const MAX_FRAME_EVALUATIONS: u64 = 1_000_000_000;
/// Most milliseconds a tracker's frame may be given.
pub const MAX_FRAME_MILLISECONDS: f64 = 3_600_000.0;
/// Most frames per second.
pub const MAX_FPS: f64 = 1000.0;
/// Largest population of a tracker's evolution stage.
pub const MAX_TRACK_POPULATION: usize = 10_000;
/// Fastest joint-speed limit, degrees per second.
pub const MAX_JOINT_SPEED: f64 = 1e6;

/// Every tracking parameter (`treeik track`, `treeik.Tracker`, the
/// workbench's Track mode), in the documented order. `objective`, `walls` and
/// `threads` mean what they mean for a run.
pub const TRACK_PARAMETERS: &[Parameter] = &[
    param("planner", Kind::Choice(Registry::Planner),
        "where each frame's search starts: restart, warm or predict ('strategy' is the older name of this parameter)"),
    Parameter {
        optional: true,
        ..number("budget_evals", Kind::Int, 1.0, MAX_FRAME_EVALUATIONS as f64,
            "pose evaluations per frame (reproducible); none: the milliseconds budget, or 100 if neither is given")
    },
    Parameter {
        optional: true,
        exclusive_minimum: true,
        ..number("budget_ms", Kind::Float, 0.0, MAX_FRAME_MILLISECONDS,
            "milliseconds per frame instead of evaluations (results then depend on the machine's speed)")
    },
    Parameter {
        exclusive_minimum: true,
        ..number("fps", Kind::Float, 0.0, MAX_FPS, "frames per second: frame k is at time k / fps")
    },
    Parameter {
        optional: true,
        exclusive_minimum: true,
        ..number("max_joint_speed", Kind::Float, 0.0, MAX_JOINT_SPEED,
            "joint-speed limit, degrees per second: no joint turns by more than max_joint_speed / fps in a frame (none: 10 degrees a frame)")
    },
    number("population", Kind::Int, 2.0, MAX_TRACK_POPULATION as f64,
        "population of the first frame's evolution stage (reached only with budgets of at least three times this many evaluations)"),
    param("preset", Kind::Choice(Registry::Preset),
        "the preset whose operators breed the first frame's evolution stage"),
    PARAMETERS[10],
    PARAMETERS[12],
    PARAMETERS[13],
];

/// The tracking parameter called `name`.
pub fn find_track(name: &str) -> Option<&'static Parameter> {
    TRACK_PARAMETERS.iter().find(|p| p.name == name)
}

/// The parameter called `name`.
pub fn find(name: &str) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.name == name)
}

/// Every parameter's name, in order.
pub fn names() -> Vec<&'static str> {
    PARAMETERS.iter().map(|p| p.name).collect()
}

impl Parameter {
    /// The names a choice parameter accepts (its registry's names, in order).
    pub fn choices(&self) -> Option<Vec<&'static str>> {
        match self.kind {
            Kind::Choice(registry) => Some(registry.names()),
            _ => None,
        }
    }

    /// The range as text: `[0, 1]`, `(0, 360]`, `2..1000000`.
    pub fn range_text(&self) -> Option<String> {
        let (lo, hi) = (self.minimum?, self.maximum?);
        Some(match self.kind {
            Kind::Int => format!("{lo}..{hi}"),
            _ => format!(
                "{}{lo}, {hi}]",
                if self.exclusive_minimum { "(" } else { "[" }
            ),
        })
    }

    /// The default of every preset, in registry order.
    pub fn defaults(&self) -> Vec<(&'static str, Value)> {
        preset::REGISTRY
            .iter()
            .map(|e| {
                let cfg = serde_json::to_value((e.build.config)()).expect("config serialises");
                (e.name, cfg[self.name].clone())
            })
            .collect()
    }

    /// Check `value` against the parameter's type and bounds; returns the value
    /// to store (a whole number as a float for a float parameter, an alias
    /// replaced by its name). The error names the parameter.
    pub fn check(&self, value: &Value) -> Result<Value> {
        let err = |m: String| config_error(self.name, m);
        if value.is_null() {
            return if self.optional {
                Ok(Value::Null)
            } else {
                Err(err("must be given (it has no 'none' value)".into()))
            };
        }
        match self.kind {
            Kind::Int => {
                let v = value
                    .as_u64()
                    .filter(|_| !value.is_boolean())
                    .ok_or_else(|| err(format!("must be a whole number, got {}", shown(value))))?;
                if self.minimum.is_some_and(|m| (v as f64) < m)
                    || self.maximum.is_some_and(|m| (v as f64) > m)
                {
                    return Err(err(format!(
                        "must be between {} and {}, got {v}",
                        self.minimum.unwrap_or(0.0),
                        self.maximum.unwrap_or(f64::INFINITY)
                    )));
                }
                Ok(Value::from(v))
            }
            Kind::Float => {
                let v = value
                    .as_f64()
                    .ok_or_else(|| err(format!("must be a number, got {}", shown(value))))?;
                let low = self.minimum.is_some_and(|m| {
                    if self.exclusive_minimum {
                        v <= m
                    } else {
                        v < m
                    }
                });
                if !v.is_finite() || low || self.maximum.is_some_and(|m| v > m) {
                    return Err(err(format!(
                        "must be in {}, got {}",
                        self.range_text().unwrap_or_else(|| "range".into()),
                        num(v)
                    )));
                }
                Ok(Value::from(v))
            }
            Kind::Bool => match value {
                Value::Bool(_) => Ok(value.clone()),
                _ => Err(err(format!("must be true or false, got {}", shown(value)))),
            },
            Kind::Choice(registry) => {
                let name = value.as_str().ok_or_else(|| {
                    err(format!(
                        "must be a name ({}), got {}",
                        registry.names().join(", "),
                        shown(value)
                    ))
                })?;
                Ok(Value::from(registry.canonical(name)?))
            }
            Kind::Paths => {
                let list = value.as_array().filter(|a| a.iter().all(Value::is_string));
                let list = list.ok_or_else(|| {
                    err(format!(
                        "must be a list of subtree paths such as [\"L\", \"R\"], got {}",
                        shown(value)
                    ))
                })?;
                if list.is_empty() {
                    return Err(err("must list at least one subtree path".into()));
                }
                Ok(value.clone())
            }
        }
    }
}

/// A JSON value as a message quotes it: cut to 40 characters, a number in bounded form.
fn shown(value: &Value) -> String {
    match value.as_f64() {
        Some(x) if value.is_f64() => num(x),
        _ => cut(&value.to_string()).into_owned(),
    }
}

/// Check every field of `map` (a serialised [`Config`]) against the table and
/// put back the stored values; then the rules between fields.
fn normalise(map: &mut Map<String, Value>) -> Result<Config> {
    let preset = map
        .get("preset")
        .and_then(Value::as_str)
        .ok_or_else(|| config_error("preset", "must be a preset name"))?;
    let preset = preset::find(preset)?.name;
    map.insert("preset".into(), Value::from(preset));
    for p in PARAMETERS {
        let v = map.get(p.name).cloned().unwrap_or(Value::Null);
        map.insert(p.name.into(), p.check(&v)?);
    }
    let config: Config = serde_json::from_value(Value::Object(map.clone()))
        .map_err(|e| config_error("parameters", e.to_string()))?;
    if config.tournament > config.population {
        return Err(config_error(
            "tournament",
            format!(
                "tournament size {} is larger than the population {}",
                config.tournament, config.population
            ),
        ));
    }
    Ok(config)
}

impl Config {
    /// Check every value against the parameter table; the error names the field.
    pub fn validate(&self) -> Result<()> {
        self.validated().map(|_| ())
    }

    /// The config checked, with older names (aliases) replaced by the current ones.
    pub fn validated(&self) -> Result<Config> {
        validated(self)
    }
}

/// `config` checked against the table, with aliases replaced by their names.
pub fn validated(config: &Config) -> Result<Config> {
    let mut map = match serde_json::to_value(config).expect("config serialises") {
        Value::Object(m) => m,
        _ => unreachable!("a config serialises as an object"),
    };
    normalise(&mut map)
}

/// The preset's parameters with `overrides` applied and checked. A `null`
/// override keeps the preset's value; an unknown name is refused with the
/// valid list; a `preset` key must name the same preset.
pub fn config_from(preset_name: &str, overrides: &Map<String, Value>) -> Result<Config> {
    let entry = preset::find(preset_name)?;
    let mut map = match serde_json::to_value((entry.build.config)()).expect("config serialises") {
        Value::Object(m) => m,
        _ => unreachable!("a config serialises as an object"),
    };
    for (k, v) in overrides {
        if k == "preset" {
            let other = v.as_str().map(preset::find).transpose()?;
            if other.is_some_and(|o| o.name != entry.name) {
                return Err(config_error(
                    "preset",
                    format!("{} differs from the preset \"{}\"", shown(v), entry.name),
                ));
            }
            continue;
        }
        let p = find(k).ok_or_else(|| {
            config_error(
                k,
                format!(
                    "unknown parameter; valid ones: preset, {}",
                    names().join(", ")
                ),
            )
        })?;
        if v.is_null() {
            // null is a value only where the table allows none; elsewhere omit the key.
            if !p.optional {
                return Err(config_error(
                    k,
                    "must not be null (leave it out to keep the preset's value)",
                ));
            }
            map.insert(k.clone(), Value::Null);
        } else {
            map.insert(k.clone(), p.check(v)?);
        }
    }
    normalise(&mut map)
}
