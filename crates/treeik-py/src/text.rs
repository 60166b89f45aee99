//! JSON text written fast for Python: rows of a large document (a solution's
//! edges and leaves) as `json.dumps(indent=2)` writes them, without a Python
//! object per number.

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::fmt::Write;

/// `x` as Python's `repr(float)` writes it (and so `json.dumps`): the shortest
/// digits that read back as `x` (of two as near, the even one), in fixed
/// notation with at least one decimal for decimal exponents -4 to 15, else as
/// `d.ddde+XX`. None if `x` is not finite.
fn python_repr(x: f64, out: &mut String) -> Option<()> {
    if !x.is_finite() {
        return None;
    }
    let exact = if short_expansion(x) {
        exact_shortest(x.abs())
    } else {
        None
    };
    let mut sci = [0u8; 32];
    let (digits, exp) = match &exact {
        Some((d, e)) => (d.as_str(), *e),
        None => shortest(x.abs(), &mut sci),
    };
    let n = digits.len() as i32;
    let point = exp + 1; // digits before the decimal point
    if x.is_sign_negative() {
        out.push('-');
    }
    if !(-4 < point && point <= 16) {
        out.push_str(&digits[..1]);
        if n > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
        }
        let _ = write!(out, "e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs());
    } else if point <= 0 {
        out.push_str("0.");
        out.extend(std::iter::repeat_n('0', (-point) as usize));
        out.push_str(digits);
    } else if point >= n {
        out.push_str(digits);
        out.extend(std::iter::repeat_n('0', (point - n) as usize));
        out.push_str(".0");
    } else {
        out.push_str(&digits[..point as usize]);
        out.push('.');
        out.push_str(&digits[point as usize..]);
    }
    Some(())
}

/// The digits (no trailing zeros) and decimal exponent of `{:e}`: `1.25e-7` is ("125", -7).
fn split_sci(sci: &str) -> (String, i32) {
    let (mantissa, exp) = sci.split_once('e').unwrap_or((sci, "0"));
    let mut digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    while digits.len() > 1 && digits.ends_with('0') {
        digits.pop();
    }
    (digits, exp.parse().unwrap_or(0))
}

/// Rust's shortest round-trip digits of `x` >= 0 (written in `buf`) and their
/// decimal exponent: the same as Python's, except where two are as near to `x`
/// (Rust rounds that tie up, Python to even, or to the one that reads back),
/// which only an exact expansion of at most 18 digits can give ([`short_expansion`]).
fn shortest(x: f64, buf: &mut [u8; 32]) -> (&str, i32) {
    let len = {
        let mut cursor = std::io::Cursor::new(&mut buf[..]);
        let _ = std::io::Write::write_fmt(&mut cursor, format_args!("{x:e}"));
        cursor.position() as usize
    };
    let e_at = buf[..len].iter().position(|&b| b == b'e').unwrap_or(len);
    let exp = std::str::from_utf8(&buf[(e_at + 1).min(len)..len])
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    // "d.ddd": the first digit moves onto the point, "dddd" (no trailing zeros in shortest form)
    let start = if e_at > 1 && buf[1] == b'.' {
        buf[1] = buf[0];
        1
    } else {
        0
    };
    (std::str::from_utf8(&buf[start..e_at]).unwrap_or("0"), exp)
}

/// Whether `x`'s exact decimal expansion may have at most 18 significant digits
/// (then a shortest form of up to 17 digits can be a tie); true for some longer
/// ones too, which [`exact_shortest`] handles as well.
fn short_expansion(x: f64) -> bool {
    if x == 0.0 {
        return false;
    }
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    let (mut m, mut e) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    let tz = m.trailing_zeros();
    m >>= tz;
    e += tz as i32;
    if e >= 0 {
        // an integer: its digits, without the trailing zeros
        return x.abs() < 1e18 || format!("{:.0}", x.abs()).trim_end_matches('0').len() <= 18;
    }
    // m * 2^e = m * 5^k / 10^k (k = -e): the digits of m * 5^k, an odd number
    let bits_m = (64 - m.leading_zeros()) as f64;
    (bits_m - 1.0) * std::f64::consts::LOG10_2 + (-e) as f64 * 5f64.log10() < 19.0
}

