//! Running sums fed one term at a time: compensated sums and a scaled sum of squares.

/// A compensated (Neumaier) sum, fed one term at a time.
///
/// The rounding error of each partial sum `t = total + v` comes from Knuth's TwoSum, which is
/// exact for any operands and needs no comparison (no branch per term); the errors are summed
/// in a second accumulator and added at the end. The result is within a few ulps of the exact
/// sum of the terms for any number of them (absent overflow).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Neumaier {
    pub(super) total: f64,
    pub(super) compensation: f64,
}

impl Neumaier {
    /// Adds one term.
    #[inline(always)]
    pub fn add(&mut self, v: f64) {
        let t = self.total + v;
        let virtual_v = t - self.total;
        self.compensation += (self.total - (t - virtual_v)) + (v - virtual_v);
        self.total = t;
    }

    /// The sum of the terms so far.
    pub fn value(self) -> f64 {
        self.total + self.compensation
    }

    /// The sum of both sets of terms.
    pub fn merged(self, other: Self) -> Self {
        let mut m = self;
        m.add(other.total);
        m.compensation += other.compensation;
        m
    }
}

/// Magnitudes at or below which a square could underflow, and its scale (Blue's constants for
/// binary64, as in Anderson, "Algorithm 978: Safe scaling in the Level 1 BLAS", 2017).
pub(super) const SMALL: f64 = f64::from_bits(((1023 - 511) as u64) << 52); // 2^-511
const SMALL_SCALE: f64 = f64::from_bits(((1023 + 537) as u64) << 52); // 2^537
/// Magnitudes at or above which a square could overflow, and its scale.
pub(super) const BIG: f64 = f64::from_bits(((1023 + 486) as u64) << 52); // 2^486
const BIG_SCALE: f64 = f64::from_bits(((1023 - 538) as u64) << 52); // 2^-538

/// A sum of squares `Σ x_k²` that neither overflows nor underflows where the root of the
/// result is representable: Blue's algorithm, the one-pass replacement of scaling by the
/// maximum (which needs the whole signal first). Terms of middle size are squared as they are;
/// small and big ones are squared after a scaling by a power of two (exact), each range in
/// its own compensated sum.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SumOfSquares {
    small: Neumaier,
    pub(super) middle: Neumaier,
    big: Neumaier,
}

impl SumOfSquares {
    /// Adds `x²` (a non-finite `x` makes the result non-finite).
    #[inline(always)]
    pub fn add(&mut self, x: f64) {
        let a = x.abs();
        if a > BIG {
            let s = a * BIG_SCALE;
            self.big.add(s * s);
        } else if a < SMALL {
            let s = a * SMALL_SCALE;
            self.small.add(s * s);
        } else {
            // Also NaN, which spoils the middle sum (and so the result).
            self.middle.add(a * a);
        }
    }

    /// The sum of both sets of squares.
    pub fn merged(self, other: Self) -> Self {
        Self {
            small: self.small.merged(other.small),
            middle: self.middle.merged(other.middle),
            big: self.big.merged(other.big),
        }
    }

    /// `(scale, sum)` with `Σ x_k² = scale² · sum`: the sum in the range of the largest terms,
    /// the smaller ranges folded into it (Anderson's combination).
    fn scaled(self) -> (f64, f64) {
        let (small, middle, big) = (self.small.value(), self.middle.value(), self.big.value());
        if big > 0.0 || big.is_nan() {
            // Middle terms are at most 2^-1076 of a big one's scaled square each: folded in
            // at the big scale, where they only round.
            (1.0 / BIG_SCALE, big + (middle * BIG_SCALE) * BIG_SCALE)
        } else if middle.is_nan() {
            (1.0, middle)
        } else if small > 0.0 {
            if middle > 0.0 {
                let (lo, hi) = {
                    let (m, s) = (middle.sqrt(), small.sqrt() / SMALL_SCALE);
                    if m >= s {
                        (s, m)
                    } else {
                        (m, s)
                    }
                };
                (1.0, hi * hi * (1.0 + (lo / hi) * (lo / hi)))
            } else {
                (1.0 / SMALL_SCALE, small)
            }
        } else {
            (1.0, middle)
        }
    }

