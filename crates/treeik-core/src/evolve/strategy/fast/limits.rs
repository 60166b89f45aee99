//! Every fixed number of the `fast` strategy, in one place, with the reason
//! for its value: [`FastLimits::DEFAULT`] (the code reads [`LIMITS`]).
//!
//! They bound work (pairs, candidates, edges), set how far a search looks
//! (directions, margins, beams) or when the run changes course (stagnation).
//! None is a tuning knob of the parameter table: a run's result depends on
//! them, so changing one changes the fast preset's results (docs/algorithm.md
//! lists them with the figures that chose them). The tests below check the
//! relations between them that the code relies on, and that each bound is
//! honoured where it applies.

/// The `fast` strategy's limits (see [`FastLimits::DEFAULT`] for every value and why).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastLimits {
    // --- The strategy (fast/mod.rs, fast/population.rs) ---
    /// Individuals drawn before the construction (the rest of the population is
    /// drawn only if the construction does not already give the pose).
    pub initial: usize,
    /// Individuals polished per generation: the best distinct ones...
    pub refine_best: usize,
    /// ...plus this many drawn at random from the rest.
    pub refine_random: usize,
    /// Levenberg-Marquardt iterations for a constructed pose (it starts close).
    pub construct_iterations: usize,
    /// Levenberg-Marquardt iterations per polish of the population.
    pub refine_iterations: usize,
    /// Leaf distance below which a pose counts as exact (no polishing needed).
    pub exact: f64,
    /// Leaf distance, relative to the scenario's scale, at which a polish stops
    /// (feasible, every leaf that close): the floating-point floor of the leaf
    /// positions, where steps only move rounding errors (never above
    /// `exact / 1000`).
    pub roundoff: f64,
    /// Generations without improvement before a restart.
    pub stagnation_limit: u32,
    /// Relative improvement of the best feasible score that counts as progress.
    pub progress: f64,

    // --- No exact pose: relaxed, split, blended and grid constructions (fast/relax/) ---
    /// Margins of the relaxed targets, tightest first.
    pub relax_margins: [f64; 4],
    /// Shares of the way from the best pose's leaf ends to the targets that a
    /// blended restart constructs for, in turn.
    pub blends: [f64; 4],
    /// Directions of a root edge tried when its subtree is split.
    pub split_directions: usize,
    /// Most edges for which restarts run the grid programme.
    pub grid_max_edges: usize,
    /// Most edges for which root subtrees are split.
    pub split_max_edges: usize,
    /// Most edges for which the relaxed problems are built in every way a pair
    /// can give, and their constructions' other matches polished.
    pub give_max_edges: usize,
    /// Most leaves for which every pair under a common joint is checked.
    pub max_pair_leaves: usize,
    /// Most projection sweeps of a relaxation.
    pub relax_sweeps: usize,
    /// Relative slack below which a necessary condition counts as met.
    pub relax_tolerance: f64,
    /// Step (degrees) of the turns tried when a dropped leaf aimed at its
    /// target meets an obstacle.
    pub aim_step: f64,
    /// Grid points in the largest grid of joint positions.
    pub grid_points: usize,
    /// Most grid points along a side.
    pub grid_side: usize,
    /// Directions tried per edge and grid point.
    pub grid_directions: usize,
    /// Directions tried per edge when the grid's pose is read.
    pub read_directions: usize,

    // --- The construction (fast/construct/) ---
    /// Pairs of candidates one construction examines at most.
    pub max_pairs: u64,
    /// Pairs shared out among the joints below the roots' children.
    pub low_pairs: u64,
    /// Most pairs one joint below a root's children examines.
    pub joint_pairs: u64,
    /// Fewest pairs one joint may examine, however large the tree.
    pub min_joint_pairs: u64,
    /// Candidates a joint below a root's children should have before its
    /// budget stops growing.
    pub want: usize,
    /// Most candidates kept for one joint below a root's children.
    pub keep: usize,
    /// Candidates kept at once below the roots' children, in all.
    pub max_stored: u64,
    /// Most candidates of one root's child joint.
    pub max_top: usize,
    /// Options per child paired in the first round at a root's child joint
    /// (each further round doubles it).
    pub top_first: usize,
    /// Options per child paired in the last round at a root's child joint.
    pub top_last: usize,
    /// Directions sampled around a joint with a single child.
    pub circle_samples: usize,
    /// Degrees of a sampled joint's circle within its reach of the start below
    /// which its directions are sampled within that part only, and how many.
    pub reach_arcs: (f64, usize),
    /// Candidates kept for a joint whose subtree holds sampled joints (beams,
    /// tried in turn until the subtree is built).
    pub beams: [usize; 3],
    /// Most candidates one try of a subtree with sampled joints may generate
    /// (its edges times the beam times `circle_samples`).
    pub beam_candidates: u64,
    /// How far two circles may miss each other, in mean edge lengths of the
    /// subtree, and still give a candidate (where they come closest), in the
    /// last try of a subtree with sampled joints.
    pub meet_slack: f64,
    /// Most joints widened (built again below with the larger beams) in one try.
    pub widen_most: usize,
    /// Nearest start-circle matches tried at a root edge.
    pub root_tries: usize,
    /// Matches kept per approximately matched root.
    pub alternatives: usize,
    /// How often (in pairs) the construction asks the cancel callback.
    pub cancel_every: u64,

    // --- The polish (fast/polish/) ---
    /// The first Levenberg-Marquardt damping, relative to the diagonal.
    pub damping: f64,
    /// Most guards held in one iteration.
    pub max_guards: usize,
    /// Most re-solves with new guards in one iteration.
    pub guard_rounds: usize,
    /// Weight of a guard relative to the heaviest leaf.
    pub guard_weight: f64,
    /// Share of an edge's length within which a guard is kept to the next iteration.
    pub guard_near: f64,
    /// Share of the gap by which a guarded edge may approach its obstacle in one step.
    pub guard_approach: f64,
}

