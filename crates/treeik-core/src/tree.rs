//! The limb's topology, stored flat: edges in depth-first order (an edge, then
//! its left subtree, then its right subtree), so every subtree is one
//! contiguous range of edge indices. Depth-first order is also the
//! lexicographic order of paths, since `L` < `R` and a prefix sorts first.

use serde::{Deserialize, Serialize};

/// One edge (bone) of the limb and the joint at its start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// Place in the tree: `L`, `R`, `LR`, ...
    pub path: String,
    /// Length of the edge.
    pub length: f64,
    /// Lowest joint angle, degrees, relative to the parent's direction.
    pub min: f64,
    /// Highest joint angle, degrees.
    pub max: f64,
}

impl Edge {
    /// A joint whose range covers the full circle (angles wrap).
    pub fn is_free(&self) -> bool {
        self.max - self.min >= 360.0
    }

    /// `angle` brought into this joint's range: wrapped into `[min, min + 360)`
    /// for a free joint, clamped to `[min, max]` otherwise.
    pub fn clamp_angle(&self, angle: f64) -> f64 {
        if self.is_free() {
            self.min
                + (angle - self.min)
                    .rem_euclid(360.0)
                    .min(360.0_f64.next_down_compat())
        } else {
            angle.clamp(self.min, self.max)
        }
    }

    /// Whether `angle` is admissible for this joint (within 1e-9 degrees).
    pub fn admits(&self, angle: f64) -> bool {
        angle.is_finite()
            && (self.is_free() || (angle >= self.min - 1e-9 && angle <= self.max + 1e-9))
    }

    /// Depth of the edge (1 for the edges leaving the start point).
    pub fn depth(&self) -> usize {
        self.path.len()
    }
}

trait NextDown {
    fn next_down_compat(self) -> f64;
}
impl NextDown for f64 {
    fn next_down_compat(self) -> f64 {
        f64::from_bits(self.to_bits() - 1)
    }
}

/// Sentinel for "no such edge" in the flat arrays.
pub const NONE: u32 = u32::MAX;

/// The flat topology of a binary-tree limb.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    edges: Vec<Edge>,
    parent: Vec<u32>,
    children: Vec<[u32; 2]>,
    end: Vec<u32>,
    leaves: Vec<u32>,
    leaf_index: Vec<u32>,
    roots: Vec<u32>,
    depth: usize,
    /// The longest path of edges from the start (the sum of its lengths).
    reach: f64,
}

impl Tree {
    /// Build the topology from edges in any order. The caller (the parser) has
    /// already checked paths, duplicates and parents; this sorts them into
    /// depth-first order.
    pub fn from_edges(mut edges: Vec<Edge>) -> Tree {
        edges.sort_by(|a, b| a.path.cmp(&b.path));
        let n = edges.len();
        let mut parent = vec![NONE; n];
        let mut children = vec![[NONE; 2]; n];
        let mut roots = Vec::new();
        // Depth-first order: an edge's parent is the nearest earlier edge whose
        // path is its prefix; keep the current root-to-edge chain on a stack.
        let mut stack: Vec<u32> = Vec::new();
        for i in 0..n {
            let p = edges[i].path.as_bytes();
            while let Some(&top) = stack.last() {
                let tp = edges[top as usize].path.as_bytes();
                if tp.len() < p.len() && p.starts_with(tp) {
                    break;
                }
                stack.pop();
            }
            match stack.last() {
                Some(&top) => {
                    parent[i] = top;
                    let side = usize::from(p[p.len() - 1] == b'R');
                    children[top as usize][side] = i as u32;
                }
                None => roots.push(i as u32),
            }
            stack.push(i as u32);
        }
        let mut end: Vec<u32> = (1..=n as u32).collect();
        for i in (0..n).rev() {
            if parent[i] != NONE {
                let p = parent[i] as usize;
                end[p] = end[p].max(end[i]);
            }
        }
        let mut leaves = Vec::new();
        let mut leaf_index = vec![NONE; n];
        for i in 0..n {
            if children[i] == [NONE; 2] {
                leaf_index[i] = leaves.len() as u32;
                leaves.push(i as u32);
            }
        }
        let depth = edges.iter().map(|e| e.path.len()).max().unwrap_or(0);
        let mut tree = Tree {
            edges,
            parent,
            children,
            end,
            leaves,
            leaf_index,
            roots,
            depth,
            reach: 0.0,
        };
        tree.reach = tree.path_reach().0.into_iter().fold(0.0, f64::max);
        tree
    }

    /// Edges kept as given, with no topology: only for writing them out so that
    /// the parser checks them ([`crate::Scenario::from_parts`]).
    pub(crate) fn from_edges_unordered_unchecked(edges: Vec<Edge>) -> Tree {
        Tree {
            edges,
            parent: Vec::new(),
            children: Vec::new(),
            end: Vec::new(),
            leaves: Vec::new(),
            leaf_index: Vec::new(),
            roots: Vec::new(),
            depth: 0,
            reach: 0.0,
        }
    }

