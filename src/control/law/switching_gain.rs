//! Law 2, eqs. 37-38: switching state gains on the canonical state.

use nalgebra::DMatrix;
use serde::Serialize;
use wide::f64x2;

use super::{ControlLaw, LawInput, Switching};
use crate::error::{Error, Result};

/// Law 2, eqs. 37-38: `u = u_eq + K X + M sign(s)` with `k_i = delta_(i-1) sign(x_i s)` on the
/// canonical state `X = P^-1 x`.
///
/// Since `k_i x_i = delta_(i-1) |x_i| sign(s)`, the law equals law 1 with the state-dependent
/// gain `M + sum delta_(i-1) |x_i|` of eq. 36 (docs/paper-notes.md, note 7): its discontinuity is not
/// smaller in amplitude than law 1 with that gain; what it buys is an amplitude that shrinks
/// with the canonical state instead of a fixed worst-case M.
///
/// # Arithmetic
///
/// The law is evaluated in that form, as `u = (u_eq + M sign(s)) + S(x) sign(s)` with
/// `S(x) = sum_i |Y_i|` and `Y = D P^-1 x`, `D = diag(delta)`, so that the eq. 36 gain is
/// `M + S(x)` ([`equivalent_gain`](Self::equivalent_gain)). `delta_i |X_i| = |delta_i X_i|`
/// because the bounds are `>= 0` ([`new`](Self::new) checks it), so the bounds are folded
/// into the rows of `P^-1` once, at construction. The order of the operations is chosen for
/// the closed loop, in which the law is most of the arithmetic of a step and which is slowed
/// by the chain of dependent operations from the state to u (each sample waits for the
/// previous one's state):
/// - `Y` is formed by columns, `Y = sum_j (D P^-1)_j x_j`, as two partial sums, of the even
///   and of the odd columns (each left to right), then added: the rows advance together, two
///   at a time in one vector operation, and each chain is `n/2` additions long;
/// - `S` sums `|Y_i|` as [`dot`](crate::control::controller::dot) sums, the even and the odd rows
///   apart, then added: the two lanes of those vectors;
/// - `M sign(s)` is added to `u_eq` while `S` is being formed, and both products with
///   `sign(s)` are sign flips ([`Switching::scale`]), so one addition waits for `S`.
///
/// The fixed-size path ([`ControlLaw::control_sized`]) performs those operations on pairs of
/// rows (SIMD lanes, through the `wide` crate; an odd last row is paired with a zero row, which
/// adds an exact `+0`), the dynamic path one row at a time: for a finite state they give the
/// same bits. Against eqs. 37-38 as printed, and against law 1 with the gain `M + S(x)`, the
/// result agrees to rounding (tests check both).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwitchingGainLaw {
    /// Discontinuity gain M = eta, V.
    pub gain: f64,
    /// Bounds delta_0..delta_(n-1) on the changes of a_0..a_(n-1) (eq. 34).
    delta: Vec<f64>,
    /// sign or boundary layer (applied to s; sign(x_i s) becomes sign(x_i) sat(s/phi)).
    pub switching: Switching,
    /// `D P^-1` by columns, each column as `ceil(n / 2)` pairs of rows (a zero row pads an odd
    /// n): pair r of column j is entry `j ceil(n / 2) + r`.
    #[serde(skip)]
    columns: Vec<[f64; 2]>,
}

