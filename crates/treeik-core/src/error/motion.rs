//! The ways a motion file can be wrong beyond what scenario files share
//! (numbers, field counts, sizes): carried by `ParseErrorKind::Motion`, so a
//! motion error is a `ParseError` located at `FILE:LINE` like any other.

use std::fmt;

/// What is wrong with a motion file (or with a motion for a scenario).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum MotionErrorKind {
    /// A word the format does not know where a directive, path kind or
    /// interpolation belongs.
    UnknownWord {
        /// What the word stands for ("directive", "path kind", ...).
        what: &'static str,
        /// The word as written.
        word: String,
        /// The valid words, comma-separated.
        expected: &'static str,
    },
    /// A target or obstacle index that is not a whole number from 1 on.
    BadIndex {
        /// "target" or "obstacle".
        what: &'static str,
        /// The token as written.
        token: String,
    },
    /// A number outside its documented range.
    OutOfRange {
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// The range, as a sentence fragment ("in (0, 1e9]").
        expected: &'static str,
    },
    /// A directive or moving part given twice.
    Repeated {
        /// What is repeated (`duration`, `target 2`, ...).
        what: String,
        /// The line of its first occurrence.
        first_line: usize,
    },
    /// A keyframe line (`t x y`) that follows no `keys` line.
    StrayKeyframe,
    /// A `keys` line with no keyframe lines after it.
    NoKeyframes {
        /// The moving part.
        part: String,
    },
    /// A keyframe whose time does not come after the previous one's.
    KeyframeOrder {
        /// Its time.
        time: f64,
        /// The previous keyframe's time.
        previous: f64,
    },
    /// A keyframe after the motion's end.
    KeyframeAfterEnd {
        /// Its time.
        time: f64,
        /// The motion's duration.
        duration: f64,
    },
    /// The file has no `duration` line.
    NoDuration,
    /// The motion moves a target or obstacle the scenario does not have.
    NoSuchPart {
        /// "target" or "obstacle".
        what: &'static str,
        /// The 1-based index given.
        index: usize,
        /// How many the scenario has.
        count: usize,
    },
    /// The start point's path leaves the scenario's board.
    StartLeavesBoard {
        /// The path's extent `[min x, min y, max x, max y]`.
        span: [f64; 4],
        /// Board width.
        width: f64,
        /// Board height.
        height: f64,
    },
}

impl fmt::Display for MotionErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use MotionErrorKind::*;
        match self {
            UnknownWord {
                what,
                word,
                expected,
            } => write!(f, "unknown {what} \"{word}\"; expected one of: {expected}"),
            BadIndex { what, token } => write!(
                f,
                "{what} index: \"{token}\" is not a whole number from 1 on (1 is the first {what} of the scenario file)"
            ),
            OutOfRange {
                field,
                value,
                expected,
            } => write!(f, "{field} must be {expected}, got {}", super::num(*value)),
            Repeated { what, first_line } => {
                write!(f, "{what} given twice (first on line {first_line})")
            }
            StrayKeyframe => write!(
                f,
                "keyframe line (t x y) outside a keys block (start one with a line such as `target 1 keys linear`)"
            ),
            NoKeyframes { part } => write!(
                f,
                "{part}: keys line without keyframe lines (t x y) after it"
            ),
            KeyframeOrder { time, previous } => write!(
                f,
                "keyframe time {} does not come after the previous keyframe's time {} (times must increase)",
                super::num(*time),
                super::num(*previous)
            ),
            KeyframeAfterEnd { time, duration } => write!(
                f,
                "keyframe time {} is after the end of the motion (duration {})",
                super::num(*time),
                super::num(*duration)
            ),
            NoDuration => write!(f, "no `duration SECONDS` line"),
            NoSuchPart { what, index, count } => write!(
                f,
                "{what} {index}: the scenario has {count} {what}{}",
                if *count == 1 { "" } else { "s" }
            ),
            StartLeavesBoard {
                span,
                width,
                height,
            } => write!(
                f,
                "start point's path spans [{}, {}] x [{}, {}], outside the board [0, {}] x [0, {}]",
                super::num(span[0]),
                super::num(span[2]),
                super::num(span[1]),
                super::num(span[3]),
                super::num(*width),
                super::num(*height)
            ),
        }
    }
}
