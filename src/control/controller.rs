//! The PI-SMC controller core: sliding variable, equivalent control, law, saturation.
//!
//! It allocates nothing per sample, so the same code can later run on a microcontroller.
//!
//! # Arithmetic
//!
//! The two inner products of each sample, `sigma_x x` and `g x`, are formed by [`dot`] (two
//! interleaved partial sums), and s adds the state term last:
//! `s = ((sigma_1 theta_r + sigma_theta' theta_r') + lambda z) - sigma_x x`. Both orders
//! shorten the chain of dependent operations from the state to u, which bounds the speed of
//! the closed loop (each sample needs the previous one's state). [`Controller::output`] and the
//! fixed-size kernel the simulator uses perform the same operations in the same order, so they
//! agree bit for bit.

use nalgebra::{DMatrix, DVector};

use crate::control::{ControlLaw, LawInput, RefPoint, ReferenceSpec, SlidingSurface};

/// What the controller computes at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// The voltage applied (after saturation), V.
    pub u: f64,
    /// The voltage the law asked for, V.
    pub u_commanded: f64,
    /// Sliding variable s_k.
    pub s: f64,
    /// Equivalent control u_eq, V.
    pub u_eq: f64,
    /// Reference angle theta_r(t_k), rad.
    pub theta_ref: f64,
}

/// The sampled PI sliding-mode controller.
///
/// At `t_k`: `s_k = sigma_x (x_r(t_k) - x_k) + lambda z_k` (eq. 23 in physical coordinates) and
/// `u_eq = sigma_x x_r'(t_k) + lambda theta_r(t_k) - (sigma_x A0 + lambda e_1^T) x_k` (eq. 26
/// with sigma_x b = 1), then the law adds its switching term. The reference state is
/// `x_r = [theta_r, 0.., theta_r', 0..]` (eqs. 16, 18); any extra state (the current) has a zero
/// reference.
#[derive(Debug, Clone)]
pub struct Controller<L> {
    sigma_x: Vec<f64>,
    lambda: f64,
    /// `A0^T sigma_x + lambda e_1`.
    g: Vec<f64>,
    theta_dot: usize,
    reference: ReferenceSpec,
    law: L,
    voltage_limit: Option<f64>,
}

/// Inner product `a . x` as two partial sums, of the even and of the odd terms, each summed
/// left to right and added at the end: `((a_0 x_0 + a_2 x_2) + ..) + ((a_1 x_1 + a_3 x_3) + ..)`.
///
/// The order is part of the results: every caller (the dynamic [`Controller::output`] and the
/// fixed-size simulation kernel) uses this function. Two chains of n/2 additions instead of one
/// of n shorten the critical path of the closed loop (a sample waits for `sigma_x x`); the
/// error bound is that of any recursive summation, `(n - 1) eps sum |a_i x_i|`, or better.
#[inline(always)]
pub fn dot(a: &[f64], x: &[f64]) -> f64 {
    let (mut even, mut odd) = (-0.0, -0.0);
    for (k, (a, x)) in a.iter().zip(x).enumerate() {
        if k % 2 == 0 {
            even += a * x;
        } else {
            odd += a * x;
        }
    }
    even + odd
}

/// s from the reference part and the state part, in the documented order.
#[inline(always)]
fn sliding_variable(
    sigma_theta: f64,
    sigma_theta_dot: f64,
    lambda: f64,
    r: &RefPoint,
    sx: f64,
    z: f64,
) -> f64 {
    ((sigma_theta * r.theta + sigma_theta_dot * r.theta_dot) + lambda * z) - sx
}

/// u_eq of eq. 26 from the reference and `g x`.
#[inline(always)]
fn equivalent_control(
    sigma_theta: f64,
    sigma_theta_dot: f64,
    lambda: f64,
    r: &RefPoint,
    gx: f64,
) -> f64 {
    ((sigma_theta * r.theta_dot + sigma_theta_dot * r.theta_ddot) + lambda * r.theta) - gx
}

