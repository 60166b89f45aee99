//! Every frame after the first: follow the previous answer under the
//! continuity contract (docs/algorithm.md, "The continuity contract"). A
//! frame's answer is, in this order of priority,
//!
//! 1. feasible;
//! 2. reachable from the previous answer by a straight joint-space move that
//!    passes the swept test ([`Sweep`]);
//! 3. within the speed limit: no joint turns by more than the frame's step
//!    limit (every candidate is made inside that box);
//! 4. among those, the closest to the targets (every exact pose counts as
//!    equally close), and then the nearest to the previous answer by its
//!    largest joint step: the minimal-displacement rule.
//!
//! While a planned transition runs, its next move is the answer unless some
//! candidate is exact (the targets came back within reach: the transition
//! ends).

use super::continuity::{self, bounds, into_bounds, step, within, Sweep};
use super::planner::{Memory, Plan};
use super::search::{exact, Search};
use super::transition::{Planning, Transition, RETRY_FRAMES};
use crate::evolve::breed::draw_initial;
use crate::evolve::individual::Individual;
use crate::evolve::state::State;
use crate::evolve::strategy::Flow;
use crate::rng::Rng;
use crate::scenario::Scenario;
use crate::tree::Edge;
use std::sync::Arc;

/// What a frame did, for its row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// Largest joint change from the previous frame's answer, degrees.
    pub step: f64,
    /// Whether the move from the previous answer passed the swept test.
    pub swept: bool,
    /// Whether the frame moved along a planned transition.
    pub transition: bool,
}

impl Default for Report {
    fn default() -> Self {
        Report {
            step: 0.0,
            swept: true,
            transition: false,
        }
    }
}

/// Closeness to the targets for rule 4: every exact pose counts as 0.
fn closeness(ind: &Individual) -> f64 {
    if exact(ind) {
        0.0
    } else {
        ind.score
    }
}

/// `ind`'s angles brought into the joints' own ranges (a bounded polish works
/// in the box's coordinates, where a free joint may run past 360).
fn wrapped(edges: &[Edge], mut ind: Individual) -> Individual {
    for (a, e) in ind.angles.iter_mut().zip(edges) {
        *a = e.clamp_angle(*a);
    }
    ind
}

/// Degrees beyond twice the last frame's step that an exact pose from a seed
/// may move before the previous pose is polished as well.
const PACE_SLACK: f64 = 0.5;

/// Poses drawn at most, in a frame whose limb is stuck, as fallbacks for the
/// construction (after the limb's own pose).
const FALLBACK_DRAWS: usize = 4;

/// A candidate answer and where it came from.
struct Candidate {
    ind: Individual,
    transition: bool,
}

