//! Scenario files: every refusal with its line, every accepted quirk, the
//! limits, and the round trip through `to_text`.

use treeik_core::scenario::{parse_bytes, parse_file};
use treeik_core::{Error, Limits, ParseError, ParseErrorKind as K, Scenario};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");

/// The report's example, compact, with known line numbers:
/// 1 width, 2 height, 3 start, 4-7 targets, 8-13 edges, 14-15 obstacles.
const BASE: &str = "8\n6\n3 5\n1 1\n5 1\n6 1\n7 5\n\
L 4 0 360\nLL 2 0 360\nLR 2 0 360\nR 3 0 360\nRL 4 0 360\nRR 1 0 360\n\
1 2 2 2\n2 2 2 4\n";

fn with_line(line: usize, replacement: &str) -> String {
    let mut lines: Vec<&str> = BASE.lines().collect();
    lines[line - 1] = replacement;
    lines.join("\n") + "\n"
}

fn refuse(text: &str) -> ParseError {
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

fn parse(text: &str) -> Scenario {
    Scenario::parse(text, "ok.txt").unwrap_or_else(|e| panic!("refused: {e}\n{text}"))
}

#[test]
fn base_text_parses() {
    let sc = parse(BASE);
    assert_eq!(sc.dof(), 6);
    assert_eq!(sc.targets.len(), 4);
    assert_eq!(sc.obstacles.len(), 2);
}

#[test]
fn non_number_where_a_number_belongs() {
    let e = refuse(&with_line(1, "eight"));
    assert_eq!(
        (e.line, &e.kind),
        (
            1,
            &K::NotANumber {
                field: "board width",
                token: "eight".into()
            }
        )
    );
    let e = refuse(&with_line(3, "3 x"));
    assert_eq!(e.line, 3);
    assert!(matches!(
        e.kind,
        K::NotANumber {
            field: "start y",
            ..
        }
    ));
    let e = refuse(&with_line(5, "5 1O"));
    assert_eq!(e.line, 5);
    assert!(matches!(
        e.kind,
        K::NotANumber {
            field: "target y",
            ..
        }
    ));
    let e = refuse(&with_line(9, "LL two 0 360"));
    assert_eq!(e.line, 9);
    assert!(matches!(
        e.kind,
        K::NotANumber {
            field: "edge length",
            ..
        }
    ));
    assert!(e.to_string().contains("\"two\" is not a number"), "{e}");
    let e = refuse(&with_line(14, "1 2 2 y"));
    assert_eq!(e.line, 14);
    assert!(matches!(
        e.kind,
        K::NotANumber {
            field: "obstacle y2",
            ..
        }
    ));
    // A word where an obstacle's first number belongs, once the obstacles began.
    let e = refuse(&with_line(15, "abc 2 2 4"));
    assert_eq!(e.line, 15);
    assert!(
        matches!(
            e.kind,
            K::NotANumber {
                field: "obstacle x1",
                ..
            }
        ),
        "{:?}",
        e.kind
    );
}

#[test]
fn edge_line_with_wrong_field_count() {
    for (line, found) in [("LL 2 0", 3), ("LL 2 0 360 5", 5), ("LL", 1)] {
        let e = refuse(&with_line(9, line));
        assert_eq!(e.line, 9, "{line}");
        assert_eq!(
            e.kind,
            K::FieldCount {
                what: "edge line (PATH length min max)",
                expected: 4,
                found
            },
            "{line}"
        );
    }
}

#[test]
fn path_with_other_letters() {
    for path in ["LX", "lr", "LRC"] {
        let e = refuse(&with_line(9, &format!("{path} 2 0 360")));
        assert_eq!(e.line, 9);
        assert_eq!(e.kind, K::BadPath { path: path.into() });
        assert!(e.to_string().contains("path may contain only L and R"));
    }
}

#[test]
fn duplicate_path() {
    let e = refuse(&with_line(13, "RL 1 0 360"));
    assert_eq!(e.line, 13);
    assert_eq!(
        e.kind,
        K::DuplicatePath {
            path: "RL".into(),
            first_line: 12
        }
    );
    assert!(e
        .to_string()
        .contains("duplicate path (first defined on line 12)"));
}

#[test]
fn missing_parent() {
    let e = refuse(&with_line(10, "LRL 2 0 360"));
    assert_eq!(e.line, 10);
    assert_eq!(
        e.kind,
        K::MissingParent {
            path: "LRL".into(),
            parent: "LR".into()
        }
    );
    // The child is reported at its own line even when listed before the others.
    let text = "8\n6\n3 5\n1 1\nLLL 1 0 360\nL 1 0 360\n";
    let e = refuse(text);
    assert_eq!(
        (e.line, e.kind),
        (
            5,
            K::MissingParent {
                path: "LLL".into(),
                parent: "LL".into()
            }
        )
    );
}

#[test]
fn target_after_edge_lines() {
    let text = BASE.replace("RR 1 0 360\n", "RR 1 0 360\n4 4\n");
    let e = refuse(&text);
    assert_eq!((e.line, e.kind), (14, K::TargetAfterEdges));
    // Between two edge lines as well.
    let text = BASE.replace("LR 2 0 360\n", "4 4\nLR 2 0 360\n");
    assert_eq!(refuse(&text).line, 10);
}

#[test]
fn obstacle_with_other_than_four_numbers() {
    for (line, found) in [("1 2 2", 3), ("1 2 2 2 3", 5), ("1", 1)] {
        let e = refuse(&with_line(15, line));
        assert_eq!(e.line, 15, "{line}");
        assert_eq!(
            e.kind,
            K::FieldCount {
                what: "obstacle line (x1 y1 x2 y2)",
                expected: 4,
                found
            }
        );
    }
    // The first obstacle line too, and a 2-number line after the obstacles began.
    assert_eq!(refuse(&with_line(14, "1 2 2")).line, 14);
    assert_eq!(refuse(&with_line(15, "1 2")).line, 15);
}

#[test]
fn nan_and_infinities() {
    let cases = [
        (1, "nan", "board width"),
        (2, "inf", "board height"),
        (3, "3 -inf", "start y"),
        (4, "NaN 1", "target x"),
        (9, "LL inf 0 360", "edge length"),
        (9, "LL 2 NaN 360", "edge min angle"),
        (9, "LL 2 0 infinity", "edge max angle"),
        (14, "nan 2 2 2", "obstacle x1"),
        (14, "inf 2 2 2", "obstacle x1"),
        (15, "Infinity 2 2 4", "obstacle x1"),
        (15, "2 2 1e999 4", "obstacle x2"),
    ];
    for (line, replacement, field) in cases {
        let e = refuse(&with_line(line, replacement));
        assert_eq!(e.line, line, "{replacement}");
        match &e.kind {
            K::NonFinite { field: f, .. } => assert_eq!(*f, field, "{replacement}"),
            other => panic!("{replacement}: expected NonFinite, got {other:?}"),
        }
        assert!(e.to_string().contains("not a finite number"));
    }
}

#[test]
fn non_positive_length() {
    for len in ["0", "-1", "0,0"] {
        let e = refuse(&with_line(11, &format!("R {len} 0 360")));
        assert_eq!(e.line, 11);
        assert!(matches!(e.kind, K::NonPositiveLength { ref path, .. } if path == "R"));
        assert!(e.to_string().contains("length must be > 0"));
    }
}

#[test]
fn min_above_max() {
    let e = refuse(&with_line(12, "RL 4 10 -10"));
    assert_eq!(e.line, 12);
    assert_eq!(
        e.kind,
        K::MinAboveMax {
            path: "RL".into(),
            min: 10.0,
            max: -10.0
        }
    );
    // Equal limits fix the joint and are accepted.
    parse(&with_line(12, "RL 4 10 10"));
}

#[test]
fn target_count_differs_from_leaves() {
    let text = BASE.replace("7 5\n", "");
    let e = refuse(&text);
    assert_eq!(
        (e.line, e.kind),
        (
            7,
            K::TargetCount {
                targets: 3,
                leaves: 4
            }
        )
    );
    let text = BASE.replace("7 5\n", "7 5\n7 4\n");
    let e = refuse(&text);
    assert_eq!(
        (e.line, e.kind),
        (
            9,
            K::TargetCount {
                targets: 5,
                leaves: 4
            }
        )
    );
}

#[test]
fn start_outside_the_board() {
    for start in ["9 5", "-0.5 1", "3 6.01", "3 -1"] {
        let e = refuse(&with_line(3, start));
        assert_eq!(e.line, 3, "{start}");
        assert!(matches!(e.kind, K::StartOutside { .. }), "{start}");
        assert!(e.to_string().contains("lies outside the board"));
    }
    // On the border is on the board.
    parse(&with_line(3, "0 6"));
}

#[test]
fn empty_and_comment_only_files() {
    for text in [
        "",
        "\n\n",
        "# only a comment\n  # another\r\n\t\n",
        "\u{feff}",
    ] {
        let e = refuse(text);
        assert_eq!((e.line, e.kind), (1, K::Empty), "{text:?}");
    }
}

#[test]
fn truncated_files() {
    let e = refuse("8\n");
    assert_eq!(
        (e.line, e.kind),
        (
            1,
            K::UnexpectedEnd {
                expected: "the board height"
            }
        )
    );
    let e = refuse("8\n6\n# no start\n");
    assert_eq!(e.line, 3);
    assert!(matches!(e.kind, K::UnexpectedEnd { .. }));
    let e = refuse("8\n6\n3 5\n1 1\n");
    assert_eq!((e.line, e.kind), (4, K::NoEdges));
}

#[test]
fn other_refusals() {
    let e = refuse(&with_line(1, "0"));
    assert_eq!(
        e.kind,
        K::NonPositiveBoard {
            field: "width",
            value: 0.0
        }
    );
    let e = refuse(&with_line(2, "8 6"));
    assert_eq!(e.line, 2);
    let e = refuse(&(BASE.to_string() + "LLL 1 0 360\n"));
    assert_eq!(
        (e.line, e.kind),
        (16, K::EdgeAfterObstacles { path: "LLL".into() })
    );
    // Non-UTF-8 bytes in a data line (not a comment) are refused at that line.
    let mut bytes = BASE.as_bytes().to_vec();
    bytes.extend_from_slice(b"1 1 2 \xb3\n");
    let e = parse_bytes(&bytes, "bad.txt", &Limits::DEFAULT).unwrap_err();
    assert_eq!((e.line, e.kind), (16, K::NotText));
}

#[test]
fn quirks_are_accepted() {
    let reference = parse(BASE);
    let crlf = BASE.replace('\n', "\r\n");
    let bom = format!("\u{feff}{BASE}");
    let spaced: String = BASE
        .lines()
        .map(|l| format!("  \t{}\t  ", l.replace(' ', " \t  ")))
        .collect::<Vec<_>>()
        .join("\n");
    let blanks = format!("\n\n{}\n\n\n", BASE.replace('\n', "\n   \n\t\n"));
    let commas = BASE
        .replace("3 5\n", "3,0 5,00\n")
        .replace("L 4 0 360", "L 4,0 0,0 360,0");
    let real_board = BASE.replacen("8\n6\n", "8.0\n6.000\n", 1);
    let comments = format!(
        "# scenario\n{}",
        BASE.replacen("L 4 0 360\n", "# edges\nL 4 0 360\n", 1)
    );
    for (what, text) in [
        ("CRLF", crlf),
        ("BOM", bom),
        ("tabs and spaces", spaced),
        ("blank lines", blanks),
        ("decimal commas", commas),
        ("real board size", real_board),
        ("comments", comments),
    ] {
        let sc = Scenario::parse(&text, "ok.txt").unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(sc.to_text(), reference.to_text(), "{what}");
    }
    // A decimal comma is a real decimal separator, not a field separator.
    let sc = parse(&with_line(9, "LL 1,5 -22,5 22,5"));
    let ll = &sc.tree.edges()[sc.tree.find("LL").unwrap()];
    assert_eq!((ll.length, ll.min, ll.max), (1.5, -22.5, 22.5));
}

#[test]
fn windows_1250_comments_bom_and_crlf_together() {
    let mut bytes = b"\xef\xbb\xbf# Scenariusz: \xb9\xe6\xea\xb3\xf1\xf3\x9c\x9f\xbf \xa5\xc6\xca\xa3\xd1\xd3\x8c\x8f\xaf\r\n".to_vec();
    bytes.extend_from_slice(BASE.replace('\n', "\r\n").as_bytes());
    bytes.extend_from_slice(b"   # przeszkody \xb3\xf3d\xbc\r\n");
    let sc = parse_bytes(&bytes, "ok.txt", &Limits::DEFAULT).expect("accepted");
    assert_eq!(sc.to_text(), parse(BASE).to_text());
}

#[test]
fn edge_lines_in_any_order() {
    let edges: Vec<&str> = BASE.lines().skip(7).take(6).collect();
    let head: String = BASE.lines().take(7).map(|l| format!("{l}\n")).collect();
    let tail: String = BASE.lines().skip(13).map(|l| format!("{l}\n")).collect();
    let reference = parse(BASE);
    // Reversed, and a rotation that lists children before their parents.
    let mut orders = vec![edges.iter().rev().copied().collect::<Vec<_>>()];
    for k in 1..edges.len() {
        let mut o = edges.clone();
        o.rotate_left(k);
        orders.push(o);
    }
    for order in orders {
        let text = format!("{head}{}\n{tail}", order.join("\n"));
        let sc = parse(&text);
        assert_eq!(
            sc,
            Scenario {
                name: sc.name.clone(),
                ..reference.clone()
            },
            "{order:?}"
        );
        let paths: Vec<&str> = sc.tree.edges().iter().map(|e| e.path.as_str()).collect();
        assert_eq!(paths, ["L", "LL", "LR", "R", "RL", "RR"]);
    }
}

#[test]
fn integer_and_real_board_sizes() {
    let sc = parse(&with_line(1, "8.5"));
    assert_eq!(sc.width, 8.5);
    let sc = parse(&with_line(2, "6,25"));
    assert_eq!(sc.height, 6.25);
    let sc = parse(&with_line(1, "1e1"));
    assert_eq!(sc.width, 10.0);
}

#[test]
fn report_example_round_trips() {
    let sc = Scenario::parse(REPORT, "report-example.txt").unwrap();
    assert_eq!((sc.width, sc.height), (8.0, 6.0));
    assert_eq!(sc.dof(), 6);
    assert_eq!(sc.obstacles.len(), 11);
    let back = Scenario::parse(&sc.to_text(), "report-example.txt").unwrap();
    assert_eq!(back, sc);
    // Writing is stable: a second round gives the same text.
    assert_eq!(back.to_text(), sc.to_text());
}

#[test]
fn awkward_numbers_round_trip_exactly() {
    // Numbers beyond +-1e9 are refused (see the range test); the awkward ones stay inside.
    let text = "0.1\n1e-300\n0.030000000000000002 5e-301\n-999999999.9999999 1e9\n\
                L 0.1 -0.0 359.99999999999994\n";
    let sc = parse(text);
    let back = parse(&sc.to_text());
    assert_eq!(
        back,
        Scenario {
            name: back.name.clone(),
            ..sc.clone()
        }
    );
    assert_eq!(back.start.x.to_bits(), sc.start.x.to_bits());
}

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
