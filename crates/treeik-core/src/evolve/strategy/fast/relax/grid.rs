//! Where no exact pose exists: the best pose over a grid of joint positions,
//! by dynamic programming from the leaves to the root.
//!
//! Given where an edge starts, its subtree's best score does not depend on the
//! rest of the limb (edges do not collide with each other, only with
//! obstacles). So, on a grid of positions laid over the board, each edge gets a
//! table: for an edge starting at a grid point, the lowest score its subtree
//! can reach, over [`Grid::directions`] directions of the edge (a leaf also
//! tries the direction of its target), counting only directions whose segment
//! meets no obstacle. An edge's table reads its children's tables where it
//! ends (bilinear between grid points), so one pass from the leaves to the
//! root ranks every way round the obstacles at once — where the construction
//! and the evolution see one basin at a time. The pose is then read from the
//! root down at the real positions, with the joint limits applied, and the
//! caller polishes it.
//!
//! The tables relax two things, so their scores are estimates: joint limits
//! below the root are applied only when the pose is read, and positions
//! between grid points are interpolated. Only the positions an edge can start
//! from (its parent path's reach annulus) get a table entry. Work: edges ×
//! grid points × directions, about half a second for a 254-edge tree on one
//! core; memory: one `f32` table per edge.

use crate::angle::sin_cos_deg;
use crate::evaluate::Scene;
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::geometry::{IndexScratch, Point, Segment};
use rayon::prelude::*;

/// The grid and the directions of one dynamic programme.
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    /// Directions tried per edge and grid point.
    pub directions: usize,
    /// Share of a spacing (0..1) by which the grid and the directions are
    /// shifted: another phase gives other positions and directions.
    pub phase: f64,
}

struct Layout {
    origin: Point,
    h: f64,
    nx: usize,
    ny: usize,
}

impl Layout {
    fn point(&self, c: usize) -> Point {
        let (i, j) = (c % self.nx, c / self.nx);
        Point::new(
            self.origin.x + i as f64 * self.h,
            self.origin.y + j as f64 * self.h,
        )
    }

    /// The table's value at `q`: bilinear between the four grid points around
    /// it, the nearest one's where some of them have none; infinite outside.
    fn lookup(&self, table: &[f32], q: Point) -> f64 {
        let fx = (q.x - self.origin.x) / self.h;
        let fy = (q.y - self.origin.y) / self.h;
        if !(fx >= 0.0 && fy >= 0.0) || fx > (self.nx - 1) as f64 || fy > (self.ny - 1) as f64 {
            return f64::INFINITY;
        }
        let (i, j) = (
            (fx as usize).min(self.nx - 2),
            (fy as usize).min(self.ny - 2),
        );
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let at = |a: usize, b: usize| f64::from(table[b * self.nx + a]);
        let (v00, v10, v01, v11) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
        if v00.is_finite() && v10.is_finite() && v01.is_finite() && v11.is_finite() {
            let lo = v00 + (v10 - v00) * tx;
            let hi = v01 + (v11 - v01) * tx;
            lo + (hi - lo) * ty
        } else {
            let (a, b) = (i + usize::from(tx >= 0.5), j + usize::from(ty >= 0.5));
            at(a, b)
        }
    }
}

/// The cheapest of `costs` (cost, the edge's end, the caller's tag for the
/// direction) whose segment from `p` to that end meets no obstacle, trying
/// them cheapest first.
fn best_clear(
    ev: Scene<'_>,
    p: Point,
    costs: &mut [(f64, Point, f64)],
    scratch: &mut IndexScratch,
) -> Option<(f64, Point, f64)> {
    let mut rest = &mut costs[..];
    while !rest.is_empty() {
        let (k, _) = rest
            .iter()
            .enumerate()
            .fold((0, f64::INFINITY), |(bk, bc), (k, c)| {
                if c.0 < bc {
                    (k, c.0)
                } else {
                    (bk, bc)
                }
            });
        let cand = rest[k];
        if !cand.0.is_finite() {
            return None;
        }
        if ev.index().count_meeting(&Segment::new(p, cand.1), scratch) == 0 {
            return Some(cand);
        }
        let last = rest.len() - 1;
        rest.swap(k, last);
        rest = &mut rest[..last];
    }
    None
}

