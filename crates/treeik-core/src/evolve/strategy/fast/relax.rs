//! Relaxed problems for scenarios with no exact pose.
//!
//! The construction builds exact poses; where a target cannot be touched it
//! builds nothing for that root's subtree, and the evolution is left to find a
//! whole subtree's pose on its own. Two cheap necessary conditions catch the
//! usual reasons a target cannot be touched:
//!
//! * a leaf's target lies within the reach of its path from the start point:
//!   `lo ≤ |t − start| ≤ hi`, with `hi` the sum of the path's lengths and
//!   `lo = max(0, 2·longest − hi)`;
//! * two leaves below one joint `c` have targets at most `len(c→a) + len(c→b)`
//!   apart (the joint must reach both), and two sibling leaves at least
//!   `|len(a) − len(b)|` apart.
//!
//! [`relaxed`] builds a scenario that meets them: a leaf out of its reach is
//! either *dropped* (its parent keeps its other child, so the construction
//! samples that joint) or has its target pulled in along the ray from the
//! start, and targets that break a pairwise condition are moved symmetrically
//! until it holds with a relative margin (bounds times `1 − margin`), swept
//! until nothing moves. [`relaxed_giving`] brings a pair to meet its condition
//! in other ways too ([`Give`]: one target alone, or one sibling leaf
//! dropped). The pose constructed for it, completed with the dropped leaves
//! ([`aim_dropped`] points them at their targets) and polished against the
//! real targets, is a start near the best pose: every other leaf exact, the
//! others as close as the limb allows.

use crate::evaluate::Evaluator;
use crate::geometry::{Point, Segment};
use crate::scenario::Scenario;
use crate::tree::Tree;

/// Most leaves for which every pair under a common joint is checked (the pairs
/// grow with the square of the leaves); larger trees check sibling leaves only.
pub const MAX_PAIR_LEAVES: usize = 512;
/// Most projection sweeps.
const SWEEPS: usize = 100;
/// Step (degrees) of the turns tried when a dropped leaf aimed at its target
/// meets an obstacle ([`aim_dropped`]).
pub const AIM_STEP: f64 = 5.0;
/// Relative slack below which a condition counts as met.
const TOLERANCE: f64 = 1e-12;

/// A scenario that meets the necessary conditions, and where its edges come from.
#[derive(Debug, Clone)]
pub struct Relaxed {
    /// The relaxed scenario: the same board, start and obstacles; some leaves
    /// dropped, some targets moved.
    pub scenario: Scenario,
    /// For each edge of the relaxed tree, its index in the real tree.
    pub kept: Vec<usize>,
    /// Leaves dropped (real edge indices).
    pub dropped: Vec<usize>,
    /// Targets moved.
    pub moved: usize,
}

impl Relaxed {
    /// A full pose of the real tree: `relaxed` on the kept edges, `fallback` on the dropped ones.
    pub fn full_pose(&self, relaxed: &[f64], fallback: &[f64]) -> Vec<f64> {
        let mut out = fallback.to_vec();
        for (r, &i) in self.kept.iter().enumerate() {
            out[i] = relaxed[r];
        }
        out
    }

    /// The kept edges' angles of a full pose.
    pub fn relaxed_pose(&self, full: &[f64]) -> Vec<f64> {
        self.kept.iter().map(|&i| full[i]).collect()
    }
}

/// One pairwise condition: targets of leaves `a` and `b` (leaf numbers) at most
/// `far` apart and at least `near`.
struct Pair {
    a: usize,
    b: usize,
    far: f64,
    near: f64,
}

/// Whether a distance `d` lies outside `[lo, hi]` (by more than [`TOLERANCE`]
/// of the bound): the condition it is measured for is broken.
fn outside(d: f64, lo: f64, hi: f64) -> bool {
    d > hi * (1.0 + TOLERANCE) || d < lo * (1.0 - TOLERANCE)
}

