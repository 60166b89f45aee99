//! The fast preset at scale: exact construction of full trees well past depth 6,
//! construction and refinement that stop when asked, and runs too large for
//! memory refused up front.

#[path = "common/counted.rs"]
mod counted;
use counted::refine_counted;

use std::sync::atomic::{AtomicU64, Ordering::SeqCst};
use std::sync::Arc;
use treeik_core::evolve::memory;
use treeik_core::evolve::strategy::fast::construct::{construct, memory_bound};
use treeik_core::kinematics::forward_into;
use treeik_core::{
    Cancel, Config, Engine, Error, Evaluator, Individual, Objective, Point, Rng, Scenario,
};

/// A full tree of `depth` with free joints and random lengths (0.5-2, as
/// `treeik generate` draws them), its targets where a random pose puts the leaves.
fn full_tree_text(depth: usize, seed: u64) -> String {
    let mut paths = Vec::new();
    fn visit(p: String, depth: usize, out: &mut Vec<String>) {
        out.push(p.clone());
        if p.len() < depth {
            visit(format!("{p}L"), depth, out);
            visit(format!("{p}R"), depth, out);
        }
    }
    visit("L".into(), depth, &mut paths);
    visit("R".into(), depth, &mut paths);
    let mut rng = Rng::new(seed);
    let lengths: Vec<f64> = paths
        .iter()
        .map(|_| (rng.uniform(0.5, 2.0) * 100.0).round() / 100.0)
        .collect();
    let angles: Vec<f64> = paths
        .iter()
        .map(|_| (rng.uniform(0.0, 360.0) * 100.0).round() / 100.0)
        .collect();
    // Place the pose with the core's own kinematics, start at the origin first.
    let edges: Vec<treeik_core::Edge> = paths
        .iter()
        .zip(&lengths)
        .map(|(p, &l)| treeik_core::Edge {
            path: p.clone(),
            length: l,
            min: 0.0,
            max: 360.0,
        })
        .collect();
    let tree = treeik_core::Tree::from_edges(edges);
    let reach: f64 = lengths.iter().copied().fold(0.0, f64::max) * depth as f64 + 1.0;
    let start = Point::new(reach, reach);
    let mut dirs = vec![0.0; tree.len()];
    let mut ends = vec![Point::default(); tree.len()];
    forward_into(&tree, start, &angles, &mut dirs, &mut ends);
    let mut text = format!(
        "{}\n{}\n{} {}\n",
        2.0 * reach,
        2.0 * reach,
        start.x,
        start.y
    );
    for &leaf in tree.leaves() {
        let p = ends[leaf as usize];
        text += &format!("{:?} {:?}\n", p.x, p.y);
    }
    for (p, l) in paths.iter().zip(&lengths) {
        text += &format!("{p} {l} 0 360\n");
    }
    text
}

fn scenario(depth: usize, seed: u64) -> Arc<Scenario> {
    Arc::new(
        Scenario::parse(&full_tree_text(depth, seed), "full").expect("generated scenario parses"),
    )
}

#[test]
fn full_trees_of_depth_7_and_8_are_constructed_exactly() {
    for (depth, seed) in [(7, 1), (7, 2), (8, 3)] {
        let sc = scenario(depth, seed);
        let ev = Evaluator::new(sc.clone(), Objective::Squared, true);
        let zeros = vec![0.0; sc.tree.len()];
        let out = construct(ev.scene(), &zeros, &|| false);
        assert_eq!(out.solved_roots, ["L", "R"], "depth {depth}, seed {seed}");
        assert!(!out.cancelled);
        let e = ev
            .try_evaluate(&out.angles)
            .expect("constructed angles are a pose");
        assert!(
            e.max_distance() <= 1e-6,
            "depth {depth}: {}",
            e.max_distance()
        );
        assert_eq!(e.violations, 0);
    }
}

#[test]
fn fast_engine_solves_a_depth_8_tree_in_its_first_generation() {
    let sc = scenario(8, 4);
    let mut engine = Engine::new(sc, Config::of_preset("fast").unwrap(), 1).unwrap();
    engine.step();
    assert!(engine.solved(1e-6), "{:?}", engine.best().max_distance);
}

