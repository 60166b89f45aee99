//! The tree linear algebra of the polish: the damped normal equations
//! `(JᵀWJ + λ·diag) δ = −JᵀW r` of the leaf residuals, never formed, solved in
//! O(edges) time and memory by eliminating from the leaves to the root, as
//! articulated-body algorithms do (docs/algorithm.md), with the guards'
//! rows added per edge.

use crate::geometry::Point;
use crate::tree::{Tree, NONE};

const RAD: f64 = std::f64::consts::PI / 180.0;

/// A symmetric 3 x 3 matrix, upper triangle `[00, 01, 02, 11, 12, 22]`, over the
/// coordinates of a planar rigid motion `(ω, vx, vy)`.
type Sym3 = [f64; 6];

/// Solves the damped Gauss-Newton (Levenberg-Marquardt) normal equations of the
/// leaf residuals in linear time, with buffers reused between solves.
///
/// A small change of the joint angles moves every edge rigidly; the motion of
/// the body beyond joint `j`, measured at the joint's position `o_j`, is a
/// *twist* `(ω, vx, vy)`: a point `q` of it moves by `(vx, vy) + ω (q.y − o_j.y,
/// −(q.x − o_j.x))`. Joint `j` adds `(δ_j·π/180, 0, 0)` to its parent's twist
/// (moved to `o_j`). A leaf's damped least-squares cost is a quadratic in its
/// edge's twist, so one pass from the leaves to the root condenses every
/// subtree into a quadratic in its input twist (a 3 x 3 matrix and a 3-vector,
/// the joint's own step eliminated by one rank-one update), and one pass from
/// the root back gives every step. No edges x edges matrix exists anywhere.
#[derive(Debug, Clone, Default)]
pub struct TreeSolver {
    /// Per edge: the subtree's quadratic before the joint's own step is eliminated.
    h: Vec<Sym3>,
    g: Vec<[f64; 3]>,
    /// Per edge: terms of the edge's own body (a leaf's residual, guards),
    /// added to its children's condensed quadratics.
    own_h: Vec<Sym3>,
    own_g: Vec<[f64; 3]>,
    /// Per edge: the guards' terms (cleared apart from the rest), and the
    /// edges that have any (so clearing them costs the guards, not the tree).
    guard_h: Vec<Sym3>,
    guard_g: Vec<[f64; 3]>,
    guard_edges: Vec<usize>,
    /// Per edge: the same after elimination (what the parent sees).
    hc: Vec<Sym3>,
    gc: Vec<[f64; 3]>,
    /// Per edge: the pivot `μ_j + s·H s` of the elimination.
    pivot: Vec<f64>,
    /// Per edge: `end − origin`, the offset between its joint and its children's.
    b: Vec<Point>,
    /// Per edge: leaf-weight moments about the joint (for the diagonal of JᵀWJ).
    m0: Vec<f64>,
    m1: Vec<Point>,
    m2: Vec<f64>,
    /// Per edge: the twist of the edge's body in the forward pass.
    twist: Vec<[f64; 3]>,
}

/// `Xᵀ H X` for the change of reference point by `b` (twists measured at `o`
/// instead of `o + b`): `X = [[1,0,0],[b.y,1,0],[−b.x,0,1]]`.
#[inline]
fn shift_sym(h: &Sym3, b: Point) -> Sym3 {
    let (p, q) = (b.y, -b.x);
    let [a00, a01, a02, a11, a12, a22] = *h;
    // H X: column 0 becomes col0 + p col1 + q col2; columns 1, 2 unchanged.
    let c0 = [
        a00 + p * a01 + q * a02,
        a01 + p * a11 + q * a12,
        a02 + p * a12 + q * a22,
    ];
    // Xᵀ (H X): row 0 becomes row0 + p row1 + q row2.
    [
        c0[0] + p * c0[1] + q * c0[2],
        a01 + p * a11 + q * a12,
        a02 + p * a12 + q * a22,
        a11,
        a12,
        a22,
    ]
}

/// `Xᵀ g` for the same change of reference point.
#[inline]
fn shift_vec(g: &[f64; 3], b: Point) -> [f64; 3] {
    [g[0] + b.y * g[1] - b.x * g[2], g[1], g[2]]
}

/// `X t`: a twist measured at `o` moved to `o + b`.
#[inline]
fn move_twist(t: &[f64; 3], b: Point) -> [f64; 3] {
    [t[0], t[1] + t[0] * b.y, t[2] - t[0] * b.x]
}