/// The distinct relaxed problems of `sc` for each `(margin, drop_out_of_reach,
/// give)` of `variants` in turn ([`relaxed_giving`]; one that comes out the same
/// as an earlier one, the same kept edges and targets, is skipped), none if
/// every condition holds.
pub fn distinct<'a, I>(sc: &'a Scenario, variants: I) -> impl Iterator<Item = Relaxed> + 'a
where
    I: IntoIterator<Item = (f64, bool, Give)>,
    I::IntoIter: 'a,
{
    let mut seen: Vec<(Vec<usize>, Vec<Point>)> = Vec::new();
    variants
        .into_iter()
        // Whether every condition holds depends on none of the three.
        .map_while(move |(margin, drop, give)| relaxed_giving(sc, margin, drop, give))
        .filter(move |r| {
            let key = (r.kept.clone(), r.scenario.targets.clone());
            let new = !seen.contains(&key);
            if new {
                seen.push(key);
            }
            new
        })
}

/// How the two targets of a pair that breaks its condition are brought to meet it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Give {
    /// Both move, about their middle (the best for the squared objective).
    Both,
    /// The first leaf's target moves alone (the second may be touched exactly).
    First,
    /// The second leaf's target moves alone.
    Second,
    /// Sibling leaves whose targets lie too far apart or too close: the first
    /// is dropped (its parent keeps the second, so the construction samples
    /// that joint and the dropped leaf goes as close as the rest allows).
    DropFirst,
    /// As [`Give::DropFirst`], dropping the second.
    DropSecond,
}

impl Give {
    /// Every way, the symmetric one first.
    pub const ALL: [Give; 5] = [
        Give::Both,
        Give::First,
        Give::Second,
        Give::DropFirst,
        Give::DropSecond,
    ];
}

/// The relaxed scenario for `sc` with the given `margin` (see the module), or
/// `None` if every target meets the conditions (nothing to relax). Leaves out
/// of reach are dropped if `drop_out_of_reach`, else their targets are pulled
/// within reach like the others; both targets of a pair that breaks its
/// condition move (as [`Give::Both`]).
pub fn relaxed(sc: &Scenario, margin: f64, drop_out_of_reach: bool) -> Option<Relaxed> {
    relaxed_giving(sc, margin, drop_out_of_reach, Give::Both)
}

