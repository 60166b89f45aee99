//! A uniform grid over the obstacle segments, so that counting the obstacles an
//! edge meets costs about the same among 2,000 obstacles as among 100.

use super::segment::Segment;
use super::segment_segment::meet_within_boxes;

/// Below this many obstacles a plain scan beats the grid.
const BRUTE_FORCE_BELOW: usize = 24;

/// Obstacle segments indexed by a uniform grid (or scanned, when few).
#[derive(Debug, Clone)]
pub struct ObstacleIndex {
    segments: Vec<Segment>,
    epsilon: f64,
    grid: Option<Grid>,
    boxes: Boxes,
}

/// The obstacles' bounding boxes as columns, for the batch scan
/// ([`ObstacleIndex::scan_boxes`]): `min_x`, `min_y`, and `max_x + epsilon`,
/// `max_y + epsilon` (the same sums [`segments_meet`](super::segments_meet) rejects with).
#[derive(Debug, Clone, Default)]
pub struct Boxes {
    /// Smallest x of each obstacle.
    pub min_x: Vec<f64>,
    /// Smallest y of each obstacle.
    pub min_y: Vec<f64>,
    /// Largest x of each obstacle, plus epsilon.
    pub max_x_eps: Vec<f64>,
    /// Largest y of each obstacle, plus epsilon.
    pub max_y_eps: Vec<f64>,
    /// Length of each obstacle (`Segment::length`).
    pub length: Vec<f64>,
}

#[derive(Debug, Clone)]
struct Grid {
    x0: f64,
    y0: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell `c`.
    cell_start: Vec<u32>,
    items: Vec<u32>,
}

/// Per-caller scratch space: marks which obstacles were already tested for the
/// current edge, so an obstacle spanning several cells counts once.
#[derive(Debug, Clone, Default)]
pub struct IndexScratch {
    stamp: Vec<u32>,
    tick: u32,
}

impl ObstacleIndex {
    /// Index `segments`, counting contacts within `epsilon`.
    pub fn new(segments: Vec<Segment>, epsilon: f64) -> Self {
        let grid = if segments.len() >= BRUTE_FORCE_BELOW {
            Some(Grid::build(&segments, epsilon))
        } else {
            None
        };
        let mut boxes = Boxes::default();
        for s in &segments {
            let (x0, y0, x1, y1) = s.bbox();
            boxes.min_x.push(x0);
            boxes.min_y.push(y0);
            boxes.max_x_eps.push(x1 + epsilon);
            boxes.max_y_eps.push(y1 + epsilon);
            boxes.length.push(s.length());
        }
        ObstacleIndex {
            segments,
            epsilon,
            grid,
            boxes,
        }
    }

    /// [`segments_meet`](super::segments_meet)`(edge, obstacle o)`, with the obstacle's box and length
    /// taken from the columns and the edge's length computed at most once per
    /// edge (`edge_length`, NaN until needed): the same answer, to the last bit.
    #[inline(always)]
    fn meets(&self, edge: &Segment, o: usize, edge_length: &mut f64) -> bool {
        let b = &self.boxes;
        let (sx0, sy0, sx1, sy1) = edge.bbox();
        let eps = self.epsilon;
        if sx1 + eps < b.min_x[o]
            || b.max_x_eps[o] < sx0
            || sy1 + eps < b.min_y[o]
            || b.max_y_eps[o] < sy0
        {
            return false;
        }
        if edge_length.is_nan() {
            *edge_length = edge.length();
        }
        meet_within_boxes(edge, &self.segments[o], eps, *edge_length, b.length[o])
    }

    /// The obstacles' bounding boxes when the index scans every obstacle (few
    /// of them), `None` when it uses the grid.
    pub fn scan_boxes(&self) -> Option<&Boxes> {
        self.grid.is_none().then_some(&self.boxes)
    }

