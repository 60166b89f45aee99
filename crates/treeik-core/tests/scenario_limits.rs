//! Scenario files against the limits: sizes, counts and number ranges refused
//! early and at their line, long tokens cut in messages, files that are not
//! regular files (the refusals and quirks: `scenario.rs`).

#[path = "common/scenario_text.rs"]
mod scenario_text;

use scenario_text::{parse, refuse, with_line, BASE};
use treeik_core::scenario::{parse_bytes, parse_file};
use treeik_core::{Error, Limits, ParseErrorKind as K, Scenario};

#[test]
fn limits_refuse_large_inputs_early() {
    let small = Limits {
        max_file_bytes: 1 << 20,
        max_edges: 3,
        max_targets: 2,
        max_obstacles: 1,
        ..Limits::DEFAULT
    };
    let refuse_with = |text: &str| parse_bytes(text.as_bytes(), "big.txt", &small).unwrap_err();
    let e = refuse_with("8\n6\n3 5\n1 1\n2 2\n3 3\nL 1 0 360\n");
    assert_eq!(
        (e.line, e.kind),
        (
            6,
            K::TooMany {
                what: "targets",
                limit: 2
            }
        )
    );
    let e = refuse_with("8\n6\n3 5\n1 1\nL 1 0 360\nLL 1 0 360\nLLL 1 0 360\nLLLL 1 0 360\n");
    assert_eq!(
        (e.line, e.kind),
        (
            8,
            K::TooMany {
                what: "edges",
                limit: 3
            }
        )
    );
    let e = refuse_with("8\n6\n3 5\n1 1\nL 1 0 360\n1 1 2 2\n1 1 2 3\n");
    assert_eq!(
        (e.line, e.kind),
        (
            7,
            K::TooMany {
                what: "obstacles",
                limit: 1
            }
        )
    );
    let tiny = Limits {
        max_file_bytes: 10,
        ..Limits::DEFAULT
    };
    let e = parse_bytes(BASE.as_bytes(), "big.txt", &tiny).unwrap_err();
    assert_eq!(e.line, 1);
    assert!(matches!(e.kind, K::FileTooLarge { limit: 10, .. }));
}

#[test]
fn two_million_leaves_are_refused_at_the_target_limit() {
    let mut text = String::with_capacity(20_000_000);
    text.push_str("3000\n3000\n1500 1500\n");
    for i in 0..2_000_000u32 {
        text.push_str(&format!("{} {}\n", i % 3000, i / 3000 % 3000));
    }
    text.push_str("L 1 0 360\n");
    let e = parse_bytes(text.as_bytes(), "huge.txt", &Limits::DEFAULT).unwrap_err();
    let limit = Limits::DEFAULT.max_targets;
    assert_eq!(
        (e.line, e.kind),
        (
            3 + limit + 1,
            K::TooMany {
                what: "targets",
                limit
            }
        )
    );
}

#[test]
fn too_many_edges_are_refused_at_the_edge_limit() {
    // A full tree of depth 17 (262,142 edges) with one target: refused at edge 65,537.
    let mut text = String::from("10\n10\n5 5\n1 1\n");
    let mut line = 4;
    'outer: for depth in 1..=17u32 {
        for bits in 0..(1u32 << depth) {
            let path: String = (0..depth)
                .map(|k| {
                    if bits >> (depth - 1 - k) & 1 == 1 {
                        'R'
                    } else {
                        'L'
                    }
                })
                .collect();
            text.push_str(&path);
            text.push_str(" 1 0 360\n");
            line += 1;
            if line > 4 + Limits::DEFAULT.max_edges + 10 {
                break 'outer;
            }
        }
    }
    let e = parse_bytes(text.as_bytes(), "edges.txt", &Limits::DEFAULT).unwrap_err();
    let limit = Limits::DEFAULT.max_edges;
    assert_eq!(
        (e.line, e.kind),
        (
            4 + limit + 1,
            K::TooMany {
                what: "edges",
                limit
            }
        )
    );
}