impl FastLimits {
    /// The values the fast preset runs with, and why each is what it is.
    pub const DEFAULT: FastLimits = FastLimits {
        // Four individuals: enough for a fallback pose and a first best; the
        // construction needs none, and a solved run never draws the other 56.
        initial: 4,
        // Four best distinct and six random ones: 2 random before the polish
        // learnt to slide along obstacles; 6 ended more no-exact runs within 1 %.
        refine_best: 4,
        refine_random: 6,
        // 25 iterations: a constructed pose starts close, and a polish of the
        // population that has not converged in 25 rarely gains by more.
        construct_iterations: 25,
        refine_iterations: 25,
        // 1e-9: far below the 1e-6 a leaf must reach to count as solved, so an
        // exact construction needs no polish.
        exact: 1e-9,
        // 1e-13 of the scale: about 500 times the rounding of one coordinate, far
        // below `exact`. The polish stopped at a squared score of 1e-28 before,
        // which a 64-leaf tree's rounding errors alone reach: a constructed
        // depth-6 pose at 1e-27 spent 30 evaluations moving rounding errors.
        roundoff: 1e-13,
        // 12 generations: long enough for the polish to finish a basin, short
        // enough to restart several times in a few seconds.
        stagnation_limit: 12,
        // 1e-4: a polish creeping along one basin gains less per generation and
        // must not put off a restart.
        progress: 1e-4,
        // Tightest first: the tightest relaxed problem is the closest to the
        // real one; looser ones leave room for the obstacles.
        relax_margins: [1e-3, 1e-2, 0.1, 0.3],
        // Half way first, then nearer and nearer, then a short step back.
        blends: [0.5, 0.8, 0.95, 0.3],
        // 16 directions of a root edge: each costs a few constructions of the subtree.
        split_directions: 16,
        // The grid's work grows with edges x grid points x directions (about
        // half a second at 254 edges on one core).
        grid_max_edges: 512,
        // 1,024 before: a 1,000-edge chain with no exact pose spent 27 s in
        // generation 1 on split constructions.
        split_max_edges: 512,
        // At depth 8 (510 edges) every way a pair can give cost 3-4 s in
        // generation 1; larger trees get the symmetric way only.
        give_max_edges: 256,
        // The pairs grow with the square of the leaves; beyond 512 leaves only
        // sibling leaves are checked.
        max_pair_leaves: 512,
        // 100 sweeps bound a relaxation that never settles.
        relax_sweeps: 100,
        // Far below any margin (1e-3), far above rounding.
        relax_tolerance: 1e-12,
        // 5 degrees: 72 turns cover the circle, fine enough to pass an obstacle's end.
        aim_step: 5.0,
        // 4,096 points (64 x 64 on a square board): one f32 table per edge.
        grid_points: 4096,
        // A long, thin board keeps at most 256 points along its long side.
        grid_side: 256,
        // 64 directions (then a third of a step to either side of the best).
        grid_directions: 64,
        // Reading the pose: one position per edge, so a finer half degree.
        read_directions: 720,
        // 40 million pairs: the construction's work is bounded whatever the tree.
        max_pairs: 40_000_000,
        // 16 million of them shared among the joints below the roots' children.
        low_pairs: 16_000_000,
        // 2^18 pairs at most and 2^10 at least per joint: a large tree gives
        // each joint a small budget, never none.
        joint_pairs: 262_144,
        min_joint_pairs: 1_024,
        // 256 candidates before the budget stops growing; 4,096 kept at most.
        want: 256,
        keep: 4_096,
        // 8 million candidates at once below the roots' children (memory_bound
        // counts them before a run starts).
        max_stored: 8_000_000,
        // A million candidates of one root's child joint.
        max_top: 1_000_000,
        // Rounds of 64, 128, ... 2,048 options per child: a full tree has many
        // near-exact poses, so a small subsample usually meets.
        top_first: 64,
        top_last: 2_048,
        // 32 directions around a single-child joint.
        circle_samples: 32,
        // 8 directions within less than a quarter of the circle, as many as an
        // even sampling puts into a quarter: a nearly stretched chain's joints
        // see a few degrees of each circle within reach, which an even
        // sampling (every 11.25 degrees) missed in most of its constructions
        // (36 of 50 stretched-chain-20 instances before).
        reach_arcs: (90.0, 8),
        // Beams of 25, 100, 400 candidates, tried in turn. A joint that keeps no
        // candidate with one has its own subtree built again with the larger
        // ones first (`widen`): on the suite's unbalanced-64 trees, 5 of 50 had
        // a root built only by the beam of 100, in 4-13 ms; widened below the
        // failing joint, the beam of 25 builds them in 1.6-2.8 ms.
        beams: [25, 100, 400],
        // Keeps a failing construction of a huge chain linear (beam 400 on
        // 1,000 edges cost 0.6 s a try); every beam is left to subtrees of up
        // to 625 edges.
        beam_candidates: 8_000_000,
        // One mean edge: in the suite's unbalanced trees (joints within +-90,
        // siblings nearly folded) a thin set of joint positions is missed by the
        // sampled ones; taken as met where its circles come closest, the subtree
        // is built approximately and polished exact. unbalanced-32: 45 of 50
        // runs within 5 ms instead of 41 (0.25 edges gave 43, 2 and 4 gave 42-44).
        meet_slack: 1.0,
        // 4 widened joints a try: the suite's unbalanced trees widen one or two;
        // the bound keeps a failing try's work within 5 times the beams' bound.
        widen_most: 4,
        // 400 nearest start-circle matches at a root edge.
        root_tries: 400,
        // 6 matches kept per approximate root: each a start for the polish.
        alternatives: 6,
        // Every 2^14 pairs: a look at the token costs nothing next to that many pairs.
        cancel_every: 1 << 14,
        // A small first damping: a start close to an answer converges fastest
        // with Gauss-Newton steps.
        damping: 1e-3,
        // 64 guards at once and 8 re-solves with new ones: bounds an
        // iteration's trials to 8 + 8.
        max_guards: 64,
        guard_rounds: 8,
        // 1e6 times the heaviest leaf: the guard holds, the leaves move round it.
        guard_weight: 1e6,
        // Kept while the edge is within 1 % of its length from the obstacle.
        guard_near: 0.01,
        // Half the gap per step (a quarter of that after each rejected step).
        guard_approach: 0.5,
    };
}

