//! Reading motion files (docs/format.md, "Motion format"), with the scenario
//! reader's habits: comments, blank lines, CRLF, a BOM, tabs and decimal commas
//! are accepted; everything else wrong is refused with `FILE:LINE: message`.

use super::trajectory::{Interpolation, Key, Trajectory};
use super::{End, Motion, MotionLimits, Moving, Part, MAX_COORDINATE, MAX_DURATION, MIN_PERIOD};
use crate::error::MotionErrorKind as M;
use crate::error::{ParseError, ParseErrorKind as K};
use crate::geometry::Point;
use crate::scenario::{number, prologue, read_regular};
use std::collections::HashMap;
use std::path::Path;

/// Read and parse the motion file at `path` within `limits`.
pub fn parse_file(path: &Path, limits: &MotionLimits) -> crate::Result<Motion> {
    let name = path.display().to_string();
    // Only a regular file, read with a counted bound (a FIFO or a device is refused, never blocks).
    let bytes = match read_regular(path, limits.max_file_bytes, &name)? {
        Ok(bytes) => bytes,
        Err(bytes) => {
            return Err(ParseError {
                file: name,
                line: 1,
                kind: K::FileTooLarge {
                    bytes,
                    limit: limits.max_file_bytes,
                },
            }
            .into())
        }
    };
    Ok(parse_bytes(&bytes, &name, limits)?)
}

/// The words that may start a directive line.
const DIRECTIVES: &str = "duration, loop, scenario, target, start, obstacle";
/// The kinds of path a moving part may follow.
const PATH_KINDS: &str = "circle, figure-eight, keys";

/// A moving part whose trajectory is complete once the whole file is read.
struct Pending {
    part: Part,
    line: usize,
    path: PendingPath,
}

/// A closed-form path, or keyframes (with their lines) to check and build at the end.
enum PendingPath {
    Ready(Trajectory),
    Keys(Interpolation, Vec<Key>, Vec<usize>),
}

/// Whether a first token is meant as a number (so the line is a keyframe).
fn numeric(token: &str) -> bool {
    let b = token.as_bytes()[0];
    b.is_ascii_digit()
        || matches!(b, b'+' | b'-' | b'.' | b',')
        || !matches!(number(token, ""), Err(K::NotANumber { .. }))
}

