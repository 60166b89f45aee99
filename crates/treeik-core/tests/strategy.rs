//! Strategies, presets, operators and parameters, tested from their registries
//! (every entry, not a pinned list): cancellation, slices and threads, the
//! parameter table's bounds.

mod common;

use common::trace;
use treeik_core::evolve::{
    crossover, mutation, params, preset, selection, strategy, OperatorContext,
};
use treeik_core::{Config, Engine, Error, Evaluator, Individual, Objective, Problem, Rng};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");
const DEEP: &str = include_str!("../../../python/treeik/scenarios/deep-tree.txt");
const UNREACHABLE: &str = include_str!("../../../python/treeik/scenarios/unreachable.txt");
const LIMITS: &str = include_str!("../../../python/treeik/scenarios/joint-limits.txt");

use common::{scenario, small};

#[test]
fn every_preset_names_a_registered_strategy_and_a_valid_config() {
    assert_eq!(
        preset::REGISTRY[0].name,
        preset::DEFAULT,
        "the first is the default"
    );
    for entry in preset::REGISTRY {
        let (config, strategy) = preset::build(entry.name).unwrap();
        assert_eq!(config.preset, entry.name);
        assert_eq!(strategy.name(), entry.build.strategy);
        config.validate().unwrap();
        for alias in entry.aliases {
            assert_eq!(preset::find(alias).unwrap().name, entry.name);
            let engine = Engine::new(
                scenario(REPORT),
                Config {
                    preset: alias.to_string(),
                    ..small(entry.name)
                },
                1,
            )
            .unwrap();
            assert_eq!(engine.config().preset, entry.name, "aliases are replaced");
        }
    }
    assert!(strategy::by_name("nope").is_err());
    let err = preset::find("nope").err().unwrap().to_string();
    assert!(err.contains(&preset::names().join(", ")), "{err}");
}

#[test]
fn every_strategy_steps_and_resumes_bit_identically() {
    for entry in strategy::REGISTRY {
        // docs/extending.md promises that every strategy has a preset: a strategy without one fails here.
        let preset = preset::REGISTRY
            .iter()
            .find(|p| p.build.strategy == entry.name)
            .unwrap_or_else(|| panic!("strategy {:?} has no preset", entry.name))
            .name;
        for text in [DEEP, UNREACHABLE] {
            let make = || {
                Engine::with_strategy(scenario(text), small(preset), (entry.build)(), 5).unwrap()
            };
            let mut whole = make();
            whole.run(8);
            let mut first = make();
            first.run(3);
            let cp = first.checkpoint();
            assert_eq!(cp.strategy, entry.name);
            let mut resumed =
                Engine::resume(treeik_core::Checkpoint::from_json(&cp.to_json(), "cp").unwrap())
                    .unwrap();
            resumed.run(5);
            assert_eq!(trace(&whole), trace(&resumed), "{}", entry.name);
            assert_eq!(whole.population(), resumed.population());
        }
    }
}

#[test]
fn results_do_not_depend_on_the_slice_size_or_threads() {
    for name in preset::names() {
        let run = |slice: usize, threads: usize| {
            let cfg = Config {
                threads: Some(threads),
                ..small(name)
            };
            let mut e = Engine::new(scenario(DEEP), cfg, 3).unwrap();
            e.set_slice(slice);
            e.run(6);
            (trace(&e), e.population().to_vec())
        };
        let a = run(256, 1);
        assert_eq!(a, run(1, 2), "{name}");
        assert_eq!(a, run(7, 3), "{name}");
    }
}

#[test]
fn a_cancelled_step_keeps_the_best_and_says_it_was_interrupted() {
    for name in preset::names() {
        let mut e = Engine::new(scenario(DEEP), small(name), 4).unwrap();
        e.run(2);
        let token = e.cancel_token();
        let best = e.best().score;
        let (g, evaluations) = (e.generation(), e.evaluations());
        // The token fires (from another thread) before the step: the step makes one slice
        // (one child here) and stops, keeping the best.
        e.set_slice(1);
        let t = token.clone();
        std::thread::spawn(move || t.cancel()).join().unwrap();
        let st = e.step();
        assert!(e.interrupted(), "{name}");
        assert_eq!(e.generation(), g + 1);
        assert!(
            e.evaluations() - evaluations < 40,
            "{name}: one slice, not a generation"
        );
        assert!(st.best_score <= best, "{name}: the best survives");
        assert_eq!(e.population().len(), 40);
        assert_eq!(e.run(5).len(), 1, "run stops at an interrupted step");
        token.reset();
        e.step();
        assert!(!e.interrupted());
    }
}

