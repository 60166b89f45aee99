//! Batch evaluation: a block of poses at once, laid out as columns (one lane per
//! pose), so the kinematics' sine and cosine and the obstacles' box tests run
//! across poses in vector registers. Scores and violation counts equal
//! [`Evaluator::evaluate`]'s to the last bit: every number is computed by the
//! same operations in the same order, only for many poses side by side.

use super::Evaluator;
use crate::angle::{sin_cos_deg, sin_cos_reduced, REDUCE_ABOVE};
use crate::geometry::{meet_within_boxes, IndexScratch, Point, Segment};
use crate::tree::NONE;

/// Most poses in one block: enough lanes for the vector loops, few enough that
/// a block's columns stay in the cache.
pub const LANES: usize = 64;

/// Most numbers per column array of a block (edges x lanes): a block of a
/// 65,534-edge tree has one lane, so its buffers stay a few megabytes.
const BLOCK_VALUES: usize = 1 << 15;

/// Reusable buffers of a batch evaluation (one per thread), edge-major columns.
#[derive(Debug, Clone)]
pub struct Block {
    lanes: usize,
    angles: Vec<f64>,
    dirs: Vec<f64>,
    xs: Vec<f64>,
    ys: Vec<f64>,
    cols: BoxColumns,
    scratch: IndexScratch,
}

/// One edge's bounding box in every lane (grown as `segments_meet` grows it),
/// which lanes' boxes meet the obstacle at hand, and the edge's length in each
/// lane once a full test needed it.
#[derive(Debug, Clone)]
struct BoxColumns {
    lo_x: [f64; LANES],
    lo_y: [f64; LANES],
    hi_x: [f64; LANES],
    hi_y: [f64; LANES],
    hit: [bool; LANES],
    length: [f64; LANES],
}

impl Block {
    /// Poses per block for this evaluator's tree.
    pub fn lanes(&self) -> usize {
        self.lanes
    }
}

impl Evaluator {
    /// Poses per block for this scenario's tree.
    pub fn block_lanes(&self) -> usize {
        (BLOCK_VALUES / self.scenario.tree.len().max(1)).clamp(1, LANES)
    }

    /// Buffers for [`Evaluator::evaluate_block`], sized for this scenario.
    pub fn block(&self) -> Block {
        let n = self.scenario.tree.len().max(1);
        let lanes = self.block_lanes();
        Block {
            lanes,
            angles: vec![0.0; n * lanes],
            dirs: vec![0.0; n * lanes],
            xs: vec![0.0; n * lanes],
            ys: vec![0.0; n * lanes],
            cols: BoxColumns {
                lo_x: [0.0; LANES],
                lo_y: [0.0; LANES],
                hi_x: [0.0; LANES],
                hi_y: [0.0; LANES],
                hit: [false; LANES],
                length: [f64::NAN; LANES],
            },
            scratch: self.index.scratch(),
        }
    }

    /// Scores and violation counts of up to `block.lanes()` poses, stored
    /// row-major in `angles` (one row of one angle per edge per pose), as
    /// [`Evaluator::evaluate`] gives them. `angles` must hold `scores.len()`
    /// rows and `violations` as many slots.
    pub fn evaluate_block(
        &self,
        angles: &[f64],
        scores: &mut [f64],
        violations: &mut [u32],
        b: &mut Block,
    ) {
        let tree = &self.scenario.tree;
        let n = tree.len();
        let m = scores.len();
        assert!(m <= b.lanes && angles.len() == n * m && violations.len() == m);
        let w = b.lanes;
        for (j, pose) in angles.chunks_exact(n).enumerate() {
            for (i, &a) in pose.iter().enumerate() {
                b.angles[i * w + j] = a;
            }
        }
        let parents = tree.parents_raw();
        let start = self.scenario.start;
        violations.fill(0);
        for (i, edge) in tree.edges().iter().enumerate() {
            let p = parents[i];
            let len = edge.length;
            let (dirs_before, dirs_rest) = b.dirs.split_at_mut(i * w);
            let (xs_before, xs_rest) = b.xs.split_at_mut(i * w);
            let (ys_before, ys_rest) = b.ys.split_at_mut(i * w);
            let (d, x, y) = (&mut dirs_rest[..m], &mut xs_rest[..m], &mut ys_rest[..m]);
            let a = &b.angles[i * w..i * w + m];
            if p == NONE {
                for (d, &a) in d.iter_mut().zip(a) {
                    *d = 0.0 + a;
                }
            } else {
                let pd = &dirs_before[p as usize * w..p as usize * w + m];
                for ((d, &a), &pd) in d.iter_mut().zip(a).zip(pd) {
                    *d = pd + a;
                }
            }
            let (ox, oy): (&[f64], &[f64]) = if p == NONE {
                (&[], &[])
            } else {
                let r = p as usize * w..p as usize * w + m;
                (&xs_before[r.clone()], &ys_before[r])
            };
            let largest = d.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
            if largest > REDUCE_ABOVE {
                place(d, ox, oy, start, len, x, y, sin_cos_deg);
            } else {
                place(d, ox, oy, start, len, x, y, sin_cos_reduced);
            }
            let origin = |j: usize| {
                if p == NONE {
                    start
                } else {
                    Point::new(ox[j], oy[j])
                }
            };
            if self.index.scan_boxes().is_some() {
                self.count_block(m, origin, x, y, violations, &mut b.cols);
            }
        }
        if self.index.scan_boxes().is_none() {
            // Through the grid pose by pose, as `evaluate` does: one pose's edges lie
            // close together, so the grid cells they visit stay in the cache.
            for (j, v) in violations.iter_mut().enumerate() {
                for (i, &p) in parents.iter().enumerate() {
                    let o = if p == NONE {
                        start
                    } else {
                        Point::new(b.xs[p as usize * w + j], b.ys[p as usize * w + j])
                    };
                    let seg = Segment::new(o, Point::new(b.xs[i * w + j], b.ys[i * w + j]));
                    *v += self.index.count_meeting(&seg, &mut b.scratch);
                }
            }
        }
        scores.fill(0.0);
        for (li, &leaf) in tree.leaves().iter().enumerate() {
            let t = self.scenario.targets[li];
            let r = leaf as usize * w..leaf as usize * w + m;
            for ((s, &x), &y) in scores.iter_mut().zip(&b.xs[r.clone()]).zip(&b.ys[r]) {
                *s += self.objective.leaf_score(Point::new(x, y).distance(t));
            }
        }
    }

