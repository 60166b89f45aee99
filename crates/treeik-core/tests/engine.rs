//! The engine behaves as docs/algorithm.md describes: selection, whole runs
//! and their seeds and threads, checkpoints, parameters, the fast preset
//! (the operators one by one: `operators.rs`).

mod common;

use common::scenario;
use treeik_core::evolve::{preset, selection};
use treeik_core::{Config, Engine};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");
const DEEP: &str = include_str!("../../../python/treeik/scenarios/deep-tree.txt");
const LIMITS: &str = include_str!("../../../python/treeik/scenarios/joint-limits.txt");

#[test]
fn selection_keeps_size_and_infeasible_cap_every_generation() {
    let sc = scenario(REPORT);
    let cfg = Config {
        population: 80,
        infeasible_share: 0.25,
        ..Config::default()
    };
    let mut engine = Engine::new(sc, cfg, 11).unwrap();
    let cap = (0.25f64 * 80.0).floor() as usize;
    for _ in 0..30 {
        engine.step();
        let pop = engine.population();
        assert_eq!(pop.len(), 80);
        let feasible = pop.iter().filter(|i| i.feasible()).count();
        // Infeasible beyond the cap only when feasible ones ran short.
        assert!(pop.len() - feasible <= cap || feasible < 80 - cap);
        assert!(
            pop.windows(2).all(|w| w[0].cmp_score(&w[1]).is_le()),
            "sorted best first"
        );
    }
}

#[test]
fn idea_ranked_selection_runs_and_keeps_size() {
    let sc = scenario(DEEP);
    let cfg = Config {
        population: 50,
        selection: "idea-ranked".into(),
        ..Config::default()
    };
    let mut engine = Engine::new(sc, cfg, 12).unwrap();
    engine.run(10);
    assert_eq!(engine.population().len(), 50);
    let objs: Vec<(f64, f64)> = (0..20).map(|i| ((i % 7) as f64, (i % 5) as f64)).collect();
    let fronts = selection::non_dominated_fronts(&objs);
    assert_eq!(fronts.iter().map(Vec::len).sum::<usize>(), 20);
}

/// Final angles and a per-generation digest of the statistics.
type RunTrace = (Vec<Vec<f64>>, Vec<(u64, f64, u32, Option<f64>, f64)>);

fn run_history(
    preset: &str,
    text: &str,
    seed: u64,
    threads: Option<usize>,
    generations: u64,
) -> RunTrace {
    let cfg = Config {
        threads,
        population: 60,
        tournament: 5,
        ..Config::of_preset(preset).unwrap()
    };
    let mut engine = Engine::new(scenario(text), cfg, seed).unwrap();
    engine.run(generations);
    let stats = engine
        .history()
        .iter()
        .map(|s| {
            (
                s.evaluations,
                s.best_score,
                s.best_violations,
                s.best_feasible_score,
                s.mean_score,
            )
        })
        .collect();
    (
        engine
            .population()
            .iter()
            .map(|i| i.angles.clone())
            .collect(),
        stats,
    )
}

#[test]
fn same_seed_same_run_whatever_the_threads() {
    for preset in preset::names() {
        let a = run_history(preset, DEEP, 42, Some(1), 8);
        let b = run_history(preset, DEEP, 42, Some(2), 8);
        let c = run_history(preset, DEEP, 42, Some(3), 8);
        assert_eq!(a, b, "{preset}: 1 vs 2 threads");
        assert_eq!(a, c, "{preset}: 1 vs 3 threads");
        let d = run_history(preset, DEEP, 43, Some(2), 8);
        assert_ne!(a.0, d.0, "another seed, another run");
    }
}

