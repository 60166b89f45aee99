//! The `fast` strategy: exact construction where an exact pose exists, then a
//! memetic evolution (the report's operators with small log-uniform steps)
//! whose best individuals are polished by Levenberg-Marquardt on the leaf
//! residuals, with restarts when the population stagnates.
//!
//! It steps like the report's algorithm: generation 1 runs the construction
//! (and polishes what it finds); every later generation breeds, selects and
//! refines. docs/algorithm.md explains each part.

pub mod construct;
pub mod grid;
pub mod local;
pub mod refine;
pub mod relax;

use super::{Flow, Strategy};
use crate::error::{Error, Result};
use crate::evaluate::Evaluation;
use crate::evolve::breed::{draw_initial_sliced, Breeding};
use crate::evolve::config::Config;
use crate::evolve::individual::Individual;
use crate::evolve::mutation::uniform_draw;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::state::State;
use crate::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Individuals drawn before the construction (the rest of the population is
/// drawn only if the construction does not already give the pose).
pub const INITIAL: usize = 4;
/// Individuals polished per generation: the best distinct ones...
pub const REFINE_BEST: usize = 4;
/// ...plus this many drawn at random from the rest.
pub const REFINE_RANDOM: usize = 6;
/// Levenberg-Marquardt iterations for a constructed pose (it starts close).
pub const CONSTRUCT_ITERATIONS: usize = 25;
/// Levenberg-Marquardt iterations per polish.
pub const REFINE_ITERATIONS: usize = 25;
/// Leaf distance below which a pose counts as exact (no polishing needed).
pub const EXACT: f64 = 1e-9;
/// Generations without improvement before a restart.
pub const STAGNATION_LIMIT: u32 = 12;
/// Relative improvement of the best feasible score that counts as progress
/// (smaller gains, the polish creeping along one basin, do not put off a restart).
pub const PROGRESS: f64 = 1e-4;
/// Margins of the relaxed targets constructed when the real ones give no
/// complete pose (`relax.rs`), tightest first.
pub const RELAX_MARGINS: [f64; 4] = [1e-3, 1e-2, 0.1, 0.3];
/// Shares of the way from the best pose's leaf ends to the targets that a
/// restart constructs for, in turn.
pub const BLENDS: [f64; 4] = [0.5, 0.8, 0.95, 0.3];
/// Directions of a root edge tried when its subtree is split (`relax::Split`).
pub const SPLIT_DIRECTIONS: usize = 16;
/// Most edges for which restarts run the grid programme (`grid.rs`; its work
/// grows with the edges times the grid points times the directions).
pub const GRID_MAX_EDGES: usize = 512;
/// Most edges for which root subtrees are split (each direction costs a few
/// constructions of the subtree).
pub const SPLIT_MAX_EDGES: usize = 512;
/// Most edges for which the relaxed problems are built in every way a pair can
/// give (`relax::Give`) and their constructions' other matches polished; larger
/// trees get the symmetric way only (at depth 8 every way cost 3-4 s in
/// generation 1).
pub const GIVE_MAX_EDGES: usize = 256;

/// What the `fast` strategy remembers between steps (its part of a checkpoint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FastState {
    /// Whether the construction has run.
    pub constructed: bool,
    /// Root subtrees the construction solved (their paths).
    pub constructed_subtrees: Vec<String>,
    /// Candidates the construction generated (all levels).
    pub candidates: u64,
    /// Best score seen, for stagnation.
    pub best_score: f64,
    /// Generations since the best score last improved.
    pub stagnant: u32,
    /// Restarts so far.
    pub restarts: u32,
}

/// The fast memetic solver.
#[derive(Default)]
pub struct Fast {
    breeding: Option<Breeding>,
    seed: u64,
    state: Option<FastState>,
    /// Whether the restarts run the grid programme: the tree is small enough
    /// and a target breaks a necessary condition (`relax.rs`), so no exact
    /// pose exists (where one may, the grid's approximate poses do not help).
    /// Decided at the first restart (`None` until then): a run solved in its
    /// first generation never pays for the relaxed problem.
    grid: Option<bool>,
}

