//! The engine's one `hypot`: `sqrt(x^2 + y^2)` without overflow or underflow,
//! within one unit in the last place, the same on every platform.
//!
//! It is C. F. Borges' corrected square root ("An Improved Algorithm for
//! hypot(a, b)", 2019, the variant without a fused multiply-add), the
//! algorithm of the GNU C library's `hypot` since version 2.35 on x86-64: on
//! such a system it gives the C library's answer to the last bit (the test
//! `equals_the_c_library` compares them), so moving the engine onto it changed
//! no result there. Unlike a call into the C library, its common case has no
//! branch, so a loop over many lanes of a batch vectorises ([`hypot_lanes`]),
//! and other platforms' C libraries no longer change the engine's last bits.

/// `2^-600`: scales arguments near the ends of the range into its middle.
const SCALE: f64 = f64::from_bits((1023 - 600) << 52);
/// `2^511`: above it, squares could overflow.
const LARGE: f64 = f64::from_bits((1023 + 511) << 52);
/// `2^-459`: below it, squares could lose bits to underflow.
const TINY: f64 = f64::from_bits((1023 - 459) << 52);
/// `2^-54`: when `ay <= ax * EPS`, `ax + ay` is already the rounded answer.
const EPS: f64 = f64::from_bits((1023 - 54) << 52);

/// `sqrt(x^2 + y^2)` for finite or non-finite `x`, `y` (infinite if either is,
/// else NaN if either is).
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    let (x, y) = (x.abs(), y.abs());
    let (ax, ay) = if x < y { (y, x) } else { (x, y) };
    if common(ax, ay) {
        return hypot_common(ax, ay);
    }
    hypot_rare(ax, ay)
}

/// Whether `(ax, ay)` (`ax >= ay >= 0`) is in [`hypot_common`]'s range: no
/// scaling needed, nothing infinite or NaN.
#[inline(always)]
fn common(ax: f64, ay: f64) -> bool {
    ax <= LARGE && (ay >= TINY || ay == 0.0)
}

/// The common case, `ax >= ay >= 0` with [`common`] true: no branch.
#[inline(always)]
fn hypot_common(ax: f64, ay: f64) -> f64 {
    let k = kernel(ax, ay);
    if ay <= ax * EPS {
        ax + ay
    } else {
        k
    }
}

/// Everything else: infinities, NaN, and scaled arguments.
#[cold]
#[inline(never)]
fn hypot_rare(ax: f64, ay: f64) -> f64 {
    if ax.is_infinite() || ay.is_infinite() {
        return f64::INFINITY;
    }
    if ax.is_nan() || ay.is_nan() {
        return f64::NAN;
    }
    if ax > LARGE {
        if ay <= ax * EPS {
            return ax + ay;
        }
        return kernel(ax * SCALE, ay * SCALE) / SCALE;
    }
    if ax >= ay / EPS {
        return ax + ay;
    }
    kernel(ax / SCALE, ay / SCALE) * SCALE
}

/// Borges' correction of `sqrt(ax^2 + ay^2)` by one Newton step on the
/// rounding error of the squares (`ax >= ay`); both sides computed, one kept.
#[inline(always)]
fn kernel(ax: f64, ay: f64) -> f64 {
    let h = (ax * ax + ay * ay).sqrt();
    let near = {
        let delta = h - ay;
        let t1 = ax * (2.0 * delta - ax);
        let t2 = (delta - 2.0 * (ax - ay)) * delta;
        t1 + t2
    };
    let far = {
        let delta = h - ax;
        let t1 = 2.0 * delta * (ax - 2.0 * ay);
        let t2 = (4.0 * delta - ay) * ay + delta * delta;
        t1 + t2
    };
    let t = if h <= 2.0 * ay { near } else { far };
    h - t / (2.0 * h)
}

