//! The tracker: every frame within its budget and the joints' limits, its
//! figures those of the frame's own scenario, the same frames on any thread
//! count, targets set by the caller, and the strategies as plain strategies.

use std::sync::Arc;
use treeik_core::track::{registry, strategy, Budget, Frame, TrackConfig, Tracker};
use treeik_core::{Config, Engine, Error, Evaluator, Motion, Point, Scenario};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");
const CHAIN: &str = include_str!("../../../python/treeik/scenarios/chain-and-unbalanced.txt");
const UNREACHABLE: &str = include_str!("../../../python/treeik/scenarios/unreachable.txt");
const CIRCLE: &str = include_str!("../../../python/treeik/motions/circle.txt");
const EIGHT: &str = include_str!("../../../python/treeik/motions/figure-eight.txt");
const BEHIND: &str = include_str!("../../../python/treeik/motions/behind-obstacle.txt");

fn pair(scenario: &str, motion: &str) -> (Arc<Scenario>, Arc<Motion>) {
    (
        Arc::new(Scenario::parse(scenario, "scenario").unwrap()),
        Arc::new(Motion::parse(motion, "motion").unwrap()),
    )
}

fn config(planner: &str, evaluations: u64, threads: Option<usize>) -> TrackConfig {
    TrackConfig {
        planner: planner.into(),
        budget: Budget::evaluations(evaluations),
        threads,
        ..TrackConfig::default()
    }
}

fn run(
    sc: &Arc<Scenario>,
    m: &Arc<Motion>,
    c: TrackConfig,
    seed: u64,
    frames: usize,
) -> Vec<Frame> {
    let mut t = Tracker::new(sc.clone(), Some(m.clone()), c, seed).unwrap();
    (0..frames).map(|_| t.step()).collect()
}

/// Everything a frame says, except its time taken.
fn figures(f: &Frame) -> (u64, Vec<u64>, u64, u64, u32, u64) {
    (
        f.frame,
        f.angles.iter().map(|a| a.to_bits()).collect(),
        f.score.to_bits(),
        f.max_distance.to_bits(),
        f.violations,
        f.evaluations,
    )
}

#[test]
fn every_frame_is_within_budget_and_limits_and_rechecks_on_its_own_scenario() {
    for (sc, mo) in [(REPORT, CIRCLE), (CHAIN, EIGHT), (CHAIN, BEHIND)] {
        let (sc, m) = pair(sc, mo);
        for name in registry::names() {
            for budget in [1, 7, 60] {
                let frames = run(&sc, &m, config(name, budget, Some(1)), 3, 24);
                for (k, f) in frames.iter().enumerate() {
                    assert_eq!(f.frame, k as u64);
                    assert_eq!(f.time, k as f64 / 30.0);
                    assert!(
                        (1..=budget).contains(&f.evaluations),
                        "{name} {budget}: {}",
                        f.evaluations
                    );
                    // The frame's own scenario: the motion's positions at its time.
                    let at = m.scenario_at(&sc, f.time);
                    assert_eq!(f.targets, at.targets);
                    assert_eq!(f.start, at.start);
                    for (e, a) in at.tree.edges().iter().zip(&f.angles) {
                        assert!(e.admits(*a), "{name}: {} at {a}", e.path);
                    }
                    let ev = Evaluator::new(Arc::new(at), treeik_core::Objective::Squared, true);
                    let e = ev.try_evaluate(&f.angles).unwrap();
                    assert_eq!(e.score, f.score);
                    assert_eq!(e.violations, f.violations);
                    assert_eq!(e.max_distance(), f.max_distance);
                }
            }
        }
    }
}

