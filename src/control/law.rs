//! Control laws (eqs. 32 and 37-38) behind one trait.
//!
//! A law adds a discontinuous (or boundary-layer) term to the equivalent control u_eq of
//! eq. 26; the [`Controller`](crate::sim::Controller) computes s and u_eq and calls the law.

use nalgebra::DMatrix;
use serde::Serialize;

use crate::error::{Error, Result};

/// How sign(s) is realised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Switching {
    /// The discontinuous sign(s), with sign(0) = 0.
    Sign,
    /// The boundary layer sat(s / width): linear inside |s| < width, a usual remedy for
    /// chattering at the price of a residual error of order width.
    Saturation {
        /// Boundary-layer width phi (> 0), in units of s.
        width: f64,
    },
}

impl Switching {
    /// sign(s) or sat(s / width).
    #[inline]
    pub fn eval(self, s: f64) -> f64 {
        match self {
            Switching::Sign => {
                if s > 0.0 {
                    1.0
                } else if s < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Switching::Saturation { width } => (s / width).clamp(-1.0, 1.0),
        }
    }
}

/// What a law sees at one sample.
#[derive(Debug, Clone, Copy)]
pub struct LawInput<'a> {
    /// Sliding variable s_k.
    pub s: f64,
    /// Equivalent control u_eq of eq. 26, V.
    pub u_eq: f64,
    /// State estimate in physical coordinates.
    pub x: &'a [f64],
}

/// A control law: the voltage to apply from s, u_eq and the state estimate.
///
/// `&mut self` lets later laws keep internal state (a super-twisting integrator, say).
pub trait ControlLaw {
    /// Short name for reports.
    fn name(&self) -> &'static str;
    /// The control voltage u_k.
    fn control(&mut self, input: &LawInput) -> f64;
    /// As [`control`](Self::control), with `x = input.x` as an array of a size known at
    /// compile time, for the simulator's inner loop. It must return the same bits as
    /// `control`; the default calls it, and a law overrides it when fixed-size arithmetic pays
    /// (law 2's `P^-1 x`).
    #[inline(always)]
    fn control_sized<const N: usize>(&mut self, input: &LawInput, x: &[f64; N]) -> f64
    where
        Self: Sized,
    {
        let _ = x;
        self.control(input)
    }
}

/// Law 1, eq. 32: `u = u_eq + M sign(s)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignLaw {
    /// Discontinuity gain M, V (eq. 33: M >= eta).
    pub gain: f64,
    /// sign or boundary layer.
    pub switching: Switching,
}

impl ControlLaw for SignLaw {
    fn name(&self) -> &'static str {
        "sign"
    }
    #[inline(always)]
    fn control(&mut self, i: &LawInput) -> f64 {
        i.u_eq + self.gain * self.switching.eval(i.s)
    }
}

/// Law 2, eqs. 37-38: `u = u_eq + K X + M sign(s)` with `k_i = delta_(i-1) sign(x_i s)` on the
/// canonical state `X = P^-1 x`.
///
/// Since `k_i x_i = delta_(i-1) |x_i| sign(s)`, the law equals law 1 with the state-dependent
/// gain `M + sum delta_(i-1) |x_i|` of eq. 36 (NOTES.md item 7): its discontinuity is not
/// smaller in amplitude than law 1 with that gain; what it buys is an amplitude that shrinks
/// with the canonical state instead of a fixed worst-case M.
///
/// # Arithmetic
///
/// The law is evaluated in that form, `u = u_eq + G(x) sign(s)` with
/// `G(x) = M + sum_i delta_(i-1) |X_i|` ([`equivalent_gain`](Self::equivalent_gain)): `G`
/// depends on the state only, so a processor computes it while s is still being formed, and
/// the switching term costs one multiplication after `sign(s)`. Each `X_i` is summed left to
/// right, `((p_i0 x_0 + p_i1 x_1) + ...)`; the sum over i is formed as `dot` forms its sums
/// (even and odd terms apart, then added), then added to M. The fixed-size path gives the same
/// bits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwitchingGainLaw {
    /// Discontinuity gain M = eta, V.
    pub gain: f64,
    /// Bounds delta_0..delta_(n-1) on the changes of a_0..a_(n-1) (eq. 34).
    pub delta: Vec<f64>,
    /// sign or boundary layer (applied to s; sign(x_i s) becomes sign(x_i) sat(s/phi)).
    pub switching: Switching,
    /// P^-1, column-major (column j is entries `j n .. (j + 1) n`), n x n: `X = P^-1 x` is then
    /// a sum of columns scaled by `x_j`, which vectorises across rows.
    #[serde(skip)]
    p_inv: Vec<f64>,
}

