//! Scenario files: every refusal with its line, every accepted quirk, and the
//! round trip through `to_text` (the limits: `scenario_limits.rs`).

#[path = "common/scenario_text.rs"]
mod scenario_text;

use scenario_text::{parse, refuse, with_line, BASE};
use treeik_core::scenario::parse_bytes;
use treeik_core::{Limits, ParseErrorKind as K, Scenario};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");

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
