//! Interrupting a run anywhere (issue 11): a cancel while the initial population
//! is drawn keeps what was drawn and the run then goes on as if nothing had
//! happened; cancellable statistics give the same figures when not cancelled and
//! say plainly (NaN) what a cancel left out; checkpoints carry both. Nothing here
//! looks at a clock: tokens fire before the work, and slices are counted.

mod common;

use common::trace;
use std::collections::HashSet;
use treeik_core::evolve::stats::{Statistics, CANCELLABLE_WORK};
use treeik_core::evolve::{preset, strategy};
use treeik_core::{Cancel, Checkpoint, Engine, Individual, LoadPhase, Loaded, Rng, Scenario};

const DEEP: &str = include_str!("../../../python/treeik/scenarios/deep-tree.txt");
const UNREACHABLE: &str = include_str!("../../../python/treeik/scenarios/unreachable.txt");

use common::{scenario, small};

fn fired() -> Cancel {
    let c = Cancel::new();
    c.cancel();
    c
}

/// Every statistic of every generation but the seconds.
fn timeless(e: &Engine) -> Vec<Statistics> {
    e.history()
        .iter()
        .map(|s| Statistics {
            seconds: 0.0,
            ..s.clone()
        })
        .collect()
}

/// An engine of `preset` built with a token that has fired, in slices of `slice`.
fn cut(text: &str, preset: &str, slice: usize, seed: u64) -> (Engine, Cancel) {
    let token = fired();
    let strategy = preset::strategy(preset).unwrap();
    let e = Engine::create(
        scenario(text),
        small(preset),
        strategy,
        seed,
        token.clone(),
        Some(slice),
    )
    .unwrap();
    (e, token)
}

#[test]
fn a_cancel_while_the_initial_population_is_drawn_keeps_the_first_slice_best_first() {
    for name in preset::names() {
        let (e, _) = cut(DEEP, name, 3, 7);
        assert!(e.interrupted(), "{name}");
        assert!(!e.initialised(), "{name}");
        assert_eq!(e.population().len(), 3, "{name}: one slice");
        assert_eq!(e.evaluations(), 3, "{name}");
        assert_eq!(e.generation(), 0);
        let pop = e.population();
        assert!(
            pop.windows(2).all(|w| w[0].cmp_score(&w[1]).is_le()),
            "best first"
        );
        assert_eq!(e.history().len(), 1);
        assert_eq!(
            e.history()[0].evaluations,
            3,
            "history[0] describes what was drawn"
        );
        assert_eq!(e.best().score, pop[0].score);
    }
}

#[test]
fn the_next_steps_complete_the_initial_population_and_the_run_is_the_uninterrupted_one() {
    for name in preset::names() {
        for text in [DEEP, UNREACHABLE] {
            let mut whole = Engine::new(scenario(text), small(name), 7).unwrap();
            whole.run(6);
            let (mut e, token) = cut(text, name, 3, 7);
            token.reset();
            e.run(6);
            assert!(e.initialised());
            assert_eq!(trace(&whole), trace(&e), "{name}");
            assert_eq!(
                timeless(&whole),
                timeless(&e),
                "{name}: history[0] is replaced"
            );
            assert_eq!(whole.population(), e.population(), "{name}");
        }
    }
}

#[test]
fn with_the_token_still_fired_each_step_draws_one_more_slice_without_advancing() {
    // The report preset draws all 40 individuals before generation 1: 3 at
    // construction, then one slice of 3 per step while the token stays fired.
    let (mut e, token) = cut(DEEP, "report", 3, 2);
    let mut steps = 0;
    loop {
        let st = e.step();
        steps += 1;
        assert!(e.interrupted());
        if e.initialised() {
            break;
        }
        assert_eq!(st.generation, 0, "the generation does not advance");
        assert_eq!(e.generation(), 0);
        assert_eq!(e.history().len(), 1);
        assert_eq!(e.history()[0], st);
        assert_eq!(e.population().len(), 3 + 3 * steps);
    }
    // 37 more individuals in slices of 3: 12 interrupted steps, the 13th completes them
    // and goes on to generation 1 (cut after its first slice, the token being fired).
    assert_eq!(steps, 13);
    assert_eq!(e.generation(), 1);
    assert!(e.interrupted());
    assert_eq!(e.population().len(), 40);
    token.reset();
    e.step();
    assert!(!e.interrupted());
}

