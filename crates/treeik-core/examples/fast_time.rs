//! Time the fast preset, one thread, from engine construction until every leaf is
//! within 1e-9 (or 1 s): `cargo run --release --example fast_time -- FILE...`.
//! Prints one line per file and the median; `REPEAT=N` runs each file N times
//! (for a profiler).

use std::sync::Arc;
use std::time::Instant;
use treeik_core::{Config, Engine, Scenario};

fn main() {
    let repeat: usize = std::env::var("REPEAT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut times = Vec::new();
    for path in std::env::args().skip(1) {
        let sc = match Scenario::load(&path) {
            Ok(s) => Arc::new(s),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        };
        for _ in 0..repeat {
            let mut config = Config::of_preset("fast").expect("the fast preset exists");
            config.threads = Some(1);
            let t = Instant::now();
            let mut engine = Engine::new(sc.clone(), config, 1).expect("preset config is valid");
            let mut generation = 0;
            while !engine.solved(1e-9) && t.elapsed().as_secs_f64() < 1.0 {
                generation = engine.step().generation;
            }
            let ms = t.elapsed().as_secs_f64() * 1e3;
            times.push(ms);
            if repeat == 1 {
                println!(
                    "{path}: {ms:.3} ms, generation {generation}, {} evaluations, solved {}",
                    engine.statistics().evaluations,
                    engine.solved(1e-9)
                );
            }
        }
    }
    times.sort_by(f64::total_cmp);
    if !times.is_empty() {
        println!(
            "median {:.3} ms over {} runs",
            times[times.len() / 2],
            times.len()
        );
    }
}