/// Polish `ind` with `iterations` Levenberg-Marquardt steps, asking `cancel`
/// before each (the best pose so far is kept); the solver's evaluations are
/// counted by the problem.
fn polish(
    problem: &Problem,
    ind: &Individual,
    iterations: usize,
    buf: &mut Evaluation,
    cancel: &Cancel,
) -> Individual {
    local::polish(
        problem,
        ind,
        local::Polish::iterations(iterations),
        buf,
        cancel,
    )
}

impl Fast {
    fn breeding(&self) -> &Breeding {
        self.breeding
            .as_ref()
            .expect("Strategy::start runs before the strategy steps")
    }

    /// Generation 1: the construction and the polish of what it built. Returns
    /// whether it gave a complete exact pose, and whether `cancel` cut it short.
    fn construct(
        &self,
        problem: &Problem,
        state: &mut State,
        fast: &mut FastState,
        cancel: &Cancel,
    ) -> (bool, Flow) {
        // The construction asks `cancel` every few thousand candidate pairs; cut
        // short, it leaves the state as it was, so the next generation constructs
        // again (the same pose: the construction is deterministic).
        let outcome = construct::construct(problem.evaluator(), &state.best().angles, &|| {
            cancel.is_cancelled()
        });
        if outcome.cancelled {
            return (false, Flow::Interrupted);
        }
        fast.constructed = true;
        fast.candidates = outcome.candidates;
        fast.constructed_subtrees = outcome.solved_roots.clone();
        if outcome.solved_roots.is_empty() && outcome.approximate_roots.is_empty() {
            let flow = relaxed_constructions(problem, state, &outcome.angles, cancel);
            return (false, flow);
        }
        let mut flow = Flow::Done;
        let mut buf = problem.buffer();
        let built = problem.individual(outcome.angles.clone(), &mut buf);
        let mut polished = polish(problem, &built, CONSTRUCT_ITERATIONS, &mut buf, cancel);
        // An approximate construction that the refinement did not close: polish the
        // other approximate matches too and keep them all (in order, deterministic).
        if polished.max_distance > EXACT && !outcome.alternatives.is_empty() {
            let (tried, f) = polish_all(problem, &outcome.alternatives, cancel);
            flow = f;
            for ind in tried {
                let better = (ind.violations, ind.score) < (polished.violations, polished.score);
                if better {
                    let old = std::mem::replace(&mut polished, ind);
                    insert(state, old);
                } else {
                    insert(state, ind);
                }
            }
        }
        let complete = polished.feasible()
            && polished.max_distance <= 1e-6
            && outcome.solved_roots.len() + outcome.approximate_roots.len()
                == problem.tree().roots().len();
        insert(state, polished);
        if !complete && flow == Flow::Done {
            flow = relaxed_constructions(problem, state, &outcome.angles, cancel);
        }
        (complete, flow)
    }
}