#[test]
fn a_checkpoint_of_an_incomplete_initial_population_resumes_the_same_run() {
    for entry in strategy::REGISTRY {
        let name = preset::REGISTRY
            .iter()
            .find(|p| p.build.strategy == entry.name)
            .map_or("report", |p| p.name);
        let mut whole = Engine::new(scenario(DEEP), small(name), 9).unwrap();
        whole.run(5);
        let (e, _) = cut(DEEP, name, 2, 9);
        let cp = e.checkpoint();
        assert!(cp.initial_incomplete, "{name}");
        let json = cp.to_json();
        assert!(json.contains("\"initial_incomplete\":true"), "{name}");
        let mut resumed = Engine::resume(Checkpoint::from_json(&json, "cp").unwrap()).unwrap();
        assert!(!resumed.initialised());
        resumed.run(5);
        assert_eq!(trace(&whole), trace(&resumed), "{name}");
        assert_eq!(whole.population(), resumed.population(), "{name}");
        // a complete run's checkpoint does not write the field at all
        assert!(!whole.checkpoint().to_json().contains("initial_incomplete"));
    }
}

#[test]
fn an_incomplete_initial_population_must_be_generation_0() {
    let (e, _) = cut(DEEP, "report", 2, 9);
    let mut cp = e.checkpoint();
    cp.generation = 1;
    cp.history.push(cp.history[0].clone());
    let err = Engine::resume(cp).unwrap_err().to_string();
    assert!(err.contains("incomplete initial population"), "{err}");
}

/// A population of `n` individuals on `scenario` without evaluating them (the
/// statistics read only angles, scores and violations), with exact copies and
/// near-copies (below the originality resolution) among them.
fn population(sc: &Scenario, n: usize) -> Vec<Individual> {
    let dof = sc.dof();
    let mut rng = Rng::derive(3, 0, 0);
    let mut out: Vec<Individual> = Vec::with_capacity(n);
    for i in 0..n {
        let angles: Vec<f64> = match i % 5 {
            1 => out[i - 1].angles.clone(),
            2 => out[i - 2].angles.iter().map(|a| a + 1e-12).collect(),
            3 => {
                let mut a = out[i - 3].angles.clone();
                a[dof - 1] += 1e-6;
                a
            }
            _ => (0..dof).map(|_| rng.uniform(-180.0, 180.0)).collect(),
        };
        out.push(Individual {
            angles,
            score: i as f64,
            violations: (i % 3) as u32,
            max_distance: 1.0 + i as f64,
            subtree_score: Vec::new(),
            subtree_violations: Vec::new(),
        });
    }
    out
}

/// A full binary tree of `depth` levels (2^(depth+1) - 2 edges), every leaf aimed at one point.
fn full_tree(depth: u32) -> String {
    let mut paths: Vec<String> = vec!["L".into(), "R".into()];
    let mut level = paths.clone();
    for _ in 1..depth {
        level = level
            .iter()
            .flat_map(|p| [format!("{p}L"), format!("{p}R")])
            .collect();
        paths.extend(level.iter().cloned());
    }
    let mut lines = vec!["1000".to_string(), "1000".into(), "500 500".into()];
    lines.extend(level.iter().map(|_| "500 600".to_string()));
    lines.extend(paths.iter().map(|p| format!("{p} 1 -10 10")));
    lines.join("\n") + "\n"
}

/// Originality and diversity as their definitions say, the slow way.
fn reference(pop: &[Individual], dof: usize) -> (f64, f64) {
    let n = pop.len() as f64;
    let keys: HashSet<Vec<i64>> = pop
        .iter()
        .map(|i| i.angles.iter().map(|a| (a / 1e-9).round() as i64).collect())
        .collect();
    let mut spread = 0.0;
    for j in 0..dof {
        let (mut s, mut c) = (0.0, 0.0);
        for ind in pop {
            let (sj, cj) = treeik_core::angle::sin_cos_deg(ind.angles[j]);
            s += sj;
            c += cj;
        }
        spread += 1.0 - (f64::hypot(s, c) / n).min(1.0);
    }
    (keys.len() as f64 / n, spread / dof as f64)
}

