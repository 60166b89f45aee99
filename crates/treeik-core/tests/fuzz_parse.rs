//! Bounded fuzzing of the scenario parser: mutated versions of the bundled
//! scenarios (byte flips, line deletions, duplications and swaps, random
//! tokens, huge numbers, long paths, CR/BOM/tabs) must parse or be refused with
//! a located, non-empty message, and never panic. Accepted scenarios are also
//! written back, evaluated and stepped for a generation, so odd but valid
//! inputs (huge coordinates, zero-width joints) cannot crash what follows.
//! The case counts keep the whole file to a few seconds in a debug build;
//! `TREEIK_FUZZ_CASES=20000 cargo test --release --test fuzz_parse` fuzzes longer.

#[path = "common/mangle.rs"]
mod mangle;

use proptest::prelude::*;
use std::sync::Arc;
use treeik_core::scenario::parse_bytes;
use treeik_core::{Config, Engine, Evaluator, Limits, Objective, ParseErrorKind, Scenario};

const BUNDLED: [(&str, &str); 6] = [
    (
        "report-example",
        include_str!("../../../python/treeik/scenarios/report-example.txt"),
    ),
    (
        "narrow-passage",
        include_str!("../../../python/treeik/scenarios/narrow-passage.txt"),
    ),
    (
        "joint-limits",
        include_str!("../../../python/treeik/scenarios/joint-limits.txt"),
    ),
    (
        "unreachable",
        include_str!("../../../python/treeik/scenarios/unreachable.txt"),
    ),
    (
        "deep-tree",
        include_str!("../../../python/treeik/scenarios/deep-tree.txt"),
    ),
    (
        "chain-and-unbalanced",
        include_str!("../../../python/treeik/scenarios/chain-and-unbalanced.txt"),
    ),
];

/// Tokens that stress number parsing, path checks and field counts.
const TOKENS: [&str; 24] = [
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e309",
    "1e-320",
    "0",
    "-0",
    "1,5",
    "1,5,5",
    ",",
    "1.2.3",
    "L",
    "R",
    "LX",
    "LLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLLL",
    "#",
    "\u{feff}",
    "\u{a0}",
    "ż",
    "99999999999999999999999999999",
    "\t",
    "0x10",
];

/// Parse `bytes` and check the outcome: Ok, or an error located within the file.
fn check(bytes: &[u8]) -> Option<Scenario> {
    match parse_bytes(bytes, "fuzz.txt", &Limits::DEFAULT) {
        Ok(sc) => Some(sc),
        Err(e) => {
            mangle::assert_located(bytes, e.line, &e.to_string());
            None
        }
    }
}

/// What follows parsing must not panic either: writing back, evaluation, a generation.
fn exercise(sc: Scenario, seed: u64) {
    let text = sc.to_text();
    let again = parse_bytes(text.as_bytes(), "written", &Limits::DEFAULT)
        .unwrap_or_else(|e| panic!("written scenario does not parse back: {e}\n{text}"));
    assert_eq!(again.tree, sc.tree);
    assert_eq!(again.targets, sc.targets);
    assert_eq!(again.obstacles, sc.obstacles);
    let sc = Arc::new(sc);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let pose: Vec<f64> = sc.tree.edges().iter().map(|e| e.min).collect();
    let eval = ev
        .try_evaluate(&pose)
        .expect("the min angles are a valid pose");
    assert_eq!(eval.leaf_distances.len(), sc.targets.len());
    if sc.dof() <= 128 && sc.obstacles.len() <= 128 {
        for preset in treeik_core::evolve::preset::names() {
            let config = Config {
                population: 6,
                tournament: 2,
                threads: Some(1),
                ..Config::of_preset(preset).unwrap()
            };
            let mut engine = Engine::new(sc.clone(), config, seed).expect("a valid configuration");
            engine.step();
            assert_eq!(engine.generation(), 1);
            // The fast strategy draws its population only when its construction falls short.
            let len = engine.population().len();
            if engine.strategy_name() == "fast" {
                assert!((1..=6).contains(&len), "{len}");
            } else {
                assert_eq!(len, 6);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: mangle::fuzz_cases(),
        max_shrink_iters: 2000,
        .. ProptestConfig::default()
    })]

    /// Mutated bundled scenarios parse or are refused with a located message.
    #[test]
    fn mutated_bundled_files(
        which in 0..BUNDLED.len(),
        mutations in prop::collection::vec(mangle::mutation(TOKENS.len(), 5), 1..6),
        seed in any::<u64>(),
    ) {
        let mut bytes = BUNDLED[which].1.as_bytes().to_vec();
        for m in &mutations {
            mangle::apply(&mut bytes, m, &TOKENS);
        }
        if let Some(sc) = check(&bytes) {
            exercise(sc, seed);
        }
    }

    /// Arbitrary bytes (mostly scenario-like characters) never panic the parser.
    #[test]
    fn random_bytes(bytes in prop::collection::vec(
        prop_oneof![
            4 => prop::sample::select(b"0123456789 .,-LR\n".to_vec()),
            1 => any::<u8>(),
        ],
        0..400,
    )) {
        if let Some(sc) = check(&bytes) {
            exercise(sc, 1);
        }
    }

    /// Scenario-shaped files built from random numbers (huge, tiny, negative).
    #[test]
    fn random_numbers(
        board in (prop::num::f64::POSITIVE | prop::num::f64::NORMAL, prop::num::f64::ANY),
        start in (prop::num::f64::ANY, prop::num::f64::ANY),
        edge in (prop::num::f64::ANY, prop::num::f64::ANY, prop::num::f64::ANY),
        obstacle in prop::array::uniform4(prop::num::f64::ANY),
    ) {
        let text = format!(
            "{}\n{}\n{} {}\n1 1\n2 2\nL {} {} {}\nR 1 0 360\n{} {} {} {}\n",
            board.0, board.1, start.0, start.1, edge.0, edge.1, edge.2,
            obstacle[0], obstacle[1], obstacle[2], obstacle[3],
        );
        if let Some(sc) = check(text.as_bytes()) {
            exercise(sc, 2);
        }
    }
}

