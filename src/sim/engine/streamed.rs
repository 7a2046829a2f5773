//! Runs summarised by their metrics as they proceed
//! ([`simulate_with_metrics`](super::simulate_with_metrics)).

use super::kernel::{closed_loop_on, Recorder};
use super::{sample_count, MetricScratch, ReferenceTable, SimPlant, SimSettings, StreamedRun};
use crate::control::controller::{ControlOutput, Controller};
use crate::control::ControlLaw;
use crate::error::Result;
use crate::sim::metrics::{MetricAccumulator, MetricSettings};

/// Feeds each sample to the metrics (nothing kept, nothing allocated).
pub(super) struct MetricRecorder<'a> {
    pub(super) acc: &'a mut MetricAccumulator,
}

impl Recorder for MetricRecorder<'_> {
    #[inline(always)]
    fn record(&mut self, _k: usize, x: &[f64], c: &ControlOutput, deflection: f64) {
        self.acc.push(x[0], c.theta_ref, deflection, c.u, c.s);
    }
}

/// The scratch's accumulator, started for a run at step `h` with `ms`.
pub(super) fn accumulator<'a>(
    scratch: &'a mut MetricScratch,
    h: f64,
    ms: &MetricSettings,
) -> Result<&'a mut MetricAccumulator> {
    let acc = match scratch.acc.take() {
        Some(mut acc) => {
            acc.reset(h, ms)?;
            acc
        }
        None => MetricAccumulator::new(h, ms)?,
    };
    Ok(scratch.acc.insert(acc))
}

pub(super) fn run_streamed<L: ControlLaw>(
    plant: &SimPlant,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    ms: &MetricSettings,
    table: Option<&ReferenceTable>,
    scratch: &mut MetricScratch,
) -> Result<StreamedRun> {
    let h = st.step;
    let samples = sample_count(h, st.duration)?;
    let acc = accumulator(scratch, h, ms)?;
    let mut rec = MetricRecorder { acc };
    let end = closed_loop_on(plant, ctl, st, samples, table, &mut rec)?;
    let metrics = rec.acc.finish();
    Ok(end.summary(h, metrics))
}
