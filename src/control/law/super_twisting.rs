//! The super-twisting algorithm, a second-order sliding mode (Levant, 1993), on the PI surface.
//!
//! # The law
//!
//! `u_k = u_eq + k1 |s_k|^(1/2) sign(s_k) + v_k`, `v_(k+1) = v_k + h k2 sign(s_k)`, `v_0 = 0`:
//! law 1's sign convention (eq. 32), with the discontinuous term moved under an integral. Since
//! `sigma_x b = 1`, `u = u_eq + w` gives `s' = -w + d` along the loop, `d` the perturbation the
//! design model does not see (matched uncertainty, eq. 34, and sampling). With `v` absorbing
//! `d`, that is the super-twisting system
//!
//! ```text
//! s' = -k1 |s|^(1/2) sign(s) + xi,    xi' = -k2 sign(s) + d'
//! ```
//!
//! (`xi = d - v`), which reaches `s = s' = 0` in finite time when `|d'| <= L` and the gains
//! are large enough for L. u is continuous: the switching acts on u's derivative, which is what
//! the algorithm offers against chattering.
//!
//! # Gains
//!
//! Either given, or derived from L by a sufficient condition for finite-time convergence under
//! every perturbation with `|d'| <= L`, proved with the quadratic Lyapunov function of Moreno and
//! Osorio ("Strict Lyapunov functions for the super-twisting algorithm", IEEE Trans. Automatic
//! Control 57(4), 1035-1040, 2012). In their coordinates `zeta = (|s|^(1/2) sign(s), xi)` the
//! system above reads, off `s = 0`, `zeta' = |zeta_1|^(-1) A(theta) zeta` with
//!
//! ```text
//! A(theta) = [[-k1/2, 1/2], [-k2 + theta L, 0]],   theta = d' sign(s) / L in [-1, 1],
//! P = [[2 k2 + k1^2/2, -k1/2], [-k1/2, 1]]         (their P, positive definite for k1, k2 > 0).
//! ```
//!
//! `V = zeta^T P zeta` gives `V' = -|zeta_1|^(-1) zeta^T Q(theta) zeta`, `Q = -(A^T P + P A)`:
//!
//! ```text
//! Q(theta) = [[k1 (k2 + k1^2/2 + theta L), -(k1^2/2 + theta L)], [-(k1^2/2 + theta L), k1/2]],
//! det Q(theta) = (k1^2 k2 - theta L k1^2 - 2 theta^2 L^2) / 2.
//! ```
//!
//! `det Q` is concave in theta, so it is least at theta = 1 or -1, and the diagonal is positive
//! once `k2 > L`: Q(theta) is positive definite for every `|theta| <= 1` exactly when
//!
//! ```text
//! k2 > L + 2 L^2 / k1^2.
//! ```
//!
//! Then, with q the least eigenvalue of Q over theta = +-1 (`zeta^T Q zeta` is affine in theta)
//! and `|zeta_1| <= |zeta|`, `V' <= -q lambda_min(P)^(1/2) / lambda_max(P) V^(1/2)`: V reaches 0
//! in finite time, and with it s and s'. The derived gains keep Levant's `k1 = 1.5 sqrt(L)`
//! (Levant, 1998, "Robust exact differentiation via sliding mode technique", Automatica 34(3),
//! 379-384) and take k2 10 % above the bound, `k2 = 1.1 (L + 2 L^2 / k1^2) = 1.1 (17/9) L`,
//! as Levant's `k2 = 1.1 L` is 10 % above the necessary `k2 > L` (for `k2 < L`, the
//! perturbation `d' = L sign(s)` is never absorbed by v). Levant's own pair (1.5 sqrt(L),
//! 1.1 L) is below this bound: it converges in his simulations, but this function does not
//! certify it. [`SuperTwistingGains`] reports, for derived and for given gains, both the
//! necessary condition and the sufficient one; `super_twisting::tests` checks the algebra above
//! against the matrix products and the convergence on the worst-case perturbation.
//!
//! # Sampling
//!
//! Sampled at period h, the algorithm keeps `|s| = O(h^2)` and `|s'| = O(h)` once it has
//! converged (Levant, 2007, "Principles of 2-sliding mode design", Automatica 43(4), 576-586);
//! first-order sliding modes keep only `|s| = O(h)`. The tests measure that order on the arm.

use serde::Serialize;

use super::{ControlLaw, LawInput, Switching};
use crate::error::{Error, Result};

/// Where the gains came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GainSource {
    /// `k1` and `k2` given in the scenario.
    Given,
    /// Derived from L: `k1 = 1.5 sqrt(L)`, `k2 = 1.1 (L + 2 L^2 / k1^2)`, 10 % above the
    /// sufficient condition of the [module documentation](self).
    SufficientCondition,
}