    /// Add to `violations[j]` the obstacles that the edge from `origin(j)` to
    /// `(x[j], y[j])` meets, for every lane `j < m`, when the index scans every
    /// obstacle (few of them): the box rejection runs across the lanes.
    fn count_block(
        &self,
        m: usize,
        origin: impl Fn(usize) -> Point,
        x: &[f64],
        y: &[f64],
        violations: &mut [u32],
        cols: &mut BoxColumns,
    ) {
        let eps = self.index.epsilon();
        let segment = |j: usize| Segment::new(origin(j), Point::new(x[j], y[j]));
        let Some(boxes) = self.index.scan_boxes() else {
            return;
        };
        let BoxColumns {
            lo_x,
            lo_y,
            hi_x,
            hi_y,
            hit,
            length,
        } = cols;
        for j in 0..m {
            let o = origin(j);
            lo_x[j] = o.x.min(x[j]);
            lo_y[j] = o.y.min(y[j]);
            hi_x[j] = o.x.max(x[j]) + eps;
            hi_y[j] = o.y.max(y[j]) + eps;
            length[j] = f64::NAN;
        }
        let obstacles = self.index.segments();
        for (k, obstacle) in obstacles.iter().enumerate() {
            let (tx0, ty0) = (boxes.min_x[k], boxes.min_y[k]);
            let (tx1, ty1) = (boxes.max_x_eps[k], boxes.max_y_eps[k]);
            let mut any = false;
            for j in 0..m {
                // segments_meet's own rejection, for every lane at once.
                // (`|`, not `||`: no branch, so the loop runs in vector registers.)
                let h = !((hi_x[j] < tx0) | (tx1 < lo_x[j]) | (hi_y[j] < ty0) | (ty1 < lo_y[j]));
                hit[j] = h;
                any |= h;
            }
            if any {
                for j in 0..m {
                    if hit[j] {
                        let s = segment(j);
                        // The edge's length once per edge and lane (NaN: not yet needed).
                        if length[j].is_nan() {
                            length[j] = s.length();
                        }
                        if meet_within_boxes(&s, obstacle, eps, length[j], boxes.length[k]) {
                            violations[j] += 1;
                        }
                    }
                }
            }
        }
    }
}

/// End points `(x, y)` of one edge in every lane: its origin (`ox`, `oy`, or
/// `start` for a root edge, given empty columns) plus `len` along direction `d`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn place(
    d: &[f64],
    ox: &[f64],
    oy: &[f64],
    start: Point,
    len: f64,
    x: &mut [f64],
    y: &mut [f64],
    sin_cos: impl Fn(f64) -> (f64, f64),
) {
    if ox.is_empty() {
        for ((&d, x), y) in d.iter().zip(x.iter_mut()).zip(y.iter_mut()) {
            let (s, c) = sin_cos(d);
            *x = start.x + len * s;
            *y = start.y + len * c;
        }
    } else {
        for ((((&d, x), y), &ox), &oy) in
            d.iter().zip(x.iter_mut()).zip(y.iter_mut()).zip(ox).zip(oy)
        {
            let (s, c) = sin_cos(d);
            *x = ox + len * s;
            *y = oy + len * c;
        }
    }
}
