//! The polish: projected Levenberg-Marquardt on the leaf residuals, in three
//! parts read in order: [`jacobian`] (the tree linear algebra: the damped
//! normal equations solved in O(edges)), [`guards`] (holding an edge off an
//! obstacle a trial step ran into, so the pose slides along it) and [`lm`]
//! (the driver: damping, active joint limits, acceptance, budgets).
//!
//! Every evaluation goes through the [`crate::evolve::Counted`] handle the
//! caller's problem lends ([`crate::evolve::Problem::counting`]); the fast
//! strategy and the tracker reach the polish through `fast::local`.

pub mod guards;
pub mod jacobian;
pub mod lm;

pub use jacobian::TreeSolver;
pub use lm::{refine, refine_bounded, refine_within};