impl Strategy for Fast {
    fn name(&self) -> &'static str {
        "fast"
    }

    fn start(&mut self, problem: &Problem, config: &Config, seed: u64) -> Result<()> {
        self.breeding = Some(Breeding::new(problem, config)?);
        self.seed = seed;
        self.grid = None;
        Ok(())
    }

    fn init(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        // Only a few individuals before the construction (which needs none); the
        // rest are drawn if the construction falls short.
        let first = self.breeding().size().min(INITIAL);
        let flow = draw_initial_sliced(problem, self.seed, state, first, cancel);
        self.state = Some(FastState {
            constructed: false,
            constructed_subtrees: Vec::new(),
            candidates: 0,
            best_score: state.best().score,
            stagnant: 0,
            restarts: 0,
        });
        flow
    }

    fn next(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        let mut fast = self.state.take().expect("fast state present after init");
        let size = self.breeding().size();
        let (fully_constructed, mut flow) = if !fast.constructed {
            self.construct(problem, state, &mut fast, cancel)
        } else {
            let flow = self
                .breeding()
                .next_generation(problem, self.seed, state, cancel);
            (false, flow)
        };
        if !fast.constructed {
            // The construction was cut short: nothing changed, the next call builds again.
            self.state = Some(fast);
            return flow;
        }
        if !fully_constructed && state.population.len() < size && flow == Flow::Done {
            // The construction fell short: complete the initial population (in slices; cut
            // short, the next generation breeds from what is there, as after an exact construction).
            flow = draw_initial_sliced(problem, self.seed, state, size, cancel);
        }
        // A constructed (and polished) or exact pose needs no further polishing this generation.
        if !fully_constructed && !state.solved(EXACT) && flow == Flow::Done {
            flow = polish_population(problem, self.seed, state, cancel);
        }
        let best = state.best_feasible().map_or(f64::MAX, |i| i.score);
        if best < fast.best_score - PROGRESS * fast.best_score.abs().max(1e-300) {
            fast.best_score = best;
            fast.stagnant = 0;
        } else {
            fast.stagnant = fast.stagnant.saturating_add(1);
        }
        // A cancelled restart leaves the population as it is, and the next step restarts.
        if fast.stagnant >= STAGNATION_LIMIT
            && !state.solved(EXACT)
            && restart(problem, self.seed, state, fast.restarts, cancel)
        {
            if flow == Flow::Done {
                let grid = *self.grid.get_or_insert_with(|| {
                    problem.tree().len() <= GRID_MAX_EDGES
                        && relax::relaxed(problem.evaluator().scenario(), RELAX_MARGINS[0], false)
                            .is_some()
                });
                flow = if grid && grid_restart(fast.restarts) {
                    // Another grid and other directions each time.
                    let k = fast.restarts.count_ones() + fast.restarts.trailing_zeros();
                    grid_construction(problem, state, golden(k), cancel)
                } else if fast.restarts % 2 == 1 && problem.tree().len() <= SPLIT_MAX_EDGES {
                    // Other root directions each time.
                    let best = state.best().angles.clone();
                    match split_constructions(problem, &best, golden(fast.restarts / 2), cancel) {
                        Some(starts) => polish_starts(problem, state, starts, cancel),
                        None => Flow::Interrupted,
                    }
                } else {
                    blended_construction(problem, state, fast.restarts, cancel)
                };
            }
            fast.restarts = fast.restarts.wrapping_add(1);
            fast.stagnant = 0;
        }
        self.state = Some(fast);
        flow
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.state).expect("fast state serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> Result<()> {
        let st: FastState = serde_json::from_value(state).map_err(|e| Error::Document {
            source: "checkpoint".into(),
            message: format!("not a fast-strategy state: {e}"),
        })?;
        self.state = Some(st);
        Ok(())
    }

    fn accepts_population(&self, len: usize, size: usize) -> bool {
        // Until the construction ran, the population may hold only the first few.
        len == size || (len > 0 && len < size)
    }

    fn memory_bound(&self, tree: &crate::tree::Tree) -> u64 {
        construct::memory_bound(tree)
    }
}