/// The pose the grid programme finds for the scenario of `scene` (one angle per
/// edge; `fallback`'s angle where no direction is clear), or `None` if
/// `cancel` fired. Runs in rayon's current pool.
pub fn grid_pose(
    scene: Scene<'_>,
    fallback: &[f64],
    grid: Grid,
    cancel: &(dyn Fn() -> bool + Sync),
) -> Option<Vec<f64>> {
    let ev = scene;
    let sc = ev.scenario();
    let tree = &sc.tree;
    let edges = tree.edges();
    let n = edges.len();
    let objective = ev.objective();
    // The grid covers the board (and the start and targets, for boards without walls).
    let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, sc.width, sc.height);
    for p in sc.targets.iter().chain([&sc.start]) {
        (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
    }
    // About LIMITS.grid_points points, and at most LIMITS.grid_side along a side (a long thin board).
    let h = ((x1 - x0) * (y1 - y0) / LIMITS.grid_points as f64)
        .sqrt()
        .max((x1 - x0).max(y1 - y0) / LIMITS.grid_side as f64);
    if !(h.is_finite() && h > 0.0) {
        return Some(fallback.to_vec());
    }
    let layout = Layout {
        origin: Point::new(x0 - grid.phase * h, y0 - grid.phase * h),
        h,
        nx: ((x1 - x0) / h).ceil() as usize + 2,
        ny: ((y1 - y0) / h).ceil() as usize + 2,
    };
    let cells = layout.nx * layout.ny;
    let k = grid.directions.max(4);
    let step = 360.0 / k as f64;
    let units: Vec<Point> = (0..k)
        .map(|i| {
            let (s, c) = sin_cos_deg((i as f64 + grid.phase) * 360.0 / k as f64);
            Point::new(s, c)
        })
        .collect();
    let (reach, longest) = tree.path_reach();
    let start = sc.start;
    // One table per edge below a root (a root starts at the start point), and
    // for every edge the sum of its children's tables (what the edge reads
    // where it ends; a child's own table is dropped once its parent's sum is made).
    let mut tables: Vec<Vec<f32>> = vec![Vec::new(); n];
    let mut sums: Vec<Vec<f32>> = vec![Vec::new(); n];
    // Children come after their parents in depth-first order: fill from the back.
    for e in (0..n).rev() {
        if cancel() {
            return None;
        }
        sums[e] = children_sum(tree, &mut tables, e);
        let Some(parent) = tree.parent(e) else {
            continue;
        };
        let (hi, lo) = (
            reach[parent] + h,
            (2.0 * longest[parent] - reach[parent]).max(0.0) - h,
        );
        let len = edges[e].length;
        let target = tree.leaf_index(e).map(|li| sc.targets[li]);
        let mut table = vec![f32::INFINITY; cells];
        let (layout, units, below) = (&layout, &units, &sums[e]);
        table.par_chunks_mut(layout.nx).enumerate().for_each_init(
            || (ev.index().scratch(), Vec::with_capacity(k + 1)),
            |(scratch, costs), (j, row)| {
                for (i, slot) in row.iter_mut().enumerate() {
                    let p = layout.point(j * layout.nx + i);
                    let d = (p.x - start.x).hypot(p.y - start.y);
                    if d > hi || d < lo {
                        continue;
                    }
                    if let Some(t) = target {
                        // A leaf's best direction is straight at its target; the
                        // others matter only where an obstacle is in the way.
                        let v = Point::new(t.x - p.x, t.y - p.y);
                        let dv = v.x.hypot(v.y);
                        if dv > 1e-12 {
                            let q = Point::new(p.x + len * v.x / dv, p.y + len * v.y / dv);
                            if ev.index().count_meeting(&Segment::new(p, q), scratch) == 0 {
                                *slot = objective.leaf_score((dv - len).abs()) as f32;
                                continue;
                            }
                        }
                    }
                    costs.clear();
                    for (i, u) in units.iter().enumerate() {
                        let q = Point::new(p.x + len * u.x, p.y + len * u.y);
                        costs.push((end_cost(layout, below, target, objective, q), q, i as f64));
                    }
                    if let Some(best) = best_clear(ev, p, costs, scratch) {
                        // Between the directions: a third of a step to either side.
                        let mut value = best.0;
                        for off in [-1.0 / 3.0, 1.0 / 3.0] {
                            let (s, c) = sin_cos_deg((best.2 + off + grid.phase) * step);
                            let q = Point::new(p.x + len * s, p.y + len * c);
                            let v = end_cost(layout, below, target, objective, q);
                            if v < value
                                && ev.index().count_meeting(&Segment::new(p, q), scratch) == 0
                            {
                                value = v;
                            }
                        }
                        *slot = value as f32;
                    }
                }
            },
        );
        tables[e] = table;
    }
    // Read the pose from the root down, at the real positions.
    let mut angles = fallback.to_vec();
    let mut dirs = vec![0.0f64; n];
    let mut ends = vec![start; n];
    let mut scratch = ev.index().scratch();
    let mut costs: Vec<(f64, Point, f64)> = Vec::with_capacity(LIMITS.read_directions + 1);
    for e in 0..n {
        if cancel() {
            return None;
        }
        let (p, base) = match tree.parent(e) {
            Some(q) => (ends[q], dirs[q]),
            None => (start, 0.0),
        };
        let edge = &edges[e];
        let target = tree.leaf_index(e).map(|li| sc.targets[li]);
        let below = &sums[e];
        costs.clear();
        // Free joints: LIMITS.read_directions around; limited ones: as many from min to max.
        let (span, steps, last) = if edge.is_free() {
            (360.0, LIMITS.read_directions, LIMITS.read_directions - 1)
        } else {
            (
                edge.max - edge.min,
                LIMITS.read_directions - 1,
                LIMITS.read_directions - 1,
            )
        };
        let push = |rel: f64, costs: &mut Vec<(f64, Point, f64)>| {
            let (s, c) = sin_cos_deg(base + rel);
            let q = Point::new(p.x + edge.length * s, p.y + edge.length * c);
            costs.push((end_cost(&layout, below, target, objective, q), q, rel));
        };
        for i in 0..=last {
            push(edge.min + span * i as f64 / steps as f64, &mut costs);
        }
        if let Some(t) = target {
            let toward = (t.x - p.x).atan2(t.y - p.y).to_degrees() - base;
            push(edge.clamp_angle(toward), &mut costs);
        }
        if let Some(best) = best_clear(ev, p, &mut costs, &mut scratch) {
            angles[e] = edge.clamp_angle(best.2);
        }
        dirs[e] = base + angles[e];
        let (s, c) = sin_cos_deg(dirs[e]);
        ends[e] = Point::new(p.x + edge.length * s, p.y + edge.length * c);
    }
    Some(angles)
}