/// Python's shortest digits of `x` >= 0 from its exact expansion: at the first
/// precision where one of the two nearest decimals reads back as `x`, that one
/// (of two that do, the nearer; of two as near, the even one).
fn exact_shortest(x: f64) -> Option<(String, i32)> {
    let (exact, exp) = split_sci(&format!("{x:.40e}"));
    if exact.len() > 40 {
        return None;
    }
    let reads_back = |(digits, e): &(String, i32)| {
        let text = if digits.len() > 1 {
            format!("{}.{}e{e}", &digits[..1], &digits[1..])
        } else {
            format!("{digits}e{e}")
        };
        text.parse::<f64>().ok() == Some(x)
    };
    for p in 1..=17usize {
        if exact.len() <= p {
            return Some((exact, exp));
        }
        let (keep, rest) = exact.split_at(p);
        let first = rest.as_bytes()[0];
        let beyond = rest[1..].bytes().any(|b| b != b'0');
        let odd = (keep.as_bytes()[p - 1] - b'0') % 2 == 1;
        let down = (keep.to_string(), exp);
        let up = increment(keep, exp);
        let (near, far) = if first > b'5' || (first == b'5' && (beyond || odd)) {
            (up, down)
        } else {
            (down, up)
        };
        for c in [near, far] {
            if reads_back(&c) {
                let (mut digits, e) = c;
                while digits.len() > 1 && digits.ends_with('0') {
                    digits.pop();
                }
                return Some((digits, e));
            }
        }
    }
    None
}

/// `digits` (with decimal exponent `exp`) plus one in their last place.
fn increment(digits: &str, exp: i32) -> (String, i32) {
    let mut out: Vec<u8> = digits.bytes().collect();
    for d in out.iter_mut().rev() {
        if *d == b'9' {
            *d = b'0';
        } else {
            *d += 1;
            return (String::from_utf8(out).unwrap_or_default(), exp);
        }
    }
    out.insert(0, b'1'); // 9.99 -> 10.0
    out.pop();
    (String::from_utf8(out).unwrap_or_default(), exp + 1)
}

/// `s` as a JSON string with ASCII escapes, as `json.dumps` writes it.
fn json_string(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{8}' => out.push_str("\\b"),
            '\u{c}' => out.push_str("\\f"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut buf = [0u16; 2];
                for unit in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "\\u{unit:04x}");
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

/// Rows of JSON text joined by `",\n"`: row `i` is `pieces[0]`, `names[i]` as a
/// JSON string, `pieces[1]`, `numbers[i, 0]`, `pieces[2]`, ... `numbers[i, k-1]`,
/// `pieces[k+1]`, the numbers as `repr` writes them. ValueError on a non-finite
/// number (JSON has none) or when the shapes do not fit.
#[pyfunction]
pub fn json_rows(
    py: Python<'_>,
    names: Vec<String>,
    numbers: PyReadonlyArray2<'_, f64>,
    pieces: Vec<String>,
) -> PyResult<String> {
    let shape = numbers.shape().to_vec();
    if shape[0] != names.len() || pieces.len() != shape[1] + 2 {
        return Err(PyValueError::new_err(format!(
            "json_rows: {} names, numbers of shape {:?} and {} pieces do not fit",
            names.len(),
            shape,
            pieces.len()
        )));
    }
    let k = shape[1];
    let flat: Vec<f64> = numbers.as_array().iter().copied().collect(); // row-major
    py.detach(|| {
        let mut out = String::with_capacity(
            names.len() * (pieces.iter().map(String::len).sum::<usize>() + 24 * k + 8),
        );
        for (i, name) in names.iter().enumerate() {
            let row = &flat[i * k..(i + 1) * k];
            if i > 0 {
                out.push_str(",\n");
            }
            out.push_str(&pieces[0]);
            json_string(name, &mut out);
            for (x, piece) in row.iter().zip(&pieces[1..]) {
                out.push_str(piece);
                python_repr(*x, &mut out)
                    .ok_or_else(|| PyValueError::new_err("json_rows: a number is not finite"))?;
            }
            out.push_str(&pieces[k + 1]);
        }
        Ok(out)
    })
}