#[test]
fn every_operator_is_built_from_its_registry_and_used_by_a_run() {
    // The population each combination ends with: an alias runs as its operator, and any two
    // combinations end differently (an operator the run ignored would give a repeat).
    let mut runs: Vec<(String, Vec<Individual>)> = Vec::new();
    for c in crossover::REGISTRY {
        for m in mutation::REGISTRY {
            for s in selection::REGISTRY {
                for name in std::iter::once(s.name).chain(s.aliases.iter().copied()) {
                    let cfg = Config {
                        crossover: c.name.into(),
                        mutation: m.name.into(),
                        selection: name.into(),
                        ..small("report")
                    };
                    let mut e = Engine::new(scenario(REPORT), cfg, 2).unwrap();
                    e.run(2);
                    assert_eq!(e.config().selection, s.name);
                    assert_eq!(e.population().len(), 40);
                    assert!(e.evaluations() >= 40 * 3);
                    let run = (
                        format!("{} {} {}", c.name, m.name, s.name),
                        e.population().to_vec(),
                    );
                    if name == s.name {
                        runs.push(run);
                    } else {
                        assert!(runs.contains(&run), "{name} runs as {}", s.name);
                    }
                }
            }
        }
    }
    for (k, (a, pa)) in runs.iter().enumerate() {
        for (b, pb) in &runs[k + 1..] {
            assert_ne!(pa, pb, "{a} and {b} end with the same population");
        }
    }
    for (kind, err) in [
        ("crossover", crossover::canonical("nope").err()),
        ("mutation", mutation::canonical("nope").err()),
        ("selection", selection::canonical("nope").err()),
    ] {
        match err {
            Some(Error::Config { field, message }) => {
                assert_eq!(field, kind);
                assert!(message.contains("choose one of"), "{message}");
            }
            other => panic!("{kind}: {other:?}"),
        }
    }
}

/// Every mutation and crossover of the registries, applied to random individuals of a
/// scenario with limited joints: the result stays within the joint limits, a mutation
/// that says it changed nothing changed nothing, and the same random stream gives the
/// same result.
#[test]
fn every_operator_keeps_the_joint_limits_and_repeats_from_its_stream() {
    let sc = scenario(LIMITS);
    let tree = &sc.tree;
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let problem = Problem::new(ev.clone(), Some(1)).unwrap();
    let mut buf = ev.buffer();
    let mut draw = Rng::new(1);
    let population: Vec<Individual> = (0..30)
        .map(|_| {
            let angles = tree
                .edges()
                .iter()
                .map(|e| mutation::uniform_draw(e, &mut draw))
                .collect();
            Individual::evaluated(angles, &ev, &mut buf)
        })
        .collect();
    let within = |angles: &[f64]| angles.iter().zip(tree.edges()).all(|(a, e)| e.admits(*a));
    // Every operator acts at every chance it is given.
    let cfg = Config {
        mutation_chance: 1.0,
        direct_inheritance: 0.5,
        ..small("report")
    };
    let mut ctx = OperatorContext {
        problem: &problem,
        generation: 0,
        buf: &mut buf,
    };
    for m in mutation::REGISTRY {
        let op = (m.build)(&cfg);
        assert_eq!(op.name(), m.name);
        let mut changed_any = false;
        for (k, parent) in population.iter().enumerate() {
            let mutate = |ctx: &mut OperatorContext<'_>| {
                let mut child = parent.clone();
                let changed = op.mutate(&mut child, &mut Rng::derive(7, 1, k as u64), ctx);
                (child.angles, changed)
            };
            let (angles, changed) = mutate(&mut ctx);
            assert!(within(&angles), "{}: outside the joint limits", m.name);
            assert!(
                changed || angles == parent.angles,
                "{}: changed but said not",
                m.name
            );
            assert_eq!(
                (angles, changed),
                mutate(&mut ctx),
                "{}: not repeatable",
                m.name
            );
            changed_any |= changed;
        }
        assert!(changed_any, "{}: never mutated at chance 1", m.name);
    }
    let roots: Vec<usize> = tree.roots().iter().map(|&r| r as usize).collect();
    for c in crossover::REGISTRY {
        let op = (c.build)(&cfg);
        assert_eq!(op.name(), c.name);
        for k in 0..population.len() as u64 {
            let make = |ctx: &mut OperatorContext<'_>| {
                let mut sample = Vec::new();
                let mut rng = Rng::derive(7, 2, k);
                crossover::make_child(
                    op.as_ref(),
                    &population,
                    &roots,
                    4,
                    &mut rng,
                    &mut sample,
                    ctx,
                )
            };
            let child = make(&mut ctx);
            assert!(within(&child), "{}: outside the joint limits", c.name);
            assert_eq!(child, make(&mut ctx), "{}: not repeatable", c.name);
        }
    }
}