#[test]
fn frames_do_not_depend_on_the_thread_count() {
    let (sc, m) = pair(CHAIN, BEHIND);
    for name in registry::names() {
        // A budget large enough for the evolution stage (three populations).
        let one: Vec<_> = run(&sc, &m, config(name, 150, Some(1)), 9, 30)
            .iter()
            .map(figures)
            .collect();
        let two: Vec<_> = run(&sc, &m, config(name, 150, Some(2)), 9, 30)
            .iter()
            .map(figures)
            .collect();
        let all: Vec<_> = run(&sc, &m, config(name, 150, None), 9, 30)
            .iter()
            .map(figures)
            .collect();
        assert_eq!(one, two, "{name}");
        assert_eq!(one, all, "{name}");
    }
    // No exact pose exists on the unreachable scenario: the first frame reaches
    // the evolution stage (a population bred on the worker threads).
    let (sc, m) = pair(UNREACHABLE, "duration 2\nloop\ntarget 2 circle 4 3 0.5 2\n");
    for name in registry::names() {
        let one: Vec<_> = run(&sc, &m, config(name, 200, Some(1)), 9, 12)
            .iter()
            .map(figures)
            .collect();
        let two: Vec<_> = run(&sc, &m, config(name, 200, Some(2)), 9, 12)
            .iter()
            .map(figures)
            .collect();
        assert_eq!(one, two, "{name}");
        assert!(one[0].5 > 3 * 16, "{name}: the evolution stage ran");
    }
}

#[test]
fn prediction_follows_a_joint_turning_at_constant_speed() {
    // The circle turns RR's joint 3 degrees per frame: after two frames the
    // linear prediction is exact, so predict mostly needs no polish: the held
    // pose, its prediction and the swept test's two poses along the move.
    let (sc, m) = pair(REPORT, CIRCLE);
    let frames = run(&sc, &m, config("predict", 20, Some(1)), 1, 60);
    let warm = run(&sc, &m, config("warm", 20, Some(1)), 1, 60);
    let (mut fewer, mut unpolished) = (0, 0);
    for (f, w) in frames[3..].iter().zip(&warm[3..]) {
        assert!(f.max_distance <= 1e-6 && f.violations == 0, "{f:?}");
        assert!(f.swept && f.step <= 3.0 + 1e-6, "{f:?}");
        assert!(
            f.evaluations <= 8,
            "frame {}: {} evaluations",
            f.frame,
            f.evaluations
        );
        unpolished += usize::from(f.evaluations <= 4);
        fewer += usize::from(f.evaluations < w.evaluations);
    }
    assert!(
        unpolished >= 50,
        "{unpolished} of 57 frames needed no polish"
    );
    assert!(fewer > 40, "prediction saved evaluations in {fewer} frames");
}

#[test]
fn caller_set_targets_and_start_take_the_motions_place() {
    let sc = Arc::new(Scenario::parse(REPORT, "report").unwrap());
    let mut t = Tracker::new(sc.clone(), None, config("warm", 80, Some(1)), 5).unwrap();
    let first = t.step();
    assert_eq!(first.targets, sc.targets);
    assert!(first.max_distance <= 1e-6);
    t.set_target(3, Point::new(6.0, 4.0)).unwrap();
    // The limb moves there within the speed limit (10 degrees per frame by
    // default), every move clear of the obstacles: it never jumps.
    let mut f = t.step();
    for _ in 0..30 {
        assert_eq!(f.targets[3], Point::new(6.0, 4.0));
        assert_eq!(f.targets[..3], sc.targets[..3]);
        assert!(
            f.step <= 10.0 + 1e-9 && f.swept && f.violations == 0,
            "{f:?}"
        );
        if f.max_distance <= 1e-6 {
            break;
        }
        f = t.step();
    }
    assert!(f.max_distance <= 1e-6 && f.violations == 0, "{f:?}");
    t.set_start(Point::new(3.0, 4.9)).unwrap();
    assert_eq!(t.step().start, Point::new(3.0, 4.9));
    t.clear_overrides();
    let back = t.step();
    assert_eq!(
        (back.start, back.targets.clone()),
        (sc.start, sc.targets.clone())
    );
    for bad in [
        t.set_targets(vec![Point::new(1.0, 1.0)]),
        t.set_target(4, Point::new(1.0, 1.0)),
        t.set_target(0, Point::new(f64::NAN, 1.0)),
        t.set_start(Point::new(9.0, 1.0)),
    ] {
        let Err(Error::Config { field, .. }) = bad else {
            panic!("{bad:?}")
        };
        assert!(field == "targets" || field == "start");
    }
}

