//! The loop driven from outside, one period at a time.

use super::kernel::{initial_integral, wrong_size};
use super::zoh::Zoh;
use super::{InitialIntegral, SimPlant};
use crate::control::controller::{ControlOutput, Controller, Kernel};
use crate::control::{ControlLaw, RefPoint, ReferenceSpec};
use crate::error::{Error, Result};

/// The closed loop advanced one controller period at a time, with the same arithmetic as
/// [`simulate`](super::simulate) (for benchmarks and for driving the loop from outside).
///
/// `N` is the number of states of the plant; [`Stepper::new`] checks it. The divergence test
/// is the caller's business: [`step`](Self::step) always advances.
#[derive(Debug)]
pub struct Stepper<'c, const N: usize, L> {
    zoh: Zoh<N>,
    kernel: Kernel<[f64; N]>,
    law: &'c mut L,
    reference: ReferenceSpec,
    step: f64,
    x: [f64; N],
    z: f64,
    k: usize,
}

impl<'c, const N: usize, L: ControlLaw> Stepper<'c, N, L> {
    /// Starts the loop at rest at t = 0 (x_0 = 0, z_0 as `initial_integral` says).
    ///
    /// Errors: the plant or the controller does not have `N` states.
    pub fn new(
        plant: &SimPlant,
        controller: &'c mut Controller<L>,
        initial_integral: InitialIntegral,
    ) -> Result<Self> {
        let n = plant.discrete.ad.nrows();
        if n != N {
            return Err(Error::invalid(
                "model",
                n,
                format!("the stepper was built for {N} states"),
            ));
        }
        let x = [0.0; N];
        let z = self::initial_integral(controller, initial_integral, &x);
        let reference = *controller.reference();
        let n_states = controller.n_states();
        let (kernel, law) = controller
            .kernel::<N>()
            .ok_or_else(|| wrong_size(n_states))?;
        Ok(Self {
            zoh: Zoh::new(&plant.discrete),
            kernel,
            law,
            reference,
            step: plant.discrete.step,
            x,
            z,
            k: 0,
        })
    }

    /// One period: the controller output at `t_k` from `x_k`, then `z_(k+1)` and `x_(k+1)`.
    #[inline]
    pub fn step(&mut self) -> ControlOutput {
        let t = self.k as f64 * self.step;
        let r = self.reference.eval(t);
        self.step_at(r)
    }

    /// As [`step`](Self::step) with the reference at `t_k` supplied, `r = reference.eval(t_k)`
    /// (for instance entry k of a [`ReferenceTable`](super::ReferenceTable)); the same bits when it is.
    #[inline]
    pub fn step_at(&mut self, r: RefPoint) -> ControlOutput {
        let c = self.kernel.output(self.law, r, &self.x, self.z);
        self.z += self.step * (c.theta_ref - self.x[0]);
        self.x = self.zoh.next(&self.x, c.u);
        self.k += 1;
        c
    }

    /// The state x_k.
    pub fn state(&self) -> &[f64; N] {
        &self.x
    }

    /// The integral state z_k.
    pub fn integral(&self) -> f64 {
        self.z
    }

    /// Number of periods done, k.
    pub fn samples(&self) -> usize {
        self.k
    }
}