impl<L: ControlLaw> Controller<L> {
    /// Builds the controller from a designed surface on the design model's A0.
    pub fn new(
        surface: &SlidingSurface,
        a0: &DMatrix<f64>,
        theta_dot_index: usize,
        reference: ReferenceSpec,
        law: L,
        voltage_limit: Option<f64>,
    ) -> Self {
        let mut g: DVector<f64> = a0.transpose() * &surface.sigma_x;
        g[0] += surface.lambda;
        Self {
            sigma_x: surface.sigma_x.as_slice().to_vec(),
            lambda: surface.lambda,
            g: g.as_slice().to_vec(),
            theta_dot: theta_dot_index,
            reference,
            law,
            voltage_limit,
        }
    }

    /// The integral state that puts the loop on the surface at t = 0 from state `x0`
    /// (`s(0) = 0`, docs/paper-notes.md, note 8).
    pub fn on_surface_integral(&self, x0: &[f64]) -> f64 {
        let r = self.reference.eval(0.0);
        let sx = dot(&self.sigma_x, x0);
        let part = sliding_variable(
            self.sigma_x[0],
            self.sigma_x[self.theta_dot],
            0.0,
            &r,
            sx,
            0.0,
        );
        -part / self.lambda
    }

    /// The reference used.
    pub fn reference(&self) -> &ReferenceSpec {
        &self.reference
    }

    /// The law used.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// Number of states the controller was designed for.
    pub fn n_states(&self) -> usize {
        self.sigma_x.len()
    }

    /// Computes s_k and u_k from time, state estimate and integral state.
    #[inline]
    pub fn output(&mut self, t: f64, x: &[f64], z: f64) -> ControlOutput {
        let r = self.reference.eval(t);
        self.output_at(r, x, z)
    }

    /// As [`output`](Self::output), with the reference already evaluated at `t_k`
    /// (`r = reference().eval(t_k)`): a simulator can then share one table of reference points
    /// between many runs.
    #[inline]
    pub fn output_at(&mut self, r: RefPoint, x: &[f64], z: f64) -> ControlOutput {
        let (kernel, law) = self.split();
        kernel.output_slices(law, r, x, z)
    }

    /// Returns the law's internal state (a super-twisting or LQR integrator) to its value
    /// before a run; [`output`](Self::output) does not, so a caller stepping the controller
    /// itself calls this before a new run.
    pub fn reset(&mut self) {
        self.law.reset();
    }

    /// The gains as a kernel on the controller's own slices, with the law.
    fn split(&mut self) -> (Kernel<&[f64]>, &mut L) {
        let kernel = Kernel {
            sigma_x: self.sigma_x.as_slice(),
            g: self.g.as_slice(),
            lambda: self.lambda,
            sigma_theta: self.sigma_x[0],
            sigma_theta_dot: self.sigma_x[self.theta_dot],
            voltage_limit: self.voltage_limit,
        };
        (kernel, &mut self.law)
    }

    /// The controller's gains for a simulator's loop on slices, with mutable access to the
    /// law. A run starts here, so the law is [`reset`](Self::reset).
    pub(crate) fn kernel_slices(&mut self) -> (Kernel<&[f64]>, &mut L) {
        self.law.reset();
        self.split()
    }

    /// The controller's gains as fixed-size arrays, for the simulator's inner loop (`None` if
    /// the controller is not for `N` states), with mutable access to the law. A run starts
    /// here, so the law is [`reset`](Self::reset).
    pub(crate) fn kernel<const N: usize>(&mut self) -> Option<(Kernel<[f64; N]>, &mut L)> {
        if self.sigma_x.len() != N || self.g.len() != N {
            return None;
        }
        self.law.reset();
        let (gains, law) = self.split();
        let mut sigma_x = [0.0; N];
        let mut g = [0.0; N];
        sigma_x.copy_from_slice(gains.sigma_x);
        g.copy_from_slice(gains.g);
        let kernel = Kernel {
            sigma_x,
            g,
            lambda: gains.lambda,
            sigma_theta: gains.sigma_theta,
            sigma_theta_dot: gains.sigma_theta_dot,
            voltage_limit: gains.voltage_limit,
        };
        Some((kernel, law))
    }
}

