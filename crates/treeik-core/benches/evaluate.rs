//! Batch evaluation throughput on a depth-6 full tree (126 edges) among 60
//! obstacle segments plus the walls. Run: `cargo bench -p treeik-core --bench evaluate`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::sync::Arc;
use treeik_core::{Evaluator, Objective, Rng, Scenario};

fn depth6_scenario(obstacles: usize) -> Scenario {
    let mut text = String::from("100\n100\n50 50\n");
    let paths: Vec<String> = (1..=6)
        .flat_map(|d| {
            (0..1u32 << d).map(move |b| {
                (0..d)
                    .map(|k| if b >> (d - 1 - k) & 1 == 1 { 'R' } else { 'L' })
                    .collect()
            })
        })
        .collect();
    let mut rng = Rng::new(1);
    for _ in 0..64 {
        text += &format!("{} {}\n", rng.uniform(10.0, 90.0), rng.uniform(10.0, 90.0));
    }
    for p in &paths {
        text += &format!("{p} {} -90 90\n", 7.0 - p.len() as f64);
    }
    for _ in 0..obstacles {
        let (x, y) = (rng.uniform(0.0, 100.0), rng.uniform(0.0, 100.0));
        text += &format!(
            "{x} {y} {} {}\n",
            x + rng.uniform(-4.0, 4.0),
            y + rng.uniform(-4.0, 4.0)
        );
    }
    Scenario::parse(&text, "bench").expect("bench scenario parses")
}

fn bench(c: &mut Criterion) {
    for obstacles in [60usize, 100, 2000] {
        let sc = Arc::new(depth6_scenario(obstacles));
        let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
        let n = sc.dof();
        let rows = 1000;
        let mut rng = Rng::new(2);
        let poses: Vec<f64> = (0..rows * n).map(|_| rng.uniform(-90.0, 90.0)).collect();
        let mut buf = ev.buffer();
        let mut group = c.benchmark_group(format!("depth6_{obstacles}_obstacles"));
        group.throughput(Throughput::Elements(rows as u64));
        group.bench_function("one_thread", |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for pose in poses.chunks_exact(n) {
                    ev.evaluate(pose, &mut buf);
                    acc += buf.score;
                }
                acc
            })
        });
        let mut scores = vec![0.0; rows];
        let mut viol = vec![0u32; rows];
        group.bench_function("evaluate_many", |b| {
            b.iter(|| ev.evaluate_many(&poses, &mut scores, &mut viol).unwrap())
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
