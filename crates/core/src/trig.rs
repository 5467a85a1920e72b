//! Sine and cosine from IEEE-754 arithmetic alone, for the bodies' physics.
//!
//! The state hash depends on every bit of every sine the plant takes, and the
//! platform's `libm` is not specified to the bit: glibc, musl and the macOS libm give
//! different last bits, and glibc picks a different code path with FMA. These
//! functions use only +, −, ×, comparisons and integer conversion, which IEEE-754
//! fixes exactly (Rust never contracts a·b + c into a fused operation), so they give
//! the same bits on every machine, and they are inlined where libm is a call.
//!
//! The algorithm is fdlibm's, as musl carries it (`src/math/__sin.c`, `__cos.c`,
//! `__rem_pio2.c`, `sincos.c`; Sun Microsystems, 1993, freely redistributable):
//!
//! - |x| ≤ π/4: the kernels, minimax polynomials of degree 13 (sin) and 14 (cos)
//!   with error < 1 ulp;
//! - π/4 < |x| < 2²⁰·π/2: Cody–Waite reduction x = n·π/2 + (y₀ + y₁) with π/2 split
//!   into three 33-bit parts (up to 118 or 151 bits when cancellation needs them), then
//!   the kernels on the tail and the quadrant n mod 4;
//! - beyond (never a body's attitude, nor ω t in a show of days): the platform's
//!   `sin_cos`; NaN and ±∞ give NaN.

/// 1.5 · 2⁵²: adding and subtracting it rounds a double of magnitude < 2⁵¹ to the
/// nearest integer (ties to even).
const TO_INT: f64 = 1.5 / f64::EPSILON;
/// 2/π. (Every constant below is fdlibm's bit pattern, its decimal value beside it.)
const INV_PIO2: f64 = f64::from_bits(0x3fe45f30_6dc9c883); // 6.36619772367581382433e-01
/// π/2 in three parts of 33 bits and their tails.
const PIO2_1: f64 = f64::from_bits(0x3ff921fb_54400000); // 1.57079632673412561417e+00
const PIO2_1T: f64 = f64::from_bits(0x3dd0b461_1a626331); // 6.07710050650619224932e-11
const PIO2_2: f64 = f64::from_bits(0x3dd0b461_1a600000); // 6.07710050630396597660e-11
const PIO2_2T: f64 = f64::from_bits(0x3ba3198a_2e037073); // 2.02226624879595063154e-21
const PIO2_3: f64 = f64::from_bits(0x3ba3198a_2e000000); // 2.02226624871116645580e-21
const PIO2_3T: f64 = f64::from_bits(0x397b839a_252049c1); // 8.47842766036889956997e-32

const S1: f64 = f64::from_bits(0xbfc55555_55555549); // -1.66666666666666324348e-01
const S2: f64 = f64::from_bits(0x3f811111_1110f8a6); // 8.33333333332248946124e-03
const S3: f64 = f64::from_bits(0xbf2a01a0_19c161d5); // -1.98412698298579493134e-04
const S4: f64 = f64::from_bits(0x3ec71de3_57b1fe7d); // 2.75573137070700676789e-06
const S5: f64 = f64::from_bits(0xbe5ae5e6_8a2b9ceb); // -2.50507602534068634195e-08
const S6: f64 = f64::from_bits(0x3de5d93a_5acfd57c); // 1.58969099521155010221e-10

const C1: f64 = f64::from_bits(0x3fa55555_5555554c); // 4.16666666666666019037e-02
const C2: f64 = f64::from_bits(0xbf56c16c_16c15177); // -1.38888888888741095749e-03
const C3: f64 = f64::from_bits(0x3efa01a0_19cb1590); // 2.48015872894767294178e-05
const C4: f64 = f64::from_bits(0xbe927e4f_809c52ad); // -2.75573143513906633035e-07
const C5: f64 = f64::from_bits(0x3e21ee9e_bdb4b1c4); // 2.08757232129817482790e-09
const C6: f64 = f64::from_bits(0xbda8fae9_be8838d4); // -1.13596475577881948265e-11