impl SwitchingGainLaw {
    /// Builds law 2 from its gain, bounds and the canonical transform `P^-1`.
    ///
    /// Errors: `p_inv` not square, larger than [`MAX_STATES`] or not finite; `delta` without
    /// one entry per canonical state, or with an entry that is not finite and `>= 0` (eq. 34
    /// bounds magnitudes).
    pub fn new(
        gain: f64,
        delta: Vec<f64>,
        switching: Switching,
        p_inv: &DMatrix<f64>,
    ) -> Result<Self> {
        let n = p_inv.nrows();
        if !p_inv.is_square() || n > MAX_STATES {
            return Err(Error::invalid(
                "P^-1",
                format!("{} x {}", n, p_inv.ncols()),
                format!("must be square with at most {MAX_STATES} rows"),
            ));
        }
        for j in 0..n {
            for i in 0..n {
                let v = p_inv[(i, j)];
                if !v.is_finite() {
                    return Err(Error::invalid(
                        format!("P^-1[({i}, {j})]"),
                        v,
                        "must be finite (the canonical transform failed)",
                    ));
                }
            }
        }
        if delta.len() != n {
            return Err(Error::DimensionMismatch {
                field: "control.delta".into(),
                expected: n,
                found: delta.len(),
                why: "one bound per canonical coefficient a_0..a_(n-1)".into(),
            });
        }
        for (i, &v) in delta.iter().enumerate() {
            crate::error::require_non_negative(&format!("control.delta[{i}]"), v)?;
        }
        let scaled = |i: usize, j: usize| if i < n { delta[i] * p_inv[(i, j)] } else { 0.0 };
        let columns = (0..n)
            .flat_map(|j| (0..n.div_ceil(2)).map(move |r| [scaled(2 * r, j), scaled(2 * r + 1, j)]))
            .collect();
        Ok(Self {
            gain,
            delta,
            switching,
            columns,
        })
    }

    /// The bounds delta_0..delta_(n-1).
    pub fn delta(&self) -> &[f64] {
        &self.delta
    }

    /// The state-dependent gain of eq. 36 at state x: `M + sum delta_(i-1) |X_i|`, `X = P^-1 x`,
    /// as `M + S(x)` in the law's arithmetic.
    #[inline]
    pub fn equivalent_gain(&self, x: &[f64]) -> f64 {
        self.gain + self.weighted_magnitude(x)
    }

    /// `S(x) = sum_i |(D P^-1 x)_i|`, one row at a time, in the order of the type's
    /// documentation.
    fn weighted_magnitude(&self, x: &[f64]) -> f64 {
        let n = self.delta.len();
        let pairs = n.div_ceil(2);
        let (mut even, mut odd) = (-0.0, -0.0);
        for i in 0..n {
            let entry = |j: usize| self.columns[j * pairs + i / 2][i % 2];
            let (mut by_even, mut by_odd) = (-0.0, -0.0);
            for (j, &xj) in x.iter().enumerate().take(n) {
                if j % 2 == 0 {
                    by_even += entry(j) * xj;
                } else {
                    by_odd += entry(j) * xj;
                }
            }
            let y: f64 = by_even + by_odd;
            if i % 2 == 0 {
                even += y.abs();
            } else {
                odd += y.abs();
            }
        }
        even + odd
    }

    /// [`weighted_magnitude`](Self::weighted_magnitude) for a state of `N >= 2` entries
    /// (`N` = the number of states), on pairs of rows; `None` for another `N`.
    #[inline(always)]
    fn weighted_magnitude_sized<const N: usize>(&self, x: &[f64; N]) -> Option<f64> {
        let pairs = N.div_ceil(2);
        if N < 2 || self.delta.len() != N || self.columns.len() != N * pairs {
            return None;
        }
        let column = |j: usize, r: usize| f64x2::new(self.columns[j * pairs + r]);
        let mut even = [f64x2::ZERO; MAX_STATES / 2];
        let mut odd = [f64x2::ZERO; MAX_STATES / 2];
        for r in 0..pairs {
            even[r] = column(0, r) * f64x2::splat(x[0]);
            odd[r] = column(1, r) * f64x2::splat(x[1]);
        }
        for (j, &xj) in x.iter().enumerate().skip(2) {
            let acc = if j % 2 == 0 { &mut even } else { &mut odd };
            for (r, a) in acc.iter_mut().enumerate().take(pairs) {
                *a += column(j, r) * f64x2::splat(xj);
            }
        }
        let mut sum = (even[0] + odd[0]).abs();
        for r in 1..pairs {
            sum += (even[r] + odd[r]).abs();
        }
        let [even_rows, odd_rows] = sum.to_array();
        Some(even_rows + odd_rows)
    }

    /// `u = (u_eq + M sign(s)) + S sign(s)`, S from either path's
    /// [`weighted_magnitude`](Self::weighted_magnitude): their final additions in one place,
    /// since the two paths must give the same bits.
    #[inline(always)]
    fn voltage(&self, i: &LawInput, magnitude: f64) -> f64 {
        (i.u_eq + self.switching.scale(i.s, self.gain)) + self.switching.scale(i.s, magnitude)
    }
}

