//! The problem a strategy works on: the evaluator and the thread pool, with an
//! evaluation counter that every evaluation goes through, the cancel token long
//! work checks between slices, and how a step ended ([`Flow`]).
//!
//! `Problem` is the only way to evaluate a pose during a run: it gives no
//! evaluator out. A strategy or a tracker evaluates through its methods
//! ([`Problem::evaluate`], [`Problem::individual`], ...), or, for a solver that
//! makes many evaluations in a row (the polish), through the [`Counted`]
//! handle that [`Problem::counting`] lends it; code that only tests segments
//! against the obstacles reads the [`Scene`]. Nothing else counts evaluations.

use super::config::config_error;
use super::individual::Individual;
use crate::error::Result;
use crate::evaluate::{Evaluation, Evaluator, Objective, Scene};
use crate::scenario::Scenario;
use crate::tree::Tree;
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

/// Children (or other units of work) made between two looks at the cancel token.
/// Results do not depend on it: every child has its own random stream.
pub const DEFAULT_SLICE: usize = 256;

/// Edges per slice at most (a child costs one or two evaluations: about 20 ms of one core's
/// work per slice): a tree with more than `SLICE_EDGES / DEFAULT_SLICE` edges (512) gets a
/// smaller default slice (32 children at 4,094 edges, 2 on the full 65,534-edge tree), so that
/// a cancel takes effect as fast on huge trees.
pub const SLICE_EDGES: usize = 1 << 17;

/// The default slice for a tree of `edges` edges.
pub fn default_slice(edges: usize) -> usize {
    (SLICE_EDGES / edges.max(1)).clamp(1, DEFAULT_SLICE)
}

/// A request to stop, shared between threads: `cancel()` from anywhere, and the
/// running step returns at its next slice boundary, keeping what it has made.
#[derive(Debug, Clone, Default)]
pub struct Cancel {
    fired: Arc<AtomicBool>,
    /// Looks left before the token fires by itself ([`Cancel::after_looks`]).
    looks: Option<Arc<AtomicU64>>,
}

impl Cancel {
    /// A token that has not fired.
    pub fn new() -> Cancel {
        Cancel::default()
    }

    /// A token that fires by itself once it has been looked at `looks` times (the
    /// next look sees it fired): stops work at a chosen slice boundary without a
    /// clock, so a test can count the slices made before a cancel.
    pub fn after_looks(looks: u64) -> Cancel {
        Cancel {
            fired: Arc::default(),
            looks: Some(Arc::new(AtomicU64::new(looks))),
        }
    }

    /// Ask the running step (and every later one, until [`Cancel::reset`]) to stop.
    pub fn cancel(&self) {
        self.fired.store(true, Ordering::SeqCst);
    }

    /// Whether the token has fired.
    pub fn is_cancelled(&self) -> bool {
        if let Some(left) = &self.looks {
            if left
                .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| n.checked_sub(1))
                .is_err()
            {
                self.cancel();
            }
        }
        self.fired.load(Ordering::SeqCst)
    }

    /// Clear the token so the run can continue (a token of [`Cancel::after_looks`]
    /// then no longer fires by itself).
    pub fn reset(&self) {
        if let Some(left) = &self.looks {
            left.store(u64::MAX, Ordering::SeqCst);
        }
        self.fired.store(false, Ordering::SeqCst);
    }
}

/// How loading a run from a checkpoint ended: the result, or nothing because the
/// cancel token fired first. A load computes nothing the checkpoint does not
/// already hold, so an interrupted one keeps nothing: the checkpoint resumes as before.
#[derive(Debug)]
pub enum Loaded<T> {
    /// Loaded in full.
    Ready(T),
    /// The cancel token fired while the checkpoint was loaded.
    Interrupted {
        /// What the load was doing.
        phase: LoadPhase,
        /// Individuals of the population read (or re-evaluated) by then.
        individuals: usize,
    },
}

/// The long parts of loading a checkpoint, which look at the cancel token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoadPhase {
    /// Reading the population's angles from the checkpoint's JSON text.
    Reading,
    /// Re-evaluating the population's poses (scores, violations) on the scenario.
    Evaluating,
}

impl std::fmt::Display for LoadPhase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LoadPhase::Reading => "reading the population",
            LoadPhase::Evaluating => "re-evaluating the population",
        })
    }
}

/// How a step (or a piece of one) ended: in full, or cut short by the cancel token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// The generation was made in full.
    Done,
    /// The cancel token fired; the generation holds what was made until then.
    Interrupted,
}

/// The evaluator, the worker threads and the evaluation count of one run.
///
/// It gives no evaluator out: every pose evaluated during a run goes through
/// one of its counting methods. This compiles:
///
/// ```
/// fn walls(problem: &treeik_core::evolve::Problem) -> bool {
///     problem.scene().walls()
/// }
/// ```
///
/// and this does not:
///
/// ```compile_fail
/// fn walls(problem: &treeik_core::evolve::Problem) -> bool {
///     problem.evaluator().walls()
/// }
/// ```
pub struct Problem {
    evaluator: Arc<Evaluator>,
    /// The worker threads asked for (None: rayon's global pool).
    threads: Option<usize>,
    /// The pool of `threads` workers; for one thread built only when some work
    /// needs it ([`Problem::install`]), as the work [`Problem::map`] shares out
    /// then runs on the caller's thread.
    pool: OnceLock<Option<rayon::ThreadPool>>,
    evaluations: AtomicU64,
    slice: usize,
}

