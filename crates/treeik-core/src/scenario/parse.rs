//! Reading scenario files exactly as the original program wrote them, quirks
//! included (CRLF, BOM, tabs, decimal commas, Windows-1250 comments), and
//! refusing everything else with `FILE:LINE: what is wrong`.

use super::read::read_regular;
use super::{Limits, Scenario};
use crate::error::{ParseError, ParseErrorKind as K};
use crate::geometry::{Point, Segment};
use crate::tree::{Edge, Tree};
use std::collections::HashMap;
use std::path::Path;

/// Read and parse the scenario file at `path` within `limits`. Anything but a
/// regular file (a folder, a FIFO, a device) is refused without blocking.
pub fn parse_file(path: &Path, limits: &Limits) -> crate::Result<Scenario> {
    let name = path.display().to_string();
    match read_regular(path, limits.max_file_bytes, &name)? {
        Ok(bytes) => Ok(parse_bytes(&bytes, &name, limits)?),
        Err(bytes) => Err(ParseError {
            file: name,
            line: 1,
            kind: K::FileTooLarge {
                bytes,
                limit: limits.max_file_bytes,
            },
        }
        .into()),
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Stage {
    Width,
    Height,
    Start,
    Targets,
    Edges,
    Obstacles,
}

struct Line<'a> {
    number: usize,
    tokens: Vec<&'a str>,
}

fn is_path(token: &str) -> bool {
    !token.is_empty() && token.bytes().all(|b| b == b'L' || b == b'R')
}

/// Parse a number as the original program's files write them: `1.5` or `1,5`.
pub(crate) fn number(token: &str, field: &'static str) -> Result<f64, K> {
    within(token, field, f64::INFINITY)
}

/// [`number`], also within `[-limit, limit]` (a scenario's numbers, `Limits::max_magnitude`).
fn within(token: &str, field: &'static str, limit: f64) -> Result<f64, K> {
    let parsed = if token.contains(',') {
        token.replace(',', ".").parse::<f64>()
    } else {
        token.parse::<f64>()
    };
    match parsed {
        Ok(v) if v.is_finite() && v.abs() <= limit => Ok(v),
        Ok(v) if v.is_finite() => Err(K::OutOfRange {
            field,
            token: token.into(),
            limit,
        }),
        Ok(_) => Err(K::NonFinite {
            field,
            token: token.into(),
        }),
        Err(_) => Err(K::NotANumber {
            field,
            token: token.into(),
        }),
    }
}

/// What every text format of the project checks first: the size bound (refused
/// at line 1, naming the size and the bound), then a UTF-8 byte-order mark is
/// dropped. Returns the bytes to parse.
pub(crate) fn prologue<'a>(
    bytes: &'a [u8],
    name: &str,
    max_bytes: u64,
) -> Result<&'a [u8], ParseError> {
    if bytes.len() as u64 > max_bytes {
        return Err(ParseError {
            file: name.to_string(),
            line: 1,
            kind: K::FileTooLarge {
                bytes: bytes.len() as u64,
                limit: max_bytes,
            },
        });
    }
    Ok(bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes))
}

