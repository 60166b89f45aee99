//! Ways of damaging a text file, shared by the parser fuzz tests
//! (`fuzz_parse.rs`, `fuzz_motion.rs`): byte flips and sets, line deletions,
//! duplications and swaps, tokens inserted or put in place of a field, long
//! edge paths, CR/LF, a byte-order mark, tabs and truncation.
#![allow(dead_code)] // not every test crate that includes `common` fuzzes

use proptest::prelude::*;

/// One way of damaging a file.
#[derive(Debug, Clone)]
pub enum Mutation {
    FlipByte {
        at: usize,
        bit: u8,
    },
    SetByte {
        at: usize,
        byte: u8,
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
    LongPath {
        line: usize,
        len: usize,
    },
    CrLf,
    Bom,
    Tabs,
    Truncate {
        at: usize,
    },
}

/// Any mutation, with tokens drawn from `tokens` of them and replaced fields
/// from the first `fields` of a line.
pub fn mutation(tokens: usize, fields: usize) -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Mutation::FlipByte { at, bit }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::SetByte { at, byte }),
        any::<usize>().prop_map(|at| Mutation::DeleteLine { at }),
        any::<usize>().prop_map(|at| Mutation::DuplicateLine { at }),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines { a, b }),
        (any::<usize>(), 0..tokens).prop_map(|(line, token)| Mutation::InsertToken { line, token }),
        (any::<usize>(), 0..fields, 0..tokens)
            .prop_map(|(line, field, token)| Mutation::ReplaceToken { line, field, token }),
        (any::<usize>(), 1usize..5000).prop_map(|(line, len)| Mutation::LongPath { line, len }),
        Just(Mutation::CrLf),
        Just(Mutation::Bom),
        Just(Mutation::Tabs),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
    ]
}

/// Apply `m` to `bytes`, with `tokens` the table `mutation` drew indices from.
pub fn apply(bytes: &mut Vec<u8>, m: &Mutation, tokens: &[&str]) {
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
        Mutation::SetByte { at, byte } => {
            if !bytes.is_empty() {
                let i = at % bytes.len();
                bytes[i] = byte;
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
        Mutation::Bom => {
            bytes.splice(0..0, b"\xEF\xBB\xBF".iter().copied());
            return;
        }
        Mutation::Tabs => {
            for b in bytes.iter_mut().filter(|b| **b == b' ') {
                *b = b'\t';
            }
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
            lines[line % n].extend_from_slice(tokens[token].as_bytes());
        }
        Mutation::ReplaceToken { line, field, token } => {
            let text = String::from_utf8_lossy(&lines[line % n]).into_owned();
            let mut fields: Vec<&str> = text.split(' ').collect();
            let f = field % fields.len();
            fields[f] = tokens[token];
            lines[line % n] = fields.join(" ").into_bytes();
        }
        Mutation::LongPath { line, len } => {
            let path: String = (0..len)
                .map(|k| if (k * 7 + line) % 3 == 0 { 'R' } else { 'L' })
                .collect();
            lines[line % n] = format!("{path} 1 0 360").into_bytes();
        }
    }
    *bytes = lines.join(&b'\n');
}

/// A parse error of `bytes` must name a line of the file, and its message must
/// start `fuzz.txt:LINE: ` and say something after it.
pub fn assert_located(bytes: &[u8], line: usize, message: &str) {
    let lines = bytes.split(|&b| b == b'\n').count().max(1);
    assert!(
        (1..=lines).contains(&line),
        "error line {line} outside 1..={lines}: {message}"
    );
    let prefix = format!("fuzz.txt:{line}: ");
    assert!(
        message.starts_with(&prefix) && message.len() > prefix.len(),
        "message not located or empty: {message:?}"
    );
}

/// Cases per property: 384 in the normal suite, more with `TREEIK_FUZZ_CASES=N`.
pub fn fuzz_cases() -> u32 {
    std::env::var("TREEIK_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(384)
}
