//! The linear-time Levenberg-Marquardt step and the O(edges) Jacobian products
//! agree with dense reference computations (finite differences, a dense
//! Jacobian and a dense Cholesky solve) on small trees, obstacle contacts
//! included; the polish slides along an obstacle it runs into.

// Dense reference linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

#[path = "common/counted.rs"]
mod counted;
use counted::refine_counted;

use std::sync::Arc;
use treeik_core::evolve::strategy::fast::polish::TreeSolver;
use treeik_core::kinematics::{forward_into, jacobian_product, jacobian_transpose_product};
use treeik_core::tree::NONE;
use treeik_core::{Edge, Evaluator, Individual, Objective, Point, Rng, Scenario, Tree};

/// A random tree with up to `max_edges` edges: full, unbalanced (with joints of
/// a single child) or a chain, and random limits (free or not).
fn random_tree(rng: &mut Rng, max_edges: usize) -> Tree {
    let mut paths: Vec<String> = vec!["L".into()];
    if rng.chance(0.7) {
        paths.push("R".into());
    }
    let mut tips: Vec<String> = paths.clone();
    while paths.len() < max_edges && !tips.is_empty() {
        let i = rng.below(tips.len());
        let tip = tips.swap_remove(i);
        let two = rng.chance(0.6);
        for side in if two { &["L", "R"][..] } else { &["L"][..] } {
            let p = format!("{tip}{side}");
            paths.push(p.clone());
            tips.push(p);
        }
    }
    let edges = paths
        .into_iter()
        .map(|path| {
            let free = rng.chance(0.5);
            Edge {
                path,
                length: rng.uniform(0.5, 3.0),
                min: if free { 0.0 } else { -120.0 },
                max: if free { 360.0 } else { 120.0 },
            }
        })
        .collect();
    Tree::from_edges(edges)
}

fn pose(rng: &mut Rng, tree: &Tree, start: Point) -> (Vec<f64>, Vec<Point>) {
    let angles: Vec<f64> = tree
        .edges()
        .iter()
        .map(|_| rng.uniform(-180.0, 180.0))
        .collect();
    let mut dirs = vec![0.0; tree.len()];
    let mut ends = vec![Point::default(); tree.len()];
    forward_into(tree, start, &angles, &mut dirs, &mut ends);
    (angles, ends)
}

/// The dense leaf Jacobian (2 rows per leaf), one column per `J e_j`.
fn dense_jacobian(tree: &Tree, start: Point, ends: &[Point]) -> Vec<Vec<f64>> {
    let n = tree.len();
    let k = tree.leaves().len();
    let mut jac = vec![vec![0.0; n]; 2 * k];
    let mut moves = vec![Point::default(); n];
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        jacobian_product(tree, start, ends, &e, &mut moves);
        for (l, &leaf) in tree.leaves().iter().enumerate() {
            jac[2 * l][j] = moves[leaf as usize].x;
            jac[2 * l + 1][j] = moves[leaf as usize].y;
        }
    }
    jac
}

/// Solve `a x = b` (symmetric positive definite, dense) by Cholesky.
fn cholesky_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        assert!(d > 0.0, "reference matrix not positive definite");
        let d = d.sqrt();
        a[j][j] = d;
        for i in j + 1..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i][k] * b[k];
        }
        b[i] = s / a[i][i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k][i] * b[k];
        }
        b[i] = s / a[i][i];
    }
    b
}

