//! The crate's one error type. Variants carry data; `Display` reads as a sentence.

use std::fmt;

mod motion;
pub use motion::MotionErrorKind;

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in treeik-core.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A scenario file (or text) could not be read; carries the file and line.
    Parse(ParseError),
    /// A file could not be read or written.
    Io {
        /// The path involved.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A configuration value is out of range or unknown.
    Config {
        /// The parameter's name as the CLI and config JSON spell it.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A pose has the wrong number of angles.
    AngleCount {
        /// Number of edges of the scenario.
        expected: usize,
        /// Number of angles given.
        found: usize,
    },
    /// A pose contains NaN or an infinite angle.
    NonFiniteAngle {
        /// Path of the edge whose angle is not finite.
        path: String,
    },
    /// An angle lies beyond the range of a pose's angles ([`crate::evaluate::angle_bound`]).
    AngleOutOfRange {
        /// Path of the edge.
        path: String,
        /// The angle given, degrees.
        angle: f64,
        /// The largest magnitude the edge's angle may have, degrees.
        bound: f64,
    },
    /// A joint angle lies outside its joint's limits.
    AngleOutsideLimits {
        /// Path of the edge.
        path: String,
        /// The angle given, degrees.
        angle: f64,
        /// The joint's lowest angle.
        min: f64,
        /// The joint's highest angle.
        max: f64,
    },
    /// A path names no edge of the scenario.
    UnknownPath {
        /// The path given.
        path: String,
    },
    /// A solution, checkpoint or other JSON document is malformed or does not fit.
    Document {
        /// Which document (file name or kind).
        source: String,
        /// What is wrong.
        message: String,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Parse(e) => e.fmt(f),
            Error::Io { path, message } => write!(f, "{path}: {message}"),
            Error::Config { field, message } => write!(f, "{field}: {message}"),
            Error::AngleCount { expected, found } => {
                write!(
                    f,
                    "a pose needs {expected} angles (one per edge), got {found}"
                )
            }
            Error::NonFiniteAngle { path } => {
                write!(f, "angle of edge \"{}\" is not a finite number", cut(path))
            }
            Error::AngleOutOfRange { path, angle, bound } => write!(
                f,
                "angle of edge \"{}\": {} is outside the range of a pose's angles, \
                 [-{}, {}] degrees",
                cut(path),
                num(*angle),
                num(*bound),
                num(*bound)
            ),
            Error::AngleOutsideLimits {
                path,
                angle,
                min,
                max,
            } => write!(
                f,
                "angle of edge \"{}\": {} is outside the joint's limits [{}, {}]",
                cut(path),
                num(*angle),
                num(*min),
                num(*max)
            ),
            Error::UnknownPath { path } => write!(f, "no edge has the path \"{}\"", cut(path)),
            Error::Document { source, message } => write!(f, "{source}: {message}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<ParseError> for Error {
    fn from(e: ParseError) -> Self {
        Error::Parse(e)
    }
}

/// A scenario error located at a line of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseError {
    /// File name (or `<string>` for parsed text).
    pub file: String,
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub kind: ParseErrorKind,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.kind)
    }
}

impl std::error::Error for ParseError {}

/// The ways a scenario file can be wrong.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ParseErrorKind {
    /// The file holds no data lines at all.
    Empty,
    /// The file ended before a required item.
    UnexpectedEnd {
        /// What was expected.
        expected: &'static str,
    },
    /// A token that should be a number is not one.
    NotANumber {
        /// The field the token stands for.
        field: &'static str,
        /// The token as written.
        token: String,
    },
    /// A number is NaN or infinite.
    NonFinite {
        /// The field.
        field: &'static str,
        /// The token as written.
        token: String,
    },
    /// A number lies outside the accepted range `[-limit, limit]`.
    OutOfRange {
        /// The field.
        field: &'static str,
        /// The token as written.
        token: String,
        /// The largest magnitude accepted.
        limit: f64,
    },
    /// A line has the wrong number of fields.
    FieldCount {
        /// What the line is.
        what: &'static str,
        /// How many fields it needs.
        expected: usize,
        /// How many it has.
        found: usize,
    },
    /// An edge path contains letters other than L and R.
    BadPath {
        /// The path as written.
        path: String,
    },
    /// Two edge lines have the same path.
    DuplicatePath {
        /// The path.
        path: String,
        /// Line of the first definition.
        first_line: usize,
    },
    /// An edge's parent edge is not defined.
    MissingParent {
        /// The edge.
        path: String,
        /// Its missing parent.
        parent: String,
    },
    /// A target line (two numbers) after the edge lines began.
    TargetAfterEdges,
    /// An edge line after the obstacle lines began.
    EdgeAfterObstacles {
        /// The edge's path.
        path: String,
    },
    /// An edge's length is zero or negative.
    NonPositiveLength {
        /// The edge.
        path: String,
        /// Its length.
        length: f64,
    },
    /// An edge's minimum angle exceeds its maximum.
    MinAboveMax {
        /// The edge.
        path: String,
        /// Minimum.
        min: f64,
        /// Maximum.
        max: f64,
    },
    /// The board width or height is zero or negative.
    NonPositiveBoard {
        /// "width" or "height".
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The number of targets differs from the number of leaves.
    TargetCount {
        /// Targets given.
        targets: usize,
        /// Leaves of the tree.
        leaves: usize,
    },
    /// The start point lies outside the board.
    StartOutside {
        /// Start x.
        x: f64,
        /// Start y.
        y: f64,
        /// Board width.
        width: f64,
        /// Board height.
        height: f64,
    },
    /// The file has no edge lines.
    NoEdges,
    /// More items of one kind than the documented limit allows.
    TooMany {
        /// "edges", "targets", "obstacles".
        what: &'static str,
        /// The limit.
        limit: usize,
    },
    /// The file is larger than the documented size limit.
    FileTooLarge {
        /// Its size in bytes.
        bytes: u64,
        /// The limit in bytes.
        limit: u64,
    },
    /// A data line is not valid UTF-8 text.
    NotText,
    /// A motion file (or a motion for a scenario) is wrong in a way of its own.
    Motion(MotionErrorKind),
}

