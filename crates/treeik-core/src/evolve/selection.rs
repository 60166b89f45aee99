//! Survivor selection, IDEA-style: the feasible and the infeasible compete in
//! separate groups; at most `N - floor(alpha * N)` feasible survive, the best
//! infeasible fill the rest, and if either group runs short the other fills in,
//! so the population always keeps its size N (the original could shrink).

use super::config::Config;
use super::individual::Individual;
use super::registry::{self, Entry};
use crate::error::Result;

/// A survivor selection.
pub trait Selection: Send + Sync {
    /// The registry name.
    fn name(&self) -> &'static str;
    /// Share of the places reserved for infeasible individuals.
    fn infeasible_share(&self) -> f64;
    /// Order the infeasible individuals best first.
    fn rank_infeasible(&self, infeasible: &mut Vec<Individual>);
}

/// Keep `n` of `merged` with `sel`'s own infeasible share (see [`select`]).
pub fn survivors(sel: &dyn Selection, merged: Vec<Individual>, n: usize) -> Vec<Individual> {
    select(sel, merged, n, sel.infeasible_share())
}

/// How a selection is built from the run's parameters.
pub type Build = fn(&Config) -> Box<dyn Selection>;

/// Every selection, in the order the CLI and GUI list them.
pub const REGISTRY: &[Entry<Build>] = &[
    Entry {
        name: "idea",
        aliases: &["seed"],
        help: "the report's IDEA selection: infeasible survivors ranked by score, then violations",
        build: |c| Box::new(Idea::new(c)),
    },
    Entry {
        name: "idea-ranked",
        aliases: &[],
        help: "Ray et al.'s IDEA: infeasible survivors ranked by non-dominated sorting on (score, violations), then crowding",
        build: |c| Box::new(IdeaRanked::new(c)),
    },
];

/// Every selection's name, as the CLI, config JSON and GUI spell it.
pub fn names() -> Vec<&'static str> {
    registry::names(REGISTRY)
}

/// The registered name of the selection called `name` (or an alias of it).
pub fn canonical(name: &str) -> Result<&'static str> {
    Ok(registry::find(REGISTRY, "selection", "selection", name)?.name)
}

/// The selection called `name` (or an alias), built with `config`'s
/// `infeasible_share`, or an error listing the valid names.
pub fn by_name(name: &str, config: &Config) -> Result<Box<dyn Selection>> {
    Ok((registry::find(REGISTRY, "selection", "selection", name)?.build)(config))
}

/// Keep `n` of `merged` with at most `floor(infeasible_share * n)` infeasible
/// places reserved; returns the survivors sorted best first (score, then violations).
pub fn select(
    sel: &dyn Selection,
    merged: Vec<Individual>,
    n: usize,
    infeasible_share: f64,
) -> Vec<Individual> {
    let (mut feasible, mut infeasible): (Vec<_>, Vec<_>) =
        merged.into_iter().partition(|i| i.feasible());
    feasible.sort_by(|a, b| a.cmp_score(b));
    sel.rank_infeasible(&mut infeasible);
    let reserved = ((infeasible_share * n as f64).floor() as usize).min(n);
    let mut keep_f = feasible.len().min(n - reserved);
    let keep_i = infeasible.len().min(n - keep_f);
    keep_f = feasible.len().min(n - keep_i);
    feasible.truncate(keep_f);
    infeasible.truncate(keep_i);
    feasible.extend(infeasible);
    feasible.sort_by(|a, b| a.cmp_score(b));
    feasible
}

/// The report's selection: infeasible ranked by score, then violations.
#[derive(Debug, Clone)]
pub struct Idea {
    /// Share of the places reserved for infeasible individuals.
    pub infeasible_share: f64,
}

impl Idea {
    /// Built from the run's `infeasible_share`.
    pub fn new(config: &Config) -> Idea {
        Idea {
            infeasible_share: config.infeasible_share,
        }
    }
}

impl Selection for Idea {
    fn name(&self) -> &'static str {
        "idea"
    }
    fn infeasible_share(&self) -> f64 {
        self.infeasible_share
    }
    fn rank_infeasible(&self, infeasible: &mut Vec<Individual>) {
        infeasible.sort_by(|a, b| a.cmp_score(b));
    }
}

/// Ray et al.'s IDEA: infeasible ranked by non-dominated sorting on
/// (score, violations), then by crowding distance within a front.
#[derive(Debug, Clone)]
pub struct IdeaRanked {
    /// Share of the places reserved for infeasible individuals.
    pub infeasible_share: f64,
}

impl IdeaRanked {
    /// Built from the run's `infeasible_share`.
    pub fn new(config: &Config) -> IdeaRanked {
        IdeaRanked {
            infeasible_share: config.infeasible_share,
        }
    }
}