#[inline]
fn add_sym(a: &mut Sym3, b: &Sym3) {
    for k in 0..6 {
        a[k] += b[k];
    }
}

impl TreeSolver {
    /// A solver with buffers for `tree`.
    pub fn new(tree: &Tree) -> TreeSolver {
        let n = tree.len();
        TreeSolver {
            h: vec![[0.0; 6]; n],
            g: vec![[0.0; 3]; n],
            own_h: vec![[0.0; 6]; n],
            own_g: vec![[0.0; 3]; n],
            guard_h: vec![[0.0; 6]; n],
            guard_g: vec![[0.0; 3]; n],
            guard_edges: Vec::new(),
            hc: vec![[0.0; 6]; n],
            gc: vec![[0.0; 3]; n],
            pivot: vec![0.0; n],
            b: vec![Point::default(); n],
            m0: vec![0.0; n],
            m1: vec![Point::default(); n],
            m2: vec![0.0; n],
            twist: vec![[0.0; 3]; n],
        }
    }

    /// Set up the least-squares problem for the pose whose edge ends are `ends`,
    /// with leaf residuals `residuals` (leaf end minus target, left to right) and
    /// leaf weights `weights`. Independent of the damping and the fixed joints,
    /// so one set-up serves every [`TreeSolver::solve`] of an LM iteration.
    pub fn set_up(
        &mut self,
        tree: &Tree,
        start: Point,
        ends: &[Point],
        residuals: &[Point],
        weights: &[f64],
    ) {
        let n = tree.len();
        if self.h.len() != n {
            *self = TreeSolver::new(tree);
        }
        let parents = tree.parents_raw();
        for j in (0..n).rev() {
            let o = if parents[j] == NONE {
                start
            } else {
                ends[parents[j] as usize]
            };
            let b = Point::new(ends[j].x - o.x, ends[j].y - o.y);
            self.b[j] = b;
            let (mut m0, mut m1, mut m2) = (0.0, Point::default(), 0.0);
            self.own_h[j] = [0.0; 6];
            self.own_g[j] = [0.0; 3];
            match tree.leaf_index(j) {
                Some(l) => {
                    // A leaf end moves by u = v + ω R(b), R(b) = (b.y, −b.x), so its
                    // residual is r + C t with C = [[b.y, 1, 0], [−b.x, 0, 1]]:
                    // w |r + C t|² = tᵀ (w CᵀC) t + 2 (w Cᵀr)ᵀ t + const.
                    let (w, r) = (weights[l], residuals[l]);
                    self.own_h[j] = [w * (b.x * b.x + b.y * b.y), w * b.y, -w * b.x, w, 0.0, w];
                    self.own_g[j] = [w * (b.y * r.x - b.x * r.y), w * r.x, w * r.y];
                    m0 = w;
                    m1 = Point::new(w * b.x, w * b.y);
                    m2 = w * (b.x * b.x + b.y * b.y);
                }
                None => {
                    for c in tree.children(j).into_iter().flatten() {
                        // Moments about o from moments about the child's joint o + b.
                        let (c0, c1, c2) = (self.m0[c], self.m1[c], self.m2[c]);
                        m0 += c0;
                        m1.x += c1.x + c0 * b.x;
                        m1.y += c1.y + c0 * b.y;
                        m2 += c2 + 2.0 * (b.x * c1.x + b.y * c1.y) + c0 * (b.x * b.x + b.y * b.y);
                    }
                }
            }
            self.m0[j] = m0;
            self.m1[j] = m1;
            self.m2[j] = m2;
        }
    }

    /// The row `a` with `aᵀt = nᵀu`: the motion along the unit normal `n` of
    /// the point at `d` from an edge's joint, for the edge's twist `t`.
    pub fn guard_row(d: Point, n: Point) -> [f64; 3] {
        // u = C t with C = [[d.y, 1, 0], [−d.x, 0, 1]]; a = Cᵀn.
        [n.x * d.y - n.y * d.x, n.x, n.y]
    }

