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
//!
//! Also here: [`split`] (a root subtree as a scenario of its own, built in
//! pieces), [`aim`] (pointing the dropped leaves at their targets), [`grid`]
//! (the grid programme's pose) and [`starts`] (the constructions the strategy
//! runs from these where no exact pose exists).

pub mod aim;
pub mod grid;
pub mod split;
pub mod starts;

pub use aim::aim_dropped;
pub use split::Split;

use super::limits::LIMITS;
use crate::geometry::Point;
use crate::scenario::Scenario;
use crate::tree::Tree;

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

/// Whether a distance `d` lies outside `[lo, hi]` (by more than `LIMITS.relax_tolerance`
/// of the bound): the condition it is measured for is broken.
fn outside(d: f64, lo: f64, hi: f64) -> bool {
    d > hi * (1.0 + LIMITS.relax_tolerance) || d < lo * (1.0 - LIMITS.relax_tolerance)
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
    let all_pairs = leaves.len() <= LIMITS.max_pair_leaves;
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
    for _ in 0..LIMITS.relax_sweeps {
        let mut any = false;
        for (li, &e) in leaves.iter().enumerate() {
            let e = e as usize;
            if drop[e] {
                continue;
            }
            let (hi, lo) = (reach[e], (2.0 * longest[e] - reach[e]).max(0.0));
            let v = Point::new(t[li].x - s.x, t[li].y - s.y);
            let d = v.x.hypot(v.y);
            let to = if d > hi * (1.0 + LIMITS.relax_tolerance) {
                hi * (1.0 - margin)
            } else if d < lo * (1.0 - LIMITS.relax_tolerance) {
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
            let to = if d > p.far * (1.0 + LIMITS.relax_tolerance) {
                p.far * (1.0 - margin)
            } else if d < p.near * (1.0 - LIMITS.relax_tolerance) {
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

#[cfg(test)]
mod tests {
    use super::*;

    const UNREACHABLE: &str = include_str!("../../../../../../../scenarios/unreachable.txt");
    const REPORT: &str = include_str!("../../../../../../../scenarios/report-example.txt");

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
}
