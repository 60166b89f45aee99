//! A root edge's subtree as a scenario of its own, with the root edge held at
//! one direction: given the root joint's position, the subtrees below it do
//! not interact, so the construction solves the pieces where it could not
//! solve the whole.

use crate::geometry::Point;
use crate::scenario::Scenario;
use crate::tree::Tree;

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
    use crate::geometry::Point;
    use std::sync::Arc;

    const REPORT: &str = include_str!("../../../../../../../scenarios/report-example.txt");

    fn dist(a: Point, b: Point) -> f64 {
        (a.x - b.x).hypot(a.y - b.y)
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
