//! The operators (mutations and crossovers) behave as docs/algorithm.md
//! describes (selection and whole runs: `engine.rs`).

mod common;

use std::sync::Arc;
use treeik_core::evolve::crossover::{self, Parents};
use treeik_core::evolve::mutation::{self, one_depth_base_depth};
use treeik_core::evolve::OperatorContext;
use treeik_core::{Config, Evaluator, Individual, Objective, Problem, Rng, Scenario};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");
const DEEP: &str = include_str!("../../../python/treeik/scenarios/deep-tree.txt");
const LIMITS: &str = include_str!("../../../python/treeik/scenarios/joint-limits.txt");

fn scenario(text: &str) -> Arc<Scenario> {
    Arc::new(Scenario::parse(text, "test").expect("bundled scenario parses"))
}

fn random_population(ev: &Evaluator, n: usize, seed: u64) -> Vec<Individual> {
    let mut rng = Rng::new(seed);
    let mut buf = ev.buffer();
    (0..n)
        .map(|_| {
            let a = ev
                .scenario()
                .tree
                .edges()
                .iter()
                .map(|e| mutation::uniform_draw(e, &mut rng))
                .collect();
            Individual::evaluated(a, ev, &mut buf)
        })
        .collect()
}

/// Run `f` with an operator context on `ev`; returns its result and the evaluations it made.
fn with_ctx<R>(
    ev: &Evaluator,
    generation: u64,
    f: impl FnOnce(&mut OperatorContext<'_>) -> R,
) -> (R, u64) {
    let problem = Problem::new(ev.clone(), Some(1)).unwrap();
    let mut buf = ev.buffer();
    let mut ctx = OperatorContext {
        problem: &problem,
        generation,
        buf: &mut buf,
    };
    let r = f(&mut ctx);
    (r, problem.evaluations())
}

/// Rebuild subtree `range` of `child` with crossover `op` from `sample` of
/// `pop` (`best` its best for that subtree); returns the evaluations it made.
#[allow(clippy::too_many_arguments)]
fn cross(
    op: &dyn crossover::Crossover,
    ev: &Evaluator,
    pop: &[Individual],
    sample: &[usize],
    best: usize,
    range: std::ops::Range<usize>,
    rng: &mut Rng,
    child: &mut Vec<f64>,
) -> u64 {
    let parents = Parents {
        population: pop,
        sample,
        best,
    };
    with_ctx(ev, 0, |ctx| op.subtree(child, &parents, range, rng, ctx)).1
}

#[test]
fn uniform_changes_all_or_nothing_and_stays_in_limits() {
    let sc = scenario(LIMITS);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let pop = random_population(&ev, 1, 1);
    let mut rng = Rng::new(2);
    let mut cfg = Config {
        mutation_chance: 0.0,
        ..Config::default()
    };
    let op = mutation::by_name("uniform", &cfg).unwrap();
    let mut child = pop[0].clone();
    assert!(!with_ctx(&ev, 0, |ctx| op.mutate(&mut child, &mut rng, ctx)).0);
    assert_eq!(child.angles, pop[0].angles);
    cfg.mutation_chance = 1.0;
    let op = mutation::by_name("uniform", &cfg).unwrap();
    assert!(with_ctx(&ev, 0, |ctx| op.mutate(&mut child, &mut rng, ctx)).0);
    for ((a, b), e) in child.angles.iter().zip(&pop[0].angles).zip(sc.tree.edges()) {
        assert_ne!(a, b);
        assert!(e.admits(*a), "{a} outside [{}, {}]", e.min, e.max);
    }
}

#[test]
fn one_depth_touches_only_its_level_and_spares_optimal_subtrees() {
    let sc = scenario(DEEP);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let tree = &sc.tree;
    let cfg = Config {
        mutation_chance: 1.0,
        generations_per_level: 100,
        ..Config::default()
    };
    let op = mutation::by_name("one-depth", &cfg).unwrap();
    let pop = random_population(&ev, 1, 3);
    for generation in [0u64, 150, 250, 10_000] {
        let base = one_depth_base_depth(generation, 100, tree.depth());
        for s in 0..20 {
            let mut child = pop[0].clone();
            let mut rng = Rng::new(s);
            with_ctx(&ev, generation, |ctx| op.mutate(&mut child, &mut rng, ctx));
            let changed: Vec<usize> = (0..tree.len())
                .filter(|&i| child.angles[i] != pop[0].angles[i])
                .collect();
            assert!(!changed.is_empty());
            let depth = tree.edges()[changed[0]].depth();
            assert!(
                depth + 1 >= base && depth <= base + 1,
                "depth {depth} far from {base}"
            );
            for &i in &changed {
                assert_eq!(tree.edges()[i].depth(), depth, "one level per mutation");
                let step =
                    treeik_core::angle::shortest_difference(pop[0].angles[i], child.angles[i])
                        .abs();
                assert!(
                    step <= cfg.mutation_angle + 1e-9,
                    "rotation {step} exceeds alpha"
                );
                assert!(tree.edges()[i].admits(child.angles[i]));
            }
        }
    }
    // An optimal subtree (score 0, no violations) is left alone.
    let mut optimal = pop[0].clone();
    let r = tree.find("L").unwrap();
    for i in tree.subtree(r) {
        optimal.subtree_score[i] = 0.0;
        optimal.subtree_violations[i] = 0;
    }
    for s in 0..30 {
        let mut child = optimal.clone();
        let mut rng = Rng::new(100 + s);
        with_ctx(&ev, 0, |ctx| op.mutate(&mut child, &mut rng, ctx));
        assert_eq!(
            child.angles[tree.subtree(r)],
            optimal.angles[tree.subtree(r)]
        );
    }
}

#[test]
fn random_subtree_turns_the_edges_leaving_one_node_mostly_by_little() {
    let sc = scenario(DEEP);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let tree = &sc.tree;
    let cfg = Config {
        mutation_chance: 1.0,
        mutation_angle: 36.0,
        ..Config::default()
    };
    let op = mutation::by_name("random-subtree", &cfg).unwrap();
    let pop = random_population(&ev, 1, 4);
    let mut steps = Vec::new();
    for s in 0..400 {
        let mut child = pop[0].clone();
        let mut rng = Rng::new(s);
        with_ctx(&ev, 0, |ctx| op.mutate(&mut child, &mut rng, ctx));
        let changed: Vec<usize> = (0..tree.len())
            .filter(|&i| child.angles[i] != pop[0].angles[i])
            .collect();
        assert!(!changed.is_empty() && changed.len() <= 2);
        let parents: Vec<Option<usize>> = changed.iter().map(|&i| tree.parent(i)).collect();
        assert!(
            parents.iter().all(|p| *p == parents[0]),
            "all changed edges leave one node"
        );
        for &i in &changed {
            steps.push(
                treeik_core::angle::shortest_difference(pop[0].angles[i], child.angles[i]).abs(),
            );
        }
    }
    let small = steps.iter().filter(|&&d| d < 3.6).count();
    let large = steps.iter().filter(|&&d| d >= 18.0).count();
    assert!(steps.iter().all(|&d| d <= 36.0 + 1e-9));
    assert!(small > 2 * large, "small {small} vs large {large}");
}

#[test]
fn direct_inheritance_copies_the_best_subtree_exactly() {
    let sc = scenario(REPORT);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let pop = random_population(&ev, 30, 5);
    let cfg = Config {
        direct_inheritance: 1.0,
        tournament: 5,
        ..Config::default()
    };
    let op = crossover::by_name("random-child", &cfg).unwrap();
    let tree = &sc.tree;
    let r = tree.find("R").unwrap();
    for s in 0..20 {
        let mut rng = Rng::new(s);
        let mut sample = Vec::new();
        rng.sample_into(pop.len(), cfg.tournament, &mut sample);
        let best = *sample
            .iter()
            .min_by(|&&a, &&b| pop[a].cmp_subtree(&pop[b], r))
            .unwrap();
        let mut child = pop[sample[0]].angles.clone();
        cross(
            op.as_ref(),
            &ev,
            &pop,
            &sample,
            best,
            tree.subtree(r),
            &mut rng,
            &mut child,
        );
        assert_eq!(child[tree.subtree(r)], pop[best].angles[tree.subtree(r)]);
        assert_eq!(
            child[..r],
            pop[sample[0]].angles[..r],
            "other genes untouched"
        );
    }
}

#[test]
fn blends_lie_between_the_parents() {
    let sc = scenario(LIMITS);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let pop = random_population(&ev, 10, 6);
    let cfg = Config {
        direct_inheritance: 0.0,
        tournament: 2,
        ..Config::default()
    };
    let op = crossover::by_name("random-child", &cfg).unwrap();
    let tree = &sc.tree;
    let r = tree.roots()[0] as usize;
    let sample = vec![0usize, 1];
    let best = 0;
    for s in 0..50 {
        let mut rng = Rng::new(s);
        let mut child = pop[1].angles.clone();
        cross(
            op.as_ref(),
            &ev,
            &pop,
            &sample,
            best,
            tree.subtree(r),
            &mut rng,
            &mut child,
        );
        for j in tree.subtree(r) {
            let (a, b) = (
                pop[0].angles[j].min(pop[1].angles[j]),
                pop[0].angles[j].max(pop[1].angles[j]),
            );
            assert!(
                child[j] >= a - 1e-9 && child[j] <= b + 1e-9,
                "{} not in [{a}, {b}]",
                child[j]
            );
        }
    }
}

#[test]
fn best_child_keeps_the_better_blend() {
    let sc = scenario(REPORT);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    let pop = random_population(&ev, 10, 7);
    let cfg = Config {
        tournament: 2,
        ..Config::default()
    };
    let op = crossover::by_name("best-child", &cfg).unwrap();
    let tree = &sc.tree;
    let r = tree.find("L").unwrap();
    for s in 0..30 {
        let sample = vec![0usize, 1];
        let best = if pop[0].cmp_subtree(&pop[1], r).is_le() {
            0
        } else {
            1
        };
        let other = 1 - best;
        let mut rng = Rng::new(s);
        let mut child = pop[0].angles.clone();
        let evals = cross(
            op.as_ref(),
            &ev,
            &pop,
            &sample,
            best,
            tree.subtree(r),
            &mut rng,
            &mut child,
        );
        assert_eq!(evals, 2, "both children are evaluated");
        // Rebuild both blends with the same draws and compare.
        let mut rng2 = Rng::new(s);
        // The same draws as the operator: the second parent (redrawn until it is not the best), then beta.
        while sample[rng2.below(2)] == best {}
        let beta = rng2.unit();
        let mut c1 = pop[0].angles.clone();
        let mut c2 = pop[0].angles.clone();
        crossover::blend(
            &mut c1,
            &pop[best].angles,
            &pop[other].angles,
            beta,
            true,
            tree.edges(),
            tree.subtree(r),
        );
        crossover::blend(
            &mut c2,
            &pop[best].angles,
            &pop[other].angles,
            beta,
            false,
            tree.edges(),
            tree.subtree(r),
        );
        let e1 = ev.try_evaluate(&c1).unwrap();
        let e2 = ev.try_evaluate(&c2).unwrap();
        let want = if (e2.violations, e2.score) < (e1.violations, e1.score) {
            &c2
        } else {
            &c1
        };
        let got = ev.try_evaluate(&child).unwrap();
        let best_of = if (e2.violations, e2.score) < (e1.violations, e1.score) {
            &e2
        } else {
            &e1
        };
        assert!(got.violations == best_of.violations && (got.score - best_of.score).abs() < 1e-12);
        assert_eq!(&child, want);
    }
}
