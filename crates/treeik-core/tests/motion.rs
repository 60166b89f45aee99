//! Motion files: the bundled ones parse and fit their scenarios, positions
//! follow the documented formulas, and every malformed file is refused at the
//! right line.

use treeik_core::motion::{parse_bytes, MotionErrorKind, MotionLimits, Part};
use treeik_core::{Motion, ParseErrorKind, Point, Scenario};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");
const CHAIN: &str = include_str!("../../../python/treeik/scenarios/chain-and-unbalanced.txt");

/// (name, motion text, the scenario it goes with).
const BUNDLED: [(&str, &str, &str); 3] = [
    (
        "circle",
        include_str!("../../../python/treeik/motions/circle.txt"),
        REPORT,
    ),
    (
        "figure-eight",
        include_str!("../../../python/treeik/motions/figure-eight.txt"),
        CHAIN,
    ),
    (
        "behind-obstacle",
        include_str!("../../../python/treeik/motions/behind-obstacle.txt"),
        CHAIN,
    ),
];

fn scenario(text: &str) -> Scenario {
    Scenario::parse(text, "scenario.txt").expect("bundled scenario parses")
}

fn refused(text: &str) -> (usize, String) {
    let e = parse_bytes(text.as_bytes(), "m.txt", &MotionLimits::DEFAULT)
        .expect_err("the motion is malformed");
    let msg = e.to_string();
    assert!(msg.starts_with(&format!("m.txt:{}: ", e.line)), "{msg}");
    (e.line, msg)
}