#[test]
fn statistics_are_the_same_figures_whether_cancellable_or_not() {
    let sc = Scenario::parse(&full_tree(9), "t").unwrap(); // 1,022 edges
    let pop = population(&sc, 1100); // 1,124,200 angles: over the cancellable threshold
    assert!(pop.len() * sc.dof() > CANCELLABLE_WORK);
    let (originality, diversity) = reference(&pop, sc.dof());
    let a = Statistics::of(&pop, &sc.tree, 4, 5, 6.0);
    assert_eq!(a.originality.to_bits(), originality.to_bits());
    assert_eq!(a.diversity.to_bits(), diversity.to_bits());
    assert!(a.originality <= 0.8, "copies and near-copies count once");
    let b = Statistics::of_cancellable(&pop, &sc.tree, 4, 5, 6.0, &Cancel::new());
    assert_eq!(a, b);
    assert!(a.complete());
}

#[test]
fn a_fired_token_leaves_originality_and_diversity_nan_on_a_huge_population_only() {
    let sc = Scenario::parse(&full_tree(9), "t").unwrap();
    let pop = population(&sc, 1100);
    let full = Statistics::of(&pop, &sc.tree, 4, 5, 6.0);
    let cut = Statistics::of_cancellable(&pop, &sc.tree, 4, 5, 6.0, &fired());
    assert!(cut.originality.is_nan() && cut.diversity.is_nan());
    assert!(!cut.complete());
    // every other figure is computed in full
    let strip = |s: &Statistics| Statistics {
        originality: 0.0,
        diversity: 0.0,
        ..s.clone()
    };
    assert_eq!(strip(&full), strip(&cut));
    // below the threshold the figures are always computed
    let few = &pop[..500];
    assert!(few.len() * sc.dof() <= CANCELLABLE_WORK);
    assert_eq!(
        Statistics::of_cancellable(few, &sc.tree, 4, 5, 6.0, &fired()),
        Statistics::of(few, &sc.tree, 4, 5, 6.0)
    );
}

#[test]
fn a_checkpoint_keeps_statistics_a_cancel_left_out() {
    let mut e = Engine::new(scenario(DEEP), small("report"), 1).unwrap();
    e.run(2);
    let mut cp = e.checkpoint();
    cp.history[2].originality = f64::NAN;
    cp.history[2].diversity = f64::NAN;
    let json = cp.to_json();
    assert!(
        json.contains("\"originality\":null"),
        "NaN is written as null"
    );
    let back = Checkpoint::from_json(&json, "cp").unwrap();
    assert!(back.history[2].originality.is_nan() && back.history[2].diversity.is_nan());
    assert_eq!(back.history[1], cp.history[1]);
    let mut resumed = Engine::resume(back).unwrap();
    resumed.run(3);
    e.run(3);
    assert_eq!(trace(&e), trace(&resumed));
    assert_eq!(e.population(), resumed.population());
}

fn restarts(e: &Engine) -> u64 {
    e.checkpoint().state["restarts"].as_u64().unwrap()
}

#[test]
fn a_cancelled_fast_restart_leaves_the_population_and_the_next_step_restarts() {
    let make = || Engine::new(scenario(UNREACHABLE), small("fast"), 3).unwrap();
    let mut whole = make();
    let mut k = 0;
    while restarts(&whole) == 0 {
        whole.step();
        k += 1;
        assert!(k < 200, "the fast preset restarts on a stagnant run");
    }
    let mut e = make();
    e.run(k - 1);
    let token = e.cancel_token();
    token.cancel();
    e.step();
    assert!(e.interrupted());
    assert_eq!(restarts(&e), 0, "no restart in a cancelled step");
    token.reset();
    e.step();
    assert_eq!(restarts(&e), 1, "the next step restarts");
}

/// A run of `preset` on DEEP stepped `n` generations, and its checkpoint.
fn checkpointed(preset: &str, n: u64) -> (Engine, Checkpoint) {
    let mut e = Engine::new(scenario(DEEP), small(preset), 4).unwrap();
    e.run(n);
    let cp = e.checkpoint();
    (e, cp)
}