    /// The indexed segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The contact tolerance.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// A scratch buffer sized for this index.
    pub fn scratch(&self) -> IndexScratch {
        IndexScratch {
            stamp: vec![0; self.segments.len()],
            tick: 0,
        }
    }

    /// How many indexed segments the closed segment `edge` meets.
    #[inline]
    pub fn count_meeting(&self, edge: &Segment, scratch: &mut IndexScratch) -> u32 {
        let mut count = 0;
        self.visit_meeting(edge, scratch, |_| count += 1);
        count
    }

    /// The indexed segments (their indices in [`ObstacleIndex::segments`]) that
    /// the closed segment `edge` meets, appended to `out` in index order.
    pub fn meeting(&self, edge: &Segment, scratch: &mut IndexScratch, out: &mut Vec<usize>) {
        let from = out.len();
        self.visit_meeting(edge, scratch, |o| out.push(o));
        out[from..].sort_unstable();
    }

    /// Call `found` once for every indexed segment that `edge` meets.
    #[inline(always)]
    fn visit_meeting(
        &self,
        edge: &Segment,
        scratch: &mut IndexScratch,
        mut found: impl FnMut(usize),
    ) {
        match &self.grid {
            None => {
                let mut edge_length = f64::NAN;
                for o in 0..self.segments.len() {
                    if self.meets(edge, o, &mut edge_length) {
                        found(o);
                    }
                }
            }
            Some(g) => {
                if scratch.stamp.len() != self.segments.len() {
                    *scratch = self.scratch();
                }
                scratch.tick = scratch.tick.wrapping_add(1);
                if scratch.tick == 0 {
                    scratch.stamp.iter_mut().for_each(|s| *s = 0);
                    scratch.tick = 1;
                }
                let tick = scratch.tick;
                let mut edge_length = f64::NAN;
                let (cx0, cy0, cx1, cy1) = g.cell_range(edge, self.epsilon);
                // A slanted edge whose box spans several cells in both directions
                // passes through only some of them: skip the others.
                let slanted = cx1 > cx0 && cy1 > cy0;
                for cy in cy0..=cy1 {
                    for cx in cx0..=cx1 {
                        if slanted && !g.cell_touches(cx, cy, edge, self.epsilon) {
                            continue;
                        }
                        let c = cy * g.nx + cx;
                        let range = g.cell_start[c] as usize..g.cell_start[c + 1] as usize;
                        for &o in &g.items[range] {
                            let o = o as usize;
                            if scratch.stamp[o] != tick {
                                scratch.stamp[o] = tick;
                                if self.meets(edge, o, &mut edge_length) {
                                    found(o);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

impl Grid {
    fn build(segments: &[Segment], epsilon: f64) -> Grid {
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        let mut total_len = 0.0;
        for s in segments {
            let (a, b, c, d) = s.bbox();
            x0 = x0.min(a);
            y0 = y0.min(b);
            x1 = x1.max(c);
            y1 = y1.max(d);
            total_len += s.length();
        }
        let w = (x1 - x0).max(1e-9);
        let h = (y1 - y0).max(1e-9);
        // About two cells per segment, but cells no smaller than the mean segment.
        let n = segments.len() as f64;
        let mean_len = (total_len / n).max(1e-9);
        let by_count = (w * h / (2.0 * n)).sqrt();
        let cell = by_count.max(mean_len * 0.5).max(w.max(h) / 1024.0);
        let nx = ((w / cell).ceil() as usize).clamp(1, 1024);
        let ny = ((h / cell).ceil() as usize).clamp(1, 1024);
        let mut g = Grid {
            x0,
            y0,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            cell_start: vec![0; nx * ny + 1],
            items: Vec::new(),
        };
        // Two passes: count per cell, then fill (a CSR layout, no Vec per cell).
        for pass in 0..2 {
            let mut fill = if pass == 1 {
                g.cell_start.clone()
            } else {
                Vec::new()
            };
            if pass == 1 {
                g.items = vec![0; g.cell_start[nx * ny] as usize];
            }
            for (i, s) in segments.iter().enumerate() {
                let (cx0, cy0, cx1, cy1) = g.cell_range(s, epsilon);
                for cy in cy0..=cy1 {
                    for cx in cx0..=cx1 {
                        let c = cy * nx + cx;
                        if g.cell_touches(cx, cy, s, epsilon) {
                            if pass == 0 {
                                g.cell_start[c + 1] += 1;
                            } else {
                                g.items[fill[c] as usize] = i as u32;
                                fill[c] += 1;
                            }
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 0..nx * ny {
                    g.cell_start[c + 1] += g.cell_start[c];
                }
            }
        }
        g
    }

    /// The inclusive range of cells that the bounding box of `s` (grown by
    /// `epsilon`) covers, clamped to the grid.
    #[inline]
    fn cell_range(&self, s: &Segment, epsilon: f64) -> (usize, usize, usize, usize) {
        let (a, b, c, d) = s.bbox();
        let clamp_x =
            |v: f64| (((v - self.x0) * self.inv_cell).floor().max(0.0) as usize).min(self.nx - 1);
        let clamp_y =
            |v: f64| (((v - self.y0) * self.inv_cell).floor().max(0.0) as usize).min(self.ny - 1);
        (
            clamp_x(a - epsilon),
            clamp_y(b - epsilon),
            clamp_x(c + epsilon),
            clamp_y(d + epsilon),
        )
    }

    /// Whether segment `s` passes within reach of cell `(cx, cy)`: a cheap
    /// conservative test (the segment's line against the grown cell), so that long
    /// diagonal obstacles are not listed in every cell of their bounding box.
    fn cell_touches(&self, cx: usize, cy: usize, s: &Segment, epsilon: f64) -> bool {
        let cell = 1.0 / self.inv_cell;
        let margin = epsilon + cell * 1e-9;
        let (lx, ly) = (
            self.x0 + cx as f64 * cell - margin,
            self.y0 + cy as f64 * cell - margin,
        );
        let (hx, hy) = (lx + cell + 2.0 * margin, ly + cell + 2.0 * margin);
        let (dx, dy) = (s.b.x - s.a.x, s.b.y - s.a.y);
        let side = |x: f64, y: f64| dx * (y - s.a.y) - dy * (x - s.a.x);
        let c = [side(lx, ly), side(hx, ly), side(lx, hy), side(hx, hy)];
        let pos = c.iter().any(|&v| v >= 0.0);
        let neg = c.iter().any(|&v| v <= 0.0);
        pos && neg
    }
}

#[cfg(test)]
mod tests {
    use super::super::segments_meet;
    use super::*;

    #[test]
    fn grid_counts_like_a_scan() {
        let mut segs = Vec::new();
        let mut r = crate::rng::Rng::new(7);
        for _ in 0..300 {
            let (x, y) = (r.uniform(0.0, 50.0), r.uniform(0.0, 50.0));
            segs.push(Segment::from_coords(
                x,
                y,
                x + r.uniform(-3.0, 3.0),
                y + r.uniform(-3.0, 3.0),
            ));
        }
        // A few long ones crossing the whole board.
        segs.push(Segment::from_coords(0.0, 0.0, 50.0, 50.0));
        segs.push(Segment::from_coords(0.0, 25.0, 50.0, 25.0));
        let index = ObstacleIndex::new(segs.clone(), 1e-9);
        assert!(index.grid.is_some());
        let mut scratch = index.scratch();
        for _ in 0..2000 {
            let (x, y) = (r.uniform(-5.0, 55.0), r.uniform(-5.0, 55.0));
            let e = Segment::from_coords(x, y, x + r.uniform(-8.0, 8.0), y + r.uniform(-8.0, 8.0));
            let scan = segs.iter().filter(|o| segments_meet(&e, o, 1e-9)).count() as u32;
            assert_eq!(index.count_meeting(&e, &mut scratch), scan);
        }
    }
}