/// Parse scenario bytes; `name` is used in error messages.
pub fn parse_bytes(bytes: &[u8], name: &str, limits: &Limits) -> Result<Scenario, ParseError> {
    let err = |line: usize, kind: K| ParseError {
        file: name.to_string(),
        line,
        kind,
    };
    let bytes = prologue(bytes, name, limits.max_file_bytes)?;

    let mut stage = Stage::Width;
    let (mut width, mut height) = (0.0, 0.0);
    let mut start = Point::default();
    let mut start_line = 0;
    let mut targets: Vec<Point> = Vec::new();
    let mut edges: Vec<(Edge, usize)> = Vec::new();
    let mut first_edge_line = 0;
    let mut seen: HashMap<&str, usize> = HashMap::new();
    let mut obstacles: Vec<Segment> = Vec::new();
    let mut last_line = 0;

    for (idx, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let number_of_line = idx + 1;
        last_line = number_of_line;
        let trimmed = raw.trim_ascii();
        if trimmed.is_empty() || trimmed[0] == b'#' {
            continue; // comments may hold any bytes (e.g. Windows-1250 letters)
        }
        let text = std::str::from_utf8(trimmed).map_err(|_| err(number_of_line, K::NotText))?;
        let line = Line {
            number: number_of_line,
            tokens: text.split_ascii_whitespace().collect(),
        };
        let n = line.tokens.len();
        let at = |kind: K| err(line.number, kind);
        let num = |i: usize, field: &'static str| {
            within(line.tokens[i], field, limits.max_magnitude).map_err(|k| err(line.number, k))
        };
        let first = line.tokens[0];
        // A word that is not a number (`inf` and `nan` are numbers, refused as
        // non-finite later) starting a four-field line before the obstacles is
        // taken for a misspelt edge path; among the obstacles only a real path is.
        let edge_like = is_path(first)
            || (stage != Stage::Obstacles
                && first.as_bytes()[0].is_ascii_alphabetic()
                && n == 4
                && matches!(number(first, ""), Err(K::NotANumber { .. })));

        match stage {
            Stage::Width | Stage::Height => {
                let field = if stage == Stage::Width {
                    "board width"
                } else {
                    "board height"
                };
                if n != 1 {
                    return Err(at(K::FieldCount {
                        what: field,
                        expected: 1,
                        found: n,
                    }));
                }
                let v = num(0, field)?;
                if v <= 0.0 {
                    return Err(at(K::NonPositiveBoard {
                        field: if stage == Stage::Width {
                            "width"
                        } else {
                            "height"
                        },
                        value: v,
                    }));
                }
                if stage == Stage::Width {
                    width = v;
                    stage = Stage::Height;
                } else {
                    height = v;
                    stage = Stage::Start;
                }
            }
            Stage::Start => {
                if n != 2 {
                    return Err(at(K::FieldCount {
                        what: "start point (x y)",
                        expected: 2,
                        found: n,
                    }));
                }
                start = Point::new(num(0, "start x")?, num(1, "start y")?);
                start_line = line.number;
                if start.x < 0.0 || start.x > width || start.y < 0.0 || start.y > height {
                    return Err(at(K::StartOutside {
                        x: start.x,
                        y: start.y,
                        width,
                        height,
                    }));
                }
                stage = Stage::Targets;
            }
            Stage::Targets | Stage::Edges | Stage::Obstacles if edge_like => {
                if stage == Stage::Obstacles {
                    return Err(at(K::EdgeAfterObstacles { path: first.into() }));
                }
                if !is_path(first) {
                    return Err(at(K::BadPath { path: first.into() }));
                }
                if n != 4 {
                    return Err(at(K::FieldCount {
                        what: "edge line (PATH length min max)",
                        expected: 4,
                        found: n,
                    }));
                }
                if stage == Stage::Targets {
                    stage = Stage::Edges;
                    first_edge_line = line.number;
                }
                if edges.len() >= limits.max_edges {
                    return Err(at(K::TooMany {
                        what: "edges",
                        limit: limits.max_edges,
                    }));
                }
                let length = num(1, "edge length")?;
                let min = num(2, "edge min angle")?;
                let max = num(3, "edge max angle")?;
                if length <= 0.0 {
                    return Err(at(K::NonPositiveLength {
                        path: first.into(),
                        length,
                    }));
                }
                if min > max {
                    return Err(at(K::MinAboveMax {
                        path: first.into(),
                        min,
                        max,
                    }));
                }
                if let Some(&first_line) = seen.get(first) {
                    return Err(at(K::DuplicatePath {
                        path: first.into(),
                        first_line,
                    }));
                }
                seen.insert(first, line.number);
                edges.push((
                    Edge {
                        path: first.into(),
                        length,
                        min,
                        max,
                    },
                    line.number,
                ));
            }
            Stage::Targets => {
                if n != 2 {
                    return Err(at(K::FieldCount {
                        what: "target line (x y)",
                        expected: 2,
                        found: n,
                    }));
                }
                if targets.len() >= limits.max_targets {
                    return Err(at(K::TooMany {
                        what: "targets",
                        limit: limits.max_targets,
                    }));
                }
                targets.push(Point::new(num(0, "target x")?, num(1, "target y")?));
            }
            Stage::Edges | Stage::Obstacles => {
                if stage == Stage::Edges && n == 2 {
                    return Err(at(K::TargetAfterEdges));
                }
                if n != 4 {
                    return Err(at(K::FieldCount {
                        what: "obstacle line (x1 y1 x2 y2)",
                        expected: 4,
                        found: n,
                    }));
                }
                if obstacles.len() >= limits.max_obstacles {
                    return Err(at(K::TooMany {
                        what: "obstacles",
                        limit: limits.max_obstacles,
                    }));
                }
                stage = Stage::Obstacles;
                obstacles.push(Segment::from_coords(
                    num(0, "obstacle x1")?,
                    num(1, "obstacle y1")?,
                    num(2, "obstacle x2")?,
                    num(3, "obstacle y2")?,
                ));
            }
        }
    }

    // A final line end does not start another line.
    if bytes.ends_with(b"\n") {
        last_line -= 1;
    }
    let end_line = last_line.max(1);
    match stage {
        Stage::Width => return Err(err(1, K::Empty)),
        Stage::Height => {
            return Err(err(
                end_line,
                K::UnexpectedEnd {
                    expected: "the board height",
                },
            ))
        }
        Stage::Start => {
            return Err(err(
                end_line,
                K::UnexpectedEnd {
                    expected: "the start point (x y)",
                },
            ))
        }
        Stage::Targets => return Err(err(end_line, K::NoEdges)),
        _ => {}
    }
    // Every edge's parent must exist; report the first offender by line.
    for (edge, line) in &edges {
        if edge.path.len() > 1 {
            let parent = &edge.path[..edge.path.len() - 1];
            if !seen.contains_key(parent) {
                return Err(err(
                    *line,
                    K::MissingParent {
                        path: edge.path.clone(),
                        parent: parent.into(),
                    },
                ));
            }
        }
    }
    let tree = Tree::from_edges(edges.into_iter().map(|(e, _)| e).collect());
    if tree.leaves().len() != targets.len() {
        return Err(err(
            first_edge_line,
            K::TargetCount {
                targets: targets.len(),
                leaves: tree.leaves().len(),
            },
        ));
    }
    let _ = start_line;
    Ok(Scenario {
        name: name.to_string(),
        width,
        height,
        start,
        targets,
        tree,
        obstacles,
    })
}
