//! A tracking run's parameters: what a frame may spend ([`Budget`]) and the
//! rest of [`TrackConfig`], each checked against the tracking section of the
//! parameter table ([`crate::evolve::params::TRACK_PARAMETERS`]), which the
//! command line, the Python API and the workbench read their bounds from.

use crate::error::Result;
use crate::evaluate::Objective;
use crate::evolve::config::{config_error, Config};
use crate::evolve::params::{self, TRACK_PARAMETERS};
use crate::evolve::preset;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

pub use crate::evolve::params::{MAX_FRAME_EVALUATIONS, MAX_FRAME_MILLISECONDS};

/// What one frame may spend: a number of evaluations (reproducible) or a time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Budget {
    /// Pose evaluations per frame.
    pub evaluations: Option<u64>,
    /// Milliseconds per frame (results then depend on the machine's speed).
    pub milliseconds: Option<f64>,
}

impl Budget {
    /// `n` evaluations per frame.
    pub fn evaluations(n: u64) -> Budget {
        Budget {
            evaluations: Some(n),
            milliseconds: None,
        }
    }

    /// `ms` milliseconds per frame.
    pub fn milliseconds(ms: f64) -> Budget {
        Budget {
            evaluations: None,
            milliseconds: Some(ms),
        }
    }

    /// Exactly one of the two, within the table's range.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: Value| {
            params::find_track(name)
                .expect("the budget's parameters are in the table")
                .check(&v)
                .map(|_| ())
        };
        match (self.evaluations, self.milliseconds) {
            (Some(n), None) => check("budget_evals", Value::from(n)),
            (None, Some(ms)) => check(
                "budget_ms",
                serde_json::Number::from_f64(ms).map_or(Value::from(f64::MAX), Value::Number),
            ),
            _ => Err(config_error(
                "budget",
                "give either an evaluations budget or a milliseconds budget per frame, not both or neither",
            )),
        }
    }
}

impl std::fmt::Display for Budget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.evaluations, self.milliseconds) {
            (Some(n), _) => write!(f, "{n} evaluations"),
            (None, Some(ms)) => write!(f, "{ms} ms"),
            _ => write!(f, "no budget"),
        }
    }
}

/// A tracking run's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackConfig {
    /// The planner's name (`strategy` is its older name).
    #[serde(alias = "strategy")]
    pub planner: String,
    /// What each frame may spend.
    pub budget: Budget,
    /// Frames per second: frame `k` is at time `k / fps`.
    pub fps: f64,
    /// Joint-speed limit, degrees per second (None: [`DEFAULT_MAX_STEP`] a frame).
    pub max_joint_speed: Option<f64>,
    /// Population of the first frame's evolution stage (reached only with
    /// budgets of at least three times this many evaluations).
    pub population: usize,
    /// The preset whose operators breed that evolution stage.
    pub preset: String,
    /// The objective (as the fast preset: squared).
    pub objective: Objective,
    /// Whether the board's borders count as obstacles.
    pub walls: bool,
    /// Worker threads (None: all cores). Results do not depend on it.
    pub threads: Option<usize>,
}

/// The default planner.
pub const DEFAULT_PLANNER: &str = "predict";
/// The default budget: 100 evaluations per frame.
pub const DEFAULT_EVALUATIONS: u64 = 100;
/// The default frame rate.
pub const DEFAULT_FPS: f64 = 30.0;
/// The default population of the evolution stage.
pub const DEFAULT_POPULATION: usize = 16;
/// The default preset of the evolution stage.
pub const DEFAULT_PRESET: &str = "fast";
/// Largest joint turn per frame without a speed limit, degrees: half of what
/// counts as a jump (20 degrees), so that the tracker never jumps.
pub const DEFAULT_MAX_STEP: f64 = 10.0;

impl Default for TrackConfig {
    fn default() -> Self {
        TrackConfig {
            planner: DEFAULT_PLANNER.into(),
            budget: Budget::evaluations(DEFAULT_EVALUATIONS),
            fps: DEFAULT_FPS,
            max_joint_speed: None,
            population: DEFAULT_POPULATION,
            preset: DEFAULT_PRESET.into(),
            objective: Objective::Squared,
            walls: true,
            threads: None,
        }
    }
}

/// Every tracking parameter's default, as the table's values.
pub fn defaults() -> Map<String, Value> {
    let c = TrackConfig::default();
    c.to_map()
}

