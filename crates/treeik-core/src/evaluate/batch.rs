//! Batch evaluation: a block of poses at once, laid out as columns (one lane per
//! pose), so the kinematics' sine and cosine and the obstacles' box tests run
//! across poses in vector registers. Scores and violation counts equal
//! [`Evaluator::evaluate`]'s to the last bit: every number is computed by the
//! same operations in the same order, only for many poses side by side.

use super::{Evaluator, Objective};
use crate::angle::{sin_cos_deg, sin_cos_reduced, REDUCE_ABOVE};
use crate::geometry::{hypot_lanes, meet_within_boxes, IndexScratch, Point, Segment};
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
    dirs: Vec<f64>,
    xs: Vec<f64>,
    ys: Vec<f64>,
    cols: BoxColumns,
    scratch: IndexScratch,
}

/// One edge's bounding box in every lane (grown as `segments_meet` grows it),
/// which lanes' boxes meet the obstacle at hand (1) or not (0), its length in each lane once a full test needs it (or each leaf's distance
/// to its target), and the differences those come from.
#[derive(Debug, Clone)]
struct BoxColumns {
    lo_x: [f64; LANES],
    lo_y: [f64; LANES],
    hi_x: [f64; LANES],
    hi_y: [f64; LANES],
    hit: [u8; LANES],
    length: [f64; LANES],
    dx: [f64; LANES],
    dy: [f64; LANES],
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
            dirs: vec![0.0; n * lanes],
            xs: vec![0.0; n * lanes],
            ys: vec![0.0; n * lanes],
            cols: BoxColumns {
                lo_x: [0.0; LANES],
                lo_y: [0.0; LANES],
                hi_x: [0.0; LANES],
                hi_y: [0.0; LANES],
                hit: [0; LANES],
                length: [0.0; LANES],
                dx: [0.0; LANES],
                dy: [0.0; LANES],
            },
            scratch: self.index.scratch(),
        }
    }

    /// Scores and violation counts of up to `block.lanes()` poses, stored
    /// row-major in `angles` (one row of one angle per edge per pose), as
    /// [`Evaluator::evaluate`] gives them. `angles` must hold `scores.len()`
    /// rows and `violations` as many slots.
    ///
    /// On an x86-64 processor with AVX2 the same code runs compiled for it (four
    /// lanes to a vector register instead of two); the operations are the same,
    /// so are the results, to the last bit.
    pub fn evaluate_block(
        &self,
        angles: &[f64],
        scores: &mut [f64],
        violations: &mut [u32],
        b: &mut Block,
    ) {
        let n = self.scenario.tree.len();
        let m = scores.len();
        assert!(m <= b.lanes && angles.len() == n * m && violations.len() == m);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2, checked just above.
            unsafe { self.block_avx2(angles, scores, violations, b) };
            return;
        }
        self.block_portable(angles, scores, violations, b);
    }

    /// [`Evaluator::block_portable`] compiled for AVX2.
    ///
    /// # Safety
    /// The processor must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn block_avx2(
        &self,
        angles: &[f64],
        scores: &mut [f64],
        violations: &mut [u32],
        b: &mut Block,
    ) {
        self.block_portable(angles, scores, violations, b);
    }

    /// The kernel of [`Evaluator::evaluate_block`], inlined into each
    /// instruction set's copy.
    #[inline(always)]
    fn block_portable(
        &self,
        angles: &[f64],
        scores: &mut [f64],
        violations: &mut [u32],
        b: &mut Block,
    ) {
        let tree = &self.scenario.tree;
        let n = tree.len();
        let m = scores.len();
        let w = b.lanes;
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
            // This edge's angle in every pose: column i of the rows.
            let a = angles[i..].iter().step_by(n);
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
            if self.index.scan_boxes().is_some() {
                self.count_block(ox, oy, start, x, y, violations, &mut b.cols);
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
        let BoxColumns { dx, dy, length, .. } = &mut b.cols;
        let (dx, dy, dist) = (&mut dx[..m], &mut dy[..m], &mut length[..m]);
        for (li, &leaf) in tree.leaves().iter().enumerate() {
            let t = self.scenario.targets[li];
            let r = leaf as usize * w..leaf as usize * w + m;
            // `Point::distance`'s differences and hypot, lane by lane.
            for (((dx, dy), &x), &y) in dx
                .iter_mut()
                .zip(dy.iter_mut())
                .zip(&b.xs[r.clone()])
                .zip(&b.ys[r])
            {
                *dx = x - t.x;
                *dy = y - t.y;
            }
            hypot_lanes(dx, dy, dist);
            match self.objective {
                Objective::Linear => {
                    for (s, &d) in scores.iter_mut().zip(dist.iter()) {
                        *s += d;
                    }
                }
                Objective::Squared => {
                    for (s, &d) in scores.iter_mut().zip(dist.iter()) {
                        *s += d * d;
                    }
                }
            }
        }
    }

    /// Add to `violations[j]` the obstacles that the edge from its origin
    /// (`ox[j]`, `oy[j]`, or `start` for a root edge, given empty columns) to
    /// `(x[j], y[j])` meets, for every lane, when the index scans every obstacle
    /// (few of them): the box rejection runs across the lanes, and the lanes'
    /// edge lengths are computed together once some box is met.
    #[inline(always)]
    // Lane loops index several columns at once.
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    fn count_block(
        &self,
        ox: &[f64],
        oy: &[f64],
        start: Point,
        x: &[f64],
        y: &[f64],
        violations: &mut [u32],
        cols: &mut BoxColumns,
    ) {
        let m = x.len();
        let eps = self.index.epsilon();
        let Some(boxes) = self.index.scan_boxes() else {
            return;
        };
        let root = ox.is_empty();
        let origin = |j: usize| {
            if root {
                start
            } else {
                Point::new(ox[j], oy[j])
            }
        };
        let BoxColumns {
            lo_x,
            lo_y,
            hi_x,
            hi_y,
            hit,
            length,
            dx,
            dy,
        } = cols;
        let (lo_x, lo_y, hi_x, hi_y) = (
            &mut lo_x[..m],
            &mut lo_y[..m],
            &mut hi_x[..m],
            &mut hi_y[..m],
        );
        // `Segment::bbox` of (origin, end), grown by epsilon as `segments_meet` grows it.
        if root {
            for j in 0..m {
                lo_x[j] = start.x.min(x[j]);
                lo_y[j] = start.y.min(y[j]);
                hi_x[j] = start.x.max(x[j]) + eps;
                hi_y[j] = start.y.max(y[j]) + eps;
            }
        } else {
            let (ox, oy) = (&ox[..m], &oy[..m]);
            for j in 0..m {
                lo_x[j] = ox[j].min(x[j]);
                lo_y[j] = oy[j].min(y[j]);
                hi_x[j] = ox[j].max(x[j]) + eps;
                hi_y[j] = oy[j].max(y[j]) + eps;
            }
        }
        let mut have_lengths = false;
        let obstacles = self.index.segments();
        for (k, obstacle) in obstacles.iter().enumerate() {
            let (tx0, ty0) = (boxes.min_x[k], boxes.min_y[k]);
            let (tx1, ty1) = (boxes.max_x_eps[k], boxes.max_y_eps[k]);
            // segments_meet's own rejection, for every lane at once.
            // (`|`, not `||`: no branch, so the loop runs in vector registers.)
            let meets =
                |j: usize| !((hi_x[j] < tx0) | (tx1 < lo_x[j]) | (hi_y[j] < ty0) | (ty1 < lo_y[j]));
            let mut any = 0u8;
            for j in 0..m {
                let h = meets(j) as u8;
                hit[j] = h;
                any |= h;
            }
            if any == 0 {
                continue;
            }
            if !have_lengths {
                // `Segment::length` of every lane's edge, once per edge.
                let (dx, dy, length) = (&mut dx[..m], &mut dy[..m], &mut length[..m]);
                if root {
                    for j in 0..m {
                        dx[j] = start.x - x[j];
                        dy[j] = start.y - y[j];
                    }
                } else {
                    for j in 0..m {
                        dx[j] = ox[j] - x[j];
                        dy[j] = oy[j] - y[j];
                    }
                }
                hypot_lanes(dx, dy, length);
                have_lengths = true;
            }
            // The full test for the lanes whose boxes meet, eight lanes to a mask word
            // (flags past lane m are left from earlier edges: masked off).
            for c in 0..m.div_ceil(8) {
                let flags: [u8; 8] = hit[c * 8..c * 8 + 8].try_into().expect("eight flags");
                let valid = if m - c * 8 >= 8 {
                    0xff
                } else {
                    (1 << (m - c * 8)) - 1
                };
                let mut bits = lane_bits(flags) & valid;
                while bits != 0 {
                    let j = c * 8 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let s = Segment::new(origin(j), Point::new(x[j], y[j]));
                    if meet_within_boxes(&s, obstacle, eps, length[j], boxes.length[k]) {
                        violations[j] += 1;
                    }
                }
            }
        }
    }
}

/// Eight flags (0 or 1, one byte each) as the low bits of a word: bit `j` is
/// `flags[j]`.
#[inline(always)]
fn lane_bits(flags: [u8; 8]) -> u32 {
    // Each byte's 0 or 1 lands on its own bit of the top byte; no carries.
    (u64::from_le_bytes(flags).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32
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

#[cfg(test)]
mod tests {
    use super::lane_bits;

    #[test]
    fn lane_bits_sets_one_bit_per_flag() {
        assert_eq!(lane_bits([0; 8]), 0);
        assert_eq!(lane_bits([1; 8]), 0xff);
        assert_eq!(lane_bits([1, 0, 0, 1, 1, 0, 0, 0]), 0b11001);
        for v in 0..256u32 {
            let flags: [u8; 8] = std::array::from_fn(|j| (v >> j & 1) as u8);
            assert_eq!(lane_bits(flags), v);
        }
    }
}