impl FastLimits {
    /// The relations between the limits that the code relies on, each with
    /// whether it holds: an empty list of broken ones for a usable set.
    pub fn broken(&self) -> Vec<&'static str> {
        let l = self;
        let last_beam = *l.beams.last().unwrap_or(&0) as u64;
        let checks: [(&'static str, bool); 21] = [
            (
                "min_joint_pairs <= joint_pairs",
                l.min_joint_pairs <= l.joint_pairs,
            ),
            ("joint_pairs <= low_pairs", l.joint_pairs <= l.low_pairs),
            ("low_pairs <= max_pairs", l.low_pairs <= l.max_pairs),
            ("want <= keep", l.want <= l.keep),
            ("keep <= max_stored", l.keep as u64 <= l.max_stored),
            ("keep <= max_top", l.keep <= l.max_top),
            (
                "top_last = top_first x a power of two",
                l.top_first >= 1
                    && l.top_last.is_multiple_of(l.top_first)
                    && (l.top_last / l.top_first).is_power_of_two(),
            ),
            ("beams grow", l.beams.windows(2).all(|w| w[0] < w[1])),
            (
                "the largest beam fits a subtree of 625 edges",
                l.beam_candidates >= 625 * last_beam * l.circle_samples as u64,
            ),
            (
                "circle_samples even",
                l.circle_samples.is_multiple_of(2) && l.circle_samples > 0,
            ),
            (
                "1 <= alternatives <= root_tries",
                (1..=l.root_tries).contains(&l.alternatives),
            ),
            (
                "cancel_every a power of two",
                l.cancel_every.is_power_of_two(),
            ),
            (
                "relax_margins grow within (relax_tolerance, 1)",
                l.relax_margins.windows(2).all(|w| w[0] < w[1])
                    && l.relax_margins
                        .iter()
                        .all(|&m| m > l.relax_tolerance && m < 1.0),
            ),
            (
                "blends within (0, 1)",
                l.blends.iter().all(|&b| b > 0.0 && b < 1.0),
            ),
            (
                "give_max_edges <= split_max_edges",
                l.give_max_edges <= l.split_max_edges,
            ),
            (
                "aim_step divides 180",
                l.aim_step > 0.0 && 180.0 % l.aim_step == 0.0,
            ),
            (
                "grid_side^2 >= grid_points",
                l.grid_side * l.grid_side >= l.grid_points,
            ),
            ("exact < 1e-6 (the solved tolerance)", l.exact < 1e-6),
            (
                "0 < roundoff <= 1e-10 (far below exact at any scale)",
                l.roundoff > 0.0 && l.roundoff <= 1e-10,
            ),
            (
                "0 < meet_slack <= 4 (the measured range: near enough to polish)",
                l.meet_slack > 0.0 && l.meet_slack <= 4.0,
            ),
            (
                "0 < guard_approach <= 1 and 0 < guard_near < 1",
                l.guard_approach > 0.0
                    && l.guard_approach <= 1.0
                    && l.guard_near > 0.0
                    && l.guard_near < 1.0,
            ),
        ];
        checks.iter().filter(|c| !c.1).map(|c| c.0).collect()
    }
}

