//! Exact natural frequencies of the flexible link: a uniform Euler-Bernoulli beam clamped to a hub
//! that is free to rotate, with an optional tip payload.
//!
//! These are the reference values an assumed-modes model of the same arm converges to. With the
//! absolute deflection Y(x, t) = x theta + y and Y = W(x) e^{i omega t}, the mode shape satisfies
//! W'''' = beta^4 W, beta^4 = rho A omega^2 / (E I), with the boundary conditions
//!
//! - hub, x = 0: W(0) = 0 (the hub does not translate) and the hub balance
//!   J theta_ddot = E I Y''(0), i.e. E I W''(0) + J omega^2 W'(0) = 0;
//! - tip, x = L: moment E I W''(L) = J_p omega^2 W'(L) and shear E I W'''(L) = -m_p omega^2 W(L).
//!
//! In the dimensionless variables xi = x / L and mu = beta L, and with the ratios
//! r = J / (rho A L^3), alpha = m_p / (rho A L) and j = J_p / (rho A L^3), the four conditions are
//! linear in the coefficients of W and their 4 x 4 determinant vanishes exactly at the
//! eigenvalues mu_k; omega_k = mu_k^2 / L^2 sqrt(E I / (rho A)). Without payload the determinant
//! is proportional to (sin mu cosh mu - sinh mu cos mu) + r mu^3 (1 + cos mu cosh mu).
//!
//! Roots are bracketed by a scan in mu and refined by Brent's method on the determinant. The
//! scan cannot miss a root: every interval is checked against an independent count of the
//! natural frequencies below omega (the Wittrick-Williams algorithm), and is split until
//! the count and the sign changes of the determinant agree.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Matrix4, RowVector4};

use crate::error::{Error, Result};
use crate::physics::params::ArmParams;

/// Largest number of roots one call may ask for.
const MAX_COUNT: usize = 50;

/// Scan step in mu above mu = 1; below 1 the step is proportional to mu, so that a heavy payload
/// (first root far below 1) is resolved as finely, relatively, as a light one.
const SCAN_STEP: f64 = 0.05;

/// Relative tolerance of the Brent refinement.
const ROOT_TOLERANCE: f64 = 1e-14;

/// Hub inertia ratios beyond this are clamped: the roots then differ from the clamped-hub ones
/// by about 1 / (r mu^3), below rounding, and clamping keeps r mu^4 far from overflow.
const MAX_HUB_RATIO: f64 = 1e16;

/// Below this first root the determinant, which vanishes like mu^3 at the rigid mode, has lost
/// too many digits to cancellation for the roots to be trusted.
const MIN_FIRST_ROOT: f64 = 1e-3;

/// Deepest interval splitting before the scan gives up.
const MAX_SPLIT_DEPTH: u32 = 60;

/// Exact natural frequencies (rad/s) of the flexible modes of the arm on a free hub.
///
/// The beam is a uniform Euler-Bernoulli beam clamped to a hub of inertia `hub_inertia`
/// (kg m^2) that is free to rotate, carrying the tip payload of `arm` (mass and rotary inertia).
/// The `count` lowest flexible frequencies are returned in ascending order; the rigid-body mode
/// (omega = 0) is excluded. `count` must be in 1..=50.
///
/// omega_k = mu_k^2 / L^2 sqrt(E I / (rho A)), with mu_k from [`exact_eigenvalues`].
pub fn exact_frequencies(arm: &ArmParams, hub_inertia: f64, count: usize) -> Result<Vec<f64>> {
    let mu = exact_eigenvalues(arm, hub_inertia, count)?;
    let scale = (arm.flexural_rigidity() / arm.linear_density()).sqrt() / arm.length.powi(2);
    if !scale.is_finite() {
        return Err(Error::Numerical {
            routine: "exact_frequencies".into(),
            detail: format!("sqrt(E I / (rho A)) / L^2 = {scale} is not finite"),
        });
    }
    Ok(mu.into_iter().map(|m| m * m * scale).collect())
}