/// The super-twisting gains and the conditions they satisfy, as `design --json` reports them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuperTwistingGains {
    /// Gain of the `|s|^(1/2) sign(s)` term, V^(1/2) s^(-1/2) (s in V s).
    pub k1: f64,
    /// Gain of the integrated `sign(s)`, V/s.
    pub k2: f64,
    /// The bound L on `|d'|`, the perturbation's derivative, V/s: the gains are derived from it
    /// or checked against it.
    pub rate_bound: f64,
    /// Where the gains came from.
    pub source: GainSource,
    /// The conditions, in words.
    pub condition: String,
    /// Whether `k2 > L`, the condition any gains must meet for v to absorb a perturbation whose
    /// derivative reaches L.
    pub k2_exceeds_rate_bound: bool,
    /// `L + 2 L^2 / k1^2`, V/s: the k2 above which convergence is proved for every `|d'| <= L`
    /// (the [module documentation](self)); `None` where it overflows (no finite k2 meets it).
    pub sufficient_k2: Option<f64>,
    /// Whether `k2 > L + 2 L^2 / k1^2`.
    pub satisfies_sufficient_condition: bool,
}

/// `L + 2 L^2 / k1^2`, formed as `L + 2 L (L / k1^2)` so that it overflows only where the bound
/// itself does.
fn sufficient_k2(k1: f64, rate_bound: f64) -> Option<f64> {
    let l = rate_bound;
    let bound = l + 2.0 * l * (l / (k1 * k1));
    bound.is_finite().then_some(bound)
}

impl SuperTwistingGains {
    fn checked(k1: f64, k2: f64, rate_bound: f64, source: GainSource, condition: String) -> Self {
        let bound = sufficient_k2(k1, rate_bound);
        Self {
            k1,
            k2,
            rate_bound,
            source,
            condition,
            k2_exceeds_rate_bound: k2 > rate_bound,
            sufficient_k2: bound,
            satisfies_sufficient_condition: bound.is_some_and(|b| k2 > b),
        }
    }

    /// The gains derived from a bound `rate_bound` = L (> 0, finite) on `|d'|`:
    /// `k1 = 1.5 sqrt(L)`, `k2 = 1.1 (L + 2 L^2 / k1^2)` (the [module documentation](self)).
    ///
    /// Errors: L not finite and > 0; L so large that k2 overflows (named as derived from
    /// `control.super_twisting.rate_bound`).
    pub fn from_rate_bound(rate_bound: f64) -> Result<Self> {
        const KEY: &str = "control.super_twisting.rate_bound";
        crate::error::require_positive(KEY, rate_bound)?;
        let k1 = 1.5 * rate_bound.sqrt();
        let k2 = sufficient_k2(k1, rate_bound)
            .map(|b| 1.1 * b)
            .filter(|k2| k2.is_finite())
            .ok_or_else(|| {
                Error::invalid(
                    KEY,
                    rate_bound,
                    "is too large: the derived k2 = 1.1 (L + 2 L^2 / k1^2) = 2.08 L overflows",
                )
            })?;
        Ok(Self::checked(
            k1,
            k2,
            rate_bound,
            GainSource::SufficientCondition,
            "k1 = 1.5 sqrt(L), k2 = 1.1 (L + 2 L^2/k1^2): k2 > L + 2 L^2/k1^2, sufficient by \
             the Lyapunov function of Moreno and Osorio (2012); k2 > L, necessary"
                .into(),
        ))
    }

    /// Given gains (finite, > 0), checked against L (finite, > 0).
    ///
    /// Errors: a gain or L not finite and > 0, named by its scenario key.
    pub fn given(k1: f64, k2: f64, rate_bound: f64) -> Result<Self> {
        crate::error::require_positive("control.super_twisting.k1", k1)?;
        crate::error::require_positive("control.super_twisting.k2", k2)?;
        crate::error::require_positive("control.super_twisting.rate_bound", rate_bound)?;
        Ok(Self::checked(
            k1,
            k2,
            rate_bound,
            GainSource::Given,
            "given gains, checked against k2 > L + 2 L^2/k1^2 (sufficient, Moreno and Osorio \
             2012) and k2 > L (necessary)"
                .into(),
        ))
    }
}

/// The super-twisting law on the PI surface (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuperTwistingLaw {
    /// The gains and their condition.
    pub gains: SuperTwistingGains,
    /// The controller period h, s (the integrator's step).
    pub step: f64,
    /// The integral term v_k, V.
    #[serde(skip)]
    v: f64,
}

