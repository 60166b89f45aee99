//! Cost of evaluating a pose against the number of obstacles (the grid index at
//! work): `cargo run --release --example obstacle_scaling`. Prints microseconds
//! per pose on one thread for a depth-6 tree (126 edges) on a 100 x 100 board.

use std::sync::Arc;
use std::time::Instant;
use treeik_core::{Evaluator, Objective, Rng, Scenario};

fn scenario(obstacles: usize) -> Scenario {
    let mut text = String::from("100\n100\n50 50\n");
    let mut rng = Rng::new(1);
    for _ in 0..64 {
        text += &format!("{} {}\n", rng.uniform(10.0, 90.0), rng.uniform(10.0, 90.0));
    }
    for d in 1..=6usize {
        for b in 0..(1u32 << d) {
            let p: String = (0..d)
                .map(|k| {
                    if (b >> (d - 1 - k)) & 1 == 1 {
                        'R'
                    } else {
                        'L'
                    }
                })
                .collect();
            text += &format!("{p} {} -90 90\n", 7.0 - d as f64);
        }
    }
    let mut orng = Rng::new(99);
    for _ in 0..obstacles {
        let (x, y) = (orng.uniform(0.0, 100.0), orng.uniform(0.0, 100.0));
        text += &format!(
            "{x} {y} {} {}\n",
            x + orng.uniform(-4.0, 4.0),
            y + orng.uniform(-4.0, 4.0)
        );
    }
    Scenario::parse(&text, "scaling").expect("parses")
}

fn main() {
    let mut base = None;
    println!("obstacles  us/pose  relative-to-100");
    for m in [100usize, 250, 500, 1000, 2000, 4000] {
        let sc = Arc::new(scenario(m));
        let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
        let mut rng = Rng::new(2);
        let n = sc.dof();
        let poses: Vec<f64> = (0..2000 * n).map(|_| rng.uniform(-90.0, 90.0)).collect();
        let mut buf = ev.buffer();
        let mut best = f64::MAX;
        for _ in 0..5 {
            let t = Instant::now();
            for p in poses.chunks_exact(n) {
                ev.evaluate(p, &mut buf);
            }
            best = best.min(t.elapsed().as_secs_f64() / 2000.0);
        }
        let b = *base.get_or_insert(best);
        println!("{m:>9}  {:>7.2}  {:>6.2}", best * 1e6, best / b);
    }
}