/// As [`relaxed`], with the pairs that break their condition brought to meet
/// it as `give` says. With the linear objective every way of stretching two
/// sibling leaves apart along the line between their targets scores the same,
/// but an obstacle or the rest of the tree may rule out the middle one; where
/// the straight stretch itself is blocked, dropping one leaf lets the
/// construction place the joint anywhere on the other's circle.
pub fn relaxed_giving(
    sc: &Scenario,
    margin: f64,
    drop_out_of_reach: bool,
    give: Give,
) -> Option<Relaxed> {
    let tree = &sc.tree;
    let n = tree.len();
    let (reach, longest) = tree.path_reach();
    let leaves = tree.leaves();
    let s = sc.start;
    // Leaves out of reach: dropped where the parent keeps another child.
    let mut drop = vec![false; n];
    for (li, &e) in leaves.iter().enumerate() {
        let e = e as usize;
        let (hi, lo) = (reach[e], (2.0 * longest[e] - reach[e]).max(0.0));
        let t = sc.targets[li];
        let d = (t.x - s.x).hypot(t.y - s.y);
        if !drop_out_of_reach || !outside(d, lo, hi) {
            continue;
        }
        let Some(p) = tree.parent(e) else { continue };
        let [Some(c1), Some(c2)] = tree.children(p) else {
            continue;
        };
        let sibling = if c1 == e { c2 } else { c1 };
        if !drop[sibling] {
            drop[e] = true;
        }
    }
    // Sibling leaves whose targets break their condition: one dropped, if asked.
    if matches!(give, Give::DropFirst | Give::DropSecond) {
        for j in 0..n {
            let [Some(c1), Some(c2)] = tree.children(j) else {
                continue;
            };
            let (Some(l1), Some(l2)) = (tree.leaf_index(c1), tree.leaf_index(c2)) else {
                continue;
            };
            if drop[c1] || drop[c2] {
                continue;
            }
            let (la, lb) = (tree.edges()[c1].length, tree.edges()[c2].length);
            let d = sc.targets[l1].distance(sc.targets[l2]);
            if outside(d, (la - lb).abs(), la + lb) {
                drop[if give == Give::DropFirst { c1 } else { c2 }] = true;
            }
        }
    }
    let leaf_of = |e: usize| tree.leaf_index(e).expect("a leaf edge");
    let is_kept_leaf = |e: usize| tree.leaf_index(e).is_some() && !drop[e];
    let mut pairs: Vec<Pair> = Vec::new();
    let all_pairs = leaves.len() <= MAX_PAIR_LEAVES;
    for j in 0..n {
        let [Some(c1), Some(c2)] = tree.children(j) else {
            continue;
        };
        if all_pairs {
            for a in tree.subtree(c1).filter(|&e| is_kept_leaf(e)) {
                for b in tree.subtree(c2).filter(|&e| is_kept_leaf(e)) {
                    let (la, lb) = (reach[a] - reach[j], reach[b] - reach[j]);
                    let sibling = a == c1 && b == c2;
                    pairs.push(Pair {
                        a: leaf_of(a),
                        b: leaf_of(b),
                        far: la + lb,
                        near: if sibling { (la - lb).abs() } else { 0.0 },
                    });
                }
            }
        } else if is_kept_leaf(c1) && is_kept_leaf(c2) {
            let (la, lb) = (tree.edges()[c1].length, tree.edges()[c2].length);
            pairs.push(Pair {
                a: leaf_of(c1),
                b: leaf_of(c2),
                far: la + lb,
                near: (la - lb).abs(),
            });
        }
    }
    let mut t = sc.targets.clone();
    let mut moved = vec![false; leaves.len()];
    let mut far = vec![false; leaves.len()];
    let unit = |v: Point, d: f64| {
        if d > 1e-300 {
            Point::new(v.x / d, v.y / d)
        } else {
            Point::new(1.0, 0.0)
        }
    };
    for _ in 0..SWEEPS {
        let mut any = false;
        for (li, &e) in leaves.iter().enumerate() {
            let e = e as usize;
            if drop[e] {
                continue;
            }
            let (hi, lo) = (reach[e], (2.0 * longest[e] - reach[e]).max(0.0));
            let v = Point::new(t[li].x - s.x, t[li].y - s.y);
            let d = v.x.hypot(v.y);
            let to = if d > hi * (1.0 + TOLERANCE) {
                hi * (1.0 - margin)
            } else if d < lo * (1.0 - TOLERANCE) {
                lo * (1.0 + margin)
            } else {
                continue;
            };
            let u = unit(v, d);
            t[li] = Point::new(s.x + u.x * to, s.y + u.y * to);
            moved[li] = true;
            far[li] = true;
            any = true;
        }
        for p in &pairs {
            let (ta, tb) = (t[p.a], t[p.b]);
            let v = Point::new(tb.x - ta.x, tb.y - ta.y);
            let d = v.x.hypot(v.y);
            let to = if d > p.far * (1.0 + TOLERANCE) {
                p.far * (1.0 - margin)
            } else if d < p.near * (1.0 - TOLERANCE) {
                p.near * (1.0 + margin)
            } else {
                continue;
            };
            let u = unit(v, d);
            // A target pulled in from beyond its reach gives way alone (the other
            // leaf may well be touched exactly); otherwise both move, about their middle.
            let share_a = match (far[p.a], far[p.b], give) {
                (true, false, _) => 1.0,
                (false, true, _) => 0.0,
                (_, _, Give::First) => 1.0,
                (_, _, Give::Second) => 0.0,
                _ => 0.5,
            };
            let (gap_a, gap_b) = ((d - to) * share_a, (d - to) * (1.0 - share_a));
            t[p.a] = Point::new(ta.x + u.x * gap_a, ta.y + u.y * gap_a);
            t[p.b] = Point::new(tb.x - u.x * gap_b, tb.y - u.y * gap_b);
            moved[p.a] |= gap_a != 0.0;
            moved[p.b] |= gap_b != 0.0;
            any = true;
        }
        if !any {
            break;
        }
    }
    let dropped: Vec<usize> = (0..n).filter(|&e| drop[e]).collect();
    let moved = moved.iter().filter(|&&m| m).count();
    if dropped.is_empty() && moved == 0 {
        return None;
    }
    let kept: Vec<usize> = (0..n).filter(|&e| !drop[e]).collect();
    let edges = kept.iter().map(|&e| tree.edges()[e].clone()).collect();
    let targets = leaves
        .iter()
        .enumerate()
        .filter(|&(_, &e)| !drop[e as usize])
        .map(|(li, _)| t[li])
        .collect();
    let scenario = Scenario {
        name: sc.name.clone(),
        width: sc.width,
        height: sc.height,
        start: sc.start,
        targets,
        tree: Tree::from_edges(edges),
        obstacles: sc.obstacles.clone(),
    };
    Some(Relaxed {
        scenario,
        kept,
        dropped,
        moved,
    })
}