/// The largest state the fixed buffers of the laws hold (the simulator's limit).
pub const MAX_STATES: usize = 24;

impl ControlLaw for SwitchingGainLaw {
    fn name(&self) -> &'static str {
        "switching-gain"
    }
    #[inline(always)]
    fn control(&mut self, i: &LawInput) -> f64 {
        // delta sign(X_i s) X_i = delta |X_i| sign(s); with a boundary layer sign(s) -> sat.
        self.voltage(i, self.weighted_magnitude(i.x))
    }
    #[inline(always)]
    fn control_sized<const N: usize>(&mut self, i: &LawInput, x: &[f64; N]) -> f64 {
        let magnitude = self
            .weighted_magnitude_sized(x)
            // On a copy of the state (the same values): a state handed to code that is not
            // inlined would have to live in memory in the simulator's loop.
            .unwrap_or_else(|| self.weighted_magnitude(&{ *x }));
        self.voltage(i, magnitude)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::law::SignLaw;
    use approx::assert_relative_eq;

    fn test_p_inv() -> DMatrix<f64> {
        // Not symmetric, so that a row/column mix-up in the storage would show.
        DMatrix::from_fn(4, 4, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 5.0 } else { 0.1 * j as f64 }
        })
    }

    /// Eqs. 37-38 as printed, `u = u_eq + sum k_i X_i + M sign(s)` with
    /// `k_i = delta_(i-1) sign(X_i s)`, on `X = P^-1 x` from nalgebra: the law, evaluated in
    /// the eq. 36 form (docs/paper-notes.md, note 7), gives the same voltage, by both of its paths.
    #[test]
    fn law_2_is_eqs_37_38() {
        let p_inv = test_p_inv();
        let delta = vec![0.0, 0.3, 1.7, 0.05];
        let mut law2 =
            SwitchingGainLaw::new(0.001, delta.clone(), Switching::Sign, &p_inv).unwrap();
        let mut checked = 0;
        for k in 0..50 {
            let x: Vec<f64> = (0..4)
                .map(|j| ((k * 13 + j * 29) % 17) as f64 - 8.0)
                .collect();
            let s = ((k * 11) % 7) as f64 - 3.0;
            let input = LawInput {
                s,
                u_eq: 0.37,
                x: &x,
                r: crate::control::RefPoint::default(),
            };
            let canonical = &p_inv * nalgebra::DVector::from_column_slice(&x);
            let sign = |v: f64| {
                if v > 0.0 {
                    1.0
                } else if v < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            };
            let printed = 0.37
                + (0..4)
                    .map(|i| delta[i] * sign(canonical[i] * s) * canonical[i])
                    .sum::<f64>()
                + 0.001 * sign(s);
            let u = law2.control(&input);
            assert_relative_eq!(u, printed, max_relative = 1e-14, epsilon = 1e-15);
            let xa: [f64; 4] = x.clone().try_into().unwrap();
            assert_eq!(law2.control_sized(&input, &xa).to_bits(), u.to_bits());
            // Law 1 with the eq. 36 gain: the same voltage up to the order of the two final
            // additions, u_eq + (M + S) sign(s) against (u_eq + M sign(s)) + S sign(s), which
            // differ by at most 2 eps (|u_eq| + M + S) (two roundings each side).
            let gain = law2.equivalent_gain(&x);
            let mut law1 = SignLaw {
                gain,
                switching: Switching::Sign,
            };
            let bound = 2.0 * f64::EPSILON * (0.37 + gain);
            assert!((law1.control(&input) - u).abs() <= bound, "k = {k}");
            checked += usize::from(s != 0.0 && u != 0.37);
        }
        assert!(checked > 30, "the switching term must be exercised");
    }

    /// The fixed-size path on pairs of rows against the dynamic one, for an even and an odd
    /// size (the odd one pads its last pair with a zero row), and both against `P^-1 x` from
    /// nalgebra.
    #[test]
    fn law_2_fixed_size_path_gives_the_dynamic_bits_for_even_and_odd_sizes() {
        fn check<const N: usize>() {
            let p_inv = DMatrix::from_fn(N, N, |i, j| {
                (((i * 5 + j * 11) % 13) as f64 - 6.0) * 10f64.powi((i + 2 * j) as i32 % 5 - 2)
            });
            let delta: Vec<f64> = (0..N).map(|i| (i % 3) as f64 * 0.7).collect();
            let mut law =
                SwitchingGainLaw::new(0.01, delta.clone(), Switching::Sign, &p_inv).unwrap();
            for k in 0..200 {
                let x: [f64; N] =
                    std::array::from_fn(|j| ((k * 7 + j * 31) % 19) as f64 / 3.0 - 3.1);
                let s = ((k * 5) % 9) as f64 - 4.0;
                let input = LawInput {
                    s,
                    u_eq: -0.2,
                    x: &x,
                    r: crate::control::RefPoint::default(),
                };
                let u = law.control(&input);
                // The fixed-size arithmetic itself, not a fallback to the dynamic one.
                let sized = law.weighted_magnitude_sized(&x).expect("a fixed-size path");
                assert_eq!(
                    sized.to_bits(),
                    law.weighted_magnitude(&x).to_bits(),
                    "N {N}"
                );
                assert_eq!(
                    law.control_sized(&input, &x).to_bits(),
                    u.to_bits(),
                    "N {N}"
                );
                let canonical = &p_inv * nalgebra::DVector::from_column_slice(&x);
                let expected = 0.01 + (0..N).map(|i| delta[i] * canonical[i].abs()).sum::<f64>();
                // Rounding of 2 N terms of magnitude up to max |delta p x|.
                let scale: f64 = (0..N)
                    .flat_map(|i| (0..N).map(move |j| (i, j)))
                    .map(|(i, j)| (delta[i] * p_inv[(i, j)] * x[j]).abs())
                    .sum();
                let gain = law.equivalent_gain(&x);
                assert!(
                    (gain - expected).abs() <= 4.0 * N as f64 * f64::EPSILON * scale,
                    "N {N}: {gain} against {expected}"
                );
            }
        }
        check::<6>();
        check::<5>();
        check::<2>();
    }

    #[test]
    fn law_2_refuses_negative_or_non_finite_bounds_and_a_non_finite_transform() {
        for bad in [-0.1, f64::NAN, f64::INFINITY] {
            let e = SwitchingGainLaw::new(
                0.1,
                vec![0.0, 1.0, bad, 0.0],
                Switching::Sign,
                &test_p_inv(),
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("control.delta[2]") && e.contains(">= 0"), "{e}");
        }
        let mut p = test_p_inv();
        p[(1, 3)] = f64::NAN;
        let e = SwitchingGainLaw::new(0.1, vec![0.0; 4], Switching::Sign, &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("P^-1[(1, 3)]") && e.contains("finite"), "{e}");
    }

    #[test]
    fn law_2_with_a_boundary_layer_scales_every_term_by_sat() {
        let p_inv = test_p_inv();
        let sat = Switching::Saturation { width: 2.0 };
        let mut law2 = SwitchingGainLaw::new(0.5, vec![1.0, 0.0, 0.2, 0.0], sat, &p_inv).unwrap();
        let x = [0.3, -1.0, 2.0, 0.7];
        let canonical = &p_inv * nalgebra::DVector::from_column_slice(&x);
        let gain = 0.5 + canonical[0].abs() + 0.2 * canonical[2].abs();
        let input = LawInput {
            s: 0.5,
            u_eq: 0.0,
            x: &x,
            r: crate::control::RefPoint::default(),
        };
        assert_relative_eq!(law2.control(&input), gain * 0.25, max_relative = 1e-14);
        assert_eq!(
            law2.control_sized(&input, &x).to_bits(),
            law2.control(&input).to_bits()
        );
    }

    #[test]
    fn law_2_refuses_mismatched_bounds() {
        let e = SwitchingGainLaw::new(0.1, vec![0.0; 3], Switching::Sign, &test_p_inv())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("control.delta") && e.contains('3') && e.contains('4'),
            "{e}"
        );
        let big = DMatrix::<f64>::identity(MAX_STATES + 1, MAX_STATES + 1);
        let delta = vec![0.0; MAX_STATES + 1];
        assert!(SwitchingGainLaw::new(0.1, delta, Switching::Sign, &big).is_err());
    }
}