impl TrackConfig {
    /// The parameters as the table names them (`budget_evals`, `budget_ms`, ...).
    pub fn to_map(&self) -> Map<String, Value> {
        let mut m = Map::new();
        let num = |v: f64| serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number);
        m.insert("planner".into(), Value::from(self.planner.clone()));
        m.insert(
            "budget_evals".into(),
            self.budget.evaluations.map_or(Value::Null, Value::from),
        );
        m.insert(
            "budget_ms".into(),
            self.budget.milliseconds.map_or(Value::Null, num),
        );
        m.insert("fps".into(), num(self.fps));
        m.insert(
            "max_joint_speed".into(),
            self.max_joint_speed.map_or(Value::Null, num),
        );
        m.insert("population".into(), Value::from(self.population));
        m.insert("preset".into(), Value::from(self.preset.clone()));
        m.insert("objective".into(), Value::from(self.objective.name()));
        m.insert("walls".into(), Value::from(self.walls));
        m.insert(
            "threads".into(),
            self.threads.map_or(Value::Null, Value::from),
        );
        m
    }

    /// The defaults with `overrides` (table names; `strategy` is accepted for
    /// `planner`) applied and checked; an unknown name is refused with the list.
    pub fn from_map(overrides: &Map<String, Value>) -> Result<TrackConfig> {
        let mut m = defaults();
        let budget_given =
            overrides.contains_key("budget_evals") || overrides.contains_key("budget_ms");
        if budget_given {
            m.insert("budget_evals".into(), Value::Null);
        }
        for (k, v) in overrides {
            let key = if k == "strategy" {
                "planner"
            } else {
                k.as_str()
            };
            let p = params::find_track(key).ok_or_else(|| {
                config_error(
                    k,
                    format!(
                        "unknown tracking parameter; valid ones: {}",
                        TRACK_PARAMETERS
                            .iter()
                            .map(|p| p.name)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?;
            let v = if v.is_null() && !p.optional {
                m[key].clone()
            } else {
                p.check(v)?
            };
            m.insert(key.into(), v);
        }
        if m["budget_evals"].is_null() && m["budget_ms"].is_null() {
            m.insert("budget_evals".into(), Value::from(DEFAULT_EVALUATIONS));
        }
        let config = TrackConfig {
            planner: m["planner"].as_str().unwrap_or(DEFAULT_PLANNER).into(),
            budget: Budget {
                evaluations: m["budget_evals"].as_u64(),
                milliseconds: m["budget_ms"].as_f64(),
            },
            fps: m["fps"].as_f64().unwrap_or(DEFAULT_FPS),
            max_joint_speed: m["max_joint_speed"].as_f64(),
            population: m["population"]
                .as_u64()
                .unwrap_or(DEFAULT_POPULATION as u64) as usize,
            preset: m["preset"].as_str().unwrap_or(DEFAULT_PRESET).into(),
            objective: Objective::from_name(m["objective"].as_str().unwrap_or("squared"))?,
            walls: m["walls"].as_bool().unwrap_or(true),
            threads: m["threads"].as_u64().map(|t| t as usize),
        };
        config.validate()?;
        Ok(config)
    }

    /// Check every value against the table; the error names the field.
    pub fn validate(&self) -> Result<()> {
        self.budget.validate()?;
        for (k, v) in self.to_map() {
            if k == "budget_evals" || k == "budget_ms" {
                continue;
            }
            let p = params::find_track(&k).expect("every field is in the table");
            if v.is_null() && !p.optional {
                return Err(config_error(&k, "must be a finite number"));
            }
            p.check(&v)?;
        }
        self.breeding_config().map(|_| ())
    }

    /// Largest joint turn per frame, degrees: the speed limit over the frame
    /// rate, or [`DEFAULT_MAX_STEP`].
    pub fn max_step(&self) -> f64 {
        self.max_joint_speed
            .map_or(DEFAULT_MAX_STEP, |s| s / self.fps)
    }

    /// The configuration of the first frame's evolution stage: the preset's
    /// operators with this run's population, objective and walls.
    pub fn breeding_config(&self) -> Result<Config> {
        let mut c = Config::of_preset(preset::find(&self.preset)?.name)?;
        c.population = self.population;
        // A preset's tournament shrinks with a smaller population.
        c.tournament = c.tournament.min(self.population.max(2));
        c.objective = self.objective;
        c.walls = self.walls;
        c.threads = self.threads;
        c.validated()
    }
}
