//! Control laws (eqs. 32 and 37-38) behind one trait.
//!
//! A law adds a discontinuous (or boundary-layer) term to the equivalent control u_eq of
//! eq. 26; the [`Controller`](crate::sim::Controller) computes s and u_eq and calls the law.

use nalgebra::DMatrix;
use serde::Serialize;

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
    #[inline]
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
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwitchingGainLaw {
    /// Discontinuity gain M = eta, V.
    pub gain: f64,
    /// Bounds delta_0..delta_(n-1) on the changes of a_0..a_(n-1) (eq. 34).
    pub delta: Vec<f64>,
    /// sign or boundary layer (applied to s; sign(x_i s) becomes sign(x_i) sat(s/phi)).
    pub switching: Switching,
    /// P^-1, row-major, n x n.
    #[serde(skip)]
    p_inv: Vec<f64>,
}

impl SwitchingGainLaw {
    /// Builds law 2 from its gain, bounds and the canonical transform `P^-1`.
    pub fn new(gain: f64, delta: Vec<f64>, switching: Switching, p_inv: &DMatrix<f64>) -> Self {
        let n = p_inv.nrows();
        let p_inv = (0..n * n).map(|k| p_inv[(k / n, k % n)]).collect();
        Self {
            gain,
            delta,
            switching,
            p_inv,
        }
    }

    /// The state-dependent gain of eq. 36 at state x: `M + sum delta_(i-1) |X_i|`.
    pub fn equivalent_gain(&self, x: &[f64]) -> f64 {
        let n = self.delta.len();
        self.gain
            + (0..n)
                .map(|i| {
                    let xi: f64 = (0..n).map(|j| self.p_inv[i * n + j] * x[j]).sum();
                    self.delta[i] * xi.abs()
                })
                .sum::<f64>()
    }
}

impl ControlLaw for SwitchingGainLaw {
    fn name(&self) -> &'static str {
        "switching-gain"
    }
    #[inline]
    fn control(&mut self, i: &LawInput) -> f64 {
        let n = self.delta.len();
        let w = self.switching.eval(i.s);
        let mut kx = 0.0;
        for r in 0..n {
            let row = &self.p_inv[r * n..(r + 1) * n];
            let xr: f64 = row.iter().zip(i.x).map(|(p, x)| p * x).sum();
            // delta sign(x_i s) x_i = delta |x_i| sign(s); with a boundary layer sign(s) -> sat.
            kx += self.delta[r] * xr.abs() * w;
        }
        i.u_eq + kx + self.gain * w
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
    #[inline]
    fn control(&mut self, i: &LawInput) -> f64 {
        match self {
            AnyLaw::Sign(l) => l.control(i),
            AnyLaw::SwitchingGain(l) => l.control(i),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// NOTES.md item 7: law 2 equals law 1 with the gain of eq. 36, at every state and s.
    #[test]
    fn law_2_is_law_1_with_the_eq_36_gain() {
        let p_inv = DMatrix::from_fn(4, 4, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 5.0 } else { 0.0 }
        });
        let delta = vec![0.0, 0.3, 1.7, 0.05];
        let mut law2 = SwitchingGainLaw::new(0.001, delta, Switching::Sign, &p_inv);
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
            let mut law1 = SignLaw {
                gain: law2.equivalent_gain(&x),
                switching: Switching::Sign,
            };
            assert_relative_eq!(
                law2.control(&input),
                law1.control(&input),
                max_relative = 1e-14
            );
        }
    }

    #[test]
    fn boundary_layer_is_linear_inside() {
        let sat = Switching::Saturation { width: 0.1 };
        assert_relative_eq!(sat.eval(0.05), 0.5);
        assert_eq!(sat.eval(3.0), 1.0);
        assert_eq!(Switching::Sign.eval(0.0), 0.0);
    }
}
