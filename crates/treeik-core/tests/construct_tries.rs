//! The construction's tries on trees of the suite whose thin sets of joint
//! positions the sampled beams miss (`treeik suite write DIR`, classes
//! unbalanced-32 and unbalanced-64: random trees, joints within +-90 degrees):
//! a joint that keeps no candidate has its own subtree widened, and the last
//! try lets circles that nearly meet give a candidate.

use std::sync::Arc;
use treeik_core::evolve::strategy::fast::construct::construct;
use treeik_core::{Config, Engine, Evaluator, Objective, Scenario};

fn load(text: &str, name: &str) -> Arc<Scenario> {
    Arc::new(Scenario::parse(text, name).unwrap_or_else(|e| panic!("{e}")))
}

/// Every root's subtree is built (exactly or approximately), with no violation.
fn built(sc: &Arc<Scenario>) -> treeik_core::evolve::strategy::fast::construct::Outcome {
    let ev = Evaluator::new(sc.clone(), Objective::Squared, true);
    let zeros: Vec<f64> = sc.tree.edges().iter().map(|e| e.clamp_angle(0.0)).collect();
    let out = construct(ev.scene(), &zeros, &|| false);
    let roots = out.solved_roots.len() + out.approximate_roots.len();
    assert_eq!(roots, sc.tree.roots().len(), "{}: roots built", sc.name);
    let e = ev.try_evaluate(&out.angles).unwrap();
    assert_eq!(e.violations, 0, "{}", sc.name);
    out
}

/// The fast preset on one thread, seed 1: solved (every leaf within 1e-9) in
/// generation 1, within `most` evaluations.
fn solved_in_generation_1(sc: Arc<Scenario>, most: u64) {
    let mut config = Config::of_preset("fast").unwrap();
    config.threads = Some(1);
    let name = sc.name.clone();
    let mut engine = Engine::new(sc, config, 1).unwrap();
    let st = engine.step();
    assert!(engine.solved(1e-9), "{name}: not solved in generation 1");
    assert!(
        st.evaluations <= most,
        "{name}: {} evaluations",
        st.evaluations
    );
}

#[test]
fn circles_that_nearly_meet_build_what_no_beam_does() {
    // No beam, strict or loose, built a root of these (the construction then
    // gave nothing, and generation 1 ran the relaxed constructions: 1,005 and
    // 615 evaluations); the try with slack builds them near enough to polish.
    for (text, name) in [
        (
            include_str!("fixtures/unbalanced-32-020.txt"),
            "unbalanced-32-020",
        ),
        (
            include_str!("fixtures/unbalanced-32-050.txt"),
            "unbalanced-32-050",
        ),
    ] {
        let sc = load(text, name);
        let out = built(&sc);
        assert!(
            !out.approximate_roots.is_empty(),
            "{name}: built by slack, so approximate"
        );
        solved_in_generation_1(sc, 100);
    }
}

#[test]
fn a_joint_that_keeps_nothing_is_widened_below_it() {
    // The beam of 25 leaves a joint of root L without candidates. Widened below
    // that joint, the beam of 25 builds the root with 4,164 candidates; building
    // the whole subtree again with the beam of 100 took 10,606.
    let sc = load(
        include_str!("fixtures/unbalanced-64-006.txt"),
        "unbalanced-64-006",
    );
    let out = built(&sc);
    assert!(out.candidates < 6_000, "{} candidates", out.candidates);
    solved_in_generation_1(sc, 40);
}