impl std::fmt::Debug for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Problem")
            .field("scenario", &self.evaluator.scenario().name)
            .field("evaluations", &self.evaluations())
            .finish()
    }
}

/// A pool of `threads` worker threads, or `None` for rayon's global pool (all
/// cores); a pool that cannot start is a configuration error naming `threads`.
pub(crate) fn thread_pool(threads: Option<usize>) -> Result<Option<rayon::ThreadPool>> {
    threads
        .map(|t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| config_error("threads", format!("cannot start {t} threads: {e}")))
        })
        .transpose()
}

impl Problem {
    /// A problem on `evaluator` run on `threads` worker threads (None: rayon's
    /// global pool, all cores). The caller may keep a share of the evaluator
    /// for work outside the run (drawing, loading a checkpoint), not counted.
    pub fn new(evaluator: impl Into<Arc<Evaluator>>, threads: Option<usize>) -> Result<Problem> {
        let evaluator = evaluator.into();
        let pool = OnceLock::new();
        if threads != Some(1) {
            // Several threads: started now (a pool that cannot start is refused here).
            let _ = pool.set(thread_pool(threads)?);
        }
        let slice = default_slice(evaluator.scenario().tree.len());
        Ok(Problem {
            evaluator,
            threads,
            pool,
            evaluations: AtomicU64::new(0),
            slice,
        })
    }

    /// The scenario, objective, walls and obstacle index, for testing single
    /// segments (no pose is evaluated through it).
    pub fn scene(&self) -> Scene<'_> {
        self.evaluator.scene()
    }

    /// The objective.
    pub fn objective(&self) -> Objective {
        self.evaluator.objective()
    }

    /// Whether the walls count as obstacles.
    pub fn walls(&self) -> bool {
        self.evaluator.walls()
    }

    /// The scenario.
    pub fn scenario(&self) -> &Arc<Scenario> {
        self.evaluator.scenario()
    }

    /// The limb's topology.
    pub fn tree(&self) -> &Tree {
        &self.evaluator.scenario().tree
    }

    /// A scratch buffer for evaluations.
    pub fn buffer(&self) -> Evaluation {
        self.evaluator.buffer()
    }

    /// Evaluate `angles` into `buf` (counted).
    #[inline]
    pub fn evaluate(&self, angles: &[f64], buf: &mut Evaluation) {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        self.evaluator.evaluate(angles, buf);
    }

    /// Evaluate `angles` into `buf` in `scenario` (counted): the same limb
    /// with other obstacles or another start point, as a tracker's swept test
    /// sees them between two frames. The scenario's tree must be this
    /// problem's.
    pub fn evaluate_in(&self, scenario: Arc<Scenario>, angles: &[f64], buf: &mut Evaluation) {
        debug_assert_eq!(scenario.tree.len(), self.tree().len());
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let ev = Evaluator::new(scenario, self.evaluator.objective(), self.evaluator.walls());
        ev.evaluate(angles, buf);
    }

    /// A new evaluated individual (counted).
    pub fn individual(&self, angles: Vec<f64>, buf: &mut Evaluation) -> Individual {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        Individual::evaluated(angles, &self.evaluator, buf)
    }

    /// Re-evaluate `ind` after its angles changed (counted).
    pub fn reevaluate(&self, ind: &mut Individual, buf: &mut Evaluation) {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        ind.reevaluate(&self.evaluator, buf);
    }

    /// Run `work` with a handle that evaluates poses of this problem and
    /// counts each one; the count is added to the problem's when `work` ends.
    /// For a solver that evaluates many poses in a row on one thread (the
    /// polish): one addition to the shared counter instead of one per pose.
    pub fn counting<R>(&self, work: impl FnOnce(&Counted<'_>) -> R) -> R {
        let handle = Counted {
            evaluator: &self.evaluator,
            made: Cell::new(0),
        };
        let out = work(&handle);
        self.evaluations
            .fetch_add(handle.made.get(), Ordering::Relaxed);
        out
    }

    /// Evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// Continue counting from `n` (a resumed run).
    pub(crate) fn set_evaluations(&self, n: u64) {
        self.evaluations.store(n, Ordering::Relaxed);
    }

    /// Units of work between two looks at the cancel token.
    pub fn slice(&self) -> usize {
        self.slice
    }

    /// Set the slice size (at least 1); results do not depend on it.
    pub fn set_slice(&mut self, slice: usize) {
        self.slice = slice.max(1);
    }

    /// Worker threads in use.
    pub fn threads(&self) -> usize {
        match self.threads {
            Some(t) => t,
            None => rayon::current_num_threads(),
        }
    }

    /// Whether the work is shared out among several threads (false for one
    /// thread: [`Problem::map`] then runs on the caller's thread).
    pub fn parallel(&self) -> bool {
        self.threads != Some(1)
    }

    /// Run `f` on the problem's thread pool (or rayon's global one), so that
    /// its parallel iterators use the problem's threads. A one-thread pool is
    /// started at the first call; should it fail to start, `f` runs on the
    /// caller's thread with rayon's global pool (results never depend on the
    /// threads).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        let pool = self
            .pool
            .get_or_init(|| thread_pool(self.threads).ok().flatten());
        match pool {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// `f` applied to each of `items`, in order, with a scratch value from
    /// `init` (one per thread, or one in all): on the problem's threads, or on
    /// the caller's thread when the problem has one (no hand-off to a worker,
    /// which costs more than a small step). `f` must not depend on which
    /// scratch value it gets, so the results never depend on the threads.
    pub fn map<T: Sync, S, R: Send>(
        &self,
        items: &[T],
        init: impl Fn() -> S + Sync + Send,
        f: impl Fn(&mut S, &T) -> R + Sync + Send,
    ) -> Vec<R> {
        if self.parallel() {
            use rayon::prelude::*;
            self.install(|| items.par_iter().map_init(init, f).collect())
        } else {
            let mut scratch = init();
            items.iter().map(|x| f(&mut scratch, x)).collect()
        }
    }

    /// As [`Problem::map`], over the indices `range`.
    pub fn map_range<S, R: Send>(
        &self,
        range: std::ops::Range<usize>,
        init: impl Fn() -> S + Sync + Send,
        f: impl Fn(&mut S, usize) -> R + Sync + Send,
    ) -> Vec<R> {
        if self.parallel() {
            use rayon::prelude::*;
            self.install(|| range.into_par_iter().map_init(init, f).collect())
        } else {
            let mut scratch = init();
            range.map(|i| f(&mut scratch, i)).collect()
        }
    }
}

/// A counting evaluation handle lent by [`Problem::counting`]: every pose it
/// evaluates is counted in the problem. It lives on one thread (each parallel
/// polish has its own).
pub struct Counted<'a> {
    evaluator: &'a Evaluator,
    made: Cell<u64>,
}

