//! Every tracking planner, by name.

use super::planner::Planner;
use crate::error::Result;
use crate::evolve::registry::{self, Entry};

/// How a planner is built.
pub type Build = fn() -> Box<dyn Planner>;

/// Every tracking planner.
pub const REGISTRY: &[Entry<Build>] = &[
    Entry {
        name: "restart",
        aliases: &[],
        help: "construct every frame from scratch (the fast strategy's construction and polish), held to the continuity contract",
        build: || Box::new(super::restart::Restart),
    },
    Entry {
        name: "warm",
        aliases: &[],
        help: "polish the previous frame's answer for the new targets",
        build: || Box::new(super::warm::Warm),
    },
    Entry {
        name: "predict",
        aliases: &[],
        help: "polish the poses predicted by linear and second-order fits of the last frames' answers (angle space), and the previous answer",
        build: || Box::new(super::predict::Predict),
    },
];

/// Every planner's name.
pub fn names() -> Vec<&'static str> {
    registry::names(REGISTRY)
}

/// The planner called `name`, or an error naming the field `planner` and listing the valid names.
pub fn planner(name: &str) -> Result<Box<dyn Planner>> {
    Ok((registry::find(
        REGISTRY,
        "planner",
        "tracking planner",
        name,
    )?
    .build)())
}