/// One frame after the first; the state ends holding the answer.
#[allow(clippy::too_many_arguments)]
pub(crate) fn follow(
    search: &Search<'_>,
    memory: &mut Memory,
    planning: &mut Option<Planning>,
    state: &mut State,
    plan: Plan,
    prev: &[f64],
    before: Option<Arc<Scenario>>,
    max_step: f64,
    seed: u64,
) -> (Flow, Report) {
    let problem = search.problem;
    let edges = problem.tree().edges();
    let sweep = Sweep::new(problem, before, search.evaluations).with_cancel(search.cancel);
    let boxed = bounds(edges, prev, max_step);
    let mut buf = problem.buffer();
    // Holding still is always a candidate (evaluated whatever the budget says).
    let hold = problem.individual(prev.to_vec(), &mut buf);
    let mut cands = vec![Candidate {
        ind: hold.clone(),
        transition: false,
    }];

    // A transition under way: its next move.
    if let Some(tr) = &memory.transition {
        let next = within(edges, prev, &tr.waypoints[0], max_step);
        if let Some(ind) = search.evaluate(vec![next]).pop() {
            cands.push(Candidate {
                ind,
                transition: true,
            });
        }
    }

    // The planner's seeds, inside the box, the best polished there.
    if plan.construct_first {
        for ind in search.construct(prev) {
            if step(edges, prev, &ind.angles) <= max_step + 1e-9 {
                cands.push(Candidate {
                    ind,
                    transition: false,
                });
            }
        }
    }
    let in_box = |p: &[f64]| -> Vec<f64> {
        into_bounds(edges, p, &boxed)
            .iter()
            .zip(edges)
            .map(|(&a, e)| e.clamp_angle(a))
            .collect()
    };
    // Budget kept back for the swept test: twice what the last move needed.
    let reserve = match memory.answers.as_slice() {
        [.., a, b] => 2 * sweep.substeps(a, b) as u64,
        _ => 2 * continuity::MIN_SUBSTEPS as u64,
    }
    .min(search.left() / 2);
    let mut seeds = search.evaluate(
        plan.seeds
            .iter()
            .map(|p| in_box(p))
            .filter(|p| p.as_slice() != prev)
            .collect(),
    );
    seeds.sort_by(|a, b| a.cmp_score(b));
    let mut starts: Vec<Individual> = seeds.into_iter().take(1).collect();
    if !starts.iter().any(|s| s.angles == prev) {
        starts.push(hold.clone());
    }
    // The limb's recent pace: the last frame's step (rule 4's yardstick).
    let pace = match memory.answers.as_slice() {
        [.., a, b] => step(edges, a, b),
        _ => max_step,
    };
    for start in starts {
        // An exact pose found already ends the polishing, unless it moved much
        // further than the limb's pace (a redundant limb sliding along its
        // null space from a predicted seed): then the previous pose is polished
        // too, and rule 4 takes the nearer of the two.
        let far = |c: &Candidate| step(edges, prev, &c.ind.angles) > 2.0 * pace + PACE_SLACK;
        if cands.iter().any(|c| exact(&c.ind) && !far(c))
            || (cands.iter().any(|c| exact(&c.ind)) && start.angles != prev)
        {
            break;
        }
        let boxed_start = Individual {
            angles: into_bounds(edges, &start.angles, &boxed),
            ..start.clone()
        };
        let most = search.left().saturating_sub(reserve);
        let ind = match search.polish_bounded(&boxed_start, most, Some(&boxed)) {
            Some(p) => wrapped(edges, p),
            None => start,
        };
        cands.push(Candidate {
            ind,
            transition: false,
        });
    }

    // The global fallback: the construction, when the limb's configuration is
    // stuck short of the targets (not merely catching up at the speed limit).
    let frame = memory.frames;
    let mut goal: Option<Vec<f64>> = None;
    let local = cands
        .iter()
        .filter(|c| !c.transition)
        .min_by(|a, b| a.ind.cmp_score(&b.ind))
        .map(|c| c.ind.clone())
        .unwrap_or_else(|| hold.clone());
    let stuck = !exact(&local) && step(edges, prev, &local.angles) < 0.999 * max_step;
    if stuck && memory.transition.is_none() && planning.is_none() && frame >= memory.retry_after {
        // The construction builds what it can and takes the rest from its
        // fallback: the limb's own pose first, then (if that gives no exact
        // pose) a pose drawn from the frame's stream, for another way round.
        let mut found = search.construct(&local.angles).into_iter().find(exact);
        let mut tries = 0;
        while found.is_none() && tries < FALLBACK_DRAWS && search.allows(1) {
            let drawn = draw_initial(
                problem,
                Rng::derive(seed, 3, frame).next_u64(),
                tries..tries + 1,
            );
            tries += 1;
            if let Some(d) = drawn.first() {
                found = search.construct(&d.angles).into_iter().find(exact);
                if found.is_none() {
                    // A random restart of the local solve (TRAC-IK's fallback).
                    found = search.polish(d).filter(exact);
                }
            }
        }
        match found {
            Some(g) if step(edges, prev, &g.angles) <= max_step + 1e-9 => cands.push(Candidate {
                ind: g,
                transition: false,
            }),
            Some(g) => goal = Some(g.angles),
            None => memory.retry_after = frame + RETRY_FRAMES,
        }
    }

    // Rule 1-4: feasible, then (during a transition) its move unless a pose is
    // exact, then closeness, then the smallest step; the first that passes the
    // swept test wins.
    let any_exact = cands.iter().any(|c| exact(&c.ind) && !c.transition);
    cands.sort_by(|a, b| {
        let key = |c: &Candidate| (c.ind.violations > 0, !c.transition || any_exact);
        key(a)
            .cmp(&key(b))
            .then(closeness(&a.ind).total_cmp(&closeness(&b.ind)))
            .then(step(edges, prev, &a.ind.angles).total_cmp(&step(edges, prev, &b.ind.angles)))
    });
    let mut chosen: Option<(Individual, bool, bool)> = None;
    for (tried, c) in cands.iter().enumerate() {
        if tried > 0 && !search.allows(1) {
            break;
        }
        match sweep.first_blocked(prev, &c.ind.angles, true) {
            None => {
                chosen = Some((c.ind.clone(), c.transition, true));
                break;
            }
            Some(t) if !c.transition => {
                // Part of the way, up to where the move was still clear.
                let part = continuity::interpolate(edges, prev, &c.ind.angles, 0.5 * t);
                if let Some(p) = search.evaluate(vec![part]).pop() {
                    if p.feasible() && sweep.clear(prev, &p.angles, true) && p.score < hold.score {
                        chosen = Some((p, false, true));
                        break;
                    }
                }
            }
            Some(_) => {}
        }
    }
    let (answer, on_transition, swept) = chosen.unwrap_or_else(|| {
        let clear = sweep.clear(prev, prev, true);
        (hold.clone(), false, clear)
    });

    // The transition: advance it, or end it.
    if on_transition {
        let tr = memory
            .transition
            .as_mut()
            .expect("a transition's move was chosen");
        if step(edges, &answer.angles, &tr.waypoints[0]) <= 1e-9 {
            tr.waypoints.remove(0);
        }
        if tr.waypoints.is_empty() {
            memory.transition = None;
        }
    } else if memory.transition.is_some() {
        memory.transition = None;
        if !exact(&answer) {
            memory.retry_after = frame + RETRY_FRAMES;
        }
    }

    // Planning: begin one, or go on with what the budget leaves.
    if exact(&answer) {
        *planning = None;
    } else if let Some(g) = goal {
        *planning = Some(Planning::new(edges, answer.angles.clone(), g));
    } else if let Some(p) = planning.as_mut() {
        p.history.push(answer.angles.clone());
    }
    if let Some(p) = planning.as_mut() {
        let mut rng = Rng::derive(seed, 2, 0);
        let most = search.evaluations;
        let cancel = || search.cancel.is_cancelled();
        if let Some(path) = p.run(&sweep, problem, most, &mut rng, &cancel) {
            let mut waypoints = Vec::new();
            if !sweep.clear(&answer.angles, &path[0], false) {
                waypoints.extend(p.history.iter().rev().skip(1).cloned());
            }
            waypoints.extend(path);
            memory.transition = Some(Transition { waypoints });
            memory.transitions += 1;
            *planning = None;
        } else if p.exhausted() {
            *planning = None;
            memory.retry_after = frame + RETRY_FRAMES;
        }
    }

    let report = Report {
        step: step(edges, prev, &answer.angles),
        swept,
        transition: on_transition,
    };
    state.population = vec![answer];
    let flow = if search.cancel.is_cancelled() {
        Flow::Interrupted
    } else {
        Flow::Done
    };
    (flow, report)
}