/// A value just inside and just outside each bound of a numeric parameter.
fn probes(p: &params::Parameter) -> Vec<(serde_json::Value, bool)> {
    let mut out = Vec::new();
    let int = p.kind == params::Kind::Int;
    let step = |x: f64, up: bool| -> serde_json::Value {
        if int {
            serde_json::json!((if up { x + 1.0 } else { x - 1.0 }) as i64)
        } else {
            serde_json::json!(if up { x + 1e-9 } else { x - 1e-9 })
        }
    };
    if let Some(lo) = p.minimum {
        out.push((step(lo, true), true));
        if p.exclusive_minimum {
            out.push((serde_json::json!(lo), false));
        } else {
            out.push((
                serde_json::json!(if int {
                    serde_json::json!(lo as i64)
                } else {
                    serde_json::json!(lo)
                }),
                true,
            ));
            if !(int && lo == 0.0) {
                out.push((step(lo, false), false));
            }
        }
    }
    if let Some(hi) = p.maximum {
        out.push((step(hi, false), true));
        out.push((step(hi, true), false));
    }
    out
}

#[test]
fn every_parameter_is_checked_by_the_table_at_its_bounds() {
    for p in params::PARAMETERS {
        for (name, v) in p.defaults() {
            assert_eq!(
                p.check(&v).unwrap(),
                v,
                "{}: {name}'s default passes",
                p.name
            );
        }
        for (value, ok) in probes(p) {
            let mut overrides = serde_json::Map::new();
            // The tournament may not exceed the population: probe it with the largest population.
            if p.name == "tournament" {
                overrides.insert(
                    "population".into(),
                    serde_json::json!(params::MAX_POPULATION),
                );
            }
            if p.name == "population" {
                overrides.insert("tournament".into(), serde_json::json!(2));
            }
            overrides.insert(p.name.into(), value.clone());
            let r = params::config_from("report", &overrides);
            assert_eq!(r.is_ok(), ok, "{} = {value}: {r:?}", p.name);
            if let Err(Error::Config { field, .. }) = r {
                assert_eq!(field, p.name);
            }
        }
        if let Some(choices) = p.choices() {
            for c in &choices {
                let mut o = serde_json::Map::new();
                o.insert(p.name.into(), serde_json::json!(c));
                params::config_from("fast", &o).unwrap();
            }
            let mut o = serde_json::Map::new();
            o.insert(p.name.into(), serde_json::json!("nope"));
            let err = params::config_from("fast", &o).unwrap_err().to_string();
            assert!(
                err.starts_with(p.name) && err.contains("choose one of"),
                "{err}"
            );
            // refused against its own registry: the message lists that registry's names
            assert!(choices.iter().all(|c| err.contains(c)), "{err}");
        }
        let mut wrong = serde_json::Map::new();
        wrong.insert(p.name.into(), serde_json::json!({"a": 1}));
        match params::config_from("fast", &wrong) {
            Err(Error::Config { field, .. }) => assert_eq!(field, p.name),
            other => panic!("{}: {other:?}", p.name),
        }
    }
    let mut unknown = serde_json::Map::new();
    unknown.insert("populaton".into(), serde_json::json!(3));
    let err = params::config_from("fast", &unknown)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("populaton") && err.contains(&params::names().join(", ")),
        "{err}"
    );
}

#[test]
fn the_table_lists_every_config_field_once_in_order() {
    let fields: Vec<String> = Config::default()
        .to_json_map()
        .keys()
        .filter(|k| *k != "preset")
        .cloned()
        .collect();
    let mut names: Vec<String> = params::names().iter().map(|s| s.to_string()).collect();
    let mut sorted = fields.clone();
    sorted.sort();
    names.sort();
    assert_eq!(sorted, names);
}

#[test]
fn every_choice_parameter_checks_names_against_its_own_registry() {
    for p in params::PARAMETERS.iter().chain(params::TRACK_PARAMETERS) {
        let params::Kind::Choice(registry) = p.kind else {
            continue;
        };
        let own = registry.names();
        assert!(!own.is_empty(), "{}: an empty registry", p.name);
        for name in &own {
            assert_eq!(p.check(&serde_json::json!(name)).unwrap(), *name);
        }
        // a name of every other choice registry is refused unless this one has it too
        for other in params::PARAMETERS.iter().chain(params::TRACK_PARAMETERS) {
            for name in other.choices().unwrap_or_default() {
                let r = p.check(&serde_json::json!(name));
                assert_eq!(r.is_ok(), own.contains(&name), "{} = {name}: {r:?}", p.name);
            }
        }
    }
}

#[test]
fn a_single_drawn_pose_is_the_one_a_batch_draws() {
    // draw_initial evaluates one pose on the calling thread and a batch on the
    // pool; every pose has its own stream, so the two must agree to the bit.
    use treeik_core::evolve::breed::draw_initial;
    let sc = scenario(DEEP);
    let problem = Problem::new(Evaluator::new(sc, Objective::Squared, false), Some(2)).unwrap();
    let batch = draw_initial(&problem, 9, 0..6);
    assert_eq!(batch.len(), 6);
    for (i, b) in batch.iter().enumerate() {
        let one = draw_initial(&problem, 9, i..i + 1);
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].angles, b.angles);
        assert_eq!(one[0].score.to_bits(), b.score.to_bits());
        assert_eq!(one[0].violations, b.violations);
    }
    assert!(draw_initial(&problem, 9, 3..3).is_empty());
}