/// High 32 bits of |x| below which the kernels apply directly: |x| ≤ π/4.
const PIO4_HIGH: u32 = 0x3fe9_21fb;
/// High 32 bits of |x| below which sin x = x and cos x = 1 to the bit: |x| < 2⁻²⁷·√2.
const TINY_HIGH: u32 = 0x3e46_a09e;
/// High 32 bits of |x| from which the Cody–Waite reduction is not enough: 2²⁰·π/2.
const MEDIUM_HIGH: u32 = 0x4139_21fb;

/// sin(x + y) for |x + y| ≤ π/4 and |y| ≪ |x| (y the tail of a reduced argument,
/// `tail` false when y = 0).
#[inline(always)]
fn kernel_sin(x: f64, y: f64, tail: bool) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    if tail {
        x - ((z * (0.5 * y - v * r) - y) - v * S1)
    } else {
        x + v * (S1 + z * r)
    }
}

/// cos(x + y) for |x + y| ≤ π/4.
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// The high 32 bits of |x|'s representation.
#[inline(always)]
fn high_word(x: f64) -> u32 {
    ((x.to_bits() >> 32) as u32) & 0x7fff_ffff
}

/// The biased exponent of x.
#[inline(always)]
fn exponent(x: f64) -> i32 {
    ((x.to_bits() >> 52) & 0x7ff) as i32
}

/// x = n·π/2 + (y₀ + y₁) with |y₀ + y₁| ≤ π/4 (approximately), for |x| < 2²⁰·π/2:
/// returns (n, y₀, y₁).
#[inline(always)]
fn reduce(x: f64) -> (i32, f64, f64) {
    let n_f = x * INV_PIO2 + TO_INT - TO_INT;
    let n = n_f as i32;
    let mut r = x - n_f * PIO2_1;
    let mut w = n_f * PIO2_1T; // first round, good to 85 bits
    let mut y0 = r - w;
    let ex = exponent(x);
    if ex - exponent(y0) > 16 {
        // Cancellation: second round, good to 118 bits.
        let t = r;
        w = n_f * PIO2_2;
        r = t - w;
        w = n_f * PIO2_2T - ((t - r) - w);
        y0 = r - w;
        if ex - exponent(y0) > 49 {
            // Third round, good to 151 bits: covers every double in range.
            let t = r;
            w = n_f * PIO2_3;
            r = t - w;
            w = n_f * PIO2_3T - ((t - r) - w);
            y0 = r - w;
        }
    }
    let y1 = (r - y0) - w;
    (n, y0, y1)
}

/// (sin x, cos x), the same bits on every platform for |x| < 2²⁰·π/2 (module doc).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let ix = high_word(x);
    if ix <= PIO4_HIGH {
        if ix < TINY_HIGH {
            return (x, 1.0);
        }
        return (kernel_sin(x, 0.0, false), kernel_cos(x, 0.0));
    }
    if ix >= MEDIUM_HIGH {
        // Huge, infinite or NaN: beyond the reduction (NaN for ±∞ and NaN).
        return x.sin_cos();
    }
    let (n, y0, y1) = reduce(x);
    let s = kernel_sin(y0, y1, true);
    let c = kernel_cos(y0, y1);
    match n & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// [`sin_cos`] of three angles, the same bits lane by lane; when all three are within