/// The limits the `fast` strategy runs with.
pub const LIMITS: FastLimits = FastLimits::DEFAULT;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_limits_keep_every_relation() {
        assert_eq!(LIMITS.broken(), Vec::<&str>::new());
    }

    /// Each relation holds at its edge and breaks just past it, alone.
    #[test]
    fn each_relation_breaks_just_past_its_edge() {
        let d = FastLimits::DEFAULT;
        let cases: [(&str, FastLimits, FastLimits); 14] = [
            (
                "want <= keep",
                FastLimits { want: d.keep, ..d },
                FastLimits {
                    want: d.keep + 1,
                    ..d
                },
            ),
            (
                "min_joint_pairs <= joint_pairs",
                FastLimits {
                    min_joint_pairs: d.joint_pairs,
                    ..d
                },
                FastLimits {
                    min_joint_pairs: d.joint_pairs + 1,
                    ..d
                },
            ),
            (
                "low_pairs <= max_pairs",
                FastLimits {
                    low_pairs: d.max_pairs,
                    ..d
                },
                FastLimits {
                    low_pairs: d.max_pairs + 1,
                    ..d
                },
            ),
            (
                "keep <= max_top",
                FastLimits {
                    max_top: d.keep,
                    ..d
                },
                FastLimits {
                    max_top: d.keep - 1,
                    ..d
                },
            ),
            (
                "top_last = top_first x a power of two",
                FastLimits {
                    top_last: 4 * d.top_first,
                    ..d
                },
                FastLimits {
                    top_last: 3 * d.top_first,
                    ..d
                },
            ),
            (
                "the largest beam fits a subtree of 625 edges",
                FastLimits {
                    beam_candidates: 625 * 400 * 32,
                    ..d
                },
                FastLimits {
                    beam_candidates: 625 * 400 * 32 - 1,
                    ..d
                },
            ),
            (
                "1 <= alternatives <= root_tries",
                FastLimits {
                    alternatives: d.root_tries,
                    ..d
                },
                FastLimits {
                    alternatives: d.root_tries + 1,
                    ..d
                },
            ),
            (
                "give_max_edges <= split_max_edges",
                FastLimits {
                    give_max_edges: d.split_max_edges,
                    ..d
                },
                FastLimits {
                    give_max_edges: d.split_max_edges + 1,
                    ..d
                },
            ),
            (
                "grid_side^2 >= grid_points",
                FastLimits {
                    grid_points: d.grid_side * d.grid_side,
                    ..d
                },
                FastLimits {
                    grid_points: d.grid_side * d.grid_side + 1,
                    ..d
                },
            ),
            (
                "exact < 1e-6 (the solved tolerance)",
                FastLimits {
                    exact: 0.99e-6,
                    ..d
                },
                FastLimits { exact: 1e-6, ..d },
            ),
            (
                "0 < roundoff <= 1e-10 (far below exact at any scale)",
                FastLimits {
                    roundoff: 1e-10,
                    ..d
                },
                FastLimits {
                    roundoff: 1.01e-10,
                    ..d
                },
            ),
            (
                "0 < meet_slack <= 4 (the measured range: near enough to polish)",
                FastLimits {
                    meet_slack: 4.0,
                    ..d
                },
                FastLimits {
                    meet_slack: 4.01,
                    ..d
                },
            ),
            (
                "0 < meet_slack <= 4 (the measured range: near enough to polish)",
                FastLimits {
                    meet_slack: 1e-9,
                    ..d
                },
                FastLimits {
                    meet_slack: 0.0,
                    ..d
                },
            ),
            (
                "0 < roundoff <= 1e-10 (far below exact at any scale)",
                FastLimits {
                    roundoff: 1e-300,
                    ..d
                },
                FastLimits { roundoff: 0.0, ..d },
            ),
        ];
        for (name, at, past) in cases {
            assert_eq!(at.broken(), Vec::<&str>::new(), "{name} at its edge");
            assert_eq!(past.broken(), vec![name], "{name} just past its edge");
        }
    }
}
