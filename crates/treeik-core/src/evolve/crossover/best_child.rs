//! `best-child`: no direct inheritance; both blends c1 and c2 are built,
//! evaluated, and the better kept. (The original compared them without
//! re-evaluating; here each is evaluated and the evaluations counted.)

use super::{blend, Crossover, Parents};
use crate::evolve::OperatorContext;
use crate::rng::Rng;
use std::ops::Range;

/// The report's "najlepszy potomek" (best child).
#[derive(Debug, Clone, Default)]
pub struct BestChild;

impl Crossover for BestChild {
    fn name(&self) -> &'static str {
        "best-child"
    }

    fn subtree(
        &self,
        child: &mut Vec<f64>,
        parents: &Parents<'_>,
        range: Range<usize>,
        rng: &mut Rng,
        ctx: &mut OperatorContext<'_>,
    ) {
        let (a1, a2, beta) = parents.blend_pair(rng);
        let edges = ctx.problem.tree().edges();
        let mut c2 = child.clone();
        blend(child, a1, a2, beta, true, edges, range.clone());
        blend(&mut c2, a1, a2, beta, false, edges, range);
        ctx.problem.evaluate(child, ctx.buf);
        let (s1, v1) = (ctx.buf.score, ctx.buf.violations);
        ctx.problem.evaluate(&c2, ctx.buf);
        let (s2, v2) = (ctx.buf.score, ctx.buf.violations);
        // Fewer violations first, then the lower score (ties keep c1).
        if (v2, s2.to_bits_ordered()) < (v1, s1.to_bits_ordered()) {
            *child = c2;
        }
    }
}

trait OrderedBits {
    fn to_bits_ordered(self) -> i64;
}
impl OrderedBits for f64 {
    /// A total order on floats as integers (same order as `total_cmp`).
    fn to_bits_ordered(self) -> i64 {
        let b = self.to_bits() as i64;
        b ^ (((b >> 63) as u64) >> 1) as i64
    }
}