    /// `sqrt(Σ x_k² / count)`, the root mean square of `count` terms (NaN for none).
    pub fn rms(self, count: usize) -> f64 {
        let (scale, sum) = self.scaled();
        scale * (sum / count as f64).sqrt()
    }

    /// `factor · Σ x_k²` for a `factor >= 0` (infinite if it overflows).
    pub fn scaled_sum(self, factor: f64) -> f64 {
        let (scale, sum) = self.scaled();
        // A big scale (> 1) only grows the product, a small one only shrinks it: neither
        // intermediate overflows where the result does not.
        scale * (scale * (factor * sum))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_are_the_powers_of_two_they_name() {
        assert_eq!(SMALL, 2f64.powi(-511));
        assert_eq!(SMALL_SCALE, 2f64.powi(537));
        assert_eq!(BIG, 2f64.powi(486));
        assert_eq!(BIG_SCALE, 2f64.powi(-538));
    }

    #[test]
    fn neumaier_recovers_what_plain_summation_loses() {
        // 1 + 1e-16 (10^4 times) - 1: plain summation loses every small term (1e-16 is below
        // half an ulp of 1) and gives 0; the sum is 1e-12. The lost terms are summed plainly
        // in the compensation, to within 10^4 roundings of relative size eps.
        let (mut s, mut plain) = (Neumaier::default(), 1.0);
        s.add(1.0);
        for _ in 0..10_000 {
            s.add(1e-16);
            plain += 1e-16;
        }
        s.add(-1.0);
        assert_eq!(plain - 1.0, 0.0);
        let bound = 1e-12 * 1e4 * f64::EPSILON;
        assert!((s.value() - 1e-12).abs() < bound, "{:e}", s.value());
        // Merging two halves gives the same as one sum.
        let (mut a, mut b, mut all) = (
            Neumaier::default(),
            Neumaier::default(),
            Neumaier::default(),
        );
        for k in 0..1000 {
            let v = (k as f64 * 0.37).sin() * 10f64.powi(k % 17 - 8);
            all.add(v);
            if k < 500 {
                a.add(v);
            } else {
                b.add(v);
            }
        }
        assert!((a.merged(b).value() - all.value()).abs() <= 1e-15 * all.value().abs());
    }

    #[test]
    fn rms_of_values_in_every_range_matches_the_closed_form() {
        // Constant |x| = c gives rms c exactly for any c, from the tiniest subnormal to the
        // largest finite value (a plain sum of squares under- or overflows at both ends).
        for c in [
            5e-324,
            1e-310,
            1e-200,
            1e-160,
            1e-100,
            1.0,
            1e100,
            1e150,
            1e200,
            f64::MAX,
        ] {
            let mut s = SumOfSquares::default();
            for k in 0..1000 {
                s.add(if k % 2 == 0 { c } else { -c });
            }
            let rms = s.rms(1000);
            assert!((rms - c).abs() <= 4.0 * f64::EPSILON * c, "{c:e}: {rms:e}");
        }
        // Mixed ranges: 3 terms of 1e200 and 1 of 1e-200: rms sqrt(3/4) 1e200.
        let mut s = SumOfSquares::default();
        for x in [1e200, -1e200, 1e200, 1e-200] {
            s.add(x);
        }
        assert!((s.rms(4) / (0.75f64.sqrt() * 1e200) - 1.0).abs() < 1e-15);
        // Middle and small: 1 and 1e-200 (the small square is below the middle's rounding).
        let mut s = SumOfSquares::default();
        s.add(3.0);
        s.add(4.0);
        s.add(1e-200);
        assert!((s.rms(2) - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(s.scaled_sum(2.0), 50.0);
        // Overflowing and NaN sums are not finite.
        let mut s = SumOfSquares::default();
        s.add(1e300);
        assert_eq!(s.scaled_sum(1.0), f64::INFINITY);
        s.add(f64::NAN);
        assert!(s.rms(2).is_nan());
        assert!(SumOfSquares::default().rms(0).is_nan());
    }
}
