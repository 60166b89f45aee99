//! Local refinement: projected Levenberg-Marquardt on the leaf residuals. Joint
//! limits are respected by projection (clamping; free joints wrap); a step is
//! accepted only if it lowers the run's objective without adding violations.
//! For the linear objective the residuals are reweighted each iteration (IRLS,
//! weight 1/distance), so the sum of distances rather than of squares is minimised.
//!
//! The damped normal equations `(JᵀWJ + λ·diag) δ = −JᵀW r` are never formed:
//! [`TreeSolver`] solves them in O(edges) time and memory by eliminating from
//! the leaves to the root, as articulated-body algorithms do (docs/algorithm.md).

use crate::evaluate::{Evaluation, Evaluator, Objective};
use crate::evolve::individual::Individual;
use crate::geometry::{closest_point, segments_meet, IndexScratch, Point, Segment};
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
    /// Per edge: terms of the edge's own body (a leaf's residual, contacts),
    /// added to its children's condensed quadratics.
    own_h: Vec<Sym3>,
    own_g: Vec<[f64; 3]>,
    /// Per edge: the contacts' terms (cleared apart from the rest), and the
    /// edges that have any (so clearing them costs the contacts, not the tree).
    contact_h: Vec<Sym3>,
    contact_g: Vec<[f64; 3]>,
    contact_edges: Vec<usize>,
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
            contact_h: vec![[0.0; 6]; n],
            contact_g: vec![[0.0; 3]; n],
            contact_edges: Vec::new(),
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
    pub fn contact_row(d: Point, n: Point) -> [f64; 3] {
        // u = C t with C = [[d.y, 1, 0], [−d.x, 0, 1]]; a = Cᵀn.
        [n.x * d.y - n.y * d.x, n.x, n.y]
    }

    /// Add a contact to the last set-up: edge `j`'s body should move by `s`
    /// along the row `a` ([`TreeSolver::contact_row`]; a negative `s` lets it
    /// approach by that much), weighted by `weight`: a term `weight (aᵀt − s)²`
    /// of the edge's twist `t`, so the solve stays O(edges).
    pub fn add_contact(&mut self, j: usize, a: [f64; 3], s: f64, weight: f64) {
        self.contact_edges.push(j);
        let h = &mut self.contact_h[j];
        h[0] += weight * a[0] * a[0];
        h[1] += weight * a[0] * a[1];
        h[2] += weight * a[0] * a[2];
        h[3] += weight * a[1] * a[1];
        h[4] += weight * a[1] * a[2];
        h[5] += weight * a[2] * a[2];
        for (g, a) in self.contact_g[j].iter_mut().zip(a) {
            *g -= weight * s * a;
        }
    }

    /// Remove every contact.
    pub fn clear_contacts(&mut self) {
        for j in self.contact_edges.drain(..) {
            self.contact_h[j] = [0.0; 6];
            self.contact_g[j] = [0.0; 3];
        }
    }

    /// `aᵀt` for edge `j`'s twist `t` in the last solve (its motion along a
    /// contact's row).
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
            add_sym(&mut h, &self.contact_h[j]);
            for (g, c) in g.iter_mut().zip(self.contact_g[j]) {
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

/// Most contacts made in one iteration (each re-solve adds those of the edges
/// the last trial step pushed into new obstacles).
pub const MAX_CONTACTS: usize = 64;
/// Most re-solves with new contacts in one iteration (a contact let go may be
/// made again; this bounds the iteration's trials to `8 + CONTACT_ROUNDS`).
pub const CONTACT_ROUNDS: usize = 8;
/// Weight of a contact relative to the heaviest leaf: the contact holds, the
/// leaves move round it.
pub const CONTACT_WEIGHT: f64 = 1e6;

/// A contact: edge `edge` may approach obstacle `obstacle`, `gap` away, by a
/// share of the gap (its motion along `row` is held at minus that, to first
/// order).
#[derive(Debug, Clone, Copy)]
struct Contact {
    edge: usize,
    obstacle: usize,
    row: [f64; 3],
    gap: f64,
}

/// The contacts of the LM iterations: (edge, obstacle) pairs where a trial step
/// met an obstacle that the edge did not meet before. The edge's point closest
/// to the obstacle may approach it by [`CONTACT_APPROACH`] of the gap (a
/// quarter of that after each rejected step of the iteration, as the damping
/// grows), may slide along it, and is let go when a solve moves it away. They
/// are kept from one iteration to the next while the edge stays near the
/// obstacle.
struct Contacts {
    held: Vec<Contact>,
    met: Vec<usize>,
    scratch: IndexScratch,
    weight: f64,
    approach: f64,
}

impl Contacts {
    fn new(ev: &Evaluator) -> Contacts {
        Contacts {
            held: Vec::new(),
            met: Vec::new(),
            scratch: ev.index().scratch(),
            weight: 0.0,
            approach: CONTACT_APPROACH,
        }
    }

    /// A new iteration at the pose whose edge ends are `ends`; `heaviest` is the
    /// largest leaf weight. The contacts whose edge is still within
    /// [`CONTACT_NEAR`] of its length from the obstacle are made again with the
    /// new geometry; the others are dropped.
    fn begin(&mut self, ev: &Evaluator, ends: &[Point], heaviest: f64, solver: &mut TreeSolver) {
        self.weight = CONTACT_WEIGHT * heaviest.max(1e-300);
        self.approach = CONTACT_APPROACH;
        let mut held = std::mem::take(&mut self.held);
        held.retain_mut(|c| match contact_row(ev, ends, c.edge, c.obstacle, true) {
            Some((row, gap)) => {
                c.row = row;
                c.gap = gap;
                true
            }
            None => false,
        });
        self.held = held;
        self.apply(solver);
    }

    /// The motion along its row that contact `c` is held at, with `approach`
    /// the share of its gap it may close.
    fn target(approach: f64, c: &Contact) -> f64 {
        -approach * c.gap
    }

    /// Give the solver the held contacts (and no others).
    fn apply(&self, solver: &mut TreeSolver) {
        solver.clear_contacts();
        for c in &self.held {
            solver.add_contact(c.edge, c.row, Self::target(self.approach, c), self.weight);
        }
    }

    /// A step was rejected and the damping grows: let the contacts approach
    /// their obstacles by a quarter of the share they had.
    fn damp(&mut self, solver: &mut TreeSolver) {
        self.approach *= 0.25;
        if !self.held.is_empty() {
            self.apply(solver);
        }
    }

    /// Release the contacts that the last solve moves away from their obstacle
    /// by more than they are held at (the obstacle does not hold them back);
    /// returns whether any was, so the step is solved again without them.
    fn release(&mut self, solver: &mut TreeSolver) -> bool {
        let before = self.held.len();
        let approach = self.approach;
        self.held
            .retain(|c| solver.motion(c.edge, c.row) <= Self::target(approach, c));
        if self.held.len() == before {
            return false;
        }
        self.apply(solver);
        true
    }

    /// Make a contact for every obstacle that the trial pose in `trial` meets
    /// and the pose whose edge ends are `ends` (with `edge_violations`) does
    /// not. Returns whether any was made.
    fn add(
        &mut self,
        ev: &Evaluator,
        ends: &[Point],
        edge_violations: &[u32],
        trial: &Evaluation,
        solver: &mut TreeSolver,
    ) -> bool {
        let index = ev.index();
        let mut added = false;
        for (j, (&tried, &before)) in trial
            .edge_violations
            .iter()
            .zip(edge_violations)
            .enumerate()
        {
            if tried <= before {
                continue;
            }
            let tried = ev.edge_segment(trial, j);
            self.met.clear();
            index.meeting(&tried, &mut self.scratch, &mut self.met);
            for &o in &self.met {
                if self.held.len() >= MAX_CONTACTS {
                    return added;
                }
                if self.held.iter().any(|c| c.edge == j && c.obstacle == o) {
                    continue;
                }
                if let Some((row, gap)) = contact_row(ev, ends, j, o, false) {
                    let c = Contact {
                        edge: j,
                        obstacle: o,
                        row,
                        gap,
                    };
                    solver.add_contact(j, row, Self::target(self.approach, &c), self.weight);
                    self.held.push(c);
                    added = true;
                }
            }
        }
        added
    }
}

/// Of edges at most this share of their length from an obstacle, a contact
/// is kept to the next iteration.
pub const CONTACT_NEAR: f64 = 0.01;
/// Share of the gap by which a contact may approach its obstacle in one step
/// (to first order; a quarter of it after each rejected step).
pub const CONTACT_APPROACH: f64 = 0.5;

/// The contact row ([`TreeSolver::contact_row`]) of edge `j` and obstacle `o`
/// in the pose whose edge ends are `ends`, and their gap: at the edge's point
/// closest to the obstacle, along the normal away from it. `None` where they
/// meet (or touch), and, if `near`, where they are further apart than
/// [`CONTACT_NEAR`] of the edge's length.
fn contact_row(
    ev: &Evaluator,
    ends: &[Point],
    j: usize,
    o: usize,
    near: bool,
) -> Option<([f64; 3], f64)> {
    let sc = ev.scenario();
    let parent = sc.tree.parents_raw()[j];
    let origin = if parent == NONE {
        sc.start
    } else {
        ends[parent as usize]
    };
    let now = Segment::new(origin, ends[j]);
    let obstacle = &ev.index().segments()[o];
    if segments_meet(&now, obstacle, ev.index().epsilon()) {
        return None;
    }
    let (on_edge, on_obstacle) = closest_points(&now, obstacle);
    let dist = on_edge.distance(on_obstacle);
    if dist.is_nan() || dist <= 0.0 || (near && dist > CONTACT_NEAR * now.length()) {
        return None;
    }
    let normal = Point::new(
        (on_edge.x - on_obstacle.x) / dist,
        (on_edge.y - on_obstacle.y) / dist,
    );
    let d = Point::new(on_edge.x - origin.x, on_edge.y - origin.y);
    Some((TreeSolver::contact_row(d, normal), dist))
}

/// The closest points of two closed segments that do not meet: (on `s`, on `t`).
fn closest_points(s: &Segment, t: &Segment) -> (Point, Point) {
    let candidates = [
        (closest_point(t.a, s), t.a),
        (closest_point(t.b, s), t.b),
        (s.a, closest_point(s.a, t)),
        (s.b, closest_point(s.b, t)),
    ];
    let mut best = candidates[0];
    for c in &candidates[1..] {
        if c.0.distance(c.1) < best.0.distance(best.1) {
            best = *c;
        }
    }
    best
}

/// Polish `start` with up to `iterations` accepted-or-rejected LM steps.
/// Returns the refined individual (never worse than `start`) and the number of
/// evaluations spent. `cancel` is asked before every iteration: when it says
/// yes, the best pose so far is returned.
pub fn refine(
    ev: &Evaluator,
    start: &Individual,
    iterations: usize,
    buf: &mut Evaluation,
    cancel: &(dyn Fn() -> bool + Sync),
) -> (Individual, u64) {
    refine_within(ev, start, iterations, u64::MAX, buf, cancel)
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
    cancel: &(dyn Fn() -> bool + Sync),
) -> (Individual, u64) {
    refine_bounded(ev, start, iterations, most, None, 0.0, 1e-3, buf, cancel)
}

/// As [`refine_within`], keeping every joint `j` within `bounds[j]` =
/// `[low, high]` degrees when given (a tracker's speed limit: a box around the
/// previous frame's pose). A bounded joint is treated as limited to its box
/// (a free joint's box may run past 360 degrees: it does not wrap inside the
/// solve); the result is brought back into the joints' own ranges. The start
/// must lie in the box. With `settle > 0` the polish stops as soon as the pose
/// is feasible with every leaf within `settle` of its target (a tracker's
/// frame needs no more); with 0 it goes on while the score still improves.
/// `damping` is the first step's Levenberg-Marquardt damping (relative to
/// the diagonal): small for a start close to an answer, where Gauss-Newton
/// steps converge fastest.
#[allow(clippy::too_many_arguments)]
pub fn refine_bounded(
    ev: &Evaluator,
    start: &Individual,
    iterations: usize,
    most: u64,
    bounds: Option<&[[f64; 2]]>,
    settle: f64,
    damping: f64,
    buf: &mut Evaluation,
    cancel: &(dyn Fn() -> bool + Sync),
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
    let mut settled = violations == 0 && buf.max_distance() <= settle;
    let mut solver = TreeSolver::new(tree);
    let mut res = vec![Point::default(); k];
    let mut w = vec![1.0; k];
    let mut lambda = damping;
    let mut trial = vec![0.0; n];
    let mut step = vec![0.0; n];
    let mut fixed = vec![false; n];
    // Obstacles each edge met at `x` (a contact is made only with a new one).
    let mut edge_violations = buf.edge_violations.clone();
    // With `settle`, the accepted pose's figures are kept, so that the result
    // needs no evaluation of its own (a tracker's frame spends one less).
    let mut kept: Option<Individual> = None;
    let mut contacts = Contacts::new(ev);
    for _ in 0..iterations {
        if score <= 1e-28 || settled || cancel() {
            break;
        }
        // Weighted residuals: r = leaf - target; weight per leaf.
        for (li, &leaf) in tree.leaves().iter().enumerate() {
            let p = ends[leaf as usize];
            let t = sc.targets[li];
            res[li] = Point::new(p.x - t.x, p.y - t.y);
            if ev.objective() == Objective::Linear {
                w[li] = 1.0 / res[li].x.hypot(res[li].y).max(1e-9);
            }
        }
        solver.set_up(tree, sc.start, &ends, &res, &w);
        contacts.begin(
            ev,
            &ends,
            w.iter().copied().fold(0.0, f64::max),
            &mut solver,
        );
        let mut accepted = false;
        let mut exhausted = false;
        let mut damped = 0;
        let mut contact_rounds = 0;
        while damped < 8 {
            // Active set: a limited joint resting on a bound that the step would push
            // past is held fixed, and the step re-solved without it.
            fixed.iter_mut().for_each(|f| *f = false);
            let mut solved = false;
            for pass in 0..5 {
                if !solver.solve(tree, lambda, &fixed, &mut step) {
                    break;
                }
                solved = true;
                let mut more = false;
                for j in 0..n {
                    let e = &edges[j];
                    let (lo, hi) = match bounds {
                        Some(b) => (b[j][0], b[j][1]),
                        None if e.is_free() => continue,
                        None => (e.min, e.max),
                    };
                    if fixed[j] {
                        continue;
                    }
                    let at_min = x[j] <= lo + 1e-12 && step[j] < 0.0;
                    let at_max = x[j] >= hi - 1e-12 && step[j] > 0.0;
                    if at_min || at_max {
                        fixed[j] = true;
                        more = true;
                    }
                }
                if !more {
                    // Contacts the step moves away from are let go, and the step solved again.
                    if pass < 4 && contacts.release(&mut solver) {
                        solved = false;
                        continue;
                    }
                    break;
                }
                solved = false;
            }
            if !solved {
                lambda *= 10.0;
                damped += 1;
                continue;
            }
            if evaluations + 2 > most {
                // No room for this trial and the final evaluation.
                exhausted = true;
                break;
            }
            for j in 0..n {
                trial[j] = match bounds {
                    Some(b) => (x[j] + step[j]).clamp(b[j][0], b[j][1]),
                    None => edges[j].clamp_angle(x[j] + step[j]),
                };
            }
            ev.evaluate(&trial, buf);
            evaluations += 1;
            if buf.violations <= violations && buf.score < score {
                let gain = score - buf.score;
                x.copy_from_slice(&trial);
                score = buf.score;
                violations = buf.violations;
                ends.copy_from_slice(&buf.ends);
                edge_violations.copy_from_slice(&buf.edge_violations);
                lambda = (lambda / 3.0).max(1e-12);
                settled = violations == 0 && buf.max_distance() <= settle;
                if settle > 0.0 {
                    kept = Some(Individual {
                        angles: Vec::new(), // the pose is `x`, set at the end
                        score: buf.score,
                        violations: buf.violations,
                        max_distance: buf.max_distance(),
                        subtree_score: buf.subtree_score.clone(),
                        subtree_violations: buf.subtree_violations.clone(),
                    });
                }
                // Converged: the step no longer changes the score measurably.
                accepted = gain > 1e-13 * score.max(1e-300);
                break;
            }
            // The step ran into obstacles: where it met new ones, hold the edges'
            // closest points off them (contacts) and solve again at the same
            // damping, so the pose slides along the obstacles instead of stopping.
            if buf.violations > violations
                && contact_rounds < CONTACT_ROUNDS
                && contacts.add(ev, &ends, &edge_violations, buf, &mut solver)
            {
                contact_rounds += 1;
                continue;
            }
            lambda *= 4.0;
            damped += 1;
            contacts.damp(&mut solver);
        }
        if !accepted || exhausted {
            break;
        }
    }
    if x == start.angles {
        return (start.clone(), evaluations);
    }
    let mut moved = false;
    if bounds.is_some() {
        for (a, e) in x.iter_mut().zip(edges) {
            let c = e.clamp_angle(*a);
            moved |= c != *a;
            *a = c;
        }
    }
    if let (Some(mut ind), false) = (kept, moved) {
        ind.angles = x;
        return (ind, evaluations);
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
