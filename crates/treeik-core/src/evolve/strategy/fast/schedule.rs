//! The restart schedule: what a restart constructs after the population is
//! redrawn, by restart number (0 for the first). The rule, read in order:
//!
//! 1. **Grid** (where the schedule runs the grid programme: a tree of at most
//!    `LIMITS.grid_max_edges` edges with no exact pose): restart 0, then
//!    restarts 8, 16, 32, 64, ... (the powers of two from 8; each costs about
//!    as much as many generations). Restart `2^m` shifts the grid by point
//!    `m + 1` of the golden-ratio sequence ([`spread`]), restart 0 by point 32.
//! 2. **Split** (trees of at most `LIMITS.split_max_edges` edges): every odd
//!    restart, `2j + 1`, splits the root subtrees with their directions
//!    shifted by point `j` of the sequence.
//! 3. **Blend**: every other restart constructs for targets the share
//!    `LIMITS.blends[n mod 4]` of the way from the best pose's leaf ends.
//!
//! Each grid or split restart so falls between the earlier ones' positions
//! and directions. The test below shows the first entries.

use super::limits::LIMITS;

/// What one restart constructs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Construction {
    /// The grid programme, its grid and directions shifted by `phase` (a share of a spacing).
    Grid {
        /// Shift, in [0, 1).
        phase: f64,
    },
    /// Root subtrees built in pieces, their root directions shifted by `phase`.
    Split {
        /// Shift, in [0, 1).
        phase: f64,
    },
    /// A construction for targets `share` of the way from the best pose's leaf ends.
    Blend {
        /// Share of the way, in (0, 1).
        share: f64,
    },
}

/// The schedule of one run: which constructions its tree allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    /// Whether restarts may run the grid programme.
    pub grid: bool,
    /// Whether restarts may split the root subtrees.
    pub split: bool,
}

/// Point `k` of the golden-ratio sequence, `k·φ mod 1` with `φ = 0.618...`:
/// successive points spread evenly over [0, 1), each between earlier ones.
pub fn spread(k: u32) -> f64 {
    (f64::from(k) * 0.618_033_988_749_895).fract()
}

/// The point of the golden-ratio sequence a grid restart uses, or `None` if
/// restart `n` is not a grid restart (rule 1 of the module's).
fn grid_point(n: u32) -> Option<u32> {
    match n {
        0 => Some(32),
        8.. if n.is_power_of_two() => Some(n.ilog2() + 1),
        _ => None,
    }
}

/// The number `j` of an odd restart `n = 2j + 1`, or `None` for an even one.
fn odd_turn(n: u32) -> Option<u32> {
    (!n.is_multiple_of(2)).then_some(n / 2)
}

impl Schedule {
    /// What restart number `n` constructs.
    pub fn construction(&self, n: u32) -> Construction {
        if let (true, Some(k)) = (self.grid, grid_point(n)) {
            return Construction::Grid { phase: spread(k) };
        }
        if let (true, Some(j)) = (self.split, odd_turn(n)) {
            return Construction::Split { phase: spread(j) };
        }
        Construction::Blend {
            share: LIMITS.blends[n as usize % LIMITS.blends.len()],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The schedule as the strategy first wrote it (bit arithmetic), kept as the reference.
    fn bit_rule(s: Schedule, restarts: u32) -> Construction {
        let golden = |k: u32| (f64::from(k) * 0.618_033_988_749_895).fract();
        let grid_restart = restarts == 0 || (restarts >= 8 && restarts.is_power_of_two());
        if s.grid && grid_restart {
            let k = restarts.count_ones() + restarts.trailing_zeros();
            Construction::Grid { phase: golden(k) }
        } else if restarts % 2 == 1 && s.split {
            Construction::Split {
                phase: golden(restarts / 2),
            }
        } else {
            Construction::Blend {
                share: LIMITS.blends[restarts as usize % LIMITS.blends.len()],
            }
        }
    }

    const ALL: [Schedule; 4] = [
        Schedule {
            grid: true,
            split: true,
        },
        Schedule {
            grid: true,
            split: false,
        },
        Schedule {
            grid: false,
            split: true,
        },
        Schedule {
            grid: false,
            split: false,
        },
    ];

    #[test]
    fn the_rule_is_the_old_bit_arithmetic_for_the_first_10000_restarts_and_the_last() {
        for s in ALL {
            let far = (u32::MAX - 100..=u32::MAX).chain([1 << 31, 1 << 30]);
            for n in (0..10_000).chain(far) {
                assert_eq!(s.construction(n), bit_rule(s, n), "{s:?} restart {n}");
            }
        }
    }

    #[test]
    fn the_first_restarts_of_a_small_tree_with_no_exact_pose() {
        use Construction::{Blend, Grid, Split};
        let s = Schedule {
            grid: true,
            split: true,
        };
        let want = [
            Grid { phase: spread(32) },
            Split { phase: spread(0) },
            Blend { share: 0.95 },
            Split { phase: spread(1) },
            Blend { share: 0.5 },
            Split { phase: spread(2) },
            Blend { share: 0.95 },
            Split { phase: spread(3) },
            Grid { phase: spread(4) },
            Split { phase: spread(4) },
            Blend { share: 0.95 },
            Split { phase: spread(5) },
            Blend { share: 0.5 },
        ];
        for (n, w) in want.iter().enumerate() {
            assert_eq!(s.construction(n as u32), *w, "restart {n}");
        }
        assert_eq!(s.construction(16), Grid { phase: spread(5) });
        assert_eq!(s.construction(32), Grid { phase: spread(6) });
        assert_eq!(s.construction(24), Blend { share: 0.5 });
    }

    #[test]
    fn a_large_tree_only_blends_in_turn() {
        let s = Schedule {
            grid: false,
            split: false,
        };
        let shares: Vec<Construction> = (0..6).map(|n| s.construction(n)).collect();
        let want = [0.5, 0.8, 0.95, 0.3, 0.5, 0.8].map(|share| Construction::Blend { share });
        assert_eq!(shares, want);
    }

    #[test]
    fn the_sequence_spreads_over_the_unit_interval() {
        let points: Vec<f64> = (0..64).map(spread).collect();
        assert!(points.iter().all(|&p| (0.0..1.0).contains(&p)));
        let mut sorted = points.clone();
        sorted.sort_by(f64::total_cmp);
        // Three-gap theorem: 64 points leave gaps of at most three lengths, none wide.
        let widest = sorted.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        assert!(widest < 3.0 / 64.0, "{widest}");
    }
}
