//! The construction's budget arithmetic: how many candidates a joint keeps,
//! how large a subsample fits a budget of pairs, and the memory a construction
//! holds at most (checked before a run starts).

use super::Cand;
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::tree::Tree;

/// Candidates one joint below the roots' children keeps, in a tree with `inner`
/// inner joints.
/// Whether a try with `beam` fits a subtree of `edges` edges: its sampled
/// directions (edges × beam × `circle_samples`) stay within `beam_candidates`.
pub(super) fn beam_fits(edges: usize, beam: usize) -> bool {
    edges as u64 * beam as u64 * LIMITS.circle_samples as u64 <= LIMITS.beam_candidates
}

pub(super) fn keep_per_joint(inner: u64) -> usize {
    ((LIMITS.max_stored / inner.max(1)) as usize).clamp(LIMITS.want, LIMITS.keep)
}

/// An upper bound of the bytes [`construct`] holds at once for `tree`: the
/// candidates of one root's subtree (kept below its children, and its
/// children's rounds), their start-circle matching, and the transient buffers
/// of one joint. A joint has at most two candidates per pair of its children's
/// options (32 per option for a joint with a single child), within the caps.
pub fn memory_bound(tree: &Tree) -> u64 {
    let n = tree.len();
    let inner = (0..n).filter(|&i| tree.leaf_index(i).is_none()).count() as u64;
    let keep = keep_per_joint(inner) as u64;
    let beam = LIMITS.beams[LIMITS.beams.len() - 1] as u64;
    let cand = std::mem::size_of::<Cand>() as u64;
    // Options of every edge's joint (1 for a leaf), children before parents.
    let mut options = vec![1u64; n];
    let mut stored = vec![0u64; n];
    let mut transient = 0u64;
    for e in (0..n).rev() {
        let kids: Vec<usize> = tree.children(e).into_iter().flatten().collect();
        let below: u64 = kids.iter().map(|&c| stored[c]).sum();
        let Some(parent) = tree.parent(e) else {
            // A root edge: its subtree's candidates, matched below.
            stored[e] = below;
            continue;
        };
        let top = tree.parent(parent).is_none();
        let (raw, cap) = match kids.as_slice() {
            [] => continue,
            [c] => (
                options[*c].saturating_mul(LIMITS.circle_samples as u64),
                beam,
            ),
            [c1, c2, ..] => {
                let raw = options[*c1].saturating_mul(options[*c2]).saturating_mul(2);
                (raw, if top { LIMITS.max_top as u64 } else { keep })
            }
        };
        let raw = raw.min(if top {
            LIMITS.max_top as u64
        } else {
            2 * LIMITS.joint_pairs
        });
        options[e] = raw.min(cap);
        transient = transient.max(raw * (cand + 16));
        stored[e] = options[e] * cand + below;
    }
    let per_root = tree
        .roots()
        .iter()
        .map(|&r| {
            let r = r as usize;
            // Matching: two start-circle points per option of each child, and their pairs.
            let matching: u64 = tree
                .children(r)
                .into_iter()
                .flatten()
                .map(|c| 2 * options[c] * (32 + 16))
                .sum();
            stored[r] + matching
        })
        .max()
        .unwrap_or(0);
    per_root + transient
}

/// Subsample sizes for pairing `n1` with `n2` options within `budget` pairs.
pub(super) fn subsample(n1: usize, n2: usize, budget: u64) -> (usize, usize) {
    if (n1 as u64) * (n2 as u64) <= budget {
        return (n1, n2);
    }
    let root = (budget as f64).sqrt() as usize;
    let (small, large) = (n1.min(n2), n1.max(n2));
    let (s_small, s_large) = if small <= root {
        (small, ((budget / small.max(1) as u64) as usize).min(large))
    } else {
        (root, root)
    };
    if n1 <= n2 {
        (s_small.max(1), s_large.max(1))
    } else {
        (s_large.max(1), s_small.max(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A joint keeps `max_stored / inner` candidates, never fewer than `want`
    /// nor more than `keep`: the edges of that rule, and just past them.
    #[test]
    fn a_joint_keeps_its_share_within_want_and_keep() {
        let (keep, want) = (LIMITS.keep as u64, LIMITS.want as u64);
        let at_keep = LIMITS.max_stored / keep;
        assert_eq!(keep_per_joint(at_keep) as u64, keep);
        assert_eq!(
            keep_per_joint(1) as u64,
            keep,
            "a small tree is capped at keep"
        );
        assert!((keep_per_joint(at_keep + 1) as u64) < keep);
        let at_want = LIMITS.max_stored / want;
        assert_eq!(keep_per_joint(at_want) as u64, want);
        assert_eq!(
            keep_per_joint(at_want * 10) as u64,
            want,
            "a huge tree keeps want"
        );
        assert_eq!(keep_per_joint(0) as u64, keep);
    }

    /// A subsample pairs at most `budget` pairs, all of them when they fit.
    #[test]
    fn a_subsample_stays_within_its_budget() {
        for budget in [1u64, 7, 64, 1_024, 262_144] {
            for n1 in [1usize, 2, 31, 1_000, 100_000] {
                for n2 in [1usize, 5, 64, 4_096] {
                    let (s1, s2) = subsample(n1, n2, budget);
                    assert!(s1 >= 1 && s1 <= n1 && s2 >= 1 && s2 <= n2);
                    if (n1 * n2) as u64 <= budget {
                        assert_eq!((s1, s2), (n1, n2));
                    } else {
                        assert!((s1 * s2) as u64 <= budget.max(1), "{n1}x{n2} in {budget}");
                    }
                }
            }
        }
    }
}