#[test]
fn a_cancel_while_a_checkpoint_is_re_evaluated_stops_at_a_slice_boundary_and_keeps_nothing() {
    for name in preset::names() {
        let (_, cp) = checkpointed(name, 3);
        let n = cp.population.len();
        // Looked at before every slice of 3: the fourth look fires, after 3 slices.
        let loaded = Engine::from_checkpoint_cancellable(
            scenario(DEEP),
            cp.clone(),
            Cancel::after_looks(3),
            Some(3),
        )
        .unwrap();
        match loaded {
            Loaded::Interrupted { phase, individuals } => {
                assert_eq!(phase, LoadPhase::Evaluating, "{name}");
                assert_eq!(individuals, 9, "{name}: three slices of 3 of {n}");
            }
            Loaded::Ready(_) => panic!("{name}: the token fired"),
        }
        // A token that has fired before the load: not one individual re-evaluated.
        match Engine::from_checkpoint_cancellable(scenario(DEEP), cp.clone(), fired(), None)
            .unwrap()
        {
            Loaded::Interrupted { individuals, .. } => assert_eq!(individuals, 0, "{name}"),
            Loaded::Ready(_) => panic!("{name}: the token had fired"),
        }
        // A token that fires after the last slice is never seen fired.
        let slices = n.div_ceil(7) as u64;
        let token = Cancel::after_looks(slices);
        let loaded =
            Engine::from_checkpoint_cancellable(scenario(DEEP), cp, token.clone(), Some(7))
                .unwrap();
        assert!(
            matches!(loaded, Loaded::Ready(_)),
            "{name}: {slices} slices of 7 for {n}"
        );
        assert!(
            token.is_cancelled(),
            "{name}: looked at once per slice, no more"
        );
    }
}

#[test]
fn a_checkpoint_whose_load_was_interrupted_resumes_the_straight_run() {
    for name in preset::names() {
        let (mut whole, cp) = checkpointed(name, 3);
        whole.run(4);
        let json = cp.to_json();
        // interrupted while reading, then while re-evaluating: the text is all there is, and it is unchanged
        let read =
            Checkpoint::from_json_cancellable(&json, "cp", &[], &Cancel::after_looks(2)).unwrap();
        assert!(
            matches!(
                read,
                Loaded::Interrupted {
                    phase: LoadPhase::Reading,
                    individuals: 2
                }
            ),
            "{name}: {read:?}"
        );
        let back =
            match Checkpoint::from_json_cancellable(&json, "cp", &[], &Cancel::new()).unwrap() {
                Loaded::Ready(cp) => cp,
                Loaded::Interrupted { .. } => panic!("{name}: a fresh token never fires"),
            };
        assert_eq!(back, Checkpoint::from_json(&json, "cp").unwrap());
        let cut =
            Engine::resume_cancellable(back.clone(), Cancel::after_looks(1), Some(2)).unwrap();
        assert!(matches!(
            cut,
            Loaded::Interrupted {
                phase: LoadPhase::Evaluating,
                individuals: 2
            }
        ));
        let straight =
            |slice| match Engine::resume_cancellable(back.clone(), Cancel::new(), slice).unwrap() {
                Loaded::Ready(mut e) => {
                    e.run(4);
                    e
                }
                Loaded::Interrupted { .. } => panic!("{name}: a fresh token never fires"),
            };
        for slice in [None, Some(1), Some(7)] {
            let e = straight(slice);
            assert_eq!(trace(&whole), trace(&e), "{name}, slice {slice:?}");
            assert_eq!(
                whole.population(),
                e.population(),
                "{name}, slice {slice:?}"
            );
            assert_eq!(timeless(&whole), timeless(&e), "{name}");
        }
        let mut plain = Engine::resume(Checkpoint::from_json(&json, "cp").unwrap()).unwrap();
        plain.run(4);
        assert_eq!(whole.population(), plain.population(), "{name}");
    }
}

#[test]
fn a_fired_token_does_not_hide_a_bad_checkpoint() {
    let (_, mut cp) = checkpointed("report", 1);
    cp.population[0][0] = f64::NAN;
    let err = Engine::from_checkpoint_cancellable(scenario(DEEP), cp, fired(), None).unwrap_err();
    assert!(err.to_string().contains("individual 0"), "{err}");
}

#[test]
fn a_token_of_after_looks_fires_on_the_look_after_its_count_and_reset_disarms_it() {
    let t = Cancel::after_looks(2);
    assert!(!t.is_cancelled());
    assert!(!t.is_cancelled());
    assert!(t.is_cancelled());
    assert!(t.clone().is_cancelled(), "clones share it");
    t.reset();
    assert!((0..100).all(|_| !t.is_cancelled()));
}
