//! The scenario: board, start point, targets, the limb's tree and obstacles.

mod parse;
mod read;
mod write;

pub(crate) use parse::{number, prologue};
pub use parse::{parse_bytes, parse_file};
pub(crate) use read::read_regular;

use crate::geometry::{Point, Segment};
use crate::tree::Tree;

/// Documented bounds on what a scenario may hold; inputs beyond them are
/// refused before they can exhaust time or memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest file accepted, in bytes.
    pub max_file_bytes: u64,
    /// Most edges.
    pub max_edges: usize,
    /// Most targets (= leaves).
    pub max_targets: usize,
    /// Most obstacle segments (walls not counted).
    pub max_obstacles: usize,
    /// Largest magnitude of any number in the file (board size, coordinates,
    /// lengths, angles): every one must lie within `[-max_magnitude, max_magnitude]`,
    /// so that sums and squares of them stay finite.
    pub max_magnitude: f64,
}

impl Limits {
    /// The limits treeik applies by default: 64 MiB, 65,536 edges and targets,
    /// 100,000 obstacles, numbers within ±1e9.
    pub const DEFAULT: Limits = Limits {
        max_file_bytes: 64 * 1024 * 1024,
        max_edges: 65_536,
        max_targets: 65_536,
        max_obstacles: 100_000,
        max_magnitude: 1e9,
    };
}

impl Default for Limits {
    fn default() -> Self {
        Limits::DEFAULT
    }
}

/// A parsed, validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Where it came from (a file path or `<string>`).
    pub name: String,
    /// Board width.
    pub width: f64,
    /// Board height.
    pub height: f64,
    /// The fixed start point of the limb.
    pub start: Point,
    /// One target per leaf, in left-to-right leaf order.
    pub targets: Vec<Point>,
    /// The limb.
    pub tree: Tree,
    /// Obstacle segments from the file (the walls are not listed here).
    pub obstacles: Vec<Segment>,
}

impl Scenario {
    /// The scenario's length scale: the larger of the board's sides and the
    /// longest path of edges from the start, at least 1. Tolerances that must
    /// mean the same on any board are multiples of it.
    pub fn scale(&self) -> f64 {
        self.width.max(self.height).max(self.tree.reach()).max(1.0)
    }

    /// Parse scenario text; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> crate::Result<Scenario> {
        Ok(parse_bytes(text.as_bytes(), name, &Limits::DEFAULT)?)
    }

    /// A scenario from its parts, checked as a scenario file is (the errors
    /// name `name` and the line of the written text). `edges` may come in any order.
    pub fn from_parts(
        name: &str,
        width: f64,
        height: f64,
        start: Point,
        targets: Vec<Point>,
        edges: Vec<crate::tree::Edge>,
        obstacles: Vec<Segment>,
    ) -> crate::Result<Scenario> {
        // Built unchecked, written and read back: one set of checks for files and parts.
        let raw = Scenario {
            name: name.into(),
            width,
            height,
            start,
            targets,
            tree: Tree::from_edges_unordered_unchecked(edges),
            obstacles,
        };
        let text = raw.to_text_with_header(&[]);
        Ok(parse_bytes(text.as_bytes(), name, &Limits::DEFAULT)?)
    }

    /// Read and parse a scenario file.
    pub fn load(path: impl AsRef<std::path::Path>) -> crate::Result<Scenario> {
        parse_file(path.as_ref(), &Limits::DEFAULT)
    }

    /// Number of edges (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.tree.len()
    }

    /// The four borders of the board as segments (top, right, bottom, left).
    pub fn walls(&self) -> [Segment; 4] {
        let (w, h) = (self.width, self.height);
        [
            Segment::from_coords(0.0, 0.0, w, 0.0),
            Segment::from_coords(w, 0.0, w, h),
            Segment::from_coords(w, h, 0.0, h),
            Segment::from_coords(0.0, h, 0.0, 0.0),
        ]
    }

    /// Sum of the edge lengths on the path from the start to each leaf: no pose
    /// reaches a target farther from the start than this.
    pub fn reach(&self) -> Vec<f64> {
        let t = &self.tree;
        let mut along = vec![0.0; t.len()];
        for i in 0..t.len() {
            along[i] = t.edges()[i].length + t.parent(i).map_or(0.0, |p| along[p]);
        }
        t.leaves().iter().map(|&l| along[l as usize]).collect()
    }

    /// The leaves whose target is farther from the start than the path's reach.
    pub fn unreachable_targets(&self) -> Vec<usize> {
        self.reach()
            .iter()
            .zip(&self.targets)
            .enumerate()
            .filter(|(_, (r, t))| self.start.distance(**t) > **r + 1e-9)
            .map(|(i, _)| i)
            .collect()
    }

    /// The same scenario with start, targets and obstacles moved by `(dx, dy)`.
    /// The board (and so the walls) stays where it is: compare evaluations with
    /// walls off, or move within a board large enough to keep everything clear of them.
    pub fn translated(&self, dx: f64, dy: f64) -> Scenario {
        let mv = |p: Point| Point::new(p.x + dx, p.y + dy);
        Scenario {
            name: self.name.clone(),
            width: self.width,
            height: self.height,
            start: mv(self.start),
            targets: self.targets.iter().map(|&p| mv(p)).collect(),
            tree: self.tree.clone(),
            obstacles: self
                .obstacles
                .iter()
                .map(|s| s.translated(dx, dy))
                .collect(),
        }
    }
}
