//! The PI-SMC controller core: sliding variable, equivalent control, law, saturation.
//!
//! It allocates nothing per sample, so the same code can later run on a microcontroller.

use nalgebra::{DMatrix, DVector};

use crate::control::{ControlLaw, LawInput, ReferenceSpec, SlidingSurface};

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
    /// (`s(0) = 0`, NOTES.md item 8).
    pub fn on_surface_integral(&self, x0: &[f64]) -> f64 {
        let r = self.reference.eval(0.0);
        -(self.surface_part(r.theta, r.theta_dot, x0)) / self.lambda
    }

    #[inline]
    fn surface_part(&self, theta_r: f64, theta_r_dot: f64, x: &[f64]) -> f64 {
        let sx: f64 = self.sigma_x.iter().zip(x).map(|(a, b)| a * b).sum();
        self.sigma_x[0] * theta_r + self.sigma_x[self.theta_dot] * theta_r_dot - sx
    }

    /// The reference used.
    pub fn reference(&self) -> &ReferenceSpec {
        &self.reference
    }

    /// The law used.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// Computes s_k and u_k from time, state estimate and integral state.
    #[inline]
    pub fn output(&mut self, t: f64, x: &[f64], z: f64) -> ControlOutput {
        let r = self.reference.eval(t);
        let s = self.surface_part(r.theta, r.theta_dot, x) + self.lambda * z;
        let gx: f64 = self.g.iter().zip(x).map(|(a, b)| a * b).sum();
        let u_eq = self.sigma_x[0] * r.theta_dot + self.sigma_x[self.theta_dot] * r.theta_ddot
            + self.lambda * r.theta
            - gx;
        let u_commanded = self.law.control(&LawInput { s, u_eq, x });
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
}