/// Where some target cannot be touched: construct poses for relaxed targets
/// (`relax.rs`: each way a pair gives, each family (leaves out of reach
/// dropped or pulled in) and each margin of [`RELAX_MARGINS`], every distinct
/// problem once), with the dropped leaves aimed at their targets, the
/// constructions' other matches up to [`GIVE_MAX_EDGES`] edges and the split
/// constructions up to [`SPLIT_MAX_EDGES`]; polish each against the real
/// targets and insert it.
/// Builds nothing where every condition holds, and stops at a cancel request.
fn relaxed_constructions(
    problem: &Problem,
    state: &mut State,
    fallback: &[f64],
    cancel: &Cancel,
) -> Flow {
    let sc = problem.evaluator().scenario().clone();
    let mut starts: Vec<Vec<f64>> = Vec::new();
    // Leaves out of reach dropped (one problem), then pulled in with each margin.
    // On trees too large to split, one margin per family (a construction there
    // costs about as much as a generation).
    let margins: &[f64] = if problem.tree().len() <= SPLIT_MAX_EDGES {
        &RELAX_MARGINS
    } else {
        &RELAX_MARGINS[1..2]
    };
    let variants = pair_ways(problem).iter().flat_map(|&give| {
        [true, false]
            .into_iter()
            .flat_map(move |drop| margins.iter().map(move |&m| (m, drop, give)))
    });
    for relaxed in relax::distinct(&sc, variants) {
        if cancel.is_cancelled() {
            return Flow::Interrupted;
        }
        let ev = problem.evaluator().with_scenario(relaxed.scenario.clone());
        let out = construct::construct(&ev, &relaxed.relaxed_pose(fallback), &|| {
            cancel.is_cancelled()
        });
        if out.cancelled {
            return Flow::Interrupted;
        }
        if !out.solved_roots.is_empty() || !out.approximate_roots.is_empty() {
            let full = |a: &[f64]| {
                let mut pose = relaxed.full_pose(a, fallback);
                problem.record(relax::aim_dropped(
                    problem.evaluator(),
                    &relaxed.dropped,
                    &mut pose,
                ));
                pose
            };
            starts.push(full(&out.angles));
            // The other approximate matches too, where the tree is small enough:
            // another way round lands in another basin.
            if problem.tree().len() <= GIVE_MAX_EDGES {
                starts.extend(out.alternatives.iter().map(|a| full(a)));
            }
        }
    }
    if problem.tree().len() <= SPLIT_MAX_EDGES {
        match split_constructions(problem, fallback, 0.0, cancel) {
            Some(more) => starts.extend(more),
            None => return Flow::Interrupted,
        }
    }
    polish_starts(problem, state, starts, cancel)
}

/// The ways a pair of targets may give in the relaxed problems (`relax::Give`),
/// the symmetric one first: all of them up to [`GIVE_MAX_EDGES`] edges, else
/// that one only.
fn pair_ways(problem: &Problem) -> &'static [relax::Give] {
    if problem.tree().len() <= GIVE_MAX_EDGES {
        &relax::Give::ALL
    } else {
        &relax::Give::ALL[..1]
    }
}

/// At a restart: construct a pose for targets a share ([`BLENDS`], in turn) of
/// the way from the best feasible pose's leaf ends to the real ones (relaxed
/// as in [`relaxed_constructions`] where they still break a condition), with
/// the best feasible pose for the subtrees it does not build; polish it and
/// insert it. The construction searches the whole plane, so it can leave the
/// best pose's basin where the evolution's small steps cannot.
fn blended_construction(
    problem: &Problem,
    state: &mut State,
    restarts: u32,
    cancel: &Cancel,
) -> Flow {
    let Some(best) = state.best_feasible().cloned() else {
        return Flow::Done;
    };
    let ev = problem.evaluator();
    let sc = ev.scenario();
    let mut buf = problem.buffer();
    ev.evaluate(&best.angles, &mut buf);
    problem.record(1);
    let ends: Vec<crate::geometry::Point> = problem
        .tree()
        .leaves()
        .iter()
        .map(|&l| buf.ends[l as usize])
        .collect();
    let alpha = BLENDS[restarts as usize % BLENDS.len()];
    let mut blended = (**sc).clone();
    blended.targets = sc
        .targets
        .iter()
        .zip(&ends)
        .map(|(t, q)| {
            crate::geometry::Point::new(q.x + alpha * (t.x - q.x), q.y + alpha * (t.y - q.y))
        })
        .collect();
    let start = match relax::relaxed(&blended, RELAX_MARGINS[0], false) {
        Some(relaxed) => {
            let ev2 = ev.with_scenario(relaxed.scenario.clone());
            let out = construct::construct(&ev2, &relaxed.relaxed_pose(&best.angles), &|| {
                cancel.is_cancelled()
            });
            if out.cancelled {
                return Flow::Interrupted;
            }
            relaxed.full_pose(&out.angles, &best.angles)
        }
        None => {
            let ev2 = ev.with_scenario(blended);
            let out = construct::construct(&ev2, &best.angles, &|| cancel.is_cancelled());
            if out.cancelled {
                return Flow::Interrupted;
            }
            out.angles
        }
    };
    if start == best.angles {
        return Flow::Done;
    }
    polish_starts(problem, state, vec![start, best.angles.clone()], cancel)
}