#[test]
fn jacobian_products_match_finite_differences_and_each_other() {
    let mut rng = Rng::new(11);
    let start = Point::new(3.0, -2.0);
    for _ in 0..40 {
        let tree = random_tree(&mut rng, 40);
        let n = tree.len();
        let (angles, ends) = pose(&mut rng, &tree, start);
        let jac = dense_jacobian(&tree, start, &ends);
        // Central differences of the forward kinematics, column by column.
        let h = 1e-5;
        let mut dirs = vec![0.0; n];
        let (mut plus, mut minus) = (vec![Point::default(); n], vec![Point::default(); n]);
        for j in 0..n {
            let mut a = angles.clone();
            a[j] += h;
            forward_into(&tree, start, &a, &mut dirs, &mut plus);
            a[j] -= 2.0 * h;
            forward_into(&tree, start, &a, &mut dirs, &mut minus);
            for (l, &leaf) in tree.leaves().iter().enumerate() {
                let (p, m) = (plus[leaf as usize], minus[leaf as usize]);
                assert!((jac[2 * l][j] - (p.x - m.x) / (2.0 * h)).abs() < 1e-6);
                assert!((jac[2 * l + 1][j] - (p.y - m.y) / (2.0 * h)).abs() < 1e-6);
            }
        }
        // Jᵀ f against the dense Jacobian.
        let k = tree.leaves().len();
        let forces: Vec<Point> = (0..k)
            .map(|_| Point::new(rng.normal(), rng.normal()))
            .collect();
        let mut jtf = vec![0.0; n];
        jacobian_transpose_product(&tree, start, &ends, &forces, &mut jtf);
        for j in 0..n {
            let dense: f64 = (0..k)
                .map(|l| jac[2 * l][j] * forces[l].x + jac[2 * l + 1][j] * forces[l].y)
                .sum();
            assert!(
                (jtf[j] - dense).abs() <= 1e-12 * (1.0 + dense.abs()),
                "{} vs {dense}",
                jtf[j]
            );
        }
    }
}