/// ±π/4 (a body's roll, pitch and yaw in flight) the kernels run side by side on four
/// lanes, which the compiler turns into vector instructions.
#[inline]
pub fn sin_cos3(x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    if x.iter().all(|&v| high_word(v) <= PIO4_HIGH) {
        let lanes = [x[0], x[1], x[2], 0.0];
        let sin: [f64; 4] = std::array::from_fn(|k| kernel_sin(lanes[k], 0.0, false));
        let cos: [f64; 4] = std::array::from_fn(|k| kernel_cos(lanes[k], 0.0));
        // |x| < 2⁻²⁷·√2 is (x, 1) in `sin_cos`.
        let pick = |k: usize| {
            if high_word(x[k]) < TINY_HIGH {
                (x[k], 1.0)
            } else {
                (sin[k], cos[k])
            }
        };
        let (a, b, c) = (pick(0), pick(1), pick(2));
        return ([a.0, b.0, c.0], [a.1, b.1, c.1]);
    }
    let (a, b, c) = (sin_cos(x[0]), sin_cos(x[1]), sin_cos(x[2]));
    ([a.0, b.0, c.0], [a.1, b.1, c.1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Distance in units in the last place between two finite doubles of one sign.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let key = |x: f64| {
            let bits = x.to_bits() as i64;
            if bits < 0 { i64::MIN - bits } else { bits }
        };
        key(a).abs_diff(key(b))
    }

    #[test]
    fn agrees_with_the_platform_to_a_unit_in_the_last_place() {
        // The platform's libm is correctly rounded nearly everywhere and fdlibm is
        // within 1 ulp, so the two differ by at most 1 ulp (and rarely).
        let mut rng = SplitMix64(7);
        let mut worst = 0;
        let mut differ = 0usize;
        let ranges = [1e-9, 1e-3, 0.1, 0.785, 1.0, 3.2, 10.0, 100.0, 1e4, 1e6];
        let per_range = 20_000;
        for &scale in &ranges {
            for _ in 0..per_range {
                let x = (2.0 * rng.uniform() - 1.0) * scale;
                let (s, c) = sin_cos(x);
                let d = ulps(s, x.sin()).max(ulps(c, x.cos()));
                worst = worst.max(d);
                differ += usize::from(d > 0);
            }
        }
        assert!(worst <= 1, "worst difference {worst} ulp");
        // Most values are the same bits; a tenth differing would be a broken kernel.
        assert!(
            differ < ranges.len() * per_range / 10,
            "{differ} of {} differ",
            ranges.len() * per_range
        );
    }

    #[test]
    fn three_at_once_are_the_bits_of_one_at_a_time() {
        let mut rng = SplitMix64(11);
        for scale in [1e-10, 1e-8, 0.3, 0.785, 0.8, 4.0] {
            for _ in 0..5_000 {
                let x: [f64; 3] = std::array::from_fn(|_| (2.0 * rng.uniform() - 1.0) * scale);
                let (s, c) = sin_cos3(x);
                for k in 0..3 {
                    let (s1, c1) = sin_cos(x[k]);
                    assert_eq!(
                        (s[k].to_bits(), c[k].to_bits()),
                        (s1.to_bits(), c1.to_bits()),
                        "{x:?}"
                    );
                }
            }
        }
        let edge = [std::f64::consts::FRAC_PI_4, -0.0, 1.0e-9];
        let (s, c) = sin_cos3(edge);
        for k in 0..3 {
            assert_eq!(
                (s[k].to_bits(), c[k].to_bits()),
                (sin_cos(edge[k]).0.to_bits(), sin_cos(edge[k]).1.to_bits())
            );
        }
    }

    #[test]
    fn is_exact_where_the_values_are_known_and_keeps_the_symmetries() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        // sin and cos of the doubles nearest the multiples of π/2 (the reduction's
        // hardest cases: the third round) match the platform's correctly rounded ones.
        for k in 1..2000 {
            let x = f64::from(k) * std::f64::consts::FRAC_PI_2;
            let (s, c) = sin_cos(x);
            assert!(ulps(s, x.sin()) <= 1, "sin({x}) = {s}, libm {}", x.sin());
            assert!(ulps(c, x.cos()) <= 1, "cos({x}) = {c}, libm {}", x.cos());
        }
        // Odd and even to the bit.
        let mut rng = SplitMix64(3);
        for _ in 0..10_000 {
            let x = (rng.uniform() - 0.5) * 200.0;
            let (s, c) = sin_cos(x);
            let (sn, cn) = sin_cos(-x);
            assert_eq!(sn.to_bits(), (-s).to_bits(), "sin(−{x})");
            assert_eq!(cn.to_bits(), c.to_bits(), "cos(−{x})");
            assert!((s * s + c * c - 1.0).abs() < 4.0 * f64::EPSILON);
        }
        // Beyond the reduction, and not finite.
        assert_eq!(sin_cos(1e300), 1e300f64.sin_cos());
        assert!(sin_cos(f64::INFINITY).0.is_nan() && sin_cos(f64::NAN).1.is_nan());
    }
}