impl SwitchingGainLaw {
    /// Builds law 2 from its gain, bounds and the canonical transform `P^-1`.
    ///
    /// Errors: `p_inv` not square, larger than [`MAX_STATES`], or `delta` without one entry
    /// per canonical state.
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
        if delta.len() != n {
            return Err(Error::DimensionMismatch {
                field: "control.delta".into(),
                expected: n,
                found: delta.len(),
                why: "one bound per canonical coefficient a_0..a_(n-1)".into(),
            });
        }
        Ok(Self {
            gain,
            delta,
            switching,
            p_inv: p_inv.as_slice().to_vec(),
        })
    }

    /// The state-dependent gain of eq. 36 at state x: `M + sum delta_(i-1) |X_i|`, `X = P^-1 x`.
    #[inline]
    pub fn equivalent_gain(&self, x: &[f64]) -> f64 {
        let n = self.delta.len();
        let mut canonical = [0.0; MAX_STATES];
        let canonical = &mut canonical[..n];
        for (j, (column, &xj)) in self.p_inv.chunks_exact(n).zip(x).enumerate() {
            for (c, &p) in canonical.iter_mut().zip(column) {
                *c = if j == 0 { p * xj } else { *c + p * xj };
            }
        }
        self.gain + weighted_abs_sum(&self.delta, canonical)
    }

    /// [`equivalent_gain`](Self::equivalent_gain) for a state of `N` entries (`N` = the
    /// number of states), with the same operations in the same order; `None` for another `N`.
    #[inline(always)]
    fn equivalent_gain_sized<const N: usize>(&self, x: &[f64; N]) -> Option<f64> {
        let (columns, _) = self.p_inv.as_chunks::<N>();
        let columns: &[[f64; N]; N] = columns.try_into().ok()?;
        let delta: &[f64; N] = self.delta.as_slice().try_into().ok()?;
        let mut canonical = columns[0].map(|p| p * x[0]);
        for (column, &xj) in columns.iter().zip(x).skip(1) {
            for (c, &p) in canonical.iter_mut().zip(column) {
                *c += p * xj;
            }
        }
        Some(self.gain + weighted_abs_sum(delta, &canonical))
    }
}

/// The largest state the fixed buffers of the laws hold (the simulator's limit).
pub const MAX_STATES: usize = 24;

/// `sum_i w_i |v_i|` as [`dot`](crate::sim::controller::dot) sums: the even and the odd terms
/// apart, each left to right from -0.0, then added (two chains of additions: the gain lies on
/// the closed loop's critical path, from the state to u).
#[inline(always)]
fn weighted_abs_sum(w: &[f64], v: &[f64]) -> f64 {
    let (mut even, mut odd) = (-0.0, -0.0);
    for (k, (w, v)) in w.iter().zip(v).enumerate() {
        if k % 2 == 0 {
            even += w * v.abs();
        } else {
            odd += w * v.abs();
        }
    }
    even + odd
}

impl ControlLaw for SwitchingGainLaw {
    fn name(&self) -> &'static str {
        "switching-gain"
    }
    #[inline(always)]
    fn control(&mut self, i: &LawInput) -> f64 {
        // delta sign(X_i s) X_i = delta |X_i| sign(s); with a boundary layer sign(s) -> sat.
        i.u_eq + self.equivalent_gain(i.x) * self.switching.eval(i.s)
    }
    #[inline(always)]
    fn control_sized<const N: usize>(&mut self, i: &LawInput, x: &[f64; N]) -> f64 {
        match self.equivalent_gain_sized(x) {
            Some(g) => i.u_eq + g * self.switching.eval(i.s),
            None => self.control(i),
        }
    }
}

/// The laws a scenario can name, as one concrete type so the simulation loop is monomorphic.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum AnyLaw {
    /// Law 1.
    Sign(SignLaw),
    /// Law 2.
    SwitchingGain(SwitchingGainLaw),
}

impl ControlLaw for AnyLaw {
    fn name(&self) -> &'static str {
        match self {
            AnyLaw::Sign(l) => l.name(),
            AnyLaw::SwitchingGain(l) => l.name(),
        }
    }
    #[inline(always)]
    fn control(&mut self, i: &LawInput) -> f64 {
        match self {
            AnyLaw::Sign(l) => l.control(i),
            AnyLaw::SwitchingGain(l) => l.control(i),
        }
    }
    #[inline(always)]
    fn control_sized<const N: usize>(&mut self, i: &LawInput, x: &[f64; N]) -> f64 {
        match self {
            AnyLaw::Sign(l) => l.control_sized(i, x),
            AnyLaw::SwitchingGain(l) => l.control_sized(i, x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn test_p_inv() -> DMatrix<f64> {
        // Not symmetric, so that a row/column mix-up in the storage would show.
        DMatrix::from_fn(4, 4, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 5.0 } else { 0.1 * j as f64 }
        })
    }

    /// Eqs. 37-38 as printed, `u = u_eq + sum k_i X_i + M sign(s)` with
    /// `k_i = delta_(i-1) sign(X_i s)`, on `X = P^-1 x` from nalgebra: the law, evaluated in
    /// the eq. 36 form (NOTES.md item 7), gives the same voltage, by both of its paths.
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
            let mut law1 = SignLaw {
                gain: law2.equivalent_gain(&x),
                switching: Switching::Sign,
            };
            assert_eq!(law1.control(&input).to_bits(), u.to_bits());
            checked += usize::from(s != 0.0 && u != 0.37);
        }
        assert!(checked > 30, "the switching term must be exercised");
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

    #[test]
    fn boundary_layer_is_linear_inside() {
        let sat = Switching::Saturation { width: 0.1 };
        assert_relative_eq!(sat.eval(0.05), 0.5);
        assert_eq!(sat.eval(3.0), 1.0);
        assert_eq!(Switching::Sign.eval(0.0), 0.0);
    }
}