#[test]
fn linear_time_step_equals_the_dense_solve() {
    let mut rng = Rng::new(5);
    let start = Point::new(50.0, 40.0);
    let mut compared = 0;
    for case in 0..200 {
        let tree = random_tree(&mut rng, 2 + case % 60);
        let n = tree.len();
        let k = tree.leaves().len();
        let (_, ends) = pose(&mut rng, &tree, start);
        let res: Vec<Point> = (0..k)
            .map(|_| Point::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)))
            .collect();
        let w: Vec<f64> = (0..k)
            .map(|_| {
                if rng.chance(0.5) {
                    1.0
                } else {
                    rng.uniform(0.01, 100.0)
                }
            })
            .collect();
        // The smallest damping LM reaches (1e-12) leaves underdetermined limbs nearly
        // singular: there the steps are compared by backward error only.
        let lambda = [1e-12, 1e-6, 1e-4, 1e-3, 1.0, 1e3][case % 6];
        let fixed: Vec<bool> = (0..n).map(|_| rng.chance(0.15)).collect();
        // Every other case holds a few points of random edges along random normals
        // (obstacle contacts): each is one more row of the least-squares problem.
        let contacts: Vec<(usize, Point, Point, f64, f64)> =
            (0..if case % 2 == 1 { 1 + case % 4 } else { 0 })
                .map(|_| {
                    let j = rng.below(n);
                    let turn = rng.uniform(0.0, std::f64::consts::TAU);
                    let d = Point::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
                    let s = if rng.chance(0.5) {
                        0.0
                    } else {
                        rng.uniform(-0.1, 0.1)
                    };
                    (
                        j,
                        d,
                        Point::new(turn.cos(), turn.sin()),
                        s,
                        rng.uniform(1.0, 1e3),
                    )
                })
                .collect();

        let jac = dense_jacobian(&tree, start, &ends);
        // Dense reference: A = JᵀWJ, g = JᵀW r, then the damped system without the fixed joints.
        let mut a = vec![vec![0.0; n]; n];
        let mut g = vec![0.0; n];
        for row in 0..2 * k {
            let (wr, r) = (
                w[row / 2],
                if row % 2 == 0 {
                    res[row / 2].x
                } else {
                    res[row / 2].y
                },
            );
            for i in 0..n {
                g[i] += wr * jac[row][i] * r;
                for j in 0..n {
                    a[i][j] += wr * jac[row][i] * jac[row][j];
                }
            }
        }
        // The damping scales with the leaves' diagonal only.
        let diag: Vec<f64> = (0..n).map(|i| a[i][i]).collect();
        for &(j, d, normal, s, weight) in &contacts {
            // The held point q = o_j + d moves by RAD (q - o_i).y, -(q - o_i).x) per degree
            // of every joint i from the root down to j; its motion along the normal
            // should be s.
            let parents = tree.parents_raw();
            let origin = |i: usize| {
                if parents[i] == NONE {
                    start
                } else {
                    ends[parents[i] as usize]
                }
            };
            let q = Point::new(origin(j).x + d.x, origin(j).y + d.y);
            let mut row = vec![0.0; n];
            let mut i = j;
            loop {
                let o = origin(i);
                let rad = std::f64::consts::PI / 180.0;
                row[i] = rad * (normal.x * (q.y - o.y) - normal.y * (q.x - o.x));
                if parents[i] == NONE {
                    break;
                }
                i = parents[i] as usize;
            }
            for a_ in 0..n {
                g[a_] -= weight * s * row[a_];
                for b_ in 0..n {
                    a[a_][b_] += weight * row[a_] * row[b_];
                }
            }
        }
        let free: Vec<usize> = (0..n).filter(|&j| !fixed[j]).collect();
        let m: Vec<Vec<f64>> = free
            .iter()
            .map(|&i| {
                free.iter()
                    .map(|&j| {
                        a[i][j]
                            + if i == j {
                                lambda * (diag[i] + 1e-9)
                            } else {
                                0.0
                            }
                    })
                    .collect()
            })
            .collect();
        let rhs: Vec<f64> = free.iter().map(|&i| -g[i]).collect();
        let mut dense = vec![0.0; n];
        if !free.is_empty() {
            for (x, &i) in cholesky_solve(m.clone(), rhs.clone())
                .into_iter()
                .zip(&free)
            {
                dense[i] = x;
            }
        }

        let mut solver = TreeSolver::new(&tree);
        solver.set_up(&tree, start, &ends, &res, &w);
        for j in 0..n {
            assert!((solver.diagonal(j) - diag[j]).abs() <= 1e-10 * (1.0 + diag[j]));
        }
        for &(j, d, normal, s, weight) in &contacts {
            solver.add_guard(j, TreeSolver::guard_row(d, normal), s, weight);
        }
        let mut step = vec![f64::NAN; n];
        assert!(solver.solve(&tree, lambda, &fixed, &mut step));
        // Backward error: the tree step solves the dense system to rounding.
        let norm = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0f64, |m, x| m.max(x.abs()));
        let m_norm = norm(&mut m.iter().map(|row| row.iter().map(|v| v.abs()).sum::<f64>()));
        let step_norm = norm(&mut free.iter().map(|&i| step[i]));
        let rhs_norm = norm(&mut rhs.iter().copied());
        for (r, row) in m.iter().enumerate() {
            let got: f64 = row.iter().zip(&free).map(|(v, &i)| v * step[i]).sum();
            assert!(
                (got - rhs[r]).abs() <= 1e-12 * (m_norm * step_norm + rhs_norm),
                "case {case}: residual {} of row {r}",
                got - rhs[r]
            );
        }
        if lambda < 1e-6 {
            continue;
        }
        let scale = dense.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        // Heavy contact rows worsen the conditioning (both solves round differently).
        let tolerance = if contacts.is_empty() { 1e-9 } else { 1e-7 };
        for j in 0..n {
            assert!(
                (step[j] - dense[j]).abs() <= tolerance * scale,
                "case {case}, {n} edges, λ {lambda}: joint {j}: {} vs {}",
                step[j],
                dense[j]
            );
        }
        compared += 1;
    }
    assert_eq!(compared, (0..200).filter(|c| c % 6 != 0).count());
}

/// A two-edge chain (lengths 2 and 1, free joints) from (1, 2) whose target
/// (4, 2.5) lies beyond a wall at x = 3.5: the best pose presses the leaf
/// against the wall at (3.5, 2.5), 0.5 from the target.
const WALL: &str = "10\n10\n1 2\n4 2.5\nL 2 0 360\nLL 1 0 360\n3.5 0 3.5 6\n";