/// The `k`-th golden-ratio offset in [0, 1): successive ones spread evenly,
/// so each restart's grid or split directions fall between the earlier ones.
fn golden(k: u32) -> f64 {
    (f64::from(k) * 0.618_033_988_749_895).fract()
}

/// Whether restart number `restarts` runs the grid programme: the first, then
/// the 8th, 16th, 32nd... (each costs about as much as many generations).
fn grid_restart(restarts: u32) -> bool {
    restarts == 0 || (restarts >= 8 && restarts.is_power_of_two())
}

/// At a restart: the best pose over a grid of joint positions (`grid.rs`,
/// shifted by `phase`), with the best feasible pose where no direction is
/// clear; polish it and the best pose (and their best root subtrees put
/// together), and insert them. The grid ranks every way round the obstacles at
/// once, so it can leave the best pose's basin for a far better one.
fn grid_construction(problem: &Problem, state: &mut State, phase: f64, cancel: &Cancel) -> Flow {
    let best = state
        .best_feasible()
        .unwrap_or_else(|| state.best())
        .angles
        .clone();
    let spec = grid::Grid {
        directions: grid::GRID_DIRECTIONS,
        phase,
    };
    let stop = || cancel.is_cancelled();
    match problem.install(|| grid::grid_pose(problem.evaluator(), &best, spec, &stop)) {
        Some(pose) if pose != best => polish_starts(problem, state, vec![pose, best], cancel),
        Some(_) => Flow::Done,
        None => Flow::Interrupted,
    }
}

