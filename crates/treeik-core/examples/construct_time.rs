//! Time the exact construction alone: `cargo run --release --example construct_time -- FILE`.

use std::sync::Arc;
use std::time::Instant;
use treeik_core::evolve::strategy::fast::construct::construct;
use treeik_core::{Evaluator, Objective, Scenario};

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/deep-tree.txt".into());
    let sc = Arc::new(Scenario::load(&path).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    }));
    let ev = Evaluator::new(sc.clone(), Objective::Squared, true);
    let zeros: Vec<f64> = sc.tree.edges().iter().map(|e| e.clamp_angle(0.0)).collect();
    let t = Instant::now();
    let out = construct(ev.scene(), &zeros, &|| false);
    let dt = t.elapsed();
    let e = ev.try_evaluate(&out.angles).ok();
    println!(
        "{path}: {:.3} ms, {} candidates, {} pairs, roots solved {:?}, max distance {:?}, violations {:?}",
        dt.as_secs_f64() * 1e3,
        out.candidates,
        out.pairs,
        out.solved_roots,
        e.as_ref().map(|e| e.max_distance()),
        e.as_ref().map(|e| e.violations)
    );
}