#[test]
fn the_polish_slides_along_an_obstacle_it_runs_into() {
    let sc = Arc::new(Scenario::parse(WALL, "wall").unwrap_or_else(|e| panic!("{e}")));
    for objective in [Objective::Linear, Objective::Squared] {
        let ev = Evaluator::new(sc.clone(), objective, false);
        let mut buf = ev.buffer();
        // Start from the feasible pose on a 5-degree grid whose leaf is nearest
        // (2.8, 3.8): the straight way to the target crosses the wall.
        let mut start: Option<(f64, Vec<f64>)> = None;
        for a in 0..72 {
            for b in 0..72 {
                let angles = vec![5.0 * a as f64, 5.0 * b as f64];
                ev.evaluate(&angles, &mut buf);
                let leaf = buf.ends[1];
                let off = leaf.distance(Point::new(2.8, 3.8));
                if buf.violations == 0 && start.as_ref().is_none_or(|s| off < s.0) {
                    start = Some((off, angles));
                }
            }
        }
        let (off, angles) = start.expect("a feasible start");
        assert!(off < 0.1);
        let from = Individual::evaluated(angles, &ev, &mut buf);
        assert!(from.max_distance > 1.3, "{}", from.max_distance);
        let (polished, _) = refine_counted(&ev, &from, 200, &mut buf, &|| false);
        assert_eq!(polished.violations, 0);
        // Stopping where the step first met the wall would leave the leaf about
        // 0.7 or more from the target.
        assert!(
            (polished.max_distance - 0.5).abs() < 1e-3,
            "{objective:?}: leaf {} from the target",
            polished.max_distance
        );
    }
}

/// A three-edge chain on a 10 x 10 board whose target is the leaf of the pose
/// (30, -20, 45) moved by `off` along x.
fn chain_near(off: f64) -> (Arc<Scenario>, Vec<f64>) {
    let angles = vec![30.0, -20.0, 45.0];
    let text = |t: Point| {
        format!(
            "10\n10\n2 2\n{} {}\nL 2 0 360\nLL 1.5 0 360\nLLL 1 0 360\n",
            t.x, t.y
        )
    };
    let probe = Arc::new(Scenario::parse(&text(Point::new(5.0, 5.0)), "probe").unwrap());
    let ev = Evaluator::new(probe, Objective::Squared, true);
    let mut buf = ev.buffer();
    ev.evaluate(&angles, &mut buf);
    let leaf = buf.ends[2];
    let sc = Scenario::parse(&text(Point::new(leaf.x + off, leaf.y)), "chain").unwrap();
    (Arc::new(sc), angles)
}

#[test]
fn the_polish_stops_at_the_rounding_floor_and_not_before() {
    // Every leaf within the floor (1e-13 of the scale, here 10): nothing left to
    // gain, so the start is returned after its one evaluation. (The polish used
    // to stop only at a squared score of 1e-28 and moved rounding errors.)
    let (sc, angles) = chain_near(5e-14);
    let ev = Evaluator::new(sc, Objective::Squared, true);
    let mut buf = ev.buffer();
    let from = Individual::evaluated(angles, &ev, &mut buf);
    assert!(
        from.score > 1e-28 && from.max_distance < 1e-12,
        "{}",
        from.max_distance
    );
    let (polished, evaluations) = refine_counted(&ev, &from, 25, &mut buf, &|| false);
    assert_eq!(evaluations, 1);
    assert_eq!(polished.angles, from.angles);
    // Above the floor the polish goes on until it is under it.
    for off in [1e-11, 1e-6, 1e-2] {
        let (sc, angles) = chain_near(off);
        let ev = Evaluator::new(sc, Objective::Squared, true);
        let from = Individual::evaluated(angles, &ev, &mut buf);
        let (polished, evaluations) = refine_counted(&ev, &from, 25, &mut buf, &|| false);
        assert!(evaluations > 1, "{off}");
        assert!(
            polished.max_distance <= 1e-12,
            "{off}: {}",
            polished.max_distance
        );
    }
}