impl Selection for IdeaRanked {
    fn name(&self) -> &'static str {
        "idea-ranked"
    }
    fn infeasible_share(&self) -> f64 {
        self.infeasible_share
    }

    fn rank_infeasible(&self, infeasible: &mut Vec<Individual>) {
        let n = infeasible.len();
        if n == 0 {
            return;
        }
        let objs: Vec<(f64, f64)> = infeasible
            .iter()
            .map(|i| (i.score, i.violations as f64))
            .collect();
        let fronts = non_dominated_fronts(&objs);
        let mut key: Vec<(usize, f64)> = vec![(0, 0.0); n];
        for (f, front) in fronts.iter().enumerate() {
            let crowd = crowding_distance(&objs, front);
            for (k, &i) in front.iter().enumerate() {
                key[i] = (f, crowd[k]);
            }
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| {
            key[a]
                .0
                .cmp(&key[b].0)
                .then(key[b].1.total_cmp(&key[a].1))
                .then(infeasible[a].cmp_score(&infeasible[b]))
        });
        let mut taken: Vec<Option<Individual>> =
            std::mem::take(infeasible).into_iter().map(Some).collect();
        *infeasible = order
            .into_iter()
            .map(|i| taken[i].take().expect("each index once"))
            .collect();
    }
}

/// Fronts of non-dominated sorting (minimising both objectives), best first.
pub fn non_dominated_fronts(objs: &[(f64, f64)]) -> Vec<Vec<usize>> {
    // Two objectives: sort by the first (then second); a point is dominated by an
    // earlier one iff that one's second objective is no larger. Assign each point
    // the first front whose last member does not dominate it (binary search).
    let mut order: Vec<usize> = (0..objs.len()).collect();
    order.sort_by(|&a, &b| {
        objs[a]
            .0
            .total_cmp(&objs[b].0)
            .then(objs[a].1.total_cmp(&objs[b].1))
    });
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    let dominates =
        |a: (f64, f64), b: (f64, f64)| a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1);
    for i in order {
        let p = objs[i];
        let (mut lo, mut hi) = (0, fronts.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            let last = *fronts[mid].last().expect("fronts are not empty");
            if dominates(objs[last], p) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        if lo == fronts.len() {
            fronts.push(vec![i]);
        } else {
            fronts[lo].push(i);
        }
    }
    fronts
}

/// Crowding distance of each member of `front` (infinite at the extremes).
pub fn crowding_distance(objs: &[(f64, f64)], front: &[usize]) -> Vec<f64> {
    let m = front.len();
    let mut dist = vec![0.0; m];
    if m <= 2 {
        return vec![f64::INFINITY; m];
    }
    for k in 0..2 {
        let get = |i: usize| {
            if k == 0 {
                objs[front[i]].0
            } else {
                objs[front[i]].1
            }
        };
        let mut idx: Vec<usize> = (0..m).collect();
        idx.sort_by(|&a, &b| get(a).total_cmp(&get(b)));
        let span = get(idx[m - 1]) - get(idx[0]);
        dist[idx[0]] = f64::INFINITY;
        dist[idx[m - 1]] = f64::INFINITY;
        if span > 0.0 {
            for w in 1..m - 1 {
                dist[idx[w]] += (get(idx[w + 1]) - get(idx[w - 1])) / span;
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ind(score: f64, violations: u32) -> Individual {
        Individual {
            angles: vec![score],
            score,
            violations,
            max_distance: score,
            subtree_score: vec![score],
            subtree_violations: vec![violations],
        }
    }

    #[test]
    fn keeps_size_and_cap() {
        let merged: Vec<_> = (0..10)
            .map(|i| ind(i as f64, 0))
            .chain((0..10).map(|i| ind(i as f64 - 0.5, 1 + i)))
            .collect();
        let out = select(
            &Idea {
                infeasible_share: 0.3,
            },
            merged,
            10,
            0.3,
        );
        assert_eq!(out.len(), 10);
        assert_eq!(out.iter().filter(|i| !i.feasible()).count(), 3);
        assert_eq!(
            out.iter()
                .filter(|i| i.feasible())
                .map(|i| i.score)
                .fold(f64::MAX, f64::min),
            0.0
        );
    }

    #[test]
    fn fills_from_the_other_group() {
        let only_infeasible: Vec<_> = (0..8).map(|i| ind(i as f64, 2)).collect();
        assert_eq!(
            select(
                &Idea {
                    infeasible_share: 0.1
                },
                only_infeasible,
                5,
                0.1
            )
            .len(),
            5
        );
        let only_feasible: Vec<_> = (0..8).map(|i| ind(i as f64, 0)).collect();
        assert_eq!(
            select(
                &IdeaRanked {
                    infeasible_share: 0.5
                },
                only_feasible,
                5,
                0.5
            )
            .len(),
            5
        );
    }

    #[test]
    fn fronts_are_non_dominated() {
        let objs = [(1.0, 5.0), (2.0, 2.0), (3.0, 1.0), (2.5, 2.5), (4.0, 4.0)];
        let f = non_dominated_fronts(&objs);
        let mut first = f[0].clone();
        first.sort();
        assert_eq!(first, vec![0, 1, 2]);
        assert_eq!(f[1], vec![3]);
        assert_eq!(f[2], vec![4]);
    }
}
