//! What the rig's loops do with each plant step's signals: keep them for a [`RigRun`]
//! ([`FullRecorder`]) or hand them on in [`Blocks`] as the run proceeds.
//!
//! [`RigRun`]: super::RigRun

use super::sensors::Reading;
use crate::sim::engine::Blocks;
use crate::sim::rig::RigTrace;
use crate::sim::Run;

/// One plant step's signals.
#[derive(Debug, Clone, Copy)]
pub(super) struct StepRecord {
    pub(super) theta_ref: f64,
    pub(super) deflection: f64,
    pub(super) applied: f64,
    pub(super) s: f64,
    pub(super) reading: Reading,
    pub(super) theta_hat: f64,
    pub(super) tip_hat: f64,
}

/// What a rig loop does with each plant step's signals.
pub(super) trait RigRecorder {
    /// Whether it takes the signals at all (the loop skips computing them otherwise).
    fn wants_signals(&self) -> bool;

    /// Plant step `i` (its state `x`, its signals `r`).
    fn record(&mut self, i: usize, x: &[f64], r: &StepRecord);

    /// Whether the loop must stop (a sink has failed); looked at every [`POLL_EVERY`](super::run::POLL_EVERY)
    /// controller periods.
    fn stop(&self) -> bool;
}

/// Records the signals of a [`RigRun`](super::RigRun) into its pre-sized buffers (if `keep`).
pub(super) struct FullRecorder<'a> {
    pub(super) run: &'a mut Run,
    pub(super) trace: &'a mut RigTrace,
    pub(super) every: usize,
    pub(super) keep: bool,
}

impl RigRecorder for FullRecorder<'_> {
    #[inline(always)]
    fn wants_signals(&self) -> bool {
        self.keep
    }

    #[inline(always)]
    fn record(&mut self, i: usize, x: &[f64], r: &StepRecord) {
        let (run, trace) = (&mut *self.run, &mut *self.trace);
        run.theta.push(x[0]);
        run.theta_ref.push(r.theta_ref);
        run.deflection.push(r.deflection);
        run.u.push(r.applied);
        run.s.push(r.s);
        trace.theta_measured.push(r.reading.theta);
        trace.strain.push(r.reading.strain);
        trace.theta_hat.push(r.theta_hat);
        trace.tip_hat.push(r.tip_hat);
        if i.is_multiple_of(self.every) {
            run.state_index.push(i);
            run.states.extend_from_slice(x);
        }
    }

    #[inline(always)]
    fn stop(&self) -> bool {
        false
    }
}

impl RigRecorder for Blocks<'_, '_> {
    #[inline(always)]
    fn wants_signals(&self) -> bool {
        true
    }

    #[inline(always)]
    fn record(&mut self, i: usize, x: &[f64], r: &StepRecord) {
        self.push_rig(
            i,
            x,
            [x[0], r.theta_ref, r.deflection, r.applied, r.s],
            [r.reading.theta, r.reading.strain, r.theta_hat, r.tip_hat],
        );
    }

    #[inline(always)]
    fn stop(&self) -> bool {
        self.failed()
    }
}
