//! The state of a run that every strategy shares: the population (best first),
//! the generation, the evaluations, the seconds stepped and the history.

use super::individual::Individual;
use super::stats::Statistics;
use crate::tree::Tree;

/// What a run has reached.
#[derive(Debug, Clone, Default)]
pub struct State {
    /// The population, best first (lower score, then fewer violations).
    pub population: Vec<Individual>,
    /// Generations stepped.
    pub generation: u64,
    /// Evaluations so far (the engine copies them from the [`super::Problem`]).
    pub evaluations: u64,
    /// Seconds spent stepping.
    pub seconds: f64,
    /// Statistics of every generation (generation 0 first).
    pub history: Vec<Statistics>,
}

impl State {
    /// Sort the population best first.
    pub fn sort(&mut self) {
        self.population.sort_by(|a, b| a.cmp_score(b));
    }

    /// The individual with the lowest score (feasible or not).
    pub fn best(&self) -> &Individual {
        &self.population[0]
    }

    /// The feasible individual with the lowest score, if any.
    pub fn best_feasible(&self) -> Option<&Individual> {
        self.population.iter().find(|i| i.feasible())
    }

    /// Whether the best feasible individual has every leaf within `target_distance`.
    pub fn solved(&self, target_distance: f64) -> bool {
        self.best_feasible()
            .is_some_and(|i| i.max_distance <= target_distance)
    }

    /// Statistics of the current population.
    pub fn statistics(&self, tree: &Tree) -> Statistics {
        Statistics::of(
            &self.population,
            tree,
            self.generation,
            self.evaluations,
            self.seconds,
        )
    }
}