/// Parse motion bytes; `name` is used in error messages.
pub fn parse_bytes(bytes: &[u8], name: &str, limits: &MotionLimits) -> Result<Motion, ParseError> {
    let err = |line: usize, kind: K| ParseError {
        file: name.to_string(),
        line,
        kind,
    };
    let bytes = prologue(bytes, name, limits.max_file_bytes)?;

    let mut duration: Option<(f64, usize)> = None;
    let mut looping: Option<usize> = None;
    let mut scenario: Option<(String, usize)> = None;
    let mut pending: Vec<Pending> = Vec::new();
    let mut seen: HashMap<Part, usize> = HashMap::new();
    let mut keyframes = 0usize;
    // Whether keyframe lines may follow: right after a `keys` line or a keyframe.
    let mut open = false;
    let mut last_line = 0;

    for (idx, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let ln = idx + 1;
        last_line = ln;
        let trimmed = raw.trim_ascii();
        if trimmed.is_empty() || trimmed[0] == b'#' {
            continue;
        }
        let text = std::str::from_utf8(trimmed).map_err(|_| err(ln, K::NotText))?;
        let tokens: Vec<&str> = text.split_ascii_whitespace().collect();
        let n = tokens.len();
        let at = |kind: K| err(ln, kind);
        let motion = |kind: M| err(ln, K::Motion(kind));
        let num = |i: usize, field: &'static str| number(tokens[i], field).map_err(|k| err(ln, k));
        // A number within `limit` in magnitude (coordinates, sizes).
        let bounded = |i: usize, field: &'static str, lo: f64, expected: &'static str| {
            let v = num(i, field)?;
            if v < lo || v.abs() > MAX_COORDINATE {
                return Err(motion(M::OutOfRange {
                    field,
                    value: v,
                    expected,
                }));
            }
            Ok(v)
        };
        let first = tokens[0];

        if numeric(first) {
            let block = match pending.last_mut() {
                Some(Pending {
                    path: PendingPath::Keys(_, keys, lines),
                    ..
                }) if open => (keys, lines),
                _ => return Err(motion(M::StrayKeyframe)),
            };
            if n != 3 {
                return Err(at(K::FieldCount {
                    what: "keyframe line (t x y)",
                    expected: 3,
                    found: n,
                }));
            }
            let time = num(0, "keyframe time")?;
            if !(0.0..=MAX_DURATION).contains(&time) {
                return Err(motion(M::OutOfRange {
                    field: "keyframe time",
                    value: time,
                    expected: "in [0, 1e9] seconds",
                }));
            }
            let x = bounded(1, "keyframe x", -MAX_COORDINATE, "within ±1e9")?;
            let y = bounded(2, "keyframe y", -MAX_COORDINATE, "within ±1e9")?;
            if let Some(prev) = block.0.last() {
                if time <= prev.time {
                    return Err(motion(M::KeyframeOrder {
                        time,
                        previous: prev.time,
                    }));
                }
            }
            if keyframes >= limits.max_keyframes {
                return Err(at(K::TooMany {
                    what: "keyframes",
                    limit: limits.max_keyframes,
                }));
            }
            keyframes += 1;
            block.0.push(Key {
                time,
                point: Point::new(x, y),
            });
            block.1.push(ln);
            continue;
        }

        // A directive closes the keys block before it.
        if open {
            close_keys(&pending, name)?;
            open = false;
        }
        let once = |slot: Option<usize>, what: &str| match slot {
            Some(first_line) => Err(motion(M::Repeated {
                what: what.into(),
                first_line,
            })),
            None => Ok(()),
        };
        let (part, rest) = match first {
            "duration" => {
                if n != 2 {
                    return Err(at(K::FieldCount {
                        what: "duration line (duration SECONDS)",
                        expected: 2,
                        found: n,
                    }));
                }
                once(duration.map(|d| d.1), "duration")?;
                let d = num(1, "duration")?;
                if !(d > 0.0 && d <= MAX_DURATION) {
                    return Err(motion(M::OutOfRange {
                        field: "duration",
                        value: d,
                        expected: "in (0, 1e9] seconds",
                    }));
                }
                duration = Some((d, ln));
                continue;
            }
            "loop" => {
                if n != 1 {
                    return Err(at(K::FieldCount {
                        what: "loop line (the word loop alone)",
                        expected: 1,
                        found: n,
                    }));
                }
                once(looping, "loop")?;
                looping = Some(ln);
                continue;
            }
            "scenario" => {
                if n != 2 {
                    return Err(at(K::FieldCount {
                        what: "scenario line (scenario NAME)",
                        expected: 2,
                        found: n,
                    }));
                }
                once(scenario.as_ref().map(|s| s.1), "scenario")?;
                scenario = Some((tokens[1].to_string(), ln));
                continue;
            }
            "target" | "obstacle" => {
                let what = if first == "target" {
                    "target"
                } else {
                    "obstacle"
                };
                let prefix = if what == "target" { 2 } else { 3 };
                if n <= prefix {
                    return Err(at(K::FieldCount {
                        what: if what == "target" {
                            "target line (target N, then circle, figure-eight or keys)"
                        } else {
                            "obstacle line (obstacle N 1|2, then circle, figure-eight or keys)"
                        },
                        expected: prefix + 1,
                        found: n,
                    }));
                }
                let index = match tokens[1].parse::<usize>() {
                    Ok(i) if i >= 1 => i - 1,
                    _ => {
                        return Err(motion(M::BadIndex {
                            what,
                            token: tokens[1].into(),
                        }))
                    }
                };
                let part = if what == "target" {
                    Part::Target(index)
                } else {
                    let end = match tokens[2] {
                        "1" => End::First,
                        "2" => End::Second,
                        w => {
                            return Err(motion(M::UnknownWord {
                                what: "obstacle end",
                                word: w.into(),
                                expected: "1 (x1 y1), 2 (x2 y2)",
                            }))
                        }
                    };
                    Part::ObstacleEnd(index, end)
                };
                (part, &tokens[prefix..])
            }
            "start" => {
                if n < 2 {
                    return Err(at(K::FieldCount {
                        what: "start line (start, then circle, figure-eight or keys)",
                        expected: 2,
                        found: n,
                    }));
                }
                (Part::Start, &tokens[1..])
            }
            w => {
                return Err(motion(M::UnknownWord {
                    what: "directive",
                    word: w.into(),
                    expected: DIRECTIVES,
                }))
            }
        };
        if let Some(&first_line) = seen.get(&part) {
            return Err(motion(M::Repeated {
                what: part.to_string(),
                first_line,
            }));
        }
        if pending.len() >= limits.max_parts {
            return Err(at(K::TooMany {
                what: "moving parts",
                limit: limits.max_parts,
            }));
        }
        // The path's fields start at `off` in `tokens`.
        let off = n - rest.len();
        let count = |what: &'static str, lo: usize, hi: usize| {
            if rest.len() < lo || rest.len() > hi {
                Err(at(K::FieldCount {
                    what,
                    expected: if rest.len() < lo { lo } else { hi },
                    found: rest.len(),
                }))
            } else {
                Ok(())
            }
        };
        let coord =
            |i: usize, field: &'static str| bounded(off + i, field, -MAX_COORDINATE, "within ±1e9");
        let size = |i: usize, field: &'static str| bounded(off + i, field, 0.0, "in [0, 1e9]");
        let period = |i: usize| {
            let p = num(off + i, "period")?;
            if !(p.abs() >= MIN_PERIOD && p.abs() <= MAX_DURATION) {
                return Err(motion(M::OutOfRange {
                    field: "period",
                    value: p,
                    expected:
                        "between 0.001 and 1e9 seconds in magnitude (negative: the other way round)",
                }));
            }
            Ok(p)
        };
        let phase = |i: usize| {
            if rest.len() <= i {
                return Ok(0.0);
            }
            let v = num(off + i, "phase")?;
            if v.abs() > MAX_DURATION {
                return Err(motion(M::OutOfRange {
                    field: "phase",
                    value: v,
                    expected: "within ±1e9 degrees",
                }));
            }
            Ok(v.rem_euclid(360.0))
        };
        let path = match rest[0] {
            "circle" => {
                count("circle path (circle CX CY RADIUS PERIOD [PHASE])", 5, 6)?;
                PendingPath::Ready(Trajectory::Circle {
                    centre: Point::new(coord(1, "circle centre x")?, coord(2, "circle centre y")?),
                    radius: size(3, "circle radius")?,
                    period: period(4)?,
                    phase: phase(5)?,
                })
            }
            "figure-eight" => {
                count(
                    "figure-eight path (figure-eight CX CY WIDTH HEIGHT PERIOD [PHASE])",
                    6,
                    7,
                )?;
                PendingPath::Ready(Trajectory::FigureEight {
                    centre: Point::new(
                        coord(1, "figure-eight centre x")?,
                        coord(2, "figure-eight centre y")?,
                    ),
                    width: size(3, "figure-eight width")?,
                    height: size(4, "figure-eight height")?,
                    period: period(5)?,
                    phase: phase(6)?,
                })
            }
            "keys" => {
                count("keys path (keys linear|smooth)", 2, 2)?;
                let interpolation = match rest[1] {
                    "linear" => Interpolation::Linear,
                    "smooth" => Interpolation::Smooth,
                    w => {
                        return Err(motion(M::UnknownWord {
                            what: "interpolation",
                            word: w.into(),
                            expected: "linear, smooth",
                        }))
                    }
                };
                open = true;
                PendingPath::Keys(interpolation, Vec::new(), Vec::new())
            }
            w => {
                return Err(motion(M::UnknownWord {
                    what: "path kind",
                    word: w.into(),
                    expected: PATH_KINDS,
                }))
            }
        };
        seen.insert(part, ln);
        pending.push(Pending {
            part,
            line: ln,
            path,
        });
    }

    if open {
        close_keys(&pending, name)?;
    }
    if bytes.ends_with(b"\n") {
        last_line -= 1;
    }
    let Some((duration, _)) = duration else {
        return Err(err(last_line.max(1), K::Motion(M::NoDuration)));
    };
    let looping = looping.is_some();
    let mut moving = Vec::with_capacity(pending.len());
    for p in pending {
        let trajectory = match p.path {
            PendingPath::Ready(t) => t,
            PendingPath::Keys(interpolation, keys, lines) => {
                if let Some(i) = keys.iter().position(|k| k.time > duration) {
                    return Err(err(
                        lines[i],
                        K::Motion(M::KeyframeAfterEnd {
                            time: keys[i].time,
                            duration,
                        }),
                    ));
                }
                let (a, b) = (keys[0], keys[keys.len() - 1]);
                let closed = looping && a.time == 0.0 && b.time == duration && a.point == b.point;
                Trajectory::keyed(interpolation, keys, closed)
            }
        };
        moving.push(Moving {
            part: p.part,
            trajectory,
            line: p.line,
        });
    }
    Ok(Motion {
        name: name.to_string(),
        duration,
        looping,
        scenario: scenario.map(|s| s.0),
        moving,
    })
}

/// Refuse a `keys` block that ended without keyframes.
fn close_keys(pending: &[Pending], name: &str) -> Result<(), ParseError> {
    if let Some(p) = pending.last() {
        if let PendingPath::Keys(_, keys, _) = &p.path {
            if keys.is_empty() {
                return Err(ParseError {
                    file: name.to_string(),
                    line: p.line,
                    kind: K::Motion(M::NoKeyframes {
                        part: p.part.to_string(),
                    }),
                });
            }
        }
    }
    Ok(())
}