/// Aim each dropped leaf of `pose` (`relax::Relaxed::dropped`; its angle is the
/// fallback's, which may cross an obstacle once its joint has moved) at its
/// target from where the pose puts its joint, within its limits, turned by
/// [`AIM_STEP`] at a time, either way, to the nearest direction whose edge
/// meets no obstacle (left as it was if none is clear). Returns the pose
/// evaluations it used (one, or none if nothing was dropped), for the caller
/// to count.
pub fn aim_dropped(ev: &Evaluator, dropped: &[usize], pose: &mut [f64]) -> u64 {
    if dropped.is_empty() {
        return 0;
    }
    let sc = ev.scenario();
    let tree = &sc.tree;
    let mut buf = ev.buffer();
    ev.evaluate(pose, &mut buf);
    let mut scratch = ev.index().scratch();
    let turns = (180.0 / AIM_STEP) as usize;
    for &e in dropped {
        let Some(leaf) = tree.leaf_index(e) else {
            continue;
        };
        let (origin, parent_dir) = match tree.parent(e) {
            Some(p) => (buf.ends[p], buf.dirs[p]),
            None => (sc.start, 0.0),
        };
        let edge = &tree.edges()[e];
        let want = crate::angle::direction(origin, sc.targets[leaf]);
        // The joint angle nearest the middle of the range (a parent direction is
        // a sum of angles, any multiple of 360 off), then clamped onto a limit.
        let mid = if edge.is_free() {
            edge.min + 180.0
        } else {
            0.5 * (edge.min + edge.max)
        };
        let clear = (0..=turns)
            .flat_map(|k| [k as f64 * AIM_STEP, -(k as f64) * AIM_STEP])
            .map(|turn| {
                let raw = want + turn - parent_dir;
                edge.clamp_angle(mid + crate::angle::shortest_difference(mid, raw))
            })
            .find(|&rel| {
                let (sn, cs) = crate::angle::sin_cos_deg(parent_dir + rel);
                let end = Point::new(origin.x + edge.length * sn, origin.y + edge.length * cs);
                let seg = Segment::new(origin, end);
                ev.index().count_meeting(&seg, &mut scratch) == 0
            });
        if let Some(rel) = clear {
            pose[e] = rel;
        }
    }
    1
}

/// The subtree below root edge `root` as a scenario of its own, with the root
/// edge held at direction `dir` (degrees): the start point moves to the root
/// edge's end, the root's children become root edges (their limits turned by
/// `dir`, since a root edge's angle is its absolute direction), and only that
/// subtree's targets remain. Given the root joint's position, the subtrees
/// below it do not interact, so the construction solves the pieces where it
/// could not solve the whole.
#[derive(Debug, Clone)]
pub struct Split {
    /// The sub-scenario.
    pub scenario: Scenario,
    /// The root edge split off (its real index).
    pub root: usize,
    /// The root edge's direction (degrees).
    pub dir: f64,
    /// For each edge of the sub-scenario, its index in the real tree.
    pub kept: Vec<usize>,
}

