//! The constructions the strategy runs where no exact pose exists, each giving
//! starts that the population module polishes and inserts: the relaxed
//! problems in generation 1 ([`relaxed_constructions`]), and at restarts a
//! blended construction ([`blended_construction`]), the split constructions
//! ([`split_constructions`]) and the grid programme ([`grid_construction`]).
//! The constructions only test segments against the obstacles (the problem's
//! [`crate::evaluate::Scene`]); every pose evaluated goes through the problem.

use super::grid;
use super::{aim_dropped, distinct, relaxed, Give, Split};
use crate::evolve::problem::{Cancel, Flow, Problem};
use crate::evolve::state::State;
use crate::evolve::strategy::fast::construct;
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::evolve::strategy::fast::population::polish_starts;

/// Where some target cannot be touched: construct poses for relaxed targets
/// (`relax.rs`: each way a pair gives, each family (leaves out of reach
/// dropped or pulled in) and each margin of `LIMITS.relax_margins`, every distinct
/// problem once), with the dropped leaves aimed at their targets, the
/// constructions' other matches up to `LIMITS.give_max_edges` edges and the split
/// constructions up to `LIMITS.split_max_edges`; polish each against the real
/// targets and insert it.
/// Builds nothing where every condition holds, and stops at a cancel request.
pub(in crate::evolve::strategy::fast) fn relaxed_constructions(
    problem: &Problem,
    state: &mut State,
    fallback: &[f64],
    cancel: &Cancel,
) -> Flow {
    let sc = problem.scenario().clone();
    let mut starts: Vec<Vec<f64>> = Vec::new();
    // Leaves out of reach dropped (one problem), then pulled in with each margin.
    // On trees too large to split, one margin per family (a construction there
    // costs about as much as a generation).
    let margins: &[f64] = if problem.tree().len() <= LIMITS.split_max_edges {
        &LIMITS.relax_margins
    } else {
        &LIMITS.relax_margins[1..2]
    };
    let variants = pair_ways(problem).iter().flat_map(|&give| {
        [true, false]
            .into_iter()
            .flat_map(move |drop| margins.iter().map(move |&m| (m, drop, give)))
    });
    for relaxed in distinct(&sc, variants) {
        if cancel.is_cancelled() {
            return Flow::Interrupted;
        }
        let scene = problem.scene().with_scenario(&relaxed.scenario);
        let out = construct::construct(scene, &relaxed.relaxed_pose(fallback), &|| {
            cancel.is_cancelled()
        });
        if out.cancelled {
            return Flow::Interrupted;
        }
        if !out.solved_roots.is_empty() || !out.approximate_roots.is_empty() {
            let full = |a: &[f64]| {
                let mut pose = relaxed.full_pose(a, fallback);
                problem.counting(|c| aim_dropped(c, &relaxed.dropped, &mut pose));
                pose
            };
            starts.push(full(&out.angles));
            // The other approximate matches too, where the tree is small enough:
            // another way round lands in another basin.
            if problem.tree().len() <= LIMITS.give_max_edges {
                starts.extend(out.alternatives.iter().map(|a| full(a)));
            }
        }
    }
    if problem.tree().len() <= LIMITS.split_max_edges {
        match split_constructions(problem, fallback, 0.0, cancel) {
            Some(more) => starts.extend(more),
            None => return Flow::Interrupted,
        }
    }
    polish_starts(problem, state, starts, cancel)
}

/// The ways a pair of targets may give in the relaxed problems ([`Give`]),
/// the symmetric one first: all of them up to `LIMITS.give_max_edges` edges, else
/// that one only.
fn pair_ways(problem: &Problem) -> &'static [Give] {
    if problem.tree().len() <= LIMITS.give_max_edges {
        &Give::ALL
    } else {
        &Give::ALL[..1]
    }
}

