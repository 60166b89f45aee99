//! Crossover operators, registered by name. Both share the report's scheme: a
//! sample of `tournament` parents is drawn, the child starts as a copy of a
//! random member, and every listed subtree is rebuilt from the sample by the
//! operator's own rule ([`Crossover::subtree`]).

mod best_child;
mod random_child;

pub use best_child::BestChild;
pub use random_child::RandomChild;

use super::config::Config;
use super::individual::Individual;
use super::registry::{self, Entry};
use super::OperatorContext;
use crate::angle::shortest_difference;
use crate::error::Result;
use crate::rng::Rng;
use crate::tree::Edge;
use std::ops::Range;

/// A crossover operator.
pub trait Crossover: Send + Sync {
    /// The registry name.
    fn name(&self) -> &'static str;

    /// Rebuild the subtree `range` (rooted at edge `range.start`) of `child` from
    /// the sample.
    fn subtree(
        &self,
        child: &mut Vec<f64>,
        parents: &Parents<'_>,
        range: Range<usize>,
        rng: &mut Rng,
        ctx: &mut OperatorContext<'_>,
    );
}

/// The parents a subtree is made from.
pub struct Parents<'a> {
    /// The whole population.
    pub population: &'a [Individual],
    /// Indices of the sampled parents.
    pub sample: &'a [usize],
    /// The sample's best member on the subtree being made.
    pub best: usize,
}

/// How a crossover is built from the run's parameters.
pub type Build = fn(&Config) -> Box<dyn Crossover>;

/// Every crossover, in the order the CLI and GUI list them.
pub const REGISTRY: &[Entry<Build>] = &[
    Entry {
        name: "random-child",
        aliases: &[],
        help: "per crossed subtree: with probability direct_inheritance a copy of the sample's best on it, else one of the two blends",
        build: |c| Box::new(RandomChild::new(c)),
    },
    Entry {
        name: "best-child",
        aliases: &[],
        help: "per crossed subtree: both blends are made and evaluated, the better kept",
        build: |_| Box::new(BestChild),
    },
];

/// Every crossover's name, as the CLI, config JSON and GUI spell it.
pub fn names() -> Vec<&'static str> {
    registry::names(REGISTRY)
}

/// The registered name of the crossover called `name` (or an alias of it).
pub fn canonical(name: &str) -> Result<&'static str> {
    Ok(registry::find(REGISTRY, "crossover", "crossover", name)?.name)
}

/// The crossover called `name`, built with `config`'s parameters, or an error
/// listing the valid names.
pub fn by_name(name: &str, config: &Config) -> Result<Box<dyn Crossover>> {
    Ok((registry::find(REGISTRY, "crossover", "crossover", name)?.build)(config))
}

/// Make one child: the shared scheme of both operators. A sample of
/// `tournament` parents is drawn from `population`; the child starts as a copy
/// of a random member and every subtree rooted at an edge of `subtrees` is
/// rebuilt by `op`.
#[allow(clippy::too_many_arguments)]
pub fn make_child(
    op: &dyn Crossover,
    population: &[Individual],
    subtrees: &[usize],
    tournament: usize,
    rng: &mut Rng,
    sample_buf: &mut Vec<usize>,
    ctx: &mut OperatorContext<'_>,
) -> Vec<f64> {
    rng.sample_into(population.len(), tournament, sample_buf);
    let sample: &[usize] = sample_buf;
    let mut child = population[sample[rng.below(sample.len())]].angles.clone();
    for &r in subtrees {
        let best = *sample
            .iter()
            .min_by(|&&a, &&b| population[a].cmp_subtree(&population[b], r).then(a.cmp(&b)))
            .expect("sample is not empty");
        let range = ctx.problem.tree().subtree(r);
        op.subtree(
            &mut child,
            &Parents {
                population,
                sample,
                best,
            },
            range,
            rng,
            ctx,
        );
    }
    child
}

impl Parents<'_> {
    /// The report's blend parents and weight: a1 = the best on the subtree, a2 =
    /// a random other member of the sample, beta uniform in [0, 1) (drawn in that order).
    pub fn blend_pair(&self, rng: &mut Rng) -> (&[f64], &[f64], f64) {
        let a1 = &self.population[self.best].angles;
        let a2 = &self.population[other_than(self.sample, self.best, rng)].angles;
        (a1, a2, rng.unit())
    }
}

/// A random member of `sample` other than `best` (the sample has >= 2 members).
pub(crate) fn other_than(sample: &[usize], best: usize, rng: &mut Rng) -> usize {
    loop {
        let c = sample[rng.below(sample.len())];
        if c != best || sample.iter().all(|&s| s == best) {
            return c;
        }
    }
}

/// The report's blend, angle by angle over `range`:
/// `c1 = (a1 + a2 + beta (a1 - a2)) / 2` (`first`), `c2 = (a1 + a2 + beta (a2 - a1)) / 2`.
/// Free joints blend along the shorter arc (the original averaged 350 and 10 into
/// 180), so the child lies between its parents on the circle.
pub fn blend(
    out: &mut [f64],
    a1: &[f64],
    a2: &[f64],
    beta: f64,
    first: bool,
    edges: &[Edge],
    range: Range<usize>,
) {
    let w = if first {
        (1.0 + beta) / 2.0
    } else {
        (1.0 - beta) / 2.0
    };
    for j in range {
        let e = &edges[j];
        out[j] = if e.is_free() {
            e.clamp_angle(a2[j] + w * shortest_difference(a2[j], a1[j]))
        } else {
            e.clamp_angle(a2[j] + w * (a1[j] - a2[j]))
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free(p: &str) -> Edge {
        Edge {
            path: p.into(),
            length: 1.0,
            min: 0.0,
            max: 360.0,
        }
    }

    #[test]
    fn blend_formulas() {
        let edges = [Edge {
            path: "L".into(),
            length: 1.0,
            min: -90.0,
            max: 90.0,
        }];
        let mut out = [0.0];
        blend(&mut out, &[40.0], &[10.0], 0.5, true, &edges, 0..1);
        assert!((out[0] - (40.0 + 10.0 + 0.5 * 30.0) / 2.0).abs() < 1e-12);
        blend(&mut out, &[40.0], &[10.0], 0.5, false, &edges, 0..1);
        assert!((out[0] - (40.0 + 10.0 + 0.5 * -30.0) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn blend_crosses_the_seam_the_short_way() {
        let edges = [free("L")];
        let mut out = [0.0];
        blend(&mut out, &[350.0], &[10.0], 0.0, true, &edges, 0..1);
        assert!(
            out[0].abs() < 1e-12 || (out[0] - 360.0).abs() < 1e-12,
            "{}",
            out[0]
        );
        blend(&mut out, &[350.0], &[10.0], 1.0, true, &edges, 0..1);
        assert!((out[0] - 350.0).abs() < 1e-12);
        blend(&mut out, &[350.0], &[10.0], 0.5, false, &edges, 0..1);
        assert!((out[0] - 5.0).abs() < 1e-12, "{}", out[0]);
    }
}