impl Split {
    /// The sub-scenario of `sc` below root edge `root` held at direction `dir`,
    /// or `None` if the root edge is a leaf.
    pub fn new(sc: &Scenario, root: usize, dir: f64) -> Option<Split> {
        let tree = &sc.tree;
        let range = tree.subtree(root);
        if range.len() < 2 {
            return None;
        }
        let edge = &tree.edges()[root];
        let prefix = edge.path.len();
        let (s, c) = crate::angle::sin_cos_deg(dir);
        let start = Point::new(sc.start.x + edge.length * s, sc.start.y + edge.length * c);
        let kept: Vec<usize> = range.clone().skip(1).collect();
        let edges = kept
            .iter()
            .map(|&i| {
                let mut e = tree.edges()[i].clone();
                if tree.parent(i) == Some(root) {
                    e.min += dir;
                    e.max += dir;
                }
                e.path = e.path[prefix..].to_string();
                e
            })
            .collect();
        let targets = tree
            .leaves()
            .iter()
            .enumerate()
            .filter(|&(_, &l)| range.contains(&(l as usize)))
            .map(|(li, _)| sc.targets[li])
            .collect();
        let scenario = Scenario {
            name: sc.name.clone(),
            width: sc.width,
            height: sc.height,
            start,
            targets,
            tree: Tree::from_edges(edges),
            obstacles: sc.obstacles.clone(),
        };
        Some(Split {
            scenario,
            root,
            dir,
            kept,
        })
    }

    /// A full pose: `base` with the root edge at `dir` and the subtree from `sub`.
    pub fn full_pose(&self, sub: &[f64], base: &[f64]) -> Vec<f64> {
        let mut out = base.to_vec();
        out[self.root] = self.dir;
        let tree = &self.scenario.tree;
        for (k, &i) in self.kept.iter().enumerate() {
            out[i] = if tree.parent(k).is_none() {
                sub[k] - self.dir
            } else {
                sub[k]
            };
        }
        out
    }