/// Roots mu_k = beta_k L of the frequency equation, ascending, the rigid mode mu = 0 excluded.
///
/// Same arguments and conventions as [`exact_frequencies`]. The mode shape is written in the
/// basis W = a e^{-beta x} + b e^{beta (x - L)} + c cos(beta x) + d sin(beta x) rather than the
/// textbook cosh/sinh: every basis function and its scaled derivatives stay within [-1, 1] on
/// [0, L], so the determinant neither overflows nor loses digits to the cancellation of two huge
/// cosh terms at large mu. Each root is refined to about 1e-14 relative; a payload of more than
/// about 1e4 beam masses, which pushes the first root far below 1, costs a few digits there, and
/// one whose first root may lie below 1e-3 is refused with [`Error::Numerical`].
pub fn exact_eigenvalues(arm: &ArmParams, hub_inertia: f64, count: usize) -> Result<Vec<f64>> {
    if !(1..=MAX_COUNT).contains(&count) {
        return Err(Error::invalid(
            "count",
            count,
            format!("must be in 1..={MAX_COUNT}"),
        ));
    }
    if !(hub_inertia.is_finite() && hub_inertia > 0.0) {
        return Err(Error::invalid(
            "hub_inertia",
            hub_inertia,
            "must be finite and > 0",
        ));
    }
    arm.validate("arm")?;
    let ratios = Ratios::new(arm, hub_inertia)?;
    find_roots(&ratios, count)
}

/// The problem in dimensionless form.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ratios {
    /// r = J / (rho A L^3).
    hub: f64,
    /// alpha = m_p / (rho A L).
    mass: f64,
    /// j = J_p / (rho A L^3).
    rotary: f64,
}

impl Ratios {
    fn new(arm: &ArmParams, hub_inertia: f64) -> Result<Self> {
        let rho_a = arm.linear_density();
        let rho_a_l3 = rho_a * arm.length.powi(3);
        let ratios = Self {
            hub: (hub_inertia / rho_a_l3).min(MAX_HUB_RATIO),
            mass: arm.payload_mass / (rho_a * arm.length),
            rotary: arm.payload_inertia / rho_a_l3,
        };
        let finite = |v: f64| v.is_finite() && v >= 0.0;
        if !(finite(ratios.hub) && ratios.hub > 0.0) {
            return Err(Error::invalid(
                "hub_inertia",
                hub_inertia,
                "J / (rho A L^3) must be finite and > 0",
            ));
        }
        if !finite(ratios.mass) {
            return Err(Error::invalid(
                "arm.payload_mass",
                arm.payload_mass,
                "m_p / (rho A L) must be finite",
            ));
        }
        if !finite(ratios.rotary) {
            return Err(Error::invalid(
                "arm.payload_inertia",
                arm.payload_inertia,
                "J_p / (rho A L^3) must be finite",
            ));
        }
        Ok(ratios)
    }

    /// A rigorous lower bound on the first flexible root.
    ///
    /// Clamping the hub only adds a constraint, so by interlacing the first flexible frequency on
    /// a free hub is at least the first frequency of the cantilever with the same payload, and
    /// Dunkerley's bound 1/omega_1^2 <= trace(flexibility * mass) gives for that cantilever
    /// mu_1^4 >= 1 / (1/12 + alpha/3 + j).
    fn first_root_bound(&self) -> f64 {
        (1.0 / 12.0 + self.mass / 3.0 + self.rotary).powf(-0.25)
    }
}

/// The basis functions e^{-mu xi}, e^{mu (xi - 1)}, cos(mu xi), sin(mu xi) at `xi`, differentiated
/// `order` times in xi and divided by mu^order, so that every entry lies in [-1, 1].
fn scaled_basis(mu: f64, xi: f64, order: u32) -> RowVector4<f64> {
    let decay = (-mu * xi).exp();
    let growth = (mu * (xi - 1.0)).exp();
    let (s, c) = (mu * xi).sin_cos();
    match order % 4 {
        0 => RowVector4::new(decay, growth, c, s),
        1 => RowVector4::new(-decay, growth, -s, c),
        2 => RowVector4::new(decay, growth, -c, -s),
        _ => RowVector4::new(-decay, growth, s, -c),
    }
}