#[test]
fn bundled_motions_parse_and_fit_their_scenarios() {
    for (name, text, sc) in BUNDLED {
        let m = Motion::parse(text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let sc = scenario(sc);
        m.check_fits(&sc).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(m.looping && m.duration > 0.0, "{name}");
        let named = m.scenario.as_deref().expect("names its scenario");
        assert!(["report-example", "chain-and-unbalanced"].contains(&named));
        // Each bundled motion starts at its scenario's own target positions.
        let at0 = m.scenario_at(&sc, 0.0);
        for (a, b) in at0.targets.iter().zip(&sc.targets) {
            assert!(a.distance(*b) < 1e-9, "{name}: {a:?} vs {b:?}");
        }
        // A looping motion is periodic.
        let t = 0.37 * m.duration;
        let (p, q) = (
            m.scenario_at(&sc, t),
            m.scenario_at(&sc, t + 3.0 * m.duration),
        );
        for (a, b) in p.targets.iter().zip(&q.targets) {
            assert!(a.distance(*b) < 1e-9, "{name}");
        }
    }
}

#[test]
fn circle_follows_the_documented_formula() {
    let m = Motion::parse(BUNDLED[0].1, "circle").unwrap();
    let sc = scenario(REPORT);
    // centre (6, 5), radius 1, period 4, phase 90: (7,5) -> (6,4) -> (5,5) -> (6,6).
    let at = |t: f64| m.scenario_at(&sc, t).targets[3];
    assert_eq!(at(0.0), Point::new(7.0, 5.0));
    assert_eq!(at(1.0), Point::new(6.0, 4.0));
    assert_eq!(at(2.0), Point::new(5.0, 5.0));
    assert_eq!(at(3.0), Point::new(6.0, 6.0));
    // The other targets and the rest of the scenario stay.
    let s = m.scenario_at(&sc, 1.3);
    assert_eq!(s.targets[..3], sc.targets[..3]);
    assert_eq!(
        (s.start, &s.obstacles, &s.tree),
        (sc.start, &sc.obstacles, &sc.tree)
    );
}

#[test]
fn start_and_obstacle_ends_move_and_keys_interpolate() {
    let text = "duration 10\n\
                start keys linear\n0 3 5\n10 4 5\n\
                obstacle 2 2 keys linear\n0 2 4\n5 3 4\n\
                target 1 keys smooth\n1 1 1\n2 2 2\n3 1 3\n";
    let m = Motion::parse(text, "m").unwrap();
    let sc = scenario(REPORT);
    m.check_fits(&sc).unwrap();
    assert!(m.moves_geometry());
    let s = m.scenario_at(&sc, 5.0);
    assert_eq!(s.start, Point::new(3.5, 5.0));
    assert_eq!(s.obstacles[1].b, Point::new(3.0, 4.0));
    assert_eq!(s.obstacles[1].a, sc.obstacles[1].a);
    // Not looping: held at the end (and before the first keyframe).
    let end = m.scenario_at(&sc, 99.0);
    assert_eq!(end.start, Point::new(4.0, 5.0));
    assert_eq!(m.scenario_at(&sc, 0.5).targets[0], Point::new(1.0, 1.0));
    assert_eq!(m.scenario_at(&sc, -3.0).start, Point::new(3.0, 5.0));
    // Smooth keys pass through their keyframes.
    assert!(m.scenario_at(&sc, 2.0).targets[0].distance(Point::new(2.0, 2.0)) < 1e-12);
    assert_eq!(m.position(Part::Target(0), 3.0), Some(Point::new(1.0, 3.0)));
    assert_eq!(m.position(Part::Target(1), 3.0), None);
}

#[test]
fn quirks_of_scenario_files_are_accepted() {
    let text = "\u{feff}# comment\r\nduration\t2,5\r\n\r\n  target 1 circle 1 1 0,5 2  \r\n";
    let m = Motion::parse(text, "m").unwrap();
    assert_eq!(m.duration, 2.5);
    assert!(!m.looping);
}

#[test]
fn a_motion_that_does_not_fit_its_scenario_is_refused_at_its_line() {
    let sc = scenario(REPORT);
    let cases: [(&str, usize, &str); 3] = [
        (
            "duration 1\n\ntarget 5 circle 1 1 1 1\n",
            3,
            "target 5: the scenario has 4 targets",
        ),
        (
            "duration 1\nobstacle 12 1 circle 1 1 1 1\n",
            2,
            "obstacle 12: the scenario has 11 obstacles",
        ),
        (
            "duration 1\nstart circle 7.5 3 1 2\n",
            2,
            "start point's path spans [6.5, 8.5] x [2, 4], outside the board [0, 8] x [0, 6]",
        ),
    ];
    for (text, line, fragment) in cases {
        let m = Motion::parse(text, "m.txt").unwrap();
        let e = m.check_fits(&sc).expect_err("does not fit");
        assert_eq!(e.line, line, "{e}");
        assert!(e.to_string().starts_with(&format!("m.txt:{line}: ")));
        assert!(e.to_string().contains(fragment), "{e}");
    }
}

#[test]
fn malformed_motions_are_refused_with_their_line() {
    let cases: [(&str, usize, &str); 25] = [
        ("", 1, "no `duration SECONDS` line"),
        ("# only a comment\n\n", 2, "no `duration SECONDS` line"),
        ("target 1 circle 1 1 1 1\n", 1, "no `duration SECONDS` line"),
        (
            "duration 0\n",
            1,
            "duration must be in (0, 1e9] seconds, got 0",
        ),
        ("duration x\n", 1, "duration: \"x\" is not a number"),
        ("duration NaN\n", 1, "not a finite number"),
        (
            "duration 1 2\n",
            1,
            "duration line (duration SECONDS) needs 2 fields, found 3",
        ),
        (
            "duration 1\nduration 2\n",
            2,
            "duration given twice (first on line 1)",
        ),
        (
            "duration 1\nloop\nloop\n",
            3,
            "loop given twice (first on line 2)",
        ),
        ("duration 1\nwobble 3\n", 2, "unknown directive \"wobble\""),
        (
            "duration 1\ntarget 0 circle 1 1 1 1\n",
            2,
            "target index: \"0\" is not a whole number from 1 on",
        ),
        (
            "duration 1\ntarget 1.5 circle 1 1 1 1\n",
            2,
            "target index: \"1.5\"",
        ),
        (
            "duration 1\ntarget 1 spiral 1 1\n",
            2,
            "unknown path kind \"spiral\"; expected one of: circle, figure-eight, keys",
        ),
        (
            "duration 1\ntarget 1 circle 1 1 1\n",
            2,
            "circle path (circle CX CY RADIUS PERIOD [PHASE]) needs 5 fields, found 4",
        ),
        (
            "duration 1\ntarget 1 circle 1 1 1 1 0 9\n",
            2,
            "needs 6 fields, found 7",
        ),
        (
            "duration 1\ntarget 1 circle 1 1 -1 1\n",
            2,
            "circle radius must be in [0, 1e9], got -1",
        ),
        (
            "duration 1\ntarget 1 circle 1 1 1 0\n",
            2,
            "period must be between 0.001 and 1e9 seconds",
        ),
        (
            "duration 1\ntarget 1 circle 1e10 1 1 1\n",
            2,
            "circle centre x must be within ±1e9",
        ),
        (
            "duration 1\ntarget 1 keys cubic\n0 1 1\n",
            2,
            "unknown interpolation \"cubic\"; expected one of: linear, smooth",
        ),
        (
            "duration 1\ntarget 1 keys linear\nloop\n",
            2,
            "target 1: keys line without keyframe lines",
        ),
        (
            "duration 1\n0 1 1\n",
            2,
            "keyframe line (t x y) outside a keys block",
        ),
        (
            "duration 1\ntarget 1 keys linear\n0 1 1\nloop\n0.5 2 2\n",
            5,
            "outside a keys block",
        ),
        (
            "duration 1\ntarget 1 keys linear\n0 1 1\n0 2 2\n",
            4,
            "keyframe time 0 does not come after the previous keyframe's time 0",
        ),
        (
            "duration 1\ntarget 1 keys linear\n0 1 1\n\n2 2 2\n",
            5,
            "keyframe time 2 is after the end of the motion (duration 1)",
        ),
        (
            "duration 1\ntarget 2 circle 1 1 1 1\n\ntarget 2 keys linear\n0 1 1\n",
            4,
            "target 2 given twice (first on line 2)",
        ),
    ];
    for (text, line, fragment) in cases {
        let (l, msg) = refused(text);
        assert_eq!(l, line, "{text:?}: {msg}");
        assert!(msg.contains(fragment), "{text:?}: {msg}");
    }
    let more: [(&str, usize, &str); 5] = [
        (
            "duration 1\ntarget 1 keys linear\n0 1\n",
            3,
            "keyframe line (t x y) needs 3 fields, found 2",
        ),
        (
            "duration 1\nobstacle 1 3 circle 1 1 1 1\n",
            2,
            "unknown obstacle end \"3\"",
        ),
        ("duration 1\nobstacle 1\n", 2, "needs 4 fields, found 2"),
        (
            "duration 1\nstart\n",
            2,
            "start line (start, then circle, figure-eight or keys) needs 2 fields, found 1",
        ),
        (
            "duration 1\ntarget 1 keys linear\n-1 1 1\n",
            3,
            "keyframe time must be in [0, 1e9] seconds, got -1",
        ),
    ];
    for (text, line, fragment) in more {
        let (l, msg) = refused(text);
        assert_eq!(l, line, "{text:?}: {msg}");
        assert!(msg.contains(fragment), "{text:?}: {msg}");
    }
    // Data lines must be text (comments may hold any bytes).
    let e = parse_bytes(
        b"# \xb3\xf3d\nduration 1\ntarget 1 circle 1 1 1 \xff\n",
        "m.txt",
        &MotionLimits::DEFAULT,
    )
    .expect_err("not text");
    assert_eq!((e.line, e.kind), (3, ParseErrorKind::NotText));
}

#[test]
fn sizes_are_bounded() {
    let limits = MotionLimits {
        max_file_bytes: 1000,
        max_parts: 2,
        max_keyframes: 3,
    };
    let e = parse_bytes(&[b'#'; 1001], "big", &limits).expect_err("too large");
    assert!(matches!(e.kind, ParseErrorKind::FileTooLarge { .. }));
    let parts =
        "duration 1\ntarget 1 circle 1 1 1 1\ntarget 2 circle 1 1 1 1\ntarget 3 circle 1 1 1 1\n";
    let e = parse_bytes(parts.as_bytes(), "m", &limits).expect_err("too many parts");
    assert_eq!(e.line, 4);
    assert!(matches!(
        e.kind,
        ParseErrorKind::TooMany {
            what: "moving parts",
            ..
        }
    ));
    let keys = "duration 9\ntarget 1 keys linear\n0 1 1\n1 1 1\n2 1 1\n3 1 1\n";
    let e = parse_bytes(keys.as_bytes(), "m", &limits).expect_err("too many keyframes");
    assert_eq!(e.line, 6);
    assert!(matches!(
        e.kind,
        ParseErrorKind::TooMany {
            what: "keyframes",
            ..
        }
    ));
    // The default limits refuse a million and one keyframes at the line over the limit.
    let mut text = String::from("duration 1e9\ntarget 1 keys linear\n");
    for i in 0..=MotionLimits::DEFAULT.max_keyframes {
        text.push_str(&format!("{i} 0 0\n"));
    }
    let e = Motion::parse(&text, "m").expect_err("over the keyframe limit");
    let treeik_core::Error::Parse(e) = e else {
        panic!("a parse error")
    };
    assert_eq!(e.line, 2 + MotionLimits::DEFAULT.max_keyframes + 1);
}

#[test]
fn motion_errors_are_their_own_kind() {
    let (_, _) = refused("duration 1\nwobble\n");
    let e = parse_bytes(b"duration 1\nwobble\n", "m", &MotionLimits::DEFAULT).unwrap_err();
    assert!(matches!(
        e.kind,
        ParseErrorKind::Motion(MotionErrorKind::UnknownWord {
            what: "directive",
            ..
        })
    ));
}