/// At a restart: construct a pose for targets a share `share` (the schedule's) of
/// the way from the best feasible pose's leaf ends to the real ones (relaxed
/// as in [`relaxed_constructions`] where they still break a condition), with
/// the best feasible pose for the subtrees it does not build; polish it and
/// insert it. The construction searches the whole plane, so it can leave the
/// best pose's basin where the evolution's small steps cannot.
pub(in crate::evolve::strategy::fast) fn blended_construction(
    problem: &Problem,
    state: &mut State,
    share: f64,
    cancel: &Cancel,
) -> Flow {
    let Some(best) = state.best_feasible().cloned() else {
        return Flow::Done;
    };
    let sc = problem.scenario();
    let mut buf = problem.buffer();
    problem.evaluate(&best.angles, &mut buf);
    let ends: Vec<crate::geometry::Point> = problem
        .tree()
        .leaves()
        .iter()
        .map(|&l| buf.ends[l as usize])
        .collect();
    let alpha = share;
    let mut blended = (**sc).clone();
    blended.targets = sc
        .targets
        .iter()
        .zip(&ends)
        .map(|(t, q)| {
            crate::geometry::Point::new(q.x + alpha * (t.x - q.x), q.y + alpha * (t.y - q.y))
        })
        .collect();
    let start = match relaxed(&blended, LIMITS.relax_margins[0], false) {
        Some(relaxed) => {
            let scene = problem.scene().with_scenario(&relaxed.scenario);
            let out = construct::construct(scene, &relaxed.relaxed_pose(&best.angles), &|| {
                cancel.is_cancelled()
            });
            if out.cancelled {
                return Flow::Interrupted;
            }
            relaxed.full_pose(&out.angles, &best.angles)
        }
        None => {
            let scene = problem.scene().with_scenario(&blended);
            let out = construct::construct(scene, &best.angles, &|| cancel.is_cancelled());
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

/// At a restart: the best pose over a grid of joint positions (`grid.rs`,
/// shifted by `phase`), with the best feasible pose where no direction is
/// clear; polish it and the best pose (and their best root subtrees put
/// together), and insert them. The grid ranks every way round the obstacles at
/// once, so it can leave the best pose's basin for a far better one.
pub(in crate::evolve::strategy::fast) fn grid_construction(
    problem: &Problem,
    state: &mut State,
    phase: f64,
    cancel: &Cancel,
) -> Flow {
    let best = state
        .best_feasible()
        .unwrap_or_else(|| state.best())
        .angles
        .clone();
    let spec = grid::Grid {
        directions: LIMITS.grid_directions,
        phase,
    };
    let stop = || cancel.is_cancelled();
    match problem.install(|| grid::grid_pose(problem.scene(), &best, spec, &stop)) {
        Some(pose) if pose != best => polish_starts(problem, state, vec![pose, best], cancel),
        Some(_) => Flow::Done,
        None => Flow::Interrupted,
    }
}

/// Construct every root subtree in pieces: for each of `LIMITS.split_directions`
/// directions of the root edge, the subtrees below its end are constructed on
/// their own ([`Split`]; exact, then relaxed where that fails); the best
/// direction of each root is kept. Returns full poses (the best and the second
/// best per root, with `fallback` elsewhere), or `None` when cancelled.
pub(in crate::evolve::strategy::fast) fn split_constructions(
    problem: &Problem,
    fallback: &[f64],
    phase: f64,
    cancel: &Cancel,
) -> Option<Vec<Vec<f64>>> {
    let sc = problem.scenario().clone();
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
        for k in 0..LIMITS.split_directions {
            let span = if e.is_free() { 360.0 } else { e.max - e.min };
            let step = if e.is_free() {
                span / LIMITS.split_directions as f64
            } else {
                span / (LIMITS.split_directions - 1) as f64
            };
            let dir = e.clamp_angle(e.min + step * (k as f64 + phase));
            let Some(split) = Split::new(&sc, r, dir) else {
                break;
            };
            let sub_scene = problem.scene().with_scenario(&split.scenario);
            let sub_fallback = split.sub_pose(fallback);
            // Sub-poses, and the leaves dropped to build them (sub-scenario edges).
            let mut subs: Vec<(Vec<f64>, Vec<usize>)> = Vec::new();
            let out = construct::construct(sub_scene, &sub_fallback, &|| cancel.is_cancelled());
            if out.cancelled {
                return None;
            }
            let exact = out.solved_roots.len() == split.scenario.tree.roots().len();
            subs.push((out.angles, Vec::new()));
            if !exact {
                let variants = pair_ways(problem)
                    .iter()
                    .flat_map(|&give| [true, false].map(|drop| (1e-2, drop, give)));
                for relaxed in distinct(&split.scenario, variants) {
                    let scene = problem.scene().with_scenario(&relaxed.scenario);
                    let out =
                        construct::construct(scene, &relaxed.relaxed_pose(&sub_fallback), &|| {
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
                problem.counting(|c| aim_dropped(c, &dropped, &mut full));
                problem.evaluate(&full, &mut buf);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolve::strategy::fast::testing;

    /// A chain of `edges` unit edges whose target (2, 2) it reaches.
    fn chain(edges: usize) -> Problem {
        testing::chain(edges, 2 * edges + 4, (2, 2))
    }

    /// Every way a pair can give up to `give_max_edges` edges; one past it, the symmetric one only.
    #[test]
    fn pairs_give_every_way_up_to_the_limit_only() {
        let at = chain(LIMITS.give_max_edges);
        assert_eq!(pair_ways(&at), &Give::ALL[..]);
        let past = chain(LIMITS.give_max_edges + 1);
        assert_eq!(pair_ways(&past), &Give::ALL[..1]);
    }
}
