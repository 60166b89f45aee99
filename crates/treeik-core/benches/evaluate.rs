//! Evaluation throughput: a depth-6 full tree (126 edges) among 60, 100 and
//! 2,000 obstacle segments plus the walls, and a 12-edge chain with only the
//! walls, one pose at a time (`evaluate`), one block at a time on one core
//! (`evaluate_block`) and in parallel (`evaluate_many`).
//! Run: `cargo bench -p treeik-core --bench evaluate`.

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

/// A chain of `n` edges of length 2 from the centre of a 100 x 100 board, free
/// joints, its one target at (70, 70), no obstacles (the walls count).
fn chain_scenario(n: usize) -> Scenario {
    let mut text = String::from("100\n100\n50 50\n70 70\n");
    let mut path = String::new();
    for _ in 0..n {
        path.push('L');
        text += &format!("{path} 2 0 360\n");
    }
    Scenario::parse(&text, "chain").expect("chain scenario parses")
}

fn bench(c: &mut Criterion) {
    let cases = [
        ("depth6_60_obstacles", depth6_scenario(60)),
        ("depth6_100_obstacles", depth6_scenario(100)),
        ("depth6_2000_obstacles", depth6_scenario(2000)),
        ("chain12_walls_only", chain_scenario(12)),
    ];
    for (name, sc) in cases {
        let sc = Arc::new(sc);
        let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
        let n = sc.dof();
        let rows = 1000;
        let mut rng = Rng::new(2);
        let poses: Vec<f64> = (0..rows * n).map(|_| rng.uniform(-90.0, 90.0)).collect();
        let mut buf = ev.buffer();
        let mut group = c.benchmark_group(name);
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
        let mut block = ev.block();
        let lanes = block.lanes();
        let (mut s, mut v) = (vec![0.0; lanes], vec![0u32; lanes]);
        group.bench_function("evaluate_block", |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for chunk in poses.chunks(n * lanes) {
                    let m = chunk.len() / n;
                    ev.evaluate_block(chunk, &mut s[..m], &mut v[..m], &mut block);
                    acc += s[0];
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