#[test]
fn bad_parameters_and_unfitting_motions_are_refused() {
    let (sc, _) = pair(REPORT, CIRCLE);
    let refused = |c: TrackConfig| match Tracker::new(sc.clone(), None, c, 1) {
        Err(Error::Config { field, message }) => (field, message),
        other => panic!("{other:?}"),
    };
    let (field, message) = refused(config("spiral", 10, None));
    assert_eq!(field, "planner");
    assert!(
        message.contains("choose one of: restart, warm, predict"),
        "{message}"
    );
    assert_eq!(refused(config("warm", 0, None)).0, "budget_evals");
    let both = TrackConfig {
        budget: Budget {
            evaluations: Some(5),
            milliseconds: Some(1.0),
        },
        ..TrackConfig::default()
    };
    assert_eq!(refused(both).0, "budget");
    assert_eq!(
        refused(TrackConfig {
            budget: Budget::milliseconds(-1.0),
            ..TrackConfig::default()
        })
        .0,
        "budget_ms"
    );
    assert_eq!(
        refused(TrackConfig {
            fps: 0.0,
            ..TrackConfig::default()
        })
        .0,
        "fps"
    );
    assert_eq!(
        refused(TrackConfig {
            population: 1,
            ..TrackConfig::default()
        })
        .0,
        "population"
    );
    let m = Arc::new(Motion::parse("duration 1\ntarget 9 circle 1 1 1 1\n", "m.txt").unwrap());
    let err = Tracker::new(sc.clone(), Some(m), TrackConfig::default(), 1).unwrap_err();
    assert_eq!(
        err.to_string(),
        "m.txt:2: target 9: the scenario has 4 targets"
    );
}

#[test]
fn a_time_budget_still_gives_every_frame_an_answer() {
    let (sc, m) = pair(CHAIN, EIGHT);
    let c = TrackConfig {
        budget: Budget::milliseconds(0.001),
        ..config("predict", 1, Some(1))
    };
    for f in run(&sc, &m, c, 2, 10) {
        assert!(f.evaluations >= 1 && f.angles.len() == sc.dof());
    }
}

#[test]
fn tracking_strategies_are_strategies_an_engine_can_step() {
    // On a still scenario every step is one more budgeted frame on the same targets.
    let sc = Arc::new(Scenario::parse(CHAIN, "chain").unwrap());
    for name in registry::names() {
        let track = strategy::Track::new(&config(name, 200, None)).unwrap();
        let mut cfg = Config::of_preset("fast").unwrap();
        cfg.population = 16;
        let mut engine = Engine::with_strategy(sc.clone(), cfg, Box::new(track), 4).unwrap();
        assert_eq!(engine.strategy_name(), name);
        for _ in 0..5 {
            engine.step();
        }
        assert!(engine.solved(1e-6), "{name}");
        assert!(engine.evaluations() <= 1 + 5 * 200);
    }
}

#[test]
fn the_shared_tracking_parameters_are_the_runs_own() {
    use treeik_core::evolve::params::{find, TRACK_PARAMETERS};
    for name in ["objective", "walls", "threads"] {
        let t = TRACK_PARAMETERS.iter().find(|p| p.name == name).unwrap();
        let r = find(name).unwrap();
        let key = |p: &treeik_core::evolve::params::Parameter| {
            (p.kind, p.optional, p.minimum, p.maximum, p.help)
        };
        assert_eq!(key(t), key(r), "{name}");
    }
    let names: Vec<_> = TRACK_PARAMETERS.iter().map(|p| p.name).collect();
    let defaults = TrackConfig::default().to_map();
    for n in &names {
        assert!(defaults.contains_key(*n), "{n} has a default");
    }
}

#[test]
fn with_a_joint_speed_limit_every_step_is_within_it_and_clear() {
    for (sc, mo) in [(REPORT, CIRCLE), (CHAIN, EIGHT), (CHAIN, BEHIND)] {
        let (sc, m) = pair(sc, mo);
        for name in registry::names() {
            for (speed, fps) in [(30.0, 30.0), (90.0, 60.0), (600.0, 30.0)] {
                let c = TrackConfig {
                    max_joint_speed: Some(speed),
                    fps,
                    ..config(name, 100, Some(1))
                };
                assert_eq!(c.max_step(), speed / fps);
                for f in run(&sc, &m, c, 4, 90).iter().skip(1) {
                    assert!(f.step <= speed / fps + 1e-9, "{name} {speed}/{fps}: {f:?}");
                    assert!(f.swept, "{name} {speed}/{fps}: {f:?}");
                    assert_eq!(f.violations, 0, "{name} {speed}/{fps}: {f:?}");
                }
            }
        }
    }
}