/// The four boundary conditions as a matrix acting on the basis coefficients.
///
/// Each condition is divided by the positive factor that keeps its entries O(1) (a power of mu
/// and 1 + ratio mu^n), which moves no root and flips no sign.
fn frequency_matrix(mu: f64, q: &Ratios) -> Matrix4<f64> {
    let hub = q.hub * mu.powi(3);
    let rotary = q.rotary * mu.powi(3);
    let mass = q.mass * mu;
    let w0 = scaled_basis(mu, 0.0, 0);
    // W_xixi + r mu^4 W_xi = mu^2 (S2 + r mu^3 S1) at the hub.
    let hub_row = (scaled_basis(mu, 0.0, 2) + scaled_basis(mu, 0.0, 1) * hub) / (1.0 + hub);
    // W_xixi - j mu^4 W_xi = mu^2 (S2 - j mu^3 S1) at the tip.
    let moment_row =
        (scaled_basis(mu, 1.0, 2) - scaled_basis(mu, 1.0, 1) * rotary) / (1.0 + rotary);
    // W_xixixi + alpha mu^4 W = mu^3 (S3 + alpha mu S0) at the tip.
    let shear_row = (scaled_basis(mu, 1.0, 3) + scaled_basis(mu, 1.0, 0) * mass) / (1.0 + mass);
    Matrix4::from_rows(&[w0, hub_row, moment_row, shear_row])
}

/// The frequency determinant: an entire function of mu whose positive zeros are the flexible
/// eigenvalues (it also vanishes, like mu^3, at the rigid mode mu = 0).
fn frequency_determinant(mu: f64, q: &Ratios) -> f64 {
    frequency_matrix(mu, q).lu().determinant()
}

/// Number of natural frequencies of the whole system strictly below omega(mu), the rigid mode
/// included, by the Wittrick-Williams algorithm; `None` too close to a point where the count is
/// ill-defined numerically (the caller moves the point).
///
/// The count is J0 + s(K): J0 is the number of clamped-clamped frequencies of the beam below
/// omega, and s(K) the number of negative eigenvalues of the dynamic stiffness of the structure in
/// the free end coordinates (theta(0), w(L), theta(L)), with the hub and the payload inertias
/// subtracted as -omega^2 J etc. It is independent of the determinant, which is what makes it a
/// check that no root was missed between two scan points.
fn modes_below(mu: f64, q: &Ratios) -> Option<usize> {
    // J0 = i - (1 - (-1)^i sgn(1 - cos mu cosh mu)) / 2 with i = floor(mu / pi) (Williams and
    // Wittrick 1970); the sign is that of sech mu - cos mu, which does not overflow. Its zeros
    // (poles of the dynamic stiffness) start at 4.73, and below pi it is positive and tiny
    // (about mu^4 / 6), so only above pi does a small value mean a nearby pole.
    let g = 1.0 / mu.cosh() - mu.cos();
    if mu > PI && g.abs() < 1e-9 {
        return None;
    }
    let i = (mu / PI).floor() as i64;
    let parity = if i % 2 == 0 { 1 } else { -1 };
    let sign = if g > 0.0 { 1 } else { -1 };
    let clamped = i - (1 - parity * sign) / 2;
    if clamped < 0 {
        return None;
    }

    // End displacements (w(0), w'(0), w(1), w'(1)) and the generalised end forces conjugate to
    // them (from the boundary term of the weak form: W'''(0), -W''(0), -W'''(1), W''(1)), both
    // in terms of the basis coefficients; the dynamic stiffness is forces * displacements^-1.
    let raw = |xi: f64, order: u32| scaled_basis(mu, xi, order) * mu.powi(order as i32);
    let displacements = Matrix4::from_rows(&[raw(0.0, 0), raw(0.0, 1), raw(1.0, 0), raw(1.0, 1)]);
    let forces = Matrix4::from_rows(&[raw(0.0, 3), -raw(0.0, 2), -raw(1.0, 3), raw(1.0, 2)]);
    let stiffness_t = displacements.transpose().lu().solve(&forces.transpose())?;
    let k = (stiffness_t + stiffness_t.transpose()) * 0.5;
    let mu4 = mu.powi(4);
    let mut structure = Matrix3::from_fn(|r, c| k[(r + 1, c + 1)]);
    structure[(0, 0)] -= q.hub * mu4;
    structure[(1, 1)] -= q.mass * mu4;
    structure[(2, 2)] -= q.rotary * mu4;
    let negative = negative_pivots(structure)?;
    Some(clamped as usize + negative)
}