#[test]
fn construction_stops_at_the_first_cancel_and_keeps_what_it_finished() {
    let sc = scenario(8, 5);
    let ev = Evaluator::new(sc.clone(), Objective::Squared, true);
    let zeros = vec![0.0; sc.tree.len()];
    let calls = AtomicU64::new(0);
    let counting = || {
        calls.fetch_add(1, SeqCst);
        false
    };
    let full = construct(ev.scene(), &zeros, &counting);
    let all_calls = calls.load(SeqCst);
    assert!(
        all_calls > 10,
        "the construction asks often ({all_calls} times)"
    );
    // Cancelled at the 10th question: nothing after it, and the pose is the fallback's
    // wherever no subtree was finished.
    calls.store(0, SeqCst);
    let cancel_at_10 = || calls.fetch_add(1, SeqCst) + 1 >= 10;
    let cut = construct(ev.scene(), &zeros, &cancel_at_10);
    assert!(cut.cancelled);
    assert_eq!(calls.load(SeqCst), 10, "no question after the first yes");
    assert!(cut.candidates < full.candidates);
    assert!(cut.solved_roots.len() < 2);
    for &r in sc.tree.roots() {
        let path = &sc.tree.edges()[r as usize].path;
        if !cut.solved_roots.contains(path) {
            assert!(cut.angles[sc.tree.subtree(r as usize)]
                .iter()
                .all(|&a| a == 0.0));
        }
    }
}

#[test]
fn a_cancelled_first_generation_returns_at_once_and_builds_the_same_pose_next() {
    let sc = scenario(8, 8);
    let fast = || Config::of_preset("fast").unwrap();
    let mut cut = Engine::new(sc.clone(), fast(), 2).unwrap();
    let mut whole = Engine::new(sc, fast(), 2).unwrap();
    let token = Cancel::new();
    cut.set_cancel(token.clone());
    token.cancel();
    cut.step();
    assert!(cut.interrupted());
    assert_eq!(
        cut.evaluations(),
        whole.evaluations(),
        "nothing was evaluated"
    );
    assert!(!cut.solved(1e-6));
    // The construction runs again in the next step and builds the same pose.
    token.reset();
    cut.step();
    whole.step();
    assert!(!cut.interrupted());
    assert!(whole.solved(1e-6));
    assert_eq!(cut.best().angles, whole.best().angles);
    assert_eq!(cut.evaluations(), whole.evaluations());
}

#[test]
fn refinement_stops_when_cancelled_and_returns_its_start() {
    let sc = scenario(6, 6);
    let ev = Evaluator::new(sc.clone(), Objective::Squared, true);
    let mut buf = ev.buffer();
    let mut rng = Rng::new(3);
    let angles: Vec<f64> = sc
        .tree
        .edges()
        .iter()
        .map(|_| rng.uniform(0.0, 360.0))
        .collect();
    let start = Individual::evaluated(angles, &ev, &mut buf);
    let (same, evaluations) = refine_counted(&ev, &start, 25, &mut buf, &|| true);
    assert_eq!(same, start);
    assert_eq!(evaluations, 1);
    // Cancelled after three iterations: fewer evaluations than a full polish, and no worse.
    let calls = AtomicU64::new(0);
    let after_3 = || calls.fetch_add(1, SeqCst) + 1 > 3;
    let (part, part_evals) = refine_counted(&ev, &start, 25, &mut buf, &after_3);
    let (whole, whole_evals) = refine_counted(&ev, &start, 25, &mut buf, &|| false);
    assert_eq!(calls.load(SeqCst), 4);
    assert!(part_evals < whole_evals);
    assert!(part.score <= start.score && whole.score <= part.score);
}