    /// The sub-scenario's angles of a full pose.
    pub fn sub_pose(&self, full: &[f64]) -> Vec<f64> {
        let tree = &self.scenario.tree;
        self.kept
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                if tree.parent(k).is_none() {
                    full[i] + self.dir
                } else {
                    full[i]
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::{Evaluator, Objective};
    use std::sync::Arc;

    const UNREACHABLE: &str = include_str!("../../../../../../scenarios/unreachable.txt");
    const REPORT: &str = include_str!("../../../../../../scenarios/report-example.txt");

    fn dist(a: Point, b: Point) -> f64 {
        (a.x - b.x).hypot(a.y - b.y)
    }

    #[test]
    fn reachable_targets_give_no_relaxed_problem() {
        let sc = Scenario::parse(REPORT, "report").unwrap();
        assert!(relaxed(&sc, 1e-3, true).is_none());
        assert!(relaxed(&sc, 1e-3, false).is_none());
    }

    #[test]
    fn a_pair_too_far_apart_gives_way_on_one_side_or_drops_a_leaf_as_asked() {
        let sc = Scenario::parse(UNREACHABLE, "unreachable").unwrap();
        let t0 = &sc.targets;
        // RL, RR (leaves 2 and 3): 2.5495 apart, edges of 1 each.
        for (give, moved_first) in [(Give::First, true), (Give::Second, false)] {
            let r = relaxed_giving(&sc, 0.01, false, give).unwrap();
            let t = &r.scenario.targets;
            assert!((dist(t[2], t[3]) - 1.98).abs() < 1e-9, "{give:?}");
            let (moved, kept) = if moved_first { (2, 3) } else { (3, 2) };
            assert_eq!(t[kept], t0[kept], "{give:?}: the other stays");
            let gap = dist(t0[2], t0[3]) - 1.98;
            assert!(
                (dist(t[moved], t0[moved]) - gap).abs() < 1e-9,
                "{give:?}: moved {} of {gap}",
                dist(t[moved], t0[moved])
            );
        }
        // Dropped instead: the other keeps its target and the tree loses one leaf.
        let rr = sc.tree.edges().iter().position(|e| e.path == "RR").unwrap();
        let rl = sc.tree.edges().iter().position(|e| e.path == "RL").unwrap();
        // (LL, LR break their condition too: one of them goes as well.)
        for (give, gone, stays, kept) in
            [(Give::DropFirst, rl, rr, 3), (Give::DropSecond, rr, rl, 2)]
        {
            let r = relaxed_giving(&sc, 0.01, false, give).unwrap();
            assert!(
                r.dropped.contains(&gone) && !r.dropped.contains(&stays),
                "{give:?}: {:?}",
                r.dropped
            );
            assert_eq!(r.dropped.len(), 2, "one of each pair");
            assert_eq!(r.scenario.tree.len(), sc.tree.len() - 2);
            assert!(r.scenario.targets.contains(&t0[kept]), "{give:?}");
        }
        // The symmetric way is what `relaxed` builds.
        let both = relaxed_giving(&sc, 0.01, false, Give::Both).unwrap();
        assert_eq!(
            both.scenario.targets,
            relaxed(&sc, 0.01, false).unwrap().scenario.targets
        );
    }

    #[test]
    fn a_dropped_leaf_is_aimed_at_its_target_past_the_obstacles() {
        use crate::evaluate::{Evaluator, Objective};
        // L points up from (5, 5) to (5, 6); LR's target lies 2 to the right of its joint.
        let open = "10\n10\n5 5\n4 7\n7 6\nL 1 0 360\nLL 1 0 360\nLR 1 0 360\n";
        let walled = format!("{open}5.5 5.8 5.5 6.2\n");
        for (text, want) in [(open.to_string(), 90.0), (walled, 115.0)] {
            let sc = std::sync::Arc::new(Scenario::parse(&text, "aim").unwrap());
            let ev = Evaluator::new(sc.clone(), Objective::Linear, false);
            let lr = sc.tree.edges().iter().position(|e| e.path == "LR").unwrap();
            let mut pose = vec![0.0, 10.0, 180.0];
            aim_dropped(&ev, &[lr], &mut pose);
            // Straight at it where nothing is in the way; past the wall (which
            // clears it beyond 21.8 degrees either way) the nearest 5-degree turn.
            assert!((pose[lr] - want).abs() < 1e-9, "{}", pose[lr]);
            assert_eq!(pose[..2], [0.0, 10.0], "the other edges stay");
            let mut buf = ev.buffer();
            ev.evaluate(&pose, &mut buf);
            assert_eq!(buf.violations, 0);
        }
    }

    #[test]
    fn a_limited_dropped_leaf_is_aimed_whatever_turn_its_parent_has_made() {
        use crate::evaluate::{Evaluator, Objective};
        // L at 350 degrees; LR, limited to +-45 degrees, has its target straight
        // ahead of L: the joint angle is 0 (the directions differ by -360).
        let (sn, cs) = crate::angle::sin_cos_deg(350.0);
        let ahead = Point::new(5.0 + 2.0 * sn, 5.0 + 2.0 * cs);
        let text = format!(
            "10\n10\n5 5\n4 7\n{:?} {:?}\nL 1 0 360\nLL 1 0 360\nLR 1 -45 45\n",
            ahead.x, ahead.y
        );
        let sc = std::sync::Arc::new(Scenario::parse(&text, "aim").unwrap());
        let ev = Evaluator::new(sc.clone(), Objective::Linear, false);
        let mut pose = vec![350.0, 0.0, 30.0];
        assert_eq!(aim_dropped(&ev, &[2], &mut pose), 1);
        assert!(pose[2].abs() < 1e-9, "{}", pose[2]);
        let mut buf = ev.buffer();
        ev.evaluate(&pose, &mut buf);
        assert!(buf.ends[2].distance(ahead) < 1e-9);
        // Nothing dropped: nothing evaluated, nothing changed.
        assert_eq!(aim_dropped(&ev, &[], &mut pose), 0);
    }

    #[test]
    fn each_distinct_relaxed_problem_comes_once_and_none_where_nothing_breaks() {
        let sc = Scenario::parse(UNREACHABLE, "unreachable").unwrap();
        let variants: Vec<(f64, bool, Give)> = Give::ALL
            .into_iter()
            .flat_map(|g| [true, false].map(|d| (0.01, d, g)))
            .collect();
        let all: Vec<Relaxed> = distinct(&sc, variants.clone()).collect();
        assert_eq!(
            all[0].scenario.targets,
            relaxed(&sc, 0.01, true).unwrap().scenario.targets
        );
        // Every problem the variants give is among them, each once.
        for &(m, d, g) in &variants {
            let r = relaxed_giving(&sc, m, d, g).unwrap();
            let same = |x: &Relaxed| x.kept == r.kept && x.scenario.targets == r.scenario.targets;
            assert_eq!(all.iter().filter(|x| same(x)).count(), 1, "{g:?} {d}");
        }
        assert!(
            all.len() > 1 && all.len() < variants.len(),
            "{} of {}",
            all.len(),
            variants.len()
        );
        let report = Scenario::parse(REPORT, "report").unwrap();
        assert_eq!(distinct(&report, variants).count(), 0);
    }

    #[test]
    fn targets_out_of_reach_are_pulled_in_and_far_siblings_together() {
        let sc = Scenario::parse(UNREACHABLE, "unreachable").unwrap();
        let r = relaxed(&sc, 0.01, false).unwrap();
        assert!(r.dropped.is_empty());
        assert_eq!(r.kept.len(), sc.tree.len());
        let t = &r.scenario.targets;
        // LL: path L, LL is 3 long; pulled within reach, and within the 2 that
        // LL and LR can be apart; LR, reachable, is untouched.
        assert!(dist(t[0], sc.start) <= 3.0);
        assert!(dist(t[0], t[1]) <= 2.0);
        assert!(dist(t[0], sc.targets[0]) > 3.020797, "at least the bound");
        assert_eq!(t[1], sc.targets[1]);
        // RL, RR: 2.5495 apart, edges of 1 each: moved symmetrically to 2 * 0.99 apart.
        assert!((dist(t[2], t[3]) - 1.98).abs() < 1e-9);
        let mid = |a: Point, b: Point| Point::new((a.x + b.x) / 2.0, (a.y + b.y) / 2.0);
        assert!(dist(mid(t[2], t[3]), mid(sc.targets[2], sc.targets[3])) < 1e-12);
        assert_eq!(r.moved, 3);
    }

    #[test]
    fn a_leaf_out_of_reach_is_dropped_and_the_pose_maps_back() {
        let sc = Scenario::parse(UNREACHABLE, "unreachable").unwrap();
        let r = relaxed(&sc, 0.01, true).unwrap();
        let ll = sc.tree.find("LL").unwrap();
        assert_eq!(r.dropped, vec![ll]);
        assert_eq!(r.scenario.tree.len(), sc.tree.len() - 1);
        assert_eq!(r.scenario.targets.len(), sc.targets.len() - 1);
        assert_eq!(r.scenario.targets[0], sc.targets[1], "LR keeps its target");
        let full: Vec<f64> = (0..sc.tree.len()).map(|i| 10.0 * i as f64).collect();
        let back = r.full_pose(&r.relaxed_pose(&full), &full);
        assert_eq!(back, full);
    }

    #[test]
    fn a_split_subtree_moves_like_the_whole_tree() {
        let sc = Scenario::parse(REPORT, "report").unwrap();
        let ev = Evaluator::new(Arc::new(sc.clone()), Objective::Linear, false);
        let angles: Vec<f64> = (0..sc.tree.len())
            .map(|i| (37.0 * i as f64 + 11.0) % 360.0)
            .collect();
        let mut whole = ev.buffer();
        ev.evaluate(&angles, &mut whole);
        for &root in sc.tree.roots() {
            let root = root as usize;
            let split = Split::new(&sc, root, angles[root]).unwrap();
            let sub_ev = ev.with_scenario(split.scenario.clone());
            let sub = split.sub_pose(&angles);
            let mut part = sub_ev.buffer();
            sub_ev.evaluate(&sub, &mut part);
            for (k, &i) in split.kept.iter().enumerate() {
                assert!(dist(part.ends[k], whole.ends[i]) < 1e-12, "edge {i}");
            }
            assert!((part.score - whole.subtree_score[root]).abs() < 1e-12);
            let back = split.full_pose(&sub, &angles);
            for (a, b) in back.iter().zip(&angles) {
                assert!((a - b).abs() < 1e-9);
            }
        }
    }
}
