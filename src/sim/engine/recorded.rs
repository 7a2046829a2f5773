//! Runs that keep their signals ([`Run`](super::Run)).

use super::kernel::{closed_loop_on, Recorder};
use super::{sample_count, ReferenceTable, Run, SimPlant, SimSettings};
use crate::control::controller::{ControlOutput, Controller};
use crate::control::ControlLaw;
use crate::error::{Error, Result};

/// Records the signals of [`Run`] (nothing when not `keep`).
pub(super) struct FullRecorder<'a> {
    out: &'a mut Run,
    every: usize,
    keep: bool,
}

impl Recorder for FullRecorder<'_> {
    #[inline(always)]
    fn record(&mut self, k: usize, x: &[f64], c: &ControlOutput, deflection: f64) {
        if !self.keep {
            return;
        }
        let out = &mut *self.out;
        out.theta.push(x[0]);
        out.theta_ref.push(c.theta_ref);
        out.deflection.push(deflection);
        out.u.push(c.u);
        out.s.push(c.s);
        if k.is_multiple_of(self.every) {
            out.state_index.push(k);
            out.states.extend_from_slice(x);
        }
    }
}

/// Asks the allocator for `bytes` in one block, released at once and never touched.
///
/// Why one block: under Linux's default overcommit policy, a single request beyond what the
/// machine has is refused, whereas the buffers of a run requested one by one would each be
/// granted, and the process killed by the system while the loop fills them. With the block
/// refused, the run stops before it starts, with an [`Error::OutOfMemory`] instead.
pub(super) fn probe_memory(
    bytes: usize,
) -> std::result::Result<(), std::collections::TryReserveError> {
    Vec::<u8>::new().try_reserve_exact(bytes)
}

/// The error for signals of a run that cannot be allocated.
pub(super) fn signal_memory_error(bytes: usize, samples: usize, step: f64) -> Error {
    Error::OutOfMemory {
        what: format!("keeping the signals of {samples} steps of {step:e} s"),
        bytes,
        remedy: "shorten `simulation.duration` or lengthen `simulation.step`".into(),
    }
}

pub(super) fn run_recorded<L: ControlLaw>(
    plant: &SimPlant,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    table: Option<&ReferenceTable>,
) -> Result<Run> {
    let h = st.step;
    let samples = sample_count(h, st.duration)?;
    let n = plant.discrete.ad.nrows();
    let every = st.record_every.max(1);
    let mut out = Run {
        step: h,
        ..Default::default()
    };
    if st.keep_signals {
        let records = samples / every + 1;
        // In u128: a product that overflows usize (a 32-bit target) is a refusal, not a wrap.
        let bytes = usize::try_from(
            (5 * samples as u128 + records as u128 * n as u128) * size_of::<f64>() as u128
                + records as u128 * size_of::<usize>() as u128,
        )
        .unwrap_or(usize::MAX);
        let fail = || signal_memory_error(bytes, samples, h);
        probe_memory(bytes).map_err(|_| fail())?;
        for v in [
            &mut out.theta,
            &mut out.theta_ref,
            &mut out.deflection,
            &mut out.u,
            &mut out.s,
        ] {
            v.try_reserve_exact(samples).map_err(|_| fail())?;
        }
        let states = records.checked_mul(n).ok_or_else(fail)?;
        out.states.try_reserve_exact(states).map_err(|_| fail())?;
        out.state_index
            .try_reserve_exact(records)
            .map_err(|_| fail())?;
    }
    let mut rec = FullRecorder {
        out: &mut out,
        every,
        keep: st.keep_signals,
    };
    let end = closed_loop_on(plant, ctl, st, samples, table, &mut rec)?;
    out.diverged = end.diverged_at.is_some();
    out.diverged_at = end.diverged_at;
    out.samples = end.samples;
    out.t_end = end.samples as f64 * h;
    out.z_end = end.z;
    out.x_end = end.x;
    Ok(out)
}