/// Longest token (in characters) repeated whole in a message; longer ones are cut.
pub const MESSAGE_TOKEN_CHARS: usize = 40;

/// `text` as a message shows it: at most [`MESSAGE_TOKEN_CHARS`] characters, then
/// `…`, so a 10-million-digit number does not make a 10 MB line.
pub fn cut(text: &str) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(MESSAGE_TOKEN_CHARS) {
        None => std::borrow::Cow::Borrowed(text),
        Some((i, _)) => std::borrow::Cow::Owned(format!("{}…", &text[..i])),
    }
}

/// `text` cut to at most `limit` characters, then `…` (for a whole message
/// that may quote tokens of any length, such as a JSON reader's).
pub fn cut_to(text: &str, limit: usize) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(limit) {
        None => std::borrow::Cow::Borrowed(text),
        Some((i, _)) => std::borrow::Cow::Owned(format!("{}…", &text[..i])),
    }
}

/// A number as a message shows it, in bounded form: as Rust writes it (`0.5`,
/// `360`, `-1.25`) when that is short, else in exponent form (`1e308`), so
/// `1e308` never becomes a 309-digit line. NaN and infinities as `NaN`, `inf`.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

impl fmt::Display for ParseErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use ParseErrorKind::*;
        match self {
            Empty => write!(f, "empty file: expected the board width"),
            UnexpectedEnd { expected } => write!(f, "file ends too early: expected {expected}"),
            NotANumber { field, token } => write!(f, "{field}: \"{}\" is not a number", cut(token)),
            NonFinite { field, token } => write!(f, "{field}: \"{}\" is not a finite number (NaN and infinities are refused)", cut(token)),
            OutOfRange { field, token, limit } => write!(
                f,
                "{field}: {} is outside the accepted range [-{limit:e}, {limit:e}]",
                cut(token)
            ),
            FieldCount { what, expected, found } => {
                write!(f, "{what} needs {expected} fields, found {found}")
            }
            BadPath { path } => write!(f, "edge \"{}\": path may contain only L and R", cut(path)),
            DuplicatePath { path, first_line } => {
                write!(f, "edge \"{}\": duplicate path (first defined on line {first_line})", cut(path))
            }
            MissingParent { path, parent } => {
                write!(f, "edge \"{}\": its parent edge \"{}\" is missing", cut(path), cut(parent))
            }
            TargetAfterEdges => write!(f, "target line after the edge lines (targets must come before the first edge)"),
            EdgeAfterObstacles { path } => {
                write!(f, "edge \"{}\": edge line after the obstacle lines (edges must come before the first obstacle)", cut(path))
            }
            NonPositiveLength { path, length } => {
                write!(f, "edge \"{}\": length must be > 0, got {}", cut(path), num(*length))
            }
            MinAboveMax { path, min, max } => {
                write!(f, "edge \"{}\": min angle {} is greater than max angle {}", cut(path), num(*min), num(*max))
            }
            NonPositiveBoard { field, value } => write!(f, "board {field} must be > 0, got {}", num(*value)),
            TargetCount { targets, leaves } => write!(
                f,
                "{targets} target(s) but the tree has {leaves} leaves (one target per leaf, matched left to right)"
            ),
            StartOutside { x, y, width, height } => write!(
                f,
                "start point ({}, {}) lies outside the board [0, {}] x [0, {}]",
                num(*x),
                num(*y),
                num(*width),
                num(*height)
            ),
            NoEdges => write!(f, "no edge lines (`PATH length min max`) found"),
            TooMany { what, limit } => write!(f, "too many {what}: the limit is {limit}"),
            FileTooLarge { bytes, limit } => write!(
                f,
                "file is {bytes} bytes, larger than the limit of {limit} bytes ({} MiB)",
                limit / (1024 * 1024)
            ),
            NotText => write!(f, "line is not valid UTF-8 text"),
            Motion(kind) => kind.fmt(f),
        }
    }
}