    /// Add a guard to the last set-up: edge `j`'s body should move by `s`
    /// along the row `a` ([`TreeSolver::guard_row`]; a negative `s` lets it
    /// approach by that much), weighted by `weight`: a term `weight (aᵀt − s)²`
    /// of the edge's twist `t`, so the solve stays O(edges).
    pub fn add_guard(&mut self, j: usize, a: [f64; 3], s: f64, weight: f64) {
        self.guard_edges.push(j);
        let h = &mut self.guard_h[j];
        h[0] += weight * a[0] * a[0];
        h[1] += weight * a[0] * a[1];
        h[2] += weight * a[0] * a[2];
        h[3] += weight * a[1] * a[1];
        h[4] += weight * a[1] * a[2];
        h[5] += weight * a[2] * a[2];
        for (g, a) in self.guard_g[j].iter_mut().zip(a) {
            *g -= weight * s * a;
        }
    }

    /// Remove every guard.
    pub fn clear_guards(&mut self) {
        for j in self.guard_edges.drain(..) {
            self.guard_h[j] = [0.0; 6];
            self.guard_g[j] = [0.0; 3];
        }
    }

    /// `aᵀt` for edge `j`'s twist `t` in the last solve (its motion along a
    /// guard's row).
    pub fn motion(&self, j: usize, a: [f64; 3]) -> f64 {
        let t = self.twist[j];
        a[0] * t[0] + a[1] * t[1] + a[2] * t[2]
    }

    /// Diagonal entry `j` of `JᵀWJ` (degrees folded in), from the last set-up.
    pub fn diagonal(&self, j: usize) -> f64 {
        RAD * RAD * self.m2[j]
    }

    /// Solve `(JᵀWJ + λ (diag(JᵀWJ) + 1e-9)) δ = −JᵀW r` with the joints marked in
    /// `fixed` held at `δ = 0` (their rows and columns removed), writing δ
    /// (degrees) into `step`. Returns false if the system is not positive definite.
    pub fn solve(&mut self, tree: &Tree, lambda: f64, fixed: &[bool], step: &mut [f64]) -> bool {
        let n = tree.len();
        let parents = tree.parents_raw();
        // Leaves to root: each subtree's quadratic in its input twist, the joint's
        // own step eliminated (a Schur complement of rank one).
        for j in (0..n).rev() {
            let b = self.b[j];
            let (mut h, mut g) = (self.own_h[j], self.own_g[j]);
            add_sym(&mut h, &self.guard_h[j]);
            for (g, c) in g.iter_mut().zip(self.guard_g[j]) {
                *g += c;
            }
            for c in tree.children(j).into_iter().flatten() {
                add_sym(&mut h, &shift_sym(&self.hc[c], b));
                let gs = shift_vec(&self.gc[c], b);
                for k in 0..3 {
                    g[k] += gs[k];
                }
            }
            self.h[j] = h;
            self.g[j] = g;
            if fixed[j] {
                self.hc[j] = h;
                self.gc[j] = g;
                continue;
            }
            // The joint's step s = (π/180, 0, 0): minimise μ δ² + F(t + δ s).
            let mu = lambda * (self.diagonal(j) + 1e-9);
            let d = mu + RAD * RAD * h[0];
            if !(d.is_finite() && d > 0.0) {
                return false;
            }
            self.pivot[j] = d;
            let f = RAD * RAD / d;
            self.hc[j] = [
                h[0] - f * h[0] * h[0],
                h[1] - f * h[0] * h[1],
                h[2] - f * h[0] * h[2],
                h[3] - f * h[1] * h[1],
                h[4] - f * h[1] * h[2],
                h[5] - f * h[2] * h[2],
            ];
            self.gc[j] = [
                g[0] - f * h[0] * g[0],
                g[1] - f * h[1] * g[0],
                g[2] - f * h[2] * g[0],
            ];
        }
        // Root to leaves: each joint's step from the twist its parent passes on.
        for j in 0..n {
            let t_in = if parents[j] == NONE {
                [0.0; 3]
            } else {
                let p = parents[j] as usize;
                move_twist(&self.twist[p], self.b[p])
            };
            let mut t = t_in;
            if fixed[j] {
                step[j] = 0.0;
            } else {
                let h = &self.h[j];
                let ht = h[0] * t_in[0] + h[1] * t_in[1] + h[2] * t_in[2];
                let dj = -RAD * (ht + self.g[j][0]) / self.pivot[j];
                step[j] = dj;
                t[0] += RAD * dj;
            }
            self.twist[j] = t;
        }
        step.iter().all(|v| v.is_finite())
    }
}