#[test]
fn a_run_too_large_for_memory_is_refused_up_front_naming_population_and_tree() {
    let sc = scenario(12, 7);
    let config = Config {
        population: 100_000,
        tournament: 4,
        ..Config::of_preset("fast").unwrap()
    };
    let bound = memory_bound(&sc.tree);
    assert!(memory::estimate(&config, &sc, bound) > memory::MAX_MEMORY);
    match Engine::new(sc.clone(), config, 1) {
        Err(Error::Config { field, message }) => {
            assert_eq!(field, "population");
            for part in ["100000", "8190 edges", "4096 leaves", "GiB", "at most"] {
                assert!(message.contains(part), "{part:?} missing from: {message}");
            }
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    // The presets' own populations fit, on the same tree.
    for (preset, extra) in [("fast", bound), ("report", 0)] {
        let config = Config::of_preset(preset).unwrap();
        assert!(memory::estimate(&config, &sc, extra) < memory::MAX_MEMORY);
        Engine::new(sc.clone(), config, 1).unwrap();
    }
}

#[test]
fn a_failing_construction_of_a_huge_chain_tries_only_the_beams_its_size_allows() {
    use treeik_core::evolve::strategy::fast::LIMITS;
    let (beams, beam_candidates, circle_samples, widen_most) = (
        LIMITS.beams,
        LIMITS.beam_candidates,
        LIMITS.circle_samples,
        LIMITS.widen_most as u64,
    );
    // 1,000 unit edges from (100, 1100) to a target 990 away: the chain must be
    // nearly straight, and a wall across the straight way (going round it costs
    // about 20) leaves no pose, so every beam the construction allows fails.
    let n = 1000u64;
    let mut text = String::from("2200\n2200\n100 1100\n1090 1100\n");
    for k in 1..=n as usize {
        text += &format!("{} 1 0 360\n", "L".repeat(k));
    }
    text += "595 1000 595 1200\n";
    let sc = Arc::new(Scenario::parse(&text, "wall-chain").expect("the chain parses"));
    let ev = Evaluator::new(sc.clone(), Objective::Linear, false);
    let out = construct(ev.scene(), &vec![0.0; n as usize], &|| false);
    assert!(out.solved_roots.is_empty() && out.approximate_roots.is_empty());
    // Each try examines at most edges x beam x samples directions, and each of
    // its at most `widen_most` widened joints as many again with every larger
    // beam within the bound; two rounds of limit tolerances over the beams within
    // the bound, and the try with slack at the first beam.
    let per_try = |b: usize| n * b as u64 * circle_samples as u64;
    let allowed: Vec<usize> = beams
        .iter()
        .copied()
        .filter(|&b| per_try(b) <= beam_candidates)
        .collect();
    assert!(allowed.len() < beams.len(), "the bound drops a beam here");
    let with_widening = |b: usize| {
        per_try(b)
            + widen_most
                * allowed
                    .iter()
                    .filter(|&&w| w > b)
                    .map(|&w| per_try(w))
                    .sum::<u64>()
    };
    let most: u64 =
        2 * allowed.iter().map(|&b| with_widening(b)).sum::<u64>() + with_widening(allowed[0]);
    assert!(
        out.pairs > 0 && out.pairs <= most,
        "{} directions examined, at most {most}",
        out.pairs
    );
}

/// A chain of `edges` free edges (lengths 0.5-2) bent at most `bend` degrees at
/// every joint, from (1, 5) towards +x, its target where that pose puts the leaf.
fn stretched_chain(edges: usize, bend: f64, seed: u64) -> Arc<Scenario> {
    let mut rng = Rng::new(seed);
    let lengths: Vec<f64> = (0..edges).map(|_| rng.uniform(0.5, 2.0)).collect();
    let mut angles: Vec<f64> = (0..edges).map(|_| rng.uniform(-bend, bend)).collect();
    angles[0] += 90.0;
    let mut text = String::from("60\n10\n1 5\n0 0\n");
    for (k, l) in lengths.iter().enumerate() {
        text += &format!("{} {l} 0 360\n", "L".repeat(k + 1));
    }
    let sc = Scenario::parse(&text, "stretched").expect("the chain parses");
    let mut dirs = vec![0.0; edges];
    let mut ends = vec![Point::default(); edges];
    forward_into(&sc.tree, sc.start, &angles, &mut dirs, &mut ends);
    let text = text.replacen(
        "\n0 0\n",
        &format!("\n{} {}\n", ends[edges - 1].x, ends[edges - 1].y),
        1,
    );
    Arc::new(Scenario::parse(&text, "stretched").expect("the chain parses"))
}

/// Nearly stretched 20-edge chains (every joint within 3 degrees of straight,
/// the suite's stretched-chain-20) are constructed, and solved to 1e-9 in
/// generation 1 by the polish of that construction: near the edge of its reach
/// only a few degrees of each sampled joint's circle are usable, which 32 even
/// directions mostly missed (the evolution then took 5-15 generations).
#[test]
fn nearly_stretched_chains_are_solved_in_generation_1() {
    let mut missed = Vec::new();
    for seed in 1..=20 {
        let sc = stretched_chain(20, 3.0, seed);
        let config = Config {
            threads: Some(1),
            ..Config::of_preset("fast").unwrap()
        };
        let mut engine = Engine::new(sc, config, 1).unwrap();
        engine.step();
        if !engine.state().solved(1e-9) {
            missed.push(seed);
        }
    }
    assert_eq!(
        missed,
        Vec::<u64>::new(),
        "chains not solved in generation 1"
    );
}