impl SuperTwistingLaw {
    /// The law with `gains`, sampled at `step` = h.
    ///
    /// Errors: h not finite and > 0.
    pub fn new(gains: SuperTwistingGains, step: f64) -> Result<Self> {
        if !(step.is_finite() && step > 0.0) {
            return Err(Error::invalid(
                "simulation.step",
                step,
                "must be finite and > 0",
            ));
        }
        Ok(Self {
            gains,
            step,
            v: 0.0,
        })
    }

    /// The integral term v_k that the next sample will use, V.
    pub fn integral(&self) -> f64 {
        self.v
    }
}

impl ControlLaw for SuperTwistingLaw {
    fn name(&self) -> &'static str {
        "super-twisting"
    }
    #[inline(never)]
    fn control(&mut self, i: &LawInput) -> f64 {
        let sign = Switching::Sign.eval(i.s);
        let u = i.u_eq + self.gains.k1 * i.s.abs().sqrt() * sign + self.v;
        self.v += self.step * self.gains.k2 * sign;
        u
    }
    fn reset(&mut self) {
        self.v = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::RefPoint;

    fn input(s: f64, u_eq: f64) -> LawInput<'static> {
        LawInput {
            s,
            u_eq,
            x: &[],
            r: RefPoint::default(),
        }
    }

    /// The recurrence of the module documentation, step by step, against a hand evaluation.
    #[test]
    fn the_law_is_the_documented_recurrence() {
        let gains = SuperTwistingGains::given(2.0, 3.0, 1.0).unwrap();
        let mut law = SuperTwistingLaw::new(gains, 0.01).unwrap();
        // s = 4: u = 0.5 + 2 * 2 + 0 = 4.5, then v = 0.03.
        assert_eq!(law.control(&input(4.0, 0.5)), 4.5);
        assert_eq!(law.integral(), 0.01 * 3.0);
        // s = -0.25: u = 0 - 2 * 0.5 + 0.03, then v = 0.03 - 0.03 = 0.
        assert_eq!(law.control(&input(-0.25, 0.0)), -1.0 + 0.03);
        assert_eq!(law.integral(), 0.0);
        // s = 0: no switching, v unchanged.
        law.control(&input(1.0, 0.0));
        let v = law.integral();
        assert_eq!(law.control(&input(0.0, 0.2)), 0.2 + v);
        assert_eq!(law.integral(), v);
        law.reset();
        assert_eq!(law.integral(), 0.0);
    }

    #[test]
    fn derived_gains_meet_both_conditions_and_bad_values_are_named() {
        let g = SuperTwistingGains::from_rate_bound(4.0).unwrap();
        // k1 = 1.5 sqrt(4) = 3; L + 2 L^2 / k1^2 = 4 + 32/9 = 68/9.
        assert_eq!(g.k1, 3.0);
        assert!((g.sufficient_k2.unwrap() - 68.0 / 9.0).abs() <= 1e-15 * 68.0 / 9.0);
        assert!((g.k2 - 1.1 * 68.0 / 9.0).abs() <= 1e-15 * g.k2);
        assert!(g.k2_exceeds_rate_bound && g.satisfies_sufficient_condition);
        assert_eq!(g.source, GainSource::SufficientCondition);
        // Levant's pair (1.5 sqrt(L), 1.1 L) meets the necessary condition only.
        let g = SuperTwistingGains::given(3.0, 4.4, 4.0).unwrap();
        assert!(g.k2_exceeds_rate_bound && !g.satisfies_sufficient_condition);
        let g = SuperTwistingGains::given(1.0, 0.5, 1.0).unwrap();
        assert!(!g.k2_exceeds_rate_bound && !g.satisfies_sufficient_condition);
        // A k1 so small that the bound overflows: no k2 meets it, and none is claimed to.
        let g = SuperTwistingGains::given(1e-200, 1e300, 1.0).unwrap();
        assert_eq!(g.sufficient_k2, None);
        assert!(!g.satisfies_sufficient_condition);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = SuperTwistingGains::from_rate_bound(bad)
                .unwrap_err()
                .to_string();
            assert!(e.contains("control.super_twisting.rate_bound"), "{e}");
            let e = SuperTwistingGains::given(1.0, bad, 1.0)
                .unwrap_err()
                .to_string();
            assert!(e.contains("control.super_twisting.k2"), "{e}");
        }
        let e = SuperTwistingGains::from_rate_bound(1e308)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("control.super_twisting.rate_bound") && e.contains("overflows"),
            "{e}"
        );
        assert!(SuperTwistingGains::from_rate_bound(1e300)
            .unwrap()
            .k2
            .is_finite());
        let g = SuperTwistingGains::given(1.0, 1.0, 1.0).unwrap();
        assert!(SuperTwistingLaw::new(g, 0.0).is_err());
    }

    /// `Q = -(A^T P + P A)` for the module documentation's A(theta) and P, by matrix products.
    fn q_by_products(k1: f64, k2: f64, l: f64, theta: f64) -> nalgebra::Matrix2<f64> {
        let a = nalgebra::Matrix2::new(-k1 / 2.0, 0.5, -k2 + theta * l, 0.0);
        let p = nalgebra::Matrix2::new(2.0 * k2 + k1 * k1 / 2.0, -k1 / 2.0, -k1 / 2.0, 1.0);
        -(a.transpose() * p + p * a)
    }

    /// The documented closed forms of Q and det Q agree with the matrix products, and the
    /// condition `k2 > L + 2 L^2/k1^2` is where Q(theta) stops being positive definite on
    /// [-1, 1]: just above it both Q(1) and Q(-1) (hence every Q(theta), affine in theta) have
    /// positive eigenvalues, just below it Q(1) has a negative one.
    #[test]
    fn the_lyapunov_condition_is_where_q_loses_definiteness() {
        for (k1, l) in [(1.0, 1.0), (3.0, 4.0), (0.2, 7.0), (15.0, 0.5), (1.5, 1.0)] {
            let bound = sufficient_k2(k1, l).unwrap();
            for theta in [-1.0, -0.3, 0.0, 0.6, 1.0] {
                let k2 = 1.7 * l;
                let q = q_by_products(k1, k2, l, theta);
                let c = k1 * k1 / 2.0 + theta * l;
                let closed = nalgebra::Matrix2::new(k1 * (k2 + c), -c, -c, k1 / 2.0);
                assert!(
                    (q - closed).norm() <= 1e-13 * closed.norm(),
                    "{q} vs {closed}"
                );
                let det = (k1 * k1 * k2 - theta * l * k1 * k1 - 2.0 * theta * theta * l * l) / 2.0;
                assert!((q.determinant() - det).abs() <= 1e-12 * (k1 * k1 * k2).max(1.0));
            }
            let least = |k2: f64| {
                [-1.0, 1.0].map(|theta| {
                    q_by_products(k1, k2, l, theta)
                        .symmetric_eigenvalues()
                        .min()
                })
            };
            let above = least(bound * (1.0 + 1e-6));
            assert!(above.iter().all(|&e| e > 0.0), "k1 {k1} L {l}: {above:?}");
            let below = least(bound * (1.0 - 1e-6));
            assert!(below[1] < 0.0, "k1 {k1} L {l}: Q(1) {:?}", below);
        }
    }

    /// The scalar super-twisting system of the module documentation under the worst
    /// perturbation the bound allows, `d' = L sign(s)` (it pushes s away at every instant),
    /// sampled as the law is (s' integrated exactly over a period with u held, v stepped by
    /// Euler): with the derived gains s converges to the sampling band, and that band shrinks
    /// with h^2 (Levant 2007: halving h divides it by about 4; a first-order sliding mode's
    /// would only halve). With `k2 < L` the same perturbation wins and s grows without bound.
    #[test]
    fn derived_gains_converge_under_the_worst_perturbation() {
        /// The largest |s| over the last tenth of the run.
        fn band(k1: f64, k2: f64, l: f64, h: f64, t_end: f64) -> f64 {
            let (mut s, mut v, mut d) = (1.0_f64, 0.0_f64, 0.0_f64);
            let steps = (t_end / h).round() as usize;
            let mut late = 0.0_f64;
            for k in 0..steps {
                let sign = if s > 0.0 {
                    1.0
                } else if s < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                // w = k1 |s|^(1/2) sign(s) + v held over the period; d' = L sign(s_k) too.
                let w = k1 * s.abs().sqrt() * sign + v;
                v += h * k2 * sign;
                // s' = -w + d, d = d_k + L sign(s_k) t: exact over [0, h].
                s += h * (-w + d) + 0.5 * l * sign * h * h;
                d += h * l * sign;
                if k >= steps - steps / 10 {
                    late = late.max(s.abs());
                }
            }
            late
        }
        for l in [0.5, 4.0, 10.0] {
            let g = SuperTwistingGains::from_rate_bound(l).unwrap();
            let coarse = band(g.k1, g.k2, l, 2e-4, 20.0);
            let fine = band(g.k1, g.k2, l, 1e-4, 20.0);
            assert!(coarse < 1e-4, "L {l}: |s| {coarse} after 18 s");
            assert!(fine < 0.35 * coarse, "L {l}: bands {coarse} and {fine}");
            let lost = band(g.k1, 0.5 * l, l, 1e-4, 20.0);
            assert!(lost > 1.0, "L {l}: k2 < L should lose, |s| {lost}");
        }
    }
}