/// `out[j] = hypot(dx[j], dy[j])` for every lane, as [`hypot`] gives it to the
/// last bit: one vector loop over the common case, then the rare lanes one by one.
#[inline(always)]
pub fn hypot_lanes(dx: &[f64], dy: &[f64], out: &mut [f64]) {
    let mut rare = false;
    for ((o, &x), &y) in out.iter_mut().zip(dx).zip(dy) {
        let (x, y) = (x.abs(), y.abs());
        let (ax, ay) = if x < y { (y, x) } else { (x, y) };
        rare |= !common(ax, ay);
        *o = hypot_common(ax, ay);
    }
    if rare {
        for ((o, &x), &y) in out.iter_mut().zip(dx).zip(dy) {
            *o = hypot(x, y);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Pairs spread over the whole range: board-sized, nearly equal, very
    /// different in size, tiny, huge, zeros, subnormals and non-finite values.
    fn pairs(count: usize) -> Vec<(f64, f64)> {
        let mut r = Rng::new(11);
        let special = [
            0.0,
            -0.0,
            5e-324,
            1e-310,
            f64::MIN_POSITIVE,
            TINY,
            1.0,
            3.0,
            4.0,
            LARGE,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut out: Vec<(f64, f64)> = special
            .iter()
            .flat_map(|&a| special.iter().map(move |&b| (a, b)))
            .collect();
        for i in 0..count {
            let (m1, m2) = (r.uniform(-1.0, 1.0), r.uniform(-1.0, 1.0));
            out.push(match i % 4 {
                0 => (100.0 * m1, 100.0 * m2),
                1 => {
                    let e = r.uniform(-1070.0, 1020.0).floor() as i32;
                    let f = e + r.uniform(-60.0, 60.0).floor() as i32;
                    (m1 * 2f64.powi(e), m2 * 2f64.powi(f.min(1023)))
                }
                2 => (m1 * 1e-3, m2 * 1e3),
                _ => (m1, m1 * (1.0 + 1e-9 * m2)),
            });
        }
        out
    }

    #[test]
    fn lanes_equal_one_by_one() {
        let p = pairs(20_000);
        let (dx, dy): (Vec<f64>, Vec<f64>) = p.iter().copied().unzip();
        let mut out = vec![0.0; p.len()];
        for chunk in [1, 4, 64, p.len()] {
            for ((x, y), o) in dx
                .chunks(chunk)
                .zip(dy.chunks(chunk))
                .zip(out.chunks_mut(chunk))
            {
                hypot_lanes(x, y, o);
            }
            for (&(x, y), o) in p.iter().zip(&out) {
                let h = hypot(x, y);
                assert!(
                    h.to_bits() == o.to_bits() || (h.is_nan() && o.is_nan()),
                    "{x:e} {y:e}"
                );
            }
        }
        // A block without any rare lane takes the vector loop alone.
        let (x, y) = ([3.0, 0.0, 1e-3, 7.5], [4.0, 2.0, 1e3, -7.5]);
        let mut o = [0.0; 4];
        hypot_lanes(&x, &y, &mut o);
        assert_eq!(o, [5.0, 2.0, hypot(1e-3, 1e3), hypot(7.5, 7.5)]);
    }

    #[test]
    fn within_one_unit_in_the_last_place() {
        // Against sqrt of the sum of squares in double-double arithmetic.
        for (x, y) in pairs(200_000) {
            let h = hypot(x, y);
            if !x.is_finite() || !y.is_finite() {
                let inf = x.is_infinite() || y.is_infinite();
                assert!(if inf { h == f64::INFINITY } else { h.is_nan() }, "{x} {y}");
                continue;
            }
            let (x, y) = (x.abs().max(y.abs()), x.abs().min(y.abs()));
            if x == 0.0 {
                assert_eq!(h, 0.0);
                continue;
            }
            // Scale by a power of two (exact) so the squares neither overflow nor underflow.
            let e = x.log2().floor() as i32;
            let scale = |v: f64, k: i32| v * 2f64.powi(k / 2) * 2f64.powi(k - k / 2);
            let (sx, sy) = (scale(x, -e), scale(y, -e));
            let (hi, lo) = two_sum_squares(sx, sy);
            let root = hi.sqrt();
            let exact = root + (hi - root * root + lo) / (2.0 * root);
            let want = scale(exact, e);
            if want.is_infinite() {
                assert_eq!(h, f64::INFINITY, "{x:e} {y:e}");
                continue;
            }
            let ulp = f64::from_bits(want.to_bits() + 1) - want;
            assert!(
                (h - want).abs() <= ulp,
                "hypot({x:e}, {y:e}) = {h:e}, about {want:e}"
            );
        }
    }

    /// `x^2 + y^2` as an unevaluated sum `hi + lo`.
    fn two_sum_squares(x: f64, y: f64) -> (f64, f64) {
        let sq = |a: f64| {
            let p = a * a;
            (p, a.mul_add(a, -p))
        };
        let ((px, ex), (py, ey)) = (sq(x), sq(y));
        let s = px + py;
        let bb = s - px;
        let err = (px - (s - bb)) + (py - bb);
        (s, err + ex + ey)
    }

    /// On a system whose C library has this algorithm (GNU C library 2.35 or
    /// later on x86-64), `hypot` gives its answers to the last bit.
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu", target_arch = "x86_64"))]
    fn equals_the_c_library() {
        extern "C" {
            fn gnu_get_libc_version() -> *const std::os::raw::c_char;
        }
        // SAFETY: the C library returns a static NUL-terminated string.
        let version = unsafe { std::ffi::CStr::from_ptr(gnu_get_libc_version()) };
        let version = version.to_str().unwrap_or("0.0");
        let mut parts = version.split('.').map(|p| p.parse::<u32>().unwrap_or(0));
        let (major, minor) = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
        if (major, minor) < (2, 35) {
            eprintln!("C library {version}: an older hypot, compared within one ulp only");
            return;
        }
        for (x, y) in pairs(400_000) {
            let (h, c) = (hypot(x, y), x.hypot(y));
            assert!(
                h.to_bits() == c.to_bits() || (h.is_nan() && c.is_nan()),
                "{x:e} {y:e}: {h:e} vs {c:e}"
            );
        }
    }
}