#[test]
fn best_feasible_never_worsens_under_seed_selection() {
    for (text, seed) in [(REPORT, 1u64), (DEEP, 2), (LIMITS, 3)] {
        let cfg = Config {
            population: 100,
            ..Config::default()
        };
        let mut engine = Engine::new(scenario(text), cfg, seed).unwrap();
        engine.run(60);
        let mut last = f64::INFINITY;
        for s in engine.history() {
            if let Some(b) = s.best_feasible_score {
                assert!(b <= last, "generation {}: {b} > {last}", s.generation);
                last = b;
            }
            assert!(s.originality > 0.0 && s.originality <= 1.0);
            assert!((0.0..=1.0).contains(&s.diversity));
            assert!(s.var_score >= 0.0 && s.var_violations >= 0.0);
        }
        assert!(last.is_finite(), "feasible individuals appear");
    }
}

#[test]
fn checkpoint_resumes_bit_identically() {
    for preset in preset::names() {
        let cfg = Config {
            population: 40,
            tournament: 4,
            ..Config::of_preset(preset).unwrap()
        };
        let mut whole = Engine::new(scenario(LIMITS), cfg.clone(), 9).unwrap();
        whole.run(12);
        let mut first = Engine::new(scenario(LIMITS), cfg, 9).unwrap();
        first.run(6);
        let json = first.checkpoint().to_json();
        let mut resumed =
            Engine::resume(treeik_core::Checkpoint::from_json(&json, "cp").unwrap()).unwrap();
        resumed.run(6);
        assert_eq!(whole.population(), resumed.population(), "{preset}");
        assert_eq!(common::trace(&whole), common::trace(&resumed));
    }
}

#[test]
fn checkpoint_for_another_scenario_is_refused() {
    let e = Engine::new(
        scenario(REPORT),
        Config {
            population: 10,
            tournament: 3,
            ..Config::default()
        },
        1,
    )
    .unwrap();
    let err = Engine::from_checkpoint(scenario(DEEP), e.checkpoint()).unwrap_err();
    assert!(err.to_string().contains("another scenario"), "{err}");
}

#[test]
fn invalid_parameters_name_their_field() {
    let bad = [
        (
            Config {
                tournament: 600,
                ..Config::default()
            },
            "tournament",
        ),
        (
            Config {
                population: 1,
                ..Config::default()
            },
            "population",
        ),
        (
            Config {
                mutation: "nope".into(),
                ..Config::default()
            },
            "mutation",
        ),
        (
            Config {
                crossover: "nope".into(),
                ..Config::default()
            },
            "crossover",
        ),
        (
            Config {
                selection: "nope".into(),
                ..Config::default()
            },
            "selection",
        ),
        (
            Config {
                infeasible_share: 1.5,
                ..Config::default()
            },
            "infeasible_share",
        ),
        (
            Config {
                mutation_angle: f64::NAN,
                ..Config::default()
            },
            "mutation_angle",
        ),
        (
            Config {
                crossover_paths: Some(vec!["LX".into()]),
                ..Config::default()
            },
            "crossover_paths",
        ),
        (
            Config {
                threads: Some(0),
                ..Config::default()
            },
            "threads",
        ),
    ];
    for (cfg, field) in bad {
        match Engine::new(scenario(REPORT), cfg, 1) {
            Err(treeik_core::Error::Config { field: f, message }) => {
                assert_eq!(f, field, "{message}");
                assert!(!message.is_empty());
            }
            other => panic!("{field}: expected a config error, got {other:?}"),
        }
    }
}

#[test]
fn fast_preset_solves_the_bundled_solvable_scenarios() {
    for (name, text) in [("report", REPORT), ("deep", DEEP), ("limits", LIMITS)] {
        for seed in 0..3 {
            let mut engine =
                Engine::new(scenario(text), Config::of_preset("fast").unwrap(), seed).unwrap();
            let mut g = 0;
            while !engine.solved(1e-6) && g < 500 {
                engine.step();
                g += 1;
            }
            assert!(
                engine.solved(1e-6),
                "{name} seed {seed} unsolved after {g} generations"
            );
            let best = engine.best_feasible().unwrap();
            let ev = engine.evaluator();
            for (a, e) in best.angles.iter().zip(ev.scenario().tree.edges()) {
                assert!(e.admits(*a));
            }
            assert_eq!(ev.try_evaluate(&best.angles).unwrap().violations, 0);
        }
    }
}
