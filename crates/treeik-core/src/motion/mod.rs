//! Motions: how a scenario's targets (and optionally its start point and
//! obstacle endpoints) move over time, read from a small text format
//! (docs/format.md, "Motion format"). A motion is checked against the scenario
//! it is used with ([`Motion::check_fits`]) and gives that scenario at any time
//! ([`Motion::scenario_at`]).

mod parse;
mod trajectory;

pub use crate::error::MotionErrorKind;
pub use parse::{parse_bytes, parse_file};
pub use trajectory::{Interpolation, Key, Trajectory};

use crate::error::{ParseError, ParseErrorKind};
use crate::geometry::Point;
use crate::scenario::Scenario;

/// Documented bounds on what a motion file may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotionLimits {
    /// Largest file accepted, in bytes.
    pub max_file_bytes: u64,
    /// Most moving parts (targets, start, obstacle endpoints).
    pub max_parts: usize,
    /// Most keyframes, all parts together.
    pub max_keyframes: usize,
}

impl MotionLimits {
    /// The limits treeik applies by default: 16 MiB, 300,000 moving parts,
    /// 1,000,000 keyframes.
    pub const DEFAULT: MotionLimits = MotionLimits {
        max_file_bytes: 16 * 1024 * 1024,
        max_parts: 300_000,
        max_keyframes: 1_000_000,
    };
}

impl Default for MotionLimits {
    fn default() -> Self {
        MotionLimits::DEFAULT
    }
}

/// Largest magnitude of a coordinate, radius or size in a motion file.
pub const MAX_COORDINATE: f64 = 1e9;
/// Longest duration (and latest keyframe time), seconds.
pub const MAX_DURATION: f64 = 1e9;
/// Shortest period of a periodic path (in magnitude), seconds.
pub const MIN_PERIOD: f64 = 1e-3;

/// Which end of an obstacle segment moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum End {
    /// The first point (`x1 y1`).
    First,
    /// The second point (`x2 y2`).
    Second,
}

/// A part of a scenario that a motion moves. Indices are 0-based here; the file
/// writes them 1-based (`target 1` is the first target line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Part {
    /// The target of the `i`-th leaf (left to right).
    Target(usize),
    /// The start point.
    Start,
    /// One end of the `i`-th obstacle segment of the file.
    ObstacleEnd(usize, End),
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Part::Target(i) => write!(f, "target {}", i + 1),
            Part::Start => write!(f, "start"),
            Part::ObstacleEnd(i, e) => write!(
                f,
                "obstacle {} {}",
                i + 1,
                if *e == End::First { 1 } else { 2 }
            ),
        }
    }
}

/// One moving part, its trajectory, and the line it was defined on.
#[derive(Debug, Clone, PartialEq)]
pub struct Moving {
    /// What moves.
    pub part: Part,
    /// How it moves.
    pub trajectory: Trajectory,
    /// The line of the file that names it.
    pub line: usize,
}

/// A parsed motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Where it came from (a file path or `<string>`).
    pub name: String,
    /// Length of the motion, seconds.
    pub duration: f64,
    /// Whether it repeats after `duration` (otherwise it holds its last position).
    pub looping: bool,
    /// The scenario it was written for, if the file names one (informational).
    pub scenario: Option<String>,
    /// The moving parts, in file order.
    pub moving: Vec<Moving>,
}

impl Motion {
    /// Parse motion text; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> crate::Result<Motion> {
        Ok(parse_bytes(text.as_bytes(), name, &MotionLimits::DEFAULT)?)
    }

    /// Read and parse a motion file.
    pub fn load(path: impl AsRef<std::path::Path>) -> crate::Result<Motion> {
        parse_file(path.as_ref(), &MotionLimits::DEFAULT)
    }

    /// The motion's own time for time `t`: `t` modulo the duration when it
    /// loops, else `t` clamped to `[0, duration]`. A non-finite `t` counts as 0.
    pub fn local_time(&self, t: f64) -> f64 {
        if !t.is_finite() {
            return 0.0;
        }
        if self.looping {
            let r = t.rem_euclid(self.duration);
            if r >= self.duration {
                0.0
            } else {
                r
            }
        } else {
            t.clamp(0.0, self.duration)
        }
    }

    /// Where `part` is at time `t`, if the motion moves it.
    pub fn position(&self, part: Part, t: f64) -> Option<Point> {
        let lt = self.local_time(t);
        self.moving
            .iter()
            .find(|m| m.part == part)
            .map(|m| m.trajectory.at(lt))
    }

    /// Check that the motion fits `scenario`: every target and obstacle it moves
    /// exists, and a moving start point stays on the board. The error names the
    /// motion file's line.
    pub fn check_fits(&self, scenario: &Scenario) -> Result<(), ParseError> {
        let at = |line: usize, kind: MotionErrorKind| ParseError {
            file: self.name.clone(),
            line,
            kind: ParseErrorKind::Motion(kind),
        };
        for m in &self.moving {
            match m.part {
                Part::Target(i) if i >= scenario.targets.len() => {
                    return Err(at(
                        m.line,
                        MotionErrorKind::NoSuchPart {
                            what: "target",
                            index: i + 1,
                            count: scenario.targets.len(),
                        },
                    ));
                }
                Part::ObstacleEnd(i, _) if i >= scenario.obstacles.len() => {
                    return Err(at(
                        m.line,
                        MotionErrorKind::NoSuchPart {
                            what: "obstacle",
                            index: i + 1,
                            count: scenario.obstacles.len(),
                        },
                    ));
                }
                Part::Start => {
                    let (x0, y0, x1, y1) = m.trajectory.bounds();
                    if x0 < 0.0 || y0 < 0.0 || x1 > scenario.width || y1 > scenario.height {
                        return Err(at(
                            m.line,
                            MotionErrorKind::StartLeavesBoard {
                                span: [x0, y0, x1, y1],
                                width: scenario.width,
                                height: scenario.height,
                            },
                        ));
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Move `scenario`'s parts to where they are at time `t`, in place. Parts the
    /// scenario does not have are skipped (see [`Motion::check_fits`]).
    pub fn apply(&self, scenario: &mut Scenario, t: f64) {
        let lt = self.local_time(t);
        for m in &self.moving {
            let p = m.trajectory.at(lt);
            match m.part {
                Part::Target(i) => {
                    if let Some(target) = scenario.targets.get_mut(i) {
                        *target = p;
                    }
                }
                Part::Start => scenario.start = p,
                Part::ObstacleEnd(i, end) => {
                    if let Some(s) = scenario.obstacles.get_mut(i) {
                        match end {
                            End::First => s.a = p,
                            End::Second => s.b = p,
                        }
                    }
                }
            }
        }
    }

    /// `scenario` with its parts where they are at time `t`.
    pub fn scenario_at(&self, scenario: &Scenario, t: f64) -> Scenario {
        let mut sc = scenario.clone();
        self.apply(&mut sc, t);
        sc
    }

    /// Whether the motion moves the start point or an obstacle (and so the
    /// obstacles' index or the limb's origin change from frame to frame).
    pub fn moves_geometry(&self) -> bool {
        self.moving
            .iter()
            .any(|m| !matches!(m.part, Part::Target(_)))
    }
}