    /// Number of edges (= degrees of freedom).
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// Whether the tree has no edges.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Edges in depth-first order.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// Parent edge index of edge `i`, if any.
    #[inline]
    pub fn parent(&self, i: usize) -> Option<usize> {
        let p = self.parent[i];
        (p != NONE).then_some(p as usize)
    }

    /// `[left, right]` children of edge `i` (each optional).
    pub fn children(&self, i: usize) -> [Option<usize>; 2] {
        let [l, r] = self.children[i];
        [
            (l != NONE).then_some(l as usize),
            (r != NONE).then_some(r as usize),
        ]
    }

    /// Raw parent array (`NONE` for root edges), for hot loops.
    #[inline]
    pub fn parents_raw(&self) -> &[u32] {
        &self.parent
    }

    /// The edges of the subtree rooted at edge `i` (itself included).
    #[inline]
    pub fn subtree(&self, i: usize) -> std::ops::Range<usize> {
        i..self.end[i] as usize
    }

    /// Leaf edges, left to right (the order targets are assigned in).
    pub fn leaves(&self) -> &[u32] {
        &self.leaves
    }

    /// Index among the leaves of edge `i`, if it is a leaf.
    #[inline]
    pub fn leaf_index(&self, i: usize) -> Option<usize> {
        let l = self.leaf_index[i];
        (l != NONE).then_some(l as usize)
    }

    /// Root edges (those leaving the start point), at most two: `L` and/or `R`.
    pub fn roots(&self) -> &[u32] {
        &self.roots
    }

    /// Maximal depth (the longest path).
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The longest path of edges from the start: the sum of its lengths (how
    /// far a leaf can reach), 0 for no edges.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Index of the edge with `path`, if any (binary search in depth-first order).
    pub fn find(&self, path: &str) -> Option<usize> {
        self.edges
            .binary_search_by(|e| e.path.as_str().cmp(path))
            .ok()
    }

    /// Indices of the edges at `depth` (1-based), i.e. the subtrees rooted there.
    pub fn at_depth(&self, depth: usize) -> impl Iterator<Item = usize> + '_ {
        self.edges
            .iter()
            .enumerate()
            .filter(move |(_, e)| e.path.len() == depth)
            .map(|(i, _)| i)
    }

    /// Per edge, the path from the start point to its end: the sum of the
    /// lengths (how far the end can reach) and the longest edge on it (the end
    /// is at least `max(0, 2·longest − sum)` from the start).
    pub fn path_reach(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.len();
        let (mut sum, mut longest) = (vec![0.0; n], vec![0.0f64; n]);
        for i in 0..n {
            let l = self.edges[i].length;
            (sum[i], longest[i]) = match self.parent(i) {
                Some(p) => (sum[p] + l, longest[p].max(l)),
                None => (l, l),
            };
        }
        (sum, longest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(p: &str) -> Edge {
        Edge {
            path: p.into(),
            length: 1.0,
            min: 0.0,
            max: 360.0,
        }
    }

    #[test]
    fn flat_depth_first_layout() {
        let t = Tree::from_edges(vec![
            e("R"),
            e("LR"),
            e("RL"),
            e("L"),
            e("LL"),
            e("RR"),
            e("LRL"),
        ]);
        let paths: Vec<_> = t.edges().iter().map(|e| e.path.as_str()).collect();
        assert_eq!(paths, ["L", "LL", "LR", "LRL", "R", "RL", "RR"]);
        assert_eq!(t.subtree(0), 0..4);
        assert_eq!(t.subtree(2), 2..4);
        assert_eq!(t.subtree(4), 4..7);
        assert_eq!(t.parent(3), Some(2));
        assert_eq!(t.parent(4), None);
        assert_eq!(t.children(2), [Some(3), None]);
        let leaves: Vec<_> = t
            .leaves()
            .iter()
            .map(|&i| t.edges()[i as usize].path.as_str())
            .collect();
        assert_eq!(leaves, ["LL", "LRL", "RL", "RR"]);
        assert_eq!(t.depth(), 3);
        assert_eq!(t.find("RL"), Some(5));
        assert_eq!(t.find("RLL"), None);
        assert_eq!(t.roots(), &[0, 4]);
    }

    #[test]
    fn free_joint_wraps() {
        let free = e("L");
        assert_eq!(free.clamp_angle(370.0), 10.0);
        assert_eq!(free.clamp_angle(-90.0), 270.0);
        assert!(free.clamp_angle(360.0) < 360.0);
        let lim = Edge {
            path: "L".into(),
            length: 1.0,
            min: -45.0,
            max: 45.0,
        };
        assert_eq!(lim.clamp_angle(50.0), 45.0);
        assert!(!lim.admits(46.0));
    }
}