/// Construct every root subtree in pieces: for each of [`SPLIT_DIRECTIONS`]
/// directions of the root edge, the subtrees below its end are constructed on
/// their own (`relax::Split`; exact, then relaxed where that fails); the best
/// direction of each root is kept. Returns full poses (the best and the second
/// best per root, with `fallback` elsewhere), or `None` when cancelled.
fn split_constructions(
    problem: &Problem,
    fallback: &[f64],
    phase: f64,
    cancel: &Cancel,
) -> Option<Vec<Vec<f64>>> {
    let ev = problem.evaluator();
    let sc = ev.scenario().clone();
    let tree = problem.tree();
    let edges = tree.edges();
    let mut buf = problem.buffer();
    let mut firsts = fallback.to_vec();
    let mut seconds = fallback.to_vec();
    let mut any = false;
    for &r in tree.roots() {
        let r = r as usize;
        let e = &edges[r];
        let mut ranked: Vec<((u32, f64), Vec<f64>)> = Vec::new();
        for k in 0..SPLIT_DIRECTIONS {
            let span = if e.is_free() { 360.0 } else { e.max - e.min };
            let step = if e.is_free() {
                span / SPLIT_DIRECTIONS as f64
            } else {
                span / (SPLIT_DIRECTIONS - 1) as f64
            };
            let dir = e.clamp_angle(e.min + step * (k as f64 + phase));
            let Some(split) = relax::Split::new(&sc, r, dir) else {
                break;
            };
            let sub_ev = ev.with_scenario(split.scenario.clone());
            let sub_fallback = split.sub_pose(fallback);
            // Sub-poses, and the leaves dropped to build them (sub-scenario edges).
            let mut subs: Vec<(Vec<f64>, Vec<usize>)> = Vec::new();
            let out = construct::construct(&sub_ev, &sub_fallback, &|| cancel.is_cancelled());
            if out.cancelled {
                return None;
            }
            let exact = out.solved_roots.len() == split.scenario.tree.roots().len();
            subs.push((out.angles, Vec::new()));
            if !exact {
                let variants = pair_ways(problem)
                    .iter()
                    .flat_map(|&give| [true, false].map(|drop| (1e-2, drop, give)));
                for relaxed in relax::distinct(&split.scenario, variants) {
                    let rev = ev.with_scenario(relaxed.scenario.clone());
                    let out =
                        construct::construct(&rev, &relaxed.relaxed_pose(&sub_fallback), &|| {
                            cancel.is_cancelled()
                        });
                    if out.cancelled {
                        return None;
                    }
                    subs.push((
                        relaxed.full_pose(&out.angles, &sub_fallback),
                        relaxed.dropped,
                    ));
                }
            }
            for (sub, dropped) in subs {
                let mut full = split.full_pose(&sub, fallback);
                for (a, e) in full.iter_mut().zip(edges) {
                    *a = e.clamp_angle(*a);
                }
                let dropped: Vec<usize> = dropped.iter().map(|&d| split.kept[d]).collect();
                problem.record(relax::aim_dropped(ev, &dropped, &mut full));
                ev.evaluate(&full, &mut buf);
                problem.record(1);
                ranked.push(((buf.subtree_violations[r], buf.subtree_score[r]), full));
            }
        }
        if ranked.is_empty() {
            continue;
        }
        ranked.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
        let range = tree.subtree(r);
        firsts[range.clone()].copy_from_slice(&ranked[0].1[range.clone()]);
        let second = ranked.get(1).unwrap_or(&ranked[0]);
        seconds[range.clone()].copy_from_slice(&second.1[range]);
        any = true;
    }
    Some(if any {
        vec![firsts, seconds]
    } else {
        Vec::new()
    })
}

/// Evaluate and polish each of `starts` for `CONSTRUCT_ITERATIONS`, as many at
/// once as there are threads, in order, with a look at `cancel` in between.
fn polish_all(problem: &Problem, starts: &[Vec<f64>], cancel: &Cancel) -> (Vec<Individual>, Flow) {
    let mut done: Vec<Individual> = Vec::with_capacity(starts.len());
    for part in starts.chunks(problem.threads().max(1)) {
        if cancel.is_cancelled() {
            return (done, Flow::Interrupted);
        }
        done.extend(problem.install(|| {
            part.par_iter()
                .map_init(
                    || problem.buffer(),
                    |buf, a| {
                        let start = problem.individual(a.clone(), buf);
                        polish(problem, &start, CONSTRUCT_ITERATIONS, buf, cancel)
                    },
                )
                .collect::<Vec<_>>()
        }));
    }
    (done, Flow::Done)
}

/// Evaluate and polish each of `starts` (as many at once as there are threads),
/// and insert the results in order.
fn polish_starts(
    problem: &Problem,
    state: &mut State,
    starts: Vec<Vec<f64>>,
    cancel: &Cancel,
) -> Flow {
    let (mut done, flow) = polish_all(problem, &starts, cancel);
    if flow == Flow::Done && done.len() > 1 {
        // The root subtrees do not interact: the best of each, put together.
        if let Some(angles) = best_roots(problem.tree(), &done) {
            let mut buf = problem.buffer();
            let start = problem.individual(angles, &mut buf);
            done.push(polish(
                problem,
                &start,
                CONSTRUCT_ITERATIONS,
                &mut buf,
                cancel,
            ));
        }
    }
    for ind in done {
        insert(state, ind);
    }
    flow
}

