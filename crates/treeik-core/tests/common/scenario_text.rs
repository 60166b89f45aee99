//! The scenario text the parser tests start from, and how they refuse and
//! parse it (`scenario.rs`, `scenario_limits.rs`).
#![allow(dead_code)] // not every test crate uses every helper

use treeik_core::scenario::parse_bytes;
use treeik_core::{Limits, ParseError, Scenario};

/// The report's example, compact, with known line numbers:
/// 1 width, 2 height, 3 start, 4-7 targets, 8-13 edges, 14-15 obstacles.
pub const BASE: &str = "8\n6\n3 5\n1 1\n5 1\n6 1\n7 5\n\
L 4 0 360\nLL 2 0 360\nLR 2 0 360\nR 3 0 360\nRL 4 0 360\nRR 1 0 360\n\
1 2 2 2\n2 2 2 4\n";

pub fn with_line(line: usize, replacement: &str) -> String {
    let mut lines: Vec<&str> = BASE.lines().collect();
    lines[line - 1] = replacement;
    lines.join("\n") + "\n"
}

pub fn refuse(text: &str) -> ParseError {
    match parse_bytes(text.as_bytes(), "bad.txt", &Limits::DEFAULT) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            assert_eq!(e.file, "bad.txt");
            let msg = e.to_string();
            assert!(
                msg.starts_with(&format!("bad.txt:{}: ", e.line)),
                "message {msg:?} does not start with FILE:LINE"
            );
            e
        }
    }
}

pub fn parse(text: &str) -> Scenario {
    Scenario::parse(text, "ok.txt").unwrap_or_else(|e| panic!("refused: {e}\n{text}"))
}
