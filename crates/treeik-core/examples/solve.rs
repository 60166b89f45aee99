//! Solve a scenario with a preset and print the progress: `cargo run --release
//! --example solve -- FILE [fast|report] [SEED] [GENERATIONS]`.

use std::sync::Arc;
use treeik_core::{Config, Engine, Scenario};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("scenarios/report-example.txt");
    let config = match Config::of_preset(args.get(2).map(String::as_str).unwrap_or("fast")) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let gens: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(200);
    let sc = match Scenario::load(path) {
        Ok(s) => Arc::new(s),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let mut engine = Engine::new(sc, config, seed).expect("preset config is valid");
    for _ in 0..gens {
        let st = engine.step();
        if engine.solved(1e-6) {
            println!(
                "solved at generation {} after {} evaluations, {:.3} ms (max distance {:.2e})",
                st.generation,
                st.evaluations,
                st.seconds * 1e3,
                st.best_max_distance
            );
            return;
        }
    }
    let st = engine.statistics();
    println!("not solved: best feasible {:?}, best {} ({} violations), max distance {:.3e}, {} evaluations", st.best_feasible_score, st.best_score, st.best_violations, st.best_max_distance, st.evaluations);
}
