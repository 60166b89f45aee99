//! Local refinement: projected Levenberg-Marquardt on the leaf residuals with
//! the tree's analytic Jacobian. Joint limits are respected by projection
//! (clamping; free joints wrap); a step is accepted only if it lowers the
//! run's objective without adding violations. For the linear objective the
//! residuals are reweighted each iteration (IRLS, weight 1/distance), so the
//! sum of distances rather than of squares is minimised.

use crate::evaluate::{Evaluation, Evaluator, Objective};
use crate::evolve::individual::Individual;
use crate::kinematics::leaf_jacobian;

/// Solve `a x = b` for symmetric positive definite `a` (n x n, row-major) by
/// Cholesky, in place; returns false if `a` is not positive definite.
pub fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    true
}

/// Polish `start` with up to `iterations` accepted-or-rejected LM steps.
/// Returns the refined individual (never worse than `start`) and the number of
/// evaluations spent.
pub fn refine(
    ev: &Evaluator,
    start: &Individual,
    iterations: usize,
    buf: &mut Evaluation,
) -> (Individual, u64) {
    refine_within(ev, start, iterations, u64::MAX, buf)
}

/// As [`refine`], making at most `most` evaluations (at least 2: the start and
/// the result are evaluated; each step tried costs one more). A tracker's
/// per-frame budget uses it; with `u64::MAX` it is [`refine`].
pub fn refine_within(
    ev: &Evaluator,
    start: &Individual,
    iterations: usize,
    most: u64,
    buf: &mut Evaluation,
) -> (Individual, u64) {
    let sc = ev.scenario();
    let tree = &sc.tree;
    let n = tree.len();
    let k = tree.leaves().len();
    let edges = tree.edges();
    let mut x = start.angles.clone();
    ev.evaluate(&x, buf);
    let mut evaluations = 1;
    let mut score = buf.score;
    let mut violations = buf.violations;
    let mut ends = buf.ends.clone();
    let mut jac = vec![0.0; 2 * k * n];
    let mut a = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    let mut lambda = 1e-3;
    let mut trial = vec![0.0; n];
    for _ in 0..iterations {
        if score <= 1e-28 {
            break;
        }
        leaf_jacobian(tree, sc.start, &ends, &mut jac);
        // Weighted residuals: r = leaf - target; weight per leaf.
        let mut res = vec![0.0; 2 * k];
        let mut w = vec![1.0; k];
        for (li, &leaf) in tree.leaves().iter().enumerate() {
            let p = ends[leaf as usize];
            let t = sc.targets[li];
            res[2 * li] = p.x - t.x;
            res[2 * li + 1] = p.y - t.y;
            if ev.objective() == Objective::Linear {
                let d = (res[2 * li].powi(2) + res[2 * li + 1].powi(2)).sqrt();
                w[li] = 1.0 / d.max(1e-9);
            }
        }
        // Normal equations A = J^T W J, g = J^T W r.
        a.iter_mut().for_each(|v| *v = 0.0);
        g.iter_mut().for_each(|v| *v = 0.0);
        for row in 0..2 * k {
            let wr = w[row / 2];
            let jr = &jac[row * n..(row + 1) * n];
            let nz: Vec<usize> = (0..n).filter(|&j| jr[j] != 0.0).collect();
            for &i in &nz {
                g[i] += wr * jr[i] * res[row];
                for &j in &nz {
                    a[i * n + j] += wr * jr[i] * jr[j];
                }
            }
        }
        let mut accepted = false;
        let mut exhausted = false;
        for _attempt in 0..8 {
            // Active set: a limited joint resting on a bound that the step would push
            // past is held fixed, and the step re-solved without it.
            let mut fixed = vec![false; n];
            let mut step = Vec::new();
            let mut solved = false;
            for _pass in 0..3 {
                let mut m = a.clone();
                step = g.iter().map(|v| -v).collect();
                for i in 0..n {
                    m[i * n + i] += lambda * (a[i * n + i] + 1e-9);
                    if fixed[i] {
                        for j in 0..n {
                            m[i * n + j] = 0.0;
                            m[j * n + i] = 0.0;
                        }
                        m[i * n + i] = 1.0;
                        step[i] = 0.0;
                    }
                }
                if !cholesky_solve(&mut m, &mut step, n) {
                    break;
                }
                solved = true;
                let mut more = false;
                for j in 0..n {
                    let e = &edges[j];
                    if fixed[j] || e.is_free() {
                        continue;
                    }
                    let at_min = x[j] <= e.min + 1e-12 && step[j] < 0.0;
                    let at_max = x[j] >= e.max - 1e-12 && step[j] > 0.0;
                    if at_min || at_max {
                        fixed[j] = true;
                        more = true;
                    }
                }
                if !more {
                    break;
                }
                solved = false;
            }
            if !solved {
                lambda *= 10.0;
                continue;
            }
            if evaluations + 2 > most {
                // No room for this trial and the final evaluation.
                exhausted = true;
                break;
            }
            for j in 0..n {
                trial[j] = edges[j].clamp_angle(x[j] + step[j]);
            }
            ev.evaluate(&trial, buf);
            evaluations += 1;
            if buf.violations <= violations && buf.score < score {
                let gain = score - buf.score;
                x.copy_from_slice(&trial);
                score = buf.score;
                violations = buf.violations;
                ends.copy_from_slice(&buf.ends);
                lambda = (lambda / 3.0).max(1e-12);
                // Converged: the step no longer changes the score measurably.
                accepted = gain > 1e-13 * score.max(1e-300);
                break;
            }
            lambda *= 4.0;
        }
        if !accepted || exhausted {
            break;
        }
    }
    if x == start.angles {
        return (start.clone(), evaluations);
    }
    ev.evaluate(&x, buf);
    evaluations += 1;
    (
        Individual {
            angles: x,
            score: buf.score,
            violations: buf.violations,
            max_distance: buf.max_distance(),
            subtree_score: buf.subtree_score.clone(),
            subtree_violations: buf.subtree_violations.clone(),
        },
        evaluations,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, &mut b, 2));
        assert!((b[0] - 0.5).abs() < 1e-12 && b[1].abs() < 1e-12, "{b:?}");
        let mut not_pd = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve(&mut not_pd, &mut [1.0, 1.0], 2));
    }
}
