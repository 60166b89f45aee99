//! Bounded fuzzing of the motion parser, in the manner of `fuzz_parse.rs`:
//! mutated bundled motions and random bytes parse or are refused with a
//! located, non-empty message, and never panic. Accepted motions are checked
//! against the report example and sampled at odd times (huge, negative), and
//! every position they give is finite.
//! `TREEIK_FUZZ_CASES=20000 cargo test --release --test fuzz_motion` fuzzes longer.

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

#[derive(Debug, Clone)]
enum Mutation {
    FlipByte {
        at: usize,
        bit: u8,
    },
    DeleteLine {
        at: usize,
    },
    DuplicateLine {
        at: usize,
    },
    SwapLines {
        a: usize,
        b: usize,
    },
    InsertToken {
        line: usize,
        token: usize,
    },
    ReplaceToken {
        line: usize,
        field: usize,
        token: usize,
    },
    Truncate {
        at: usize,
    },
    CrLf,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Mutation::FlipByte { at, bit }),
        any::<usize>().prop_map(|at| Mutation::DeleteLine { at }),
        any::<usize>().prop_map(|at| Mutation::DuplicateLine { at }),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines { a, b }),
        (any::<usize>(), 0..TOKENS.len())
            .prop_map(|(line, token)| Mutation::InsertToken { line, token }),
        (any::<usize>(), 0usize..8, 0..TOKENS.len())
            .prop_map(|(line, field, token)| Mutation::ReplaceToken { line, field, token }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        Just(Mutation::CrLf),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let mut lines: Vec<Vec<u8>> = bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
    let n = lines.len();
    match *m {
        Mutation::FlipByte { at, bit } => {
            if !bytes.is_empty() {
                let i = at % bytes.len();
                bytes[i] ^= 1 << bit;
            }
            return;
        }
        Mutation::Truncate { at } => {
            let len = bytes.len();
            bytes.truncate(at % (len + 1));
            return;
        }
        Mutation::CrLf => {
            *bytes = lines.join(&b"\r\n"[..]);
            return;
        }
        Mutation::DeleteLine { at } => {
            lines.remove(at % n);
        }
        Mutation::DuplicateLine { at } => {
            let l = lines[at % n].clone();
            lines.insert(at % n, l);
        }
        Mutation::SwapLines { a, b } => lines.swap(a % n, b % n),
        Mutation::InsertToken { line, token } => {
            lines[line % n].push(b' ');
            lines[line % n].extend_from_slice(TOKENS[token].as_bytes());
        }
        Mutation::ReplaceToken { line, field, token } => {
            let text = String::from_utf8_lossy(&lines[line % n]).into_owned();
            let mut fields: Vec<&str> = text.split(' ').collect();
            let f = field % fields.len();
            fields[f] = TOKENS[token];
            lines[line % n] = fields.join(" ").into_bytes();
        }
    }
    *bytes = lines.join(&b'\n');
}

/// Parse and check the outcome; an accepted motion is exercised.
fn check(bytes: &[u8], sc: &Scenario) {
    let lines = bytes.split(|&b| b == b'\n').count().max(1);
    match parse_bytes(bytes, "fuzz.txt", &MotionLimits::DEFAULT) {
        Ok(m) => exercise(&m, sc),
        Err(e) => {
            assert!(
                (1..=lines).contains(&e.line),
                "line {} outside 1..={lines}: {e}",
                e.line
            );
            let msg = e.to_string();
            let prefix = format!("fuzz.txt:{}: ", e.line);
            assert!(
                msg.starts_with(&prefix) && msg.len() > prefix.len(),
                "{msg:?}"
            );
        }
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

fn cases() -> u32 {
    std::env::var("TREEIK_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(384)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), max_shrink_iters: 2000, .. ProptestConfig::default() })]

    /// Mutated bundled motions parse or are refused with a located message.
    #[test]
    fn mutated_bundled_motions(
        which in 0..BUNDLED.len(),
        mutations in prop::collection::vec(mutation(), 1..6),
    ) {
        let sc = Scenario::parse(REPORT, "report").unwrap();
        let mut bytes = BUNDLED[which].as_bytes().to_vec();
        for m in &mutations {
            apply(&mut bytes, m);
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
