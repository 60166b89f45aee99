//! The spread order of a joint's candidates: every prefix of it is spread over
//! the plane (what a beam or a budget keeps of them).

use crate::geometry::Point;

/// A splitmix64 step: a deterministic scramble of grid cells.
#[inline]
fn scramble(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// An order of `points` in which every prefix is spread over the plane: the
/// points' bounding box is cut into about `cells` cells, visited round-robin
/// in a scrambled (deterministic) order, so stretched and folded
/// configurations both survive any cut. (A beam that kept only the most
/// comfortable reach lost the nearly straight chains.)
///
/// The order is by (member number within the cell, scrambled cell, index).
/// Where the box's grid of cells is small (it is, unless the box is degenerate),
/// the members are counted into that grid and only the occupied cells are
/// sorted; otherwise the points are sorted by cell ([`spread_order_sorted`]).
/// Both give the same order.
pub(super) fn spread_order(points: impl Iterator<Item = Point> + Clone, cells: usize) -> Vec<u32> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut n = 0;
    for p in points.clone() {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
        n += 1;
    }
    if n == 0 {
        return Vec::new();
    }
    let h = (((x1 - x0).max(1e-9) * (y1 - y0).max(1e-9)) / cells.max(1) as f64)
        .sqrt()
        .max(1e-12);
    let (nx, ny) = (((x1 - x0) / h) as u64 + 1, ((y1 - y0) / h) as u64 + 1);
    if nx.saturating_mul(ny) > 4 * n as u64 + 1024 {
        return spread_order_sorted(points, (x0, y0), h);
    }
    let (nx, ny) = (nx as usize, ny as usize);
    // The cell of every point (row-major in the grid), and each cell's members.
    let cell: Vec<u32> = points
        .map(|p| {
            let kx = (((p.x - x0) / h) as usize).min(nx - 1);
            let ky = (((p.y - y0) / h) as usize).min(ny - 1);
            (kx * ny + ky) as u32
        })
        .collect();
    let mut count = vec![0u32; nx * ny];
    for &c in &cell {
        count[c as usize] += 1;
    }
    // Occupied cells by scrambled key (distinct cells have distinct keys, as
    // their coordinates are below 2^32): the round-robin's order of cells.
    let mut occupied: Vec<(u64, u32)> = count
        .iter()
        .enumerate()
        .filter(|(_, &k)| k > 0)
        .map(|(c, _)| {
            let (kx, ky) = ((c / ny) as u64, (c % ny) as u64);
            (scramble(kx.wrapping_mul(0x1_0000_0001) ^ ky), c as u32)
        })
        .collect();
    occupied.sort_unstable();
    // Each cell's members in index order, cells in that order.
    let mut first = vec![0u32; nx * ny];
    let mut at = 0u32;
    for &(_, c) in &occupied {
        first[c as usize] = at;
        at += count[c as usize];
    }
    let starts: Vec<u32> = occupied.iter().map(|&(_, c)| first[c as usize]).collect();
    let mut members = vec![0u32; n];
    for (i, &c) in cell.iter().enumerate() {
        let slot = &mut first[c as usize];
        members[*slot as usize] = i as u32;
        *slot += 1;
    }
    // Round-robin: member 0 of every cell in order, then member 1, ...
    let mut out = Vec::with_capacity(n);
    let mut live: Vec<(u32, u32)> = occupied
        .iter()
        .zip(&starts)
        .map(|(&(_, c), &s)| (s, s + count[c as usize]))
        .collect();
    while !live.is_empty() {
        live.retain_mut(|(next, end)| {
            out.push(members[*next as usize]);
            *next += 1;
            next < end
        });
    }
    out
}

