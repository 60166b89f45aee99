//! Bounded fuzzing of the motion parser, in the manner of `fuzz_parse.rs`:
//! mutated bundled motions and random bytes parse or are refused with a
//! located, non-empty message, and never panic. Accepted motions are checked
//! against the report example and sampled at odd times (huge, negative), and
//! every position they give is finite.
//! `TREEIK_FUZZ_CASES=20000 cargo test --release --test fuzz_motion` fuzzes longer.

#[path = "common/mangle.rs"]
mod mangle;

use proptest::prelude::*;
use treeik_core::motion::{parse_bytes, MotionLimits};
use treeik_core::{Motion, Scenario};

const BUNDLED: [&str; 3] = [
    include_str!("../../../python/treeik/motions/circle.txt"),
    include_str!("../../../python/treeik/motions/figure-eight.txt"),
    include_str!("../../../python/treeik/motions/behind-obstacle.txt"),
];

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");

/// Tokens that stress numbers, indices, words and field counts.
const TOKENS: [&str; 26] = [
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e309",
    "1e-320",
    "0",
    "-0",
    "1,5",
    "1.2.3",
    ",",
    "target",
    "start",
    "obstacle",
    "keys",
    "circle",
    "figure-eight",
    "smooth",
    "linear",
    "loop",
    "duration",
    "99999999999999999999",
    "\u{feff}",
    "ż",
    "-1",
];

/// Parse and check the outcome; an accepted motion is exercised.
fn check(bytes: &[u8], sc: &Scenario) {
    match parse_bytes(bytes, "fuzz.txt", &MotionLimits::DEFAULT) {
        Ok(m) => exercise(&m, sc),
        Err(e) => mangle::assert_located(bytes, e.line, &e.to_string()),
    }
}

fn exercise(m: &Motion, sc: &Scenario) {
    if let Err(e) = m.check_fits(sc) {
        assert!(e.to_string().starts_with("fuzz.txt:"), "{e}");
    }
    for t in [
        0.0,
        0.5,
        m.duration,
        -7.0,
        1e12,
        -1e300,
        f64::NAN,
        f64::INFINITY,
    ] {
        let s = m.scenario_at(sc, t);
        let lt = m.local_time(t);
        assert!((0.0..=m.duration).contains(&lt), "{t} -> {lt}");
        for p in s.targets.iter().chain([&s.start]) {
            assert!(p.x.is_finite() && p.y.is_finite(), "t={t}: {p:?}");
        }
        for o in &s.obstacles {
            assert!(o.a.x.is_finite() && o.b.y.is_finite());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: mangle::fuzz_cases(), max_shrink_iters: 2000, .. ProptestConfig::default() })]

    /// Mutated bundled motions parse or are refused with a located message.
    #[test]
    fn mutated_bundled_motions(
        which in 0..BUNDLED.len(),
        mutations in prop::collection::vec(mangle::mutation(TOKENS.len(), 8), 1..6),
    ) {
        let sc = Scenario::parse(REPORT, "report").unwrap();
        let mut bytes = BUNDLED[which].as_bytes().to_vec();
        for m in &mutations {
            mangle::apply(&mut bytes, m, &TOKENS);
        }
        check(&bytes, &sc);
    }

    /// Arbitrary motion-like bytes never panic the parser.
    #[test]
    fn random_bytes(bytes in prop::collection::vec(
        prop_oneof![
            4 => prop::sample::select(b"0123456789 .,-\n".to_vec()),
            1 => prop::sample::select(b"durationtargetstartcircleykeyslinearsmooth".to_vec()),
            1 => any::<u8>(),
        ],
        0..300,
    )) {
        let sc = Scenario::parse(REPORT, "report").unwrap();
        let mut text = b"duration 5\ntarget 1 keys smooth\n".to_vec();
        text.extend_from_slice(&bytes);
        check(&text, &sc);
        check(&bytes, &sc);
    }

    /// Paths built from random numbers (huge, tiny, negative) give finite positions or are refused.
    #[test]
    fn random_numbers(
        values in prop::array::uniform7(prop::num::f64::ANY),
        times in prop::collection::vec(prop::num::f64::ANY, 1..6),
    ) {
        let sc = Scenario::parse(REPORT, "report").unwrap();
        let v = values;
        let mut text = format!(
            "duration {}\nloop\ntarget 1 circle {} {} {} {} {}\nstart figure-eight {} {} {} {} {} {}\ntarget 2 keys smooth\n",
            v[0].abs(), v[1], v[2], v[3], v[4], v[5], v[6], v[1], v[2], v[3], v[4], v[5],
        );
        let mut t = 0.0;
        for (i, dt) in times.iter().enumerate() {
            t += dt.abs().min(1e6);
            text.push_str(&format!("{t} {} {}\n", v[i % 7], v[(i + 3) % 7]));
        }
        check(text.as_bytes(), &sc);
    }
}

#[test]
fn bundled_motions_parse() {
    let sc = Scenario::parse(REPORT, "report").unwrap();
    for text in BUNDLED {
        let m = parse_bytes(text.as_bytes(), "fuzz.txt", &MotionLimits::DEFAULT).unwrap();
        exercise(&m, &sc);
    }
}