/// The arithmetic of [`Controller::output_at`], on gains `G`: the controller's own slices, or
/// arrays of a size `N` known at compile time, which the simulator's inner loop unrolls. Both
/// perform the same operations in the same order, so they give the same bits.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kernel<G> {
    sigma_x: G,
    g: G,
    lambda: f64,
    sigma_theta: f64,
    sigma_theta_dot: f64,
    voltage_limit: Option<f64>,
}

impl<G: AsRef<[f64]>> Kernel<G> {
    /// s and u_eq at x (the law's input but the state).
    #[inline(always)]
    fn surface(&self, r: &RefPoint, x: &[f64], z: f64) -> (f64, f64) {
        let (st, std) = (self.sigma_theta, self.sigma_theta_dot);
        let s = sliding_variable(st, std, self.lambda, r, dot(self.sigma_x.as_ref(), x), z);
        let u_eq = equivalent_control(st, std, self.lambda, r, dot(self.g.as_ref(), x));
        (s, u_eq)
    }

    /// The output, with the law's voltage `u_commanded` saturated.
    #[inline(always)]
    fn saturate(&self, r: &RefPoint, s: f64, u_eq: f64, u_commanded: f64) -> ControlOutput {
        let u = match self.voltage_limit {
            Some(v) => u_commanded.clamp(-v, v),
            None => u_commanded,
        };
        ControlOutput {
            u,
            u_commanded,
            s,
            u_eq,
            theta_ref: r.theta,
        }
    }

    /// See [`Controller::output_at`].
    #[inline(always)]
    pub(crate) fn output_slices<L: ControlLaw>(
        &self,
        law: &mut L,
        r: RefPoint,
        x: &[f64],
        z: f64,
    ) -> ControlOutput {
        let (s, u_eq) = self.surface(&r, x, z);
        let u_commanded = law.control(&LawInput { s, u_eq, x, r });
        self.saturate(&r, s, u_eq, u_commanded)
    }
}

impl<const N: usize> Kernel<[f64; N]> {
    /// See [`Controller::output_at`]; the law sees the state as an array
    /// ([`ControlLaw::control_sized`]).
    #[inline(always)]
    pub(crate) fn output<L: ControlLaw>(
        &self,
        law: &mut L,
        r: RefPoint,
        x: &[f64; N],
        z: f64,
    ) -> ControlOutput {
        let (s, u_eq) = self.surface(&r, x, z);
        let u_commanded = law.control_sized(&LawInput { s, u_eq, x, r }, x);
        self.saturate(&r, s, u_eq, u_commanded)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_sums_even_and_odd_terms_apart() {
        let a: Vec<f64> = (0..7).map(|i| 1.0 + 0.1 * i as f64).collect();
        let x: Vec<f64> = (0..7).map(|i| 1e-3 * (i as f64 - 3.3)).collect();
        let (mut even, mut odd) = (a[0] * x[0], a[1] * x[1]);
        for j in 2..7 {
            if j % 2 == 0 {
                even += a[j] * x[j];
            } else {
                odd += a[j] * x[j];
            }
        }
        assert_eq!(dot(&a, &x).to_bits(), (even + odd).to_bits());
        // Zip semantics, and an order a single left-to-right sum would round differently.
        assert_eq!(dot(&[2.0], &[3.0, 99.0]), 6.0);
        // Left to right, ((1e16 + 1) - 1e16) + 1 would give 1 (1e16 + 1 rounds to 1e16).
        assert_eq!(dot(&[1.0; 4], &[1e16, 1.0, -1e16, 1.0]), 2.0);
    }
}