/// [`spread_order`] by sorting the points by cell (any box): cells of side `h`
/// from `origin`.
fn spread_order_sorted(
    points: impl Iterator<Item = Point>,
    (x0, y0): (f64, f64),
    h: f64,
) -> Vec<u32> {
    // (cell rank, scrambled cell, index): sort by cell, number the members, then
    // sort by (member number, cell) for the round-robin.
    let mut keyed: Vec<(u64, u32, u32)> = points
        .enumerate()
        .map(|(i, p)| {
            let kx = ((p.x - x0) / h) as u64;
            let ky = ((p.y - y0) / h) as u64;
            (scramble(kx.wrapping_mul(0x1_0000_0001) ^ ky), 0, i as u32)
        })
        .collect();
    keyed.sort_unstable_by_key(|k| (k.0, k.2));
    let mut rank = 0;
    let mut per_rank: Vec<u32> = Vec::new();
    for i in 0..keyed.len() {
        rank = if i > 0 && keyed[i].0 == keyed[i - 1].0 {
            rank + 1
        } else {
            0
        };
        keyed[i].1 = rank;
        if per_rank.len() <= rank as usize {
            per_rank.push(0);
        }
        per_rank[rank as usize] += 1;
    }
    // The order by (member number, cell, index): a counting sort by member number,
    // as the members of each number already come in (cell, index) order.
    let mut start: Vec<u32> = Vec::with_capacity(per_rank.len());
    let mut at = 0;
    for &c in &per_rank {
        start.push(at);
        at += c;
    }
    let mut out = vec![0u32; keyed.len()];
    for k in &keyed {
        let slot = &mut start[k.1 as usize];
        out[*slot as usize] = k.2;
        *slot += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    /// The order as the two sorts gave it before the counting sort replaced the second.
    fn two_sorts(points: &[Point], cells: usize) -> Vec<u32> {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in points {
            (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
        }
        let h = (((x1 - x0).max(1e-9) * (y1 - y0).max(1e-9)) / cells.max(1) as f64)
            .sqrt()
            .max(1e-12);
        let mut keyed: Vec<(u64, u32, u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (kx, ky) = (((p.x - x0) / h) as u64, ((p.y - y0) / h) as u64);
                (scramble(kx.wrapping_mul(0x1_0000_0001) ^ ky), 0, i as u32)
            })
            .collect();
        keyed.sort_unstable_by_key(|k| (k.0, k.2));
        for i in 0..keyed.len() {
            keyed[i].1 = if i > 0 && keyed[i].0 == keyed[i - 1].0 {
                keyed[i - 1].1 + 1
            } else {
                0
            };
        }
        keyed.sort_unstable_by_key(|k| (k.1, k.0, k.2));
        keyed.into_iter().map(|k| k.2).collect()
    }

    #[test]
    fn spread_order_is_the_round_robin_over_cells() {
        let mut r = crate::rng::Rng::new(11);
        for n in [0usize, 1, 2, 7, 100, 2_000] {
            for cells in [1usize, 3, 16, 500] {
                // Clustered points, so cells hold many members and some hold one.
                let points: Vec<Point> = (0..n)
                    .map(|i| {
                        let c = (i % 5) as f64 * 10.0;
                        Point::new(c + r.uniform(0.0, 2.0), c * 0.5 + r.uniform(0.0, 0.5))
                    })
                    .collect();
                let fast = spread_order(points.iter().copied(), cells);
                assert_eq!(fast, two_sorts(&points, cells), "{n} points, {cells} cells");
                let mut seen = fast.clone();
                seen.sort_unstable();
                assert_eq!(seen, (0..n as u32).collect::<Vec<_>>());
            }
        }
    }

    /// Points on a line (a box of zero height: far more cells than points,
    /// sorted instead of counted), on a line but one, and repeated points:
    /// the same order as the two sorts.
    #[test]
    fn spread_order_of_degenerate_boxes_is_the_round_robin_too() {
        let mut r = crate::rng::Rng::new(5);
        for n in [1usize, 2, 50, 3_000] {
            let line: Vec<Point> = (0..n)
                .map(|_| Point::new(r.uniform(0.0, 100.0), 7.0))
                .collect();
            let mut nearly = line.clone();
            nearly[n / 2].y += 1e-6;
            let same: Vec<Point> = (0..n).map(|i| Point::new((i % 3) as f64, 1.0)).collect();
            for points in [&line, &nearly, &same] {
                for cells in [1usize, 25, 400] {
                    let order = spread_order(points.iter().copied(), cells);
                    assert_eq!(order, two_sorts(points, cells), "{n} points, {cells} cells");
                }
            }
        }
    }
}