/// Every bundled file parses unchanged (the seeds of the fuzzing are valid).
#[test]
fn bundled_files_parse() {
    for (name, text) in BUNDLED {
        let sc = check(text.as_bytes()).unwrap_or_else(|| panic!("{name} does not parse"));
        exercise(sc, 3);
    }
}

fn too_many(bytes: &[u8], what: &str) -> usize {
    let e = parse_bytes(bytes, "big.txt", &Limits::DEFAULT).expect_err("over a limit");
    match e.kind {
        ParseErrorKind::TooMany { what: w, .. } => assert_eq!(w, what),
        other => panic!("expected TooMany {what}, got {other:?}"),
    }
    e.line
}

/// Two million target lines are refused at the first target over the limit,
/// without reading the rest into memory.
#[test]
fn two_million_targets_refused() {
    let mut text = String::from("10\n10\n5 5\n");
    text.push_str(&"1 1\n".repeat(2_000_000));
    text.push_str("L 1 0 360\n");
    let line = too_many(text.as_bytes(), "targets");
    assert_eq!(line, 3 + Limits::DEFAULT.max_targets + 1);
}

/// A file with 65,537 edges is refused at the 65,537th edge line.
#[test]
fn edge_limit_refused() {
    let n = Limits::DEFAULT.max_edges + 1;
    let mut text = String::from("10\n10\n5 5\n");
    // A complete binary tree of depth 16 (65,534 edges) plus a deeper chain.
    let mut paths: Vec<String> = vec!["L".into(), "R".into()];
    let mut all = paths.clone();
    while all.len() < n {
        let mut next = Vec::new();
        for p in &paths {
            for c in ["L", "R"] {
                if all.len() + next.len() < n {
                    next.push(format!("{p}{c}"));
                }
            }
        }
        all.extend(next.iter().cloned());
        paths = next;
    }
    assert_eq!(all.len(), n);
    for p in &all {
        text.push_str(p);
        text.push_str(" 1 0 360\n");
    }
    let line = too_many(text.as_bytes(), "edges");
    assert_eq!(line, 3 + n);
}

/// 100,001 obstacles are refused; a file over 64 MiB is refused before parsing.
#[test]
fn obstacle_and_size_limits_refused() {
    let mut text = String::from("10\n10\n5 5\n1 1\nL 1 0 360\n");
    text.push_str(&"1 2 3 4\n".repeat(Limits::DEFAULT.max_obstacles + 1));
    too_many(text.as_bytes(), "obstacles");

    let big = vec![b'#'; Limits::DEFAULT.max_file_bytes as usize + 1];
    let e = parse_bytes(&big, "big.txt", &Limits::DEFAULT).expect_err("too large");
    assert!(matches!(e.kind, ParseErrorKind::FileTooLarge { .. }), "{e}");
    assert_eq!(e.line, 1);
}

/// A deep chain (its paths make the file grow with the square of the depth, so
/// the 64 MiB limit caps a chain near depth 11,500) parses and evaluates: no
/// recursion depth to overflow.
#[test]
fn deep_chain_evaluates() {
    let n = 4_000;
    let mut text = String::from("10\n10\n5 5\n1 1\n");
    for d in 1..=n {
        text.push_str(&"L".repeat(d));
        text.push_str(" 0.0001 0 360\n");
    }
    let sc = check(text.as_bytes()).expect("a deep chain is valid");
    assert_eq!(sc.tree.depth(), n);
    let ev = Evaluator::new(Arc::new(sc), Objective::Linear, true);
    let eval = ev.try_evaluate(&vec![0.0; n]).expect("valid pose");
    assert_eq!(eval.leaf_distances.len(), 1);
}