impl Counted<'_> {
    /// Evaluate `angles` into `buf` (counted).
    #[inline]
    pub fn evaluate(&self, angles: &[f64], buf: &mut Evaluation) {
        self.made.set(self.made.get() + 1);
        self.evaluator.evaluate(angles, buf);
    }

    /// Evaluations made through this handle so far.
    pub fn made(&self) -> u64 {
        self.made.get()
    }

    /// The scenario, objective, walls and obstacle index.
    pub fn scene(&self) -> Scene<'_> {
        self.evaluator.scene()
    }

    /// A scratch buffer for evaluations.
    pub fn buffer(&self) -> Evaluation {
        self.evaluator.buffer()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolve::config::Config;
    use crate::evolve::engine::Engine;

    /// A chain of three unit edges from (1, 1) to a target 2 away.
    fn chain() -> Arc<Scenario> {
        let text = "10\n10\n1 1\n3 1\nL 1 0 360\nLL 1 0 360\nLLL 1 0 360\n";
        Arc::new(Scenario::parse(text, "chain").unwrap())
    }

    /// With one thread, `map` runs on the caller's thread and starts no
    /// worker; two threads give the same results, in the same order.
    #[test]
    fn one_thread_maps_on_the_callers_thread() {
        let ev = Evaluator::new(chain(), Objective::Linear, false);
        let caller = std::thread::current().id();
        let one = Problem::new(ev.clone(), Some(1)).unwrap();
        let two = Problem::new(ev, Some(2)).unwrap();
        let items: Vec<u64> = (0..64).collect();
        let square = |_: &mut (), &x: &u64| (x * x, std::thread::current().id());
        let on_one = one.map(&items, || (), square);
        assert!(on_one.iter().all(|r| r.1 == caller));
        assert!(one.pool.get().is_none(), "no worker started for one thread");
        let on_two: Vec<u64> = two.map(&items, || (), square).iter().map(|r| r.0).collect();
        assert_eq!(on_one.iter().map(|r| r.0).collect::<Vec<_>>(), on_two);
        let ranged = one.map_range(3..9, || 10, |s, i| *s + i);
        assert_eq!(ranged, (13..19).collect::<Vec<_>>());
        assert_eq!((one.threads(), two.threads()), (1, 2));
    }

    /// A fast run on one thread that the construction solves starts no worker
    /// thread at all (engine construction, its steps and their statistics).
    #[test]
    fn a_one_thread_fast_run_starts_no_worker() {
        let config = Config {
            threads: Some(1),
            ..Config::of_preset("fast").unwrap()
        };
        let mut engine = Engine::new(chain(), config, 1).unwrap();
        engine.run(3);
        assert!(engine.state().solved(1e-9));
        assert!(engine.problem().pool.get().is_none());
    }
}