#[test]
fn file_over_the_size_limit_is_refused_without_reading_it() {
    let path = std::env::temp_dir().join(format!("treeik-sparse-{}.txt", std::process::id()));
    let f = std::fs::File::create(&path).unwrap();
    // Sparse: 1 TiB would take minutes to read; the size alone decides.
    f.set_len(1 << 40).unwrap();
    drop(f);
    let result = parse_file(&path, &Limits::DEFAULT);
    std::fs::remove_file(&path).unwrap();
    match result {
        Err(Error::Parse(e)) => {
            assert_eq!(e.line, 1);
            assert_eq!(
                e.kind,
                K::FileTooLarge {
                    bytes: 1 << 40,
                    limit: 64 << 20
                }
            );
            assert!(e.to_string().contains("64 MiB"), "{e}");
        }
        other => panic!("expected a size refusal, got {other:?}"),
    }
}

#[test]
fn missing_file_and_directory_are_io_errors() {
    let e = Scenario::load("/nonexistent/treeik.txt").unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
    let e = Scenario::load(std::env::temp_dir()).unwrap_err();
    assert!(matches!(e, Error::Io { ref message, .. } if message.contains("directory")));
}

#[test]
fn every_number_outside_the_documented_range_is_refused_at_its_line() {
    let limit = Limits::DEFAULT.max_magnitude;
    assert_eq!(limit, 1e9);
    // (line, replacement, field): board, start, target, edge length and limits, obstacle.
    let cases = [
        (1, "1e308", "board width"),
        (2, "2e9", "board height"),
        (5, "-1e308 1", "target x"),
        (6, "6 1000000001", "target y"),
        (9, "LL 1e300 0 360", "edge length"),
        (12, "RL 4 -1e10 360", "edge min angle"),
        (13, "RR 1 0 1e20", "edge max angle"),
        (14, "1 2 2 1e308", "obstacle y2"),
        (15, "-1.5e9 2 2 4", "obstacle x1"),
    ];
    for (line, replacement, field) in cases {
        let e = refuse(&with_line(line, replacement));
        assert_eq!(e.line, line, "{replacement}");
        match &e.kind {
            K::OutOfRange {
                field: f, limit: l, ..
            } => assert_eq!((*f, *l), (field, limit), "{replacement}"),
            other => panic!("{replacement}: expected OutOfRange, got {other:?}"),
        }
        assert!(
            e.to_string()
                .contains("outside the accepted range [-1e9, 1e9]"),
            "{e}"
        );
    }
    // The bounds themselves are accepted, and scores on such a board stay finite.
    let text = "1e9\n1e9\n0 0\n1e9 1e9\nL 1e9 -1e9 1e9\n-1e9 1 1e9 1\n";
    let sc = parse(text);
    let ev = treeik_core::Evaluator::new(
        std::sync::Arc::new(sc),
        treeik_core::Objective::Squared,
        true,
    );
    let e = ev.try_evaluate(&[45.0]).expect("evaluates");
    assert!(e.score.is_finite(), "{}", e.score);
}

#[test]
fn long_tokens_are_cut_in_messages() {
    let huge = "9".repeat(1_000_000);
    for text in [
        with_line(9, &format!("LL {huge}x 0 360")), // not a number
        with_line(9, &format!("LL {huge} 0 360")),  // not finite (overflows to inf)
        with_line(9, &format!("LL 1{} 0 360", "0".repeat(200))), // out of range
        with_line(9, &format!("L{} 2 0 360", "X".repeat(100_000))), // bad path
    ] {
        let msg = refuse(&text).to_string();
        assert!(msg.len() < 300, "{} bytes: {}", msg.len(), &msg[..300]);
        assert!(msg.contains('…'), "{msg}");
    }
    // A path of exactly the cut length is shown whole.
    let short = format!("{}X", "L".repeat(39));
    let msg = refuse(&with_line(9, &format!("{short} 2 0 360"))).to_string();
    assert!(msg.contains(&format!("\"{short}\"")), "{msg}");
}

#[test]
fn a_fifo_or_a_device_is_refused_without_blocking() {
    let dir = std::env::temp_dir().join(format!("treeik-fifo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("scenario.fifo");
    let status = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(status.success());
    let e = Scenario::load(&fifo).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        matches!(e, Error::Io { ref message, .. } if message.contains("FIFO")),
        "{e}"
    );
    let e = Scenario::load("/dev/zero").unwrap_err();
    assert!(
        matches!(e, Error::Io { ref message, .. } if message.contains("device")),
        "{e}"
    );
    // The operating system's message without Rust's "(os error 2)".
    let e = Scenario::load("/nonexistent/treeik.txt").unwrap_err();
    assert_eq!(
        e.to_string(),
        "/nonexistent/treeik.txt: No such file or directory"
    );
}