/// Number of negative eigenvalues of a symmetric matrix (Sylvester's law of inertia applied to
/// Gaussian elimination without pivoting); `None` if a pivot vanishes or is not finite.
fn negative_pivots(mut a: Matrix3<f64>) -> Option<usize> {
    let mut negative = 0;
    for p in 0..3 {
        let pivot = a[(p, p)];
        if pivot == 0.0 || !pivot.is_finite() {
            return None;
        }
        if pivot < 0.0 {
            negative += 1;
        }
        for r in p + 1..3 {
            let factor = a[(r, p)] / pivot;
            for c in p + 1..3 {
                a[(r, c)] -= factor * a[(p, c)];
            }
        }
    }
    Some(negative)
}

/// A scan point: where it is, the determinant there and the mode count below it.
#[derive(Debug, Clone, Copy)]
struct Probe {
    mu: f64,
    det: f64,
    below: usize,
}

/// Evaluates a scan point at `mu`, or a few parts in 1e9 away if `mu` itself is a root of the
/// determinant or a point where the mode count is ill-defined.
fn probe(mu: f64, q: &Ratios) -> Result<Probe> {
    for nudge in [0.0, 1e-9, -1e-9, 3e-9, -3e-9, 1e-8] {
        let at = mu * (1.0 + nudge);
        let det = frequency_determinant(at, q);
        if !det.is_finite() {
            return Err(Error::Numerical {
                routine: "exact_eigenvalues".into(),
                detail: format!("frequency determinant is {det} at mu = {at}"),
            });
        }
        if det == 0.0 {
            continue;
        }
        if let Some(below) = modes_below(at, q) {
            return Ok(Probe { mu: at, det, below });
        }
    }
    Err(Error::Numerical {
        routine: "exact_eigenvalues".into(),
        detail: format!("no usable scan point near mu = {mu}"),
    })
}

/// The `count` lowest flexible roots for the ratios `q`.
fn find_roots(q: &Ratios, count: usize) -> Result<Vec<f64>> {
    let bound = q.first_root_bound();
    if bound < MIN_FIRST_ROOT {
        return Err(Error::Numerical {
            routine: "exact_eigenvalues".into(),
            detail: format!(
                "the payload is too heavy for the beam: the first root may lie below {bound:.3e}, \
                 where the determinant is dominated by rounding"
            ),
        });
    }
    let mut left = probe(0.9 * bound, q)?;
    if left.below != 1 {
        return Err(Error::Numerical {
            routine: "exact_eigenvalues".into(),
            detail: format!(
                "{} modes counted below the lower bound mu = {:.6}, expected only the rigid mode",
                left.below, left.mu
            ),
        });
    }
    // Roots are spaced by about pi asymptotically and the hub and payload add at most a few, so
    // this limit is only reached if something is badly wrong.
    let limit = (count as f64 + 10.0) * PI + 10.0;
    let mut roots = Vec::with_capacity(count + 3);
    while roots.len() < count {
        if left.mu > limit {
            return Err(Error::Numerical {
                routine: "exact_eigenvalues".into(),
                detail: format!(
                    "found {} of {count} roots below mu = {limit:.1}",
                    roots.len()
                ),
            });
        }
        let right = probe(left.mu + SCAN_STEP * left.mu.min(1.0), q)?;
        roots_between(q, &left, &right, 0, &mut roots)?;
        left = right;
    }
    roots.truncate(count);
    Ok(roots)
}

/// Appends the roots in (a.mu, b.mu) to `roots`, ascending, splitting the interval until each
/// piece holds at most one root and its sign change agrees with the mode count.
fn roots_between(q: &Ratios, a: &Probe, b: &Probe, depth: u32, roots: &mut Vec<f64>) -> Result<()> {
    let sign_change = (a.det < 0.0) != (b.det < 0.0);
    match (b.below.checked_sub(a.below), sign_change) {
        (Some(0), false) => return Ok(()),
        (Some(1), true) => {
            roots.push(refine_root(q, a, b)?);
            return Ok(());
        }
        _ => {}
    }
    if depth >= MAX_SPLIT_DEPTH || b.mu - a.mu <= 1e-12 * b.mu {
        return Err(Error::Numerical {
            routine: "exact_eigenvalues".into(),
            detail: format!(
                "mode count ({} to {}) and determinant signs disagree between mu = {} and {}",
                a.below, b.below, a.mu, b.mu
            ),
        });
    }
    let mid = probe(0.5 * (a.mu + b.mu), q)?;
    if !(a.mu < mid.mu && mid.mu < b.mu) {
        return Err(Error::Numerical {
            routine: "exact_eigenvalues".into(),
            detail: format!("cannot split the interval [{}, {}]", a.mu, b.mu),
        });
    }
    roots_between(q, a, &mid, depth + 1, roots)?;
    roots_between(q, &mid, b, depth + 1, roots)
}