/// The sum of the tables of `e`'s children, point by point (the bilinear
/// value of a sum is the sum of the bilinear values), or an empty table for a
/// leaf; the children's tables are taken (only their parent reads them).
fn children_sum(tree: &crate::tree::Tree, tables: &mut [Vec<f32>], e: usize) -> Vec<f32> {
    match tree.children(e) {
        [Some(a), Some(b)] => {
            let tb = std::mem::take(&mut tables[b]);
            let mut ta = std::mem::take(&mut tables[a]);
            ta.iter_mut().zip(&tb).for_each(|(x, y)| *x += y);
            ta
        }
        [Some(a), None] | [None, Some(a)] => std::mem::take(&mut tables[a]),
        [None, None] => Vec::new(),
    }
}

/// The score of a subtree whose edge ends at `q`: its children's summed
/// table there (`below`), or a leaf's score.
fn end_cost(
    layout: &Layout,
    below: &[f32],
    target: Option<Point>,
    objective: crate::evaluate::Objective,
    q: Point,
) -> f64 {
    match target {
        Some(t) => objective.leaf_score((t.x - q.x).hypot(t.y - q.y)),
        None => layout.lookup(below, q),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::{Evaluator, Objective};
    use crate::scenario::Scenario;
    use std::sync::Arc;

    const UNREACHABLE: &str = include_str!("../../../../../../../scenarios/unreachable.txt");

    fn evaluator(text: &str) -> Evaluator {
        let sc = Scenario::parse(text, "test").unwrap();
        Evaluator::new(Arc::new(sc), Objective::Linear, true)
    }

    fn score(ev: &Evaluator, angles: &[f64]) -> (u32, f64) {
        let e = ev.try_evaluate(angles).unwrap();
        (e.violations, e.score)
    }

    fn spec(phase: f64) -> Grid {
        Grid {
            directions: LIMITS.grid_directions,
            phase,
        }
    }

    /// A leaf edge whose straight way to a target out of reach is blocked: the
    /// pose passes the obstacle's end, as close as the limb allows (the best
    /// clear direction ends 3.0067 from the target).
    #[test]
    fn a_blocked_leaf_goes_round_the_obstacle() {
        let ev = evaluator("10\n10\n5 1\n5 6\nL 3 0 360\n4 2.5 6 2.5\n");
        let pose = grid_pose(ev.scene(), &[0.0], spec(0.0), &|| false).unwrap();
        let (violations, d) = score(&ev, &pose);
        assert_eq!(violations, 0);
        let best = {
            let (s, c) = sin_cos_deg(1.0f64.atan2(1.5).to_degrees());
            (5.0 + 3.0 * s - 5.0).hypot(1.0 + 3.0 * c - 6.0)
        };
        assert!(d >= best - 1e-9 && d <= best + 0.03, "{d} vs {best}");
    }

    /// A two-edge chain round a wall, against a brute force over both angles
    /// (1 degree steps): the grid's pose is clear and about as close.
    #[test]
    fn a_chain_matches_a_brute_force() {
        let ev = evaluator(
            "10\n10\n5 1\n5 7.5\nL 2 0 360\nLL 2.5 0 360\n3.5 2.2 6.5 2.2\n5.5 4.5 8 4.5\n",
        );
        let pose = grid_pose(ev.scene(), &[0.0, 0.0], spec(0.0), &|| false).unwrap();
        let (violations, d) = score(&ev, &pose);
        assert_eq!(violations, 0);
        let mut brute = f64::INFINITY;
        for a in 0..360 {
            for b in 0..360 {
                let (v, s) = score(&ev, &[f64::from(a), f64::from(b)]);
                if v == 0 {
                    brute = brute.min(s);
                }
            }
        }
        assert!(brute.is_finite());
        assert!(d <= brute * 1.02 + 0.02, "grid {d} vs brute force {brute}");
    }

    /// The same pose from any number of threads, another one for another phase.
    #[test]
    fn deterministic_for_any_thread_count() {
        let ev = evaluator(UNREACHABLE);
        let fallback = vec![0.0; ev.scenario().tree.len()];
        let run = |threads: usize, phase: f64| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| grid_pose(ev.scene(), &fallback, spec(phase), &|| false).unwrap())
        };
        let one = run(1, 0.0);
        assert_eq!(one, run(3, 0.0));
        assert_ne!(one, run(1, 0.5));
        let (violations, s) = score(&ev, &one);
        assert_eq!(violations, 0);
        // The file's bound is 3.5703 and the fast preset's best 4.5735
        // (docs/algorithm.md); the grid's raw, unpolished pose is near that.
        assert!(s < 4.5735 * 1.25, "{s}");
    }

    /// The programme asks `cancel` once per edge while it fills the tables and
    /// once per edge it reads, and stops at the first `true`.
    #[test]
    fn a_cancel_stops_it_between_edges() {
        let ev = evaluator(UNREACHABLE);
        let n = ev.scenario().tree.len();
        let fallback = vec![0.0; n];
        let looks = std::sync::atomic::AtomicUsize::new(0);
        let count = || {
            looks.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            false
        };
        grid_pose(ev.scene(), &fallback, spec(0.0), &count).unwrap();
        assert_eq!(looks.into_inner(), 2 * n);
        let looks = std::sync::atomic::AtomicUsize::new(0);
        let third = || looks.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= 2;
        assert!(grid_pose(ev.scene(), &fallback, spec(0.0), &third).is_none());
        assert_eq!(looks.into_inner(), 3);
    }

    /// A long, thin board gets at most LIMITS.grid_side points along its long side.
    #[test]
    fn a_thin_board_keeps_the_grid_small() {
        let ev = evaluator("0.000001\n100\n0 1\n0 50\nL 30 0 360\nLL 30 0 360\n");
        let pose = grid_pose(ev.scene(), &[0.0, 0.0], spec(0.0), &|| false).unwrap();
        assert_eq!(pose.len(), 2);
    }
}