/// The pose made of each root subtree's best version among `poses` (fewest
/// violations, then lowest score; the first on ties), or `None` if one pose
/// already holds every best.
fn best_roots(tree: &crate::tree::Tree, poses: &[Individual]) -> Option<Vec<f64>> {
    let mut angles = poses[0].angles.clone();
    let mut mixed = false;
    for &r in tree.roots() {
        let r = r as usize;
        let key = |p: &Individual| (p.subtree_violations[r], p.subtree_score[r]);
        let best = (1..poses.len()).fold(0, |b, i| {
            if key(&poses[i]) < key(&poses[b]) {
                i
            } else {
                b
            }
        });
        if best != 0 {
            let range = tree.subtree(r);
            angles[range.clone()].copy_from_slice(&poses[best].angles[range]);
            mixed = true;
        }
    }
    mixed.then_some(angles)
}

/// Replace the worst individual with `ind`, keeping the population sorted.
fn insert(state: &mut State, ind: Individual) {
    let pop = &mut state.population;
    pop.pop();
    let at = pop.partition_point(|p| p.cmp_score(&ind) != std::cmp::Ordering::Greater);
    pop.insert(at, ind);
}

/// Polish the best distinct individuals and a few random ones, a few at a time
/// (as many as there are threads) with a look at `cancel` in between.
fn polish_population(problem: &Problem, seed: u64, state: &mut State, cancel: &Cancel) -> Flow {
    let n = state.population.len();
    let mut chosen: Vec<usize> = Vec::new();
    for i in 0..n {
        if chosen.len() >= REFINE_BEST {
            break;
        }
        if chosen
            .iter()
            .all(|&c| state.population[c].angles != state.population[i].angles)
        {
            chosen.push(i);
        }
    }
    let mut rng = Rng::derive(seed, state.generation + 1, u64::MAX);
    for _ in 0..REFINE_RANDOM {
        let i = rng.below(n);
        if !chosen.contains(&i) {
            chosen.push(i);
        }
    }
    let chunk = problem.threads().max(1);
    let mut flow = Flow::Done;
    let mut refined: Vec<(usize, Individual)> = Vec::with_capacity(chosen.len());
    for (k, part) in chosen.chunks(chunk).enumerate() {
        if k > 0 && cancel.is_cancelled() {
            flow = Flow::Interrupted;
            break;
        }
        let pop = &state.population;
        refined.extend(problem.install(|| {
            part.par_iter()
                .map_init(
                    || problem.buffer(),
                    |buf, &i| (i, polish(problem, &pop[i], REFINE_ITERATIONS, buf, cancel)),
                )
                .collect::<Vec<_>>()
        }));
    }
    for (i, r) in refined {
        state.population[i] = r;
    }
    state.sort();
    flow
}

/// Keep the best individual and the best feasible one; redraw everyone else
/// (in slices; false, with the population unchanged, if `cancel` fired).
fn restart(
    problem: &Problem,
    seed: u64,
    state: &mut State,
    restarts: u32,
    cancel: &Cancel,
) -> bool {
    let tag = state.generation;
    let edges = problem.tree().edges();
    let n = state.population.len();
    let mut fresh: Vec<Individual> = Vec::with_capacity(n);
    for part in (1..n).collect::<Vec<_>>().chunks(problem.slice()) {
        if cancel.is_cancelled() {
            return false;
        }
        fresh.extend(problem.install(|| {
            part.par_iter()
                .map_init(
                    || problem.buffer(),
                    |buf, &i| {
                        let mut rng =
                            Rng::derive(seed ^ 0x5EED_0000_0000 ^ restarts as u64, tag, i as u64);
                        let angles = edges.iter().map(|e| uniform_draw(e, &mut rng)).collect();
                        problem.individual(angles, buf)
                    },
                )
                .collect::<Vec<_>>()
        }));
    }
    let best_feasible = state.best_feasible().cloned();
    state.population.truncate(1);
    if let Some(bf) = best_feasible {
        if !state.population[0].feasible() {
            // The lowest score may be infeasible: the best feasible must survive too.
            fresh.pop();
            state.population.push(bf);
        }
    }
    state.population.extend(fresh);
    state.sort();
    true
}