/// Refines the single root bracketed by `a` and `b`.
fn refine_root(q: &Ratios, a: &Probe, b: &Probe) -> Result<f64> {
    let f = |mu: f64| frequency_determinant(mu, q);
    let root =
        brent(f, a.mu, b.mu, a.det, b.det, ROOT_TOLERANCE).ok_or_else(|| Error::Numerical {
            routine: "exact_eigenvalues".into(),
            detail: format!("Brent's method did not converge in [{}, {}]", a.mu, b.mu),
        })?;
    // The determinant is entire, so a sign change should be a zero and not a pole; a value at
    // the root that is not far below the bracket's would say otherwise.
    let at_root = f(root).abs();
    if at_root > 1e-6 * a.det.abs().max(b.det.abs()) {
        return Err(Error::Numerical {
            routine: "exact_eigenvalues".into(),
            detail: format!(
                "sign change at mu = {root} is not a zero: |det| = {at_root:.3e} against \
                 {:.3e} and {:.3e} at the bracket ends",
                a.det.abs(),
                b.det.abs()
            ),
        });
    }
    Ok(root)
}

/// Brent's root finder (zeroin) on [a, b] with f(a) = fa and f(b) = fb of opposite signs; `None`
/// if it does not converge.
fn brent(
    f: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    rel_tol: f64,
) -> Option<f64> {
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * rel_tol * b.abs();
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Some(b);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // Inverse quadratic interpolation, or the secant when only two points are distinct.
            let s = fb / fa;
            let (mut p, mut qq) = if a == c {
                (2.0 * m * s, 1.0 - s)
            } else {
                let t = fa / fc;
                let u = fb / fc;
                (
                    s * (2.0 * m * t * (t - u) - (b - a) * (u - 1.0)),
                    (t - 1.0) * (u - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                qq = -qq;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * qq - (tol * qq).abs()).min((e * qq).abs()) {
                e = d;
                d = p / qq;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
        if !fb.is_finite() {
            return None;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Hub inertia of Table 1 (the motor's J at the output shaft), kg m^2.
    const TABLE1_HUB: f64 = 2.08e-3;

    fn rho_a_l3(arm: &ArmParams) -> f64 {
        arm.linear_density() * arm.length.powi(3)
    }

    /// Roots of `f` on (lo, hi), by an independent scan and plain bisection.
    fn bisect_all(f: impl Fn(f64) -> f64, lo: f64, hi: f64, step: f64, count: usize) -> Vec<f64> {
        let mut roots = Vec::new();
        let mut a = lo;
        let mut fa = f(a);
        while roots.len() < count && a < hi {
            let b = a + step;
            let fb = f(b);
            if fa * fb < 0.0 {
                let (mut x0, mut x1, mut f0) = (a, b, fa);
                for _ in 0..200 {
                    let xm = 0.5 * (x0 + x1);
                    let fm = f(xm);
                    if (fm < 0.0) == (f0 < 0.0) {
                        x0 = xm;
                        f0 = fm;
                    } else {
                        x1 = xm;
                    }
                    if x1 - x0 <= 1e-15 * x1 {
                        break;
                    }
                }
                roots.push(0.5 * (x0 + x1));
            }
            a = b;
            fa = fb;
        }
        roots
    }

    /// The no-payload frequency equation (sin mu cosh mu - sinh mu cos mu)
    /// + r mu^3 (1 + cos mu cosh mu), divided by cosh mu so that it does not overflow.
    fn no_payload_equation(mu: f64, r: f64) -> f64 {
        (mu.sin() - mu.tanh() * mu.cos()) + r * mu.powi(3) * (1.0 / mu.cosh() + mu.cos())
    }

    /// The general closed form, derived symbolically (sympy) from the determinant of the same
    /// four boundary conditions in the cosh/sinh/cos/sin basis; it reduces to the no-payload
    /// equation for alpha = j = 0 and, divided by r mu^3 for r -> infinity, to the textbook
    /// cantilever with tip mass and rotary inertia.
    fn general_equation(mu: f64, q: &Ratios) -> f64 {
        let (s, c, sh, ch) = (mu.sin(), mu.cos(), mu.sinh(), mu.cosh());
        let (r, al, j) = (q.hub, q.mass, q.rotary);
        al * j * r * mu.powi(7) * (1.0 - c * ch)
            + al * mu.powi(4) * (j + r) * (c * sh - s * ch)
            + 2.0 * al * mu * s * sh
            - j * r * mu.powi(6) * (s * ch + c * sh)
            + 2.0 * j * mu.powi(3) * c * ch
            + r * mu.powi(3) * (1.0 + c * ch)
            + (s * ch - c * sh)
    }

    // Test 1: the general 4x4 determinant against an independent solve of the closed form.
    #[test]
    fn no_payload_roots_match_the_closed_form() {
        let arm = ArmParams::default();
        let table1_r = TABLE1_HUB / rho_a_l3(&arm);
        for r in [table1_r, 0.01, 1.0, 100.0] {
            let roots = exact_eigenvalues(&arm, r * rho_a_l3(&arm), 8).unwrap();
            let reference = bisect_all(|mu| no_payload_equation(mu, r), 0.5, 40.0, 0.01, 8);
            assert_eq!(roots.len(), 8, "r = {r}");
            assert_eq!(reference.len(), 8, "r = {r}");
            for (got, want) in roots.iter().zip(&reference) {
                assert_relative_eq!(*got, *want, max_relative = 1e-10);
            }
        }
    }

    // Test 2: the two limits of the hub inertia.
    #[test]
    fn hub_inertia_limits_give_clamped_free_and_pinned_free() {
        let arm = ArmParams::default();
        // Clamped-free roots of 1 + cos mu cosh mu = 0, as given in the task brief, to 10 digits
        // (they agree with Blevins, Formulas for Natural Frequency and Mode Shape, Table 8-1).
        let clamped = [1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349];
        let roots = exact_eigenvalues(&arm, 1e6, 4).unwrap();
        for (got, want) in roots.iter().zip(clamped) {
            assert_relative_eq!(*got, want, max_relative = 1e-8);
        }
        // Pinned-free flexible roots of tan mu = tanh mu, as given in the brief (Blevins, Table
        // 8-1).
        let pinned = [3.9266023120, 7.0685827500, 10.2101761242];
        let roots = exact_eigenvalues(&arm, 1e-12, 3).unwrap();
        for (got, want) in roots.iter().zip(pinned) {
            assert_relative_eq!(*got, want, max_relative = 1e-6);
        }
    }

    // Test 3: a cantilever with a tip mass.
    #[test]
    fn clamped_beam_with_tip_mass_ratio_one() {
        let base = ArmParams::default();
        let arm = ArmParams {
            payload_mass: base.linear_density() * base.length,
            ..base
        };
        let mu = exact_eigenvalues(&arm, 1e6, 3).unwrap();
        // Textbook value for a cantilever with tip mass ratio m_p / (rho A L) = 1 (tabulated in
        // Blevins, Formulas for Natural Frequency and Mode Shape, ch. 8; a 60-digit mpmath solve
        // of the closed form below gives 1.2479174096).
        assert!((mu[0] - 1.24792).abs() < 1e-5, "mu_1 = {}", mu[0]);
        // Independent closed form, derived here (the r -> infinity limit of general_equation):
        // 1 + cos mu cosh mu + alpha mu (cos mu sinh mu - sin mu cosh mu) = 0, alpha = 1.
        let alpha = 1.0;
        let f = |m: f64| 1.0 / m.cosh() + m.cos() + alpha * m * (m.cos() * m.tanh() - m.sin());
        let reference = bisect_all(f, 0.5, 20.0, 0.01, 3);
        assert_eq!(reference.len(), 3);
        for (got, want) in mu.iter().zip(&reference) {
            // The hub ratio is finite (about 9e7), which shifts the roots by 1e-8 or less.
            assert_relative_eq!(*got, *want, max_relative = 1e-7);
        }
    }

    // Test 4: the Table 1 arm on the Table 1 hub.
    #[test]
    fn table1_arm_frequencies() {
        let arm = ArmParams::default();
        let omega = exact_frequencies(&arm, TABLE1_HUB, 4).unwrap();
        let hz: Vec<f64> = omega.iter().map(|w| w / (2.0 * PI)).collect();
        // Computed once with this routine (and checked against an independent scipy brentq solve
        // of the no-payload closed form, r = 0.182286): 7.520759, 29.460236, 80.857482,
        // 158.108479 Hz.
        for (got, want) in hz.iter().zip([7.520759, 29.460236, 80.857482, 158.108479]) {
            assert_relative_eq!(*got, want, max_relative = 1e-6);
        }
        assert!(hz[0] > 0.0);
        assert!(hz.windows(2).all(|w| w[0] < w[1]), "{hz:?}");
        // The first frequency lies between the clamped-free (J -> infinity) and pinned-free
        // (J -> 0) first frequencies of the same beam (mu = 1.8751 and 3.9266, Blevins).
        let scale = (arm.flexural_rigidity() / arm.linear_density()).sqrt() / arm.length.powi(2);
        let clamped = 1.8751040687_f64.powi(2) * scale;
        let pinned = 3.9266023120_f64.powi(2) * scale;
        assert!(
            clamped < omega[0] && omega[0] < pinned,
            "{clamped} {} {pinned}",
            omega[0]
        );
    }

    // Test 5: bad input is an error, not a panic.
    #[test]
    fn bad_input_is_an_error() {
        let arm = ArmParams::default();
        assert!(exact_frequencies(&arm, TABLE1_HUB, 0).is_err());
        assert!(exact_frequencies(&arm, TABLE1_HUB, MAX_COUNT + 1).is_err());
        assert!(exact_frequencies(&arm, -1.0, 3).is_err());
        assert!(exact_frequencies(&arm, 0.0, 3).is_err());
        assert!(exact_frequencies(&arm, f64::NAN, 3).is_err());
        assert!(exact_frequencies(&arm, f64::INFINITY, 3).is_err());
        let nan_length = ArmParams {
            length: f64::NAN,
            ..arm
        };
        let msg = exact_frequencies(&nan_length, TABLE1_HUB, 3)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("arm.length"), "{msg}");
        let negative_mass = ArmParams {
            payload_mass: -1.0,
            ..arm
        };
        assert!(exact_eigenvalues(&negative_mass, TABLE1_HUB, 3).is_err());
        let msg = exact_eigenvalues(&arm, -1.0, 3).unwrap_err().to_string();
        assert!(msg.contains("hub_inertia"), "{msg}");
    }

    // The implemented matrix is the closed form times a positive factor: 4 e^{-mu} F / the row
    // scalings, where 2 e^{-mu} is the determinant of the change of basis from cosh/sinh and
    // -2 mu^7 F that of the unscaled conditions (sympy).
    #[test]
    fn determinant_is_the_closed_form_times_a_positive_factor() {
        let cases = [
            Ratios {
                hub: 0.3,
                mass: 0.0,
                rotary: 0.0,
            },
            Ratios {
                hub: 0.05,
                mass: 0.7,
                rotary: 0.02,
            },
            Ratios {
                hub: 4.0,
                mass: 2.5,
                rotary: 0.3,
            },
        ];
        for q in cases {
            for mu in [0.7_f64, 1.9, 3.3, 6.1, 9.4, 14.2] {
                let scaling = (1.0 + q.hub * mu.powi(3))
                    * (1.0 + q.rotary * mu.powi(3))
                    * (1.0 + q.mass * mu);
                let expected = 4.0 * (-mu).exp() * general_equation(mu, &q) / scaling;
                let got = frequency_determinant(mu, &q);
                assert_relative_eq!(got, expected, max_relative = 1e-9, epsilon = 1e-14);
            }
        }
    }

    // At low frequency the dynamic stiffness of the Wittrick-Williams count must be the static
    // stiffness of a beam element (in units of E I / L^3, lengths in L): the textbook
    // [12 6 -12 6; 6 4 -6 2; -12 -6 12 -6; 6 2 -6 4]. This pins its sign conventions.
    #[test]
    fn dynamic_stiffness_tends_to_the_static_one() {
        let mu: f64 = 1e-2;
        let raw = |xi: f64, order: u32| scaled_basis(mu, xi, order) * mu.powi(order as i32);
        let displacements =
            Matrix4::from_rows(&[raw(0.0, 0), raw(0.0, 1), raw(1.0, 0), raw(1.0, 1)]);
        let forces = Matrix4::from_rows(&[raw(0.0, 3), -raw(0.0, 2), -raw(1.0, 3), raw(1.0, 2)]);
        let k = forces * displacements.try_inverse().unwrap();
        let statics = Matrix4::new(
            12.0, 6.0, -12.0, 6.0, 6.0, 4.0, -6.0, 2.0, -12.0, -6.0, 12.0, -6.0, 6.0, 2.0, -6.0,
            4.0,
        );
        assert!((k - statics).abs().max() < 1e-4, "{k}");
    }

    #[test]
    fn mode_count_steps_by_one_at_each_root() {
        let q = Ratios {
            hub: 0.2,
            mass: 0.5,
            rotary: 0.01,
        };
        let roots = find_roots(&q, 10).unwrap();
        for (k, mu) in roots.iter().enumerate() {
            // Rigid mode plus k flexible modes below, one more just above.
            assert_eq!(modes_below(mu * (1.0 - 1e-7), &q), Some(k + 1));
            assert_eq!(modes_below(mu * (1.0 + 1e-7), &q), Some(k + 2));
        }
    }

    #[test]
    fn fifty_roots_are_found_and_space_out_by_pi() {
        let arm = ArmParams::default();
        let mu = exact_eigenvalues(&arm, TABLE1_HUB, MAX_COUNT).unwrap();
        assert_eq!(mu.len(), MAX_COUNT);
        // For large mu the hub acts as a clamp (r mu^3 >> 1), so the roots approach those of
        // 1 + cos mu cosh mu = 0, which are spaced by pi up to terms of order e^{-mu}.
        let gap = mu[MAX_COUNT - 1] - mu[MAX_COUNT - 2];
        assert!((gap - PI).abs() < 1e-6, "gap {gap}");
        let r = TABLE1_HUB / rho_a_l3(&arm);
        for m in &mu {
            // Relative to the equation's scale (about r mu^3), the residual is at rounding level.
            let residual = no_payload_equation(*m, r) / (r * m.powi(3));
            assert!(residual.abs() < 1e-10, "mu {m}: {residual}");
        }
    }

    #[test]
    fn heavy_payload_first_root_is_resolved() {
        // m_p = 1e4 beam masses: the massless-beam estimate mu_1^4 ~ 3 / alpha for a clamped hub.
        let q = Ratios {
            hub: 1e12,
            mass: 1e4,
            rotary: 0.0,
        };
        let roots = find_roots(&q, 3).unwrap();
        let estimate = (3.0_f64 / 1e4).powf(0.25);
        assert_relative_eq!(roots[0], estimate, max_relative = 1e-3);
        let f = |m: f64| 1.0 / m.cosh() + m.cos() + q.mass * m * (m.cos() * m.tanh() - m.sin());
        let reference = bisect_all(f, 0.05, 20.0, 0.001, 3);
        assert_eq!(reference.len(), 3);
        for (got, want) in roots.iter().zip(&reference) {
            assert_relative_eq!(*got, *want, max_relative = 1e-7);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        // Every root is a sign change of the independently derived general closed form, and
        // adding hub inertia lowers every frequency (Rayleigh: more inertia, same stiffness).
        #[test]
        fn roots_solve_the_general_equation(
            log_r in -3.0f64..3.0,
            log_alpha in -3.0f64..1.5,
            log_j in -4.0f64..0.0,
        ) {
            let q = Ratios {
                hub: 10f64.powf(log_r),
                mass: 10f64.powf(log_alpha),
                rotary: 10f64.powf(log_j),
            };
            let roots = find_roots(&q, 6).unwrap();
            for mu in &roots {
                let below = general_equation(mu * (1.0 - 1e-9), &q);
                let above = general_equation(mu * (1.0 + 1e-9), &q);
                prop_assert!(below * above < 0.0, "mu {mu}: {below} {above}");
            }
            let heavier = Ratios { hub: q.hub * 1.5, ..q };
            let lower = find_roots(&heavier, 6).unwrap();
            for (a, b) in lower.iter().zip(&roots) {
                prop_assert!(a < b, "{a} !< {b}");
            }
        }
    }
}
