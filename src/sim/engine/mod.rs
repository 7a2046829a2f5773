//! The sampled-data closed loop.
//!
//! Semantics (the contract every implementation must meet, and that the RK4 cross-check tests):
//! the controller runs at `t_k = k h`, k = 0 .. N-1 with `N = round(duration / h)`. At `t_k` it
//! reads the state `x_k`, computes `s_k` and `u_k`, and `u_k` is held over `[t_k, t_k + h)`. The
//! plant is propagated exactly over each period, `x_(k+1) = Ad x_k + bd u_k`, with the
//! zero-order-hold matrices of the simulated plant computed once. The integral of eq. 23 is
//! accumulated as `z_(k+1) = z_k + h (theta_r(t_k) - theta_k)`. Sample k records
//! `(t_k, theta_k, theta_r(t_k), deflection_k, u_k, s_k)`.
//!
//! Divergence: if at some `t_k` the state or `u_k` is not finite, `|theta_k - theta_r(t_k)|`
//! exceeds `max_tracking_error`, or `|u_k|` exceeds `max_voltage`, the run stops there, keeps the
//! samples before k and reports `diverged = true` with the time. A diverging law is a result,
//! not an error.
//!
//! # Implementation
//!
//! `kernel` is the loop, `zoh` its plant step (shared with the rig's loop); `recorded` keeps a
//! run's signals, `streamed` summarises a run by its metrics as it proceeds, `block` hands its
//! signals on in blocks of fixed size as it proceeds, `stepper` drives the loop from outside,
//! and `reference` gives it `theta_r(t_k)`.
//!
//! One loop serves every entry point ([`simulate`], [`simulate_with_reference`],
//! [`simulate_with_metrics`], [`simulate_blocks`], [`Stepper`]): on x86-64 with AVX2 (and on
//! other targets) it is monomorphised over the state size (2 to 24) so that the state, `Ad` and
//! `bd` are arrays the compiler unrolls, the controller's gains are copied into arrays of the
//! same size (a kernel of [`Controller`]), and nothing is allocated per step; a processor
//! without AVX2 runs the same step on slices (`kernel` says why). Each row of the update is
//! `((Ad_i0 x_0 + Ad_i1 x_1) + ...) + bd_i u_k`: the input comes last, so that `Ad x` is formed
//! while the controller is still computing `u_k` (a shorter chain of dependent operations from
//! `x_k` to `x_(k+1)`, which each step waits for). A reference table is read ahead of the loop
//! (a prefetch), so that a table longer than the caches is not waited for. All entry points
//! and both builds perform the same operations in the same order, so a run gives the same bits
//! whichever is used.
//!
//! With [`SimSettings::interruptible`], every entry point looks at the Ctrl-C flag
//! ([`interrupted`](crate::interrupt::interrupted)) every 65,536 steps and returns [`Error::Interrupted`] when it is set.
//!
//! [`simulate_with_metrics`] is the path for sweeps, which need the metrics and not the
//! signals; [`simulate_with_metrics_pipelined`] is the same on two threads (the metrics on the
//! second), for `simulate --summary-only`. It feeds each sample to a
//! [`MetricAccumulator`] as the loop produces it (fixed
//! memory, whatever the length of the run; kept from run to run in a [`MetricScratch`]), and
//! optionally reads the reference from a shared [`ReferenceTable`] instead of evaluating it
//! (an `exp` per step for the first-order reference). Its metrics are those of
//! [`metrics::compute`](super::metrics::compute) on the recorded run, bit for bit: `compute`
//! feeds the same accumulator the same samples (tests check the equality).

use serde::{Deserialize, Serialize};

use super::metrics::{MetricAccumulator, MetricSettings, Metrics, Signals};
use crate::control::controller::Controller;
use crate::control::{ControlLaw, ReferenceSpec};
use crate::error::{Error, Result};
use crate::linalg::Discrete;

mod block;
mod kernel;
mod pipelined;
mod recorded;
mod reference;
mod stepper;
mod streamed;
#[cfg(test)]
mod tests;
mod zoh;

use block::run_blocks;
use pipelined::run_pipelined;
use recorded::run_recorded;
use streamed::run_streamed;

pub(crate) use block::Blocks;
pub use block::{Block, Sink, BLOCK_SAMPLES};
pub(crate) use kernel::diverges;
pub use kernel::force_baseline_loop;
#[cfg(target_arch = "x86_64")]
pub(crate) use kernel::wide_vectors;
pub use reference::ReferenceTable;
pub use stepper::Stepper;
pub(crate) use zoh::{propagate, Zoh};

/// How the integral state z starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum InitialIntegral {
    /// z_0 chosen so that s_0 = 0: the loop starts on the surface despite the reference's
    /// velocity jump (docs/paper-notes.md, note 8). The default.
    #[default]
    OnSurface,
    /// z_0 = 0, as eq. 22 reads literally: the loop must first reach the surface, which takes
    /// |s_0| / M seconds (about 4.5 s for M = 0.001 with the default design).
    Zero,
}

/// Run-time settings of one simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Controller period h, s.
    pub step: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Keep every `record_every`-th full state (for the CSV); the scalar signals are kept at
    /// every sample for the metrics.
    pub record_every: usize,
    /// Initial integral state.
    pub initial_integral: InitialIntegral,
    /// Divergence bound on |theta - theta_r|, rad.
    pub max_tracking_error: f64,
    /// Divergence bound on |u|, V.
    pub max_voltage: f64,
    /// Whether to keep the scalar signals (false for sweeps that only need the summary).
    pub keep_signals: bool,
    /// Whether the run stops with [`Error::Interrupted`] when the process's Ctrl-C flag
    /// ([`interrupted`](crate::interrupt::interrupted)) is set; looked at every 65,536 steps. The command line sets it for
    /// `flexlink simulate`; library callers that do not install the handler leave it false.
    pub interruptible: bool,
}

/// The recorded closed-loop run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Run {
    /// Controller period h, s.
    pub step: f64,
    /// Number of samples executed.
    pub samples: usize,
    /// theta_k, rad.
    pub theta: Vec<f64>,
    /// theta_r(t_k), rad.
    pub theta_ref: Vec<f64>,
    /// Tip deflection relative to the rigid body, m.
    pub deflection: Vec<f64>,
    /// Applied voltage u_k, V.
    pub u: Vec<f64>,
    /// Sliding variable s_k.
    pub s: Vec<f64>,
    /// Sample indices of the recorded full states.
    pub state_index: Vec<usize>,
    /// Recorded full states, flattened (n per record).
    pub states: Vec<f64>,
    /// Whether the run diverged.
    pub diverged: bool,
    /// Time at which divergence was detected.
    pub diverged_at: Option<f64>,
    /// Time at which the run ended (duration, or the divergence time).
    pub t_end: f64,
    /// Final integral state.
    pub z_end: f64,
    /// Final state.
    pub x_end: Vec<f64>,
}

impl Run {
    /// The recorded signals, as [`metrics::compute`](super::metrics::compute) reads them.
    pub fn signals(&self) -> Signals<'_> {
        Signals {
            step: self.step,
            theta: &self.theta,
            theta_ref: &self.theta_ref,
            deflection: &self.deflection,
            u: &self.u,
            s: &self.s,
        }
    }
}

/// The plant the loop acts on: its exact ZOH model and the tip shape for the deflection output.
#[derive(Debug, Clone)]
pub struct SimPlant {
    /// ZOH matrices of the simulated plant at the controller period.
    pub discrete: Discrete,
    /// phi_i(L) for i = 1..n_modes (deflection = sum phi_i(L) q_i).
    pub tip_shape: Vec<f64>,
}

/// Number of controller samples of a run, `round(duration / h)`, checked.
pub fn sample_count(step: f64, duration: f64) -> Result<usize> {
    if !(step.is_finite() && step > 0.0) {
        return Err(Error::invalid(
            "simulation.step",
            step,
            "must be finite and > 0",
        ));
    }
    let samples = (duration / step).round();
    if !(samples.is_finite() && (1.0..=1e10).contains(&samples)) {
        return Err(Error::invalid(
            "simulation.duration",
            duration,
            format!("must give between 1 and 1e10 steps of {step} s"),
        ));
    }
    Ok(samples as usize)
}

fn check_step(plant: &SimPlant, settings: &SimSettings) -> Result<()> {
    if !(settings.step.is_finite() && settings.step > 0.0) {
        return Err(Error::invalid(
            "simulation.step",
            settings.step,
            "must be finite and > 0",
        ));
    }
    if (plant.discrete.step - settings.step).abs() > 1e-15 * settings.step {
        return Err(Error::invalid(
            "simulation.step",
            settings.step,
            format!(
                "must equal the step the plant was discretised at ({})",
                plant.discrete.step
            ),
        ));
    }
    Ok(())
}

/// Runs the closed loop from the arm at rest (x_0 = 0).
pub fn simulate<L: ControlLaw>(
    plant: &SimPlant,
    controller: &mut Controller<L>,
    settings: &SimSettings,
) -> Result<Run> {
    check_step(plant, settings)?;
    run_recorded(plant, controller, settings, None)
}

/// As [`simulate`], with the reference read from `table` instead of evaluated at each step
/// (the same bits): for runs that share one reference, where its evaluation (an `exp` per step
/// for the first-order reference) is a large part of the cost.
///
/// Errors: as [`simulate`], and a table that does not tabulate the controller's reference at
/// the settings' step for the run's samples.
pub fn simulate_with_reference<L: ControlLaw>(
    plant: &SimPlant,
    controller: &mut Controller<L>,
    settings: &SimSettings,
    table: &ReferenceTable,
) -> Result<Run> {
    check_step(plant, settings)?;
    check_table(table, controller.reference(), settings)?;
    run_recorded(plant, controller, settings, Some(table))
}

fn check_table(
    table: &ReferenceTable,
    reference: &ReferenceSpec,
    settings: &SimSettings,
) -> Result<()> {
    let samples = sample_count(settings.step, settings.duration)?;
    if table.spec() != reference || table.step() != settings.step || table.len() < samples {
        return Err(Error::invalid(
            "reference table",
            format!("{} points at h = {}", table.len(), table.step()),
            format!(
                "must tabulate the controller's reference at h = {} for {samples} samples",
                settings.step
            ),
        ));
    }
    Ok(())
}

/// A run summarised by its metrics ([`simulate_with_metrics`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StreamedRun {
    /// Number of samples executed.
    pub samples: usize,
    /// Whether the run diverged.
    pub diverged: bool,
    /// Time at which divergence was detected.
    pub diverged_at: Option<f64>,
    /// Time at which the run ended (duration, or the divergence time).
    pub t_end: f64,
    /// Final integral state.
    pub z_end: f64,
    /// Final state.
    pub x_end: Vec<f64>,
    /// The metrics of the samples executed, equal to
    /// [`metrics::compute`](super::metrics::compute) on the recorded signals.
    pub metrics: Metrics,
}

/// What [`simulate_with_metrics`] keeps from one run to the next (keep one per thread): the
/// metrics' accumulator with the buffers and plan of its spectral estimate, so that nothing is
/// allocated per run once it exists.
#[derive(Debug, Default)]
pub struct MetricScratch {
    acc: Option<MetricAccumulator>,
}

/// Runs the closed loop from rest and computes its [`Metrics`] on the fly, without recording
/// the signals (see the [module documentation](self)).
///
/// `reference`, if given, must tabulate the controller's reference at the settings' step for
/// at least the run's samples ([`ReferenceTable::new`]); the result is the same with or
/// without it. `settings.keep_signals` and `record_every` are ignored.
///
/// Errors: as [`simulate`], plus invalid metric settings and a table that does not match.
pub fn simulate_with_metrics<L: ControlLaw>(
    plant: &SimPlant,
    controller: &mut Controller<L>,
    settings: &SimSettings,
    metric_settings: &MetricSettings,
    reference: Option<&ReferenceTable>,
    scratch: &mut MetricScratch,
) -> Result<StreamedRun> {
    check_step(plant, settings)?;
    metric_settings.validate()?;
    if let Some(table) = reference {
        check_table(table, controller.reference(), settings)?;
    }
    run_streamed(
        plant,
        controller,
        settings,
        metric_settings,
        reference,
        scratch,
    )
}

/// Runs the closed loop from rest, computes its [`Metrics`] on the fly as
/// [`simulate_with_metrics`] does (the same bits), and hands its signals to `sink` in
/// [`Block`]s of [`BLOCK_SAMPLES`] as they are produced: the path of a full `flexlink
/// simulate`, whose memory does not grow with the run's length.
///
/// Each block holds every sample's signals and every `settings.record_every`-th full state;
/// the last one may be shorter. If `sink` fails, no further block is handed on, the loop
/// stops within 65,536 steps and the run returns the sink's first error.
/// `settings.keep_signals` is ignored.
///
/// Errors: as [`simulate_with_metrics`], and the sink's.
pub fn simulate_blocks<L: ControlLaw>(
    plant: &SimPlant,
    controller: &mut Controller<L>,
    settings: &SimSettings,
    metric_settings: &MetricSettings,
    sink: &mut Sink<'_>,
) -> Result<StreamedRun> {
    check_step(plant, settings)?;
    metric_settings.validate()?;
    run_blocks(plant, controller, settings, metric_settings, sink)
}

/// As [`simulate_with_metrics`] without a reference table, on two threads: the loop on this
/// one, the reference's evaluation and the metrics on a second one, a chunk of steps ahead
/// and behind (the same bits; on this thread alone if no second one can be started).
///
/// For a single long run (`simulate --summary-only`) on a machine with a core to spare; a
/// sweep keeps every core busy with runs of its own and uses [`simulate_with_metrics`].
///
/// Errors: as [`simulate_with_metrics`].
pub fn simulate_with_metrics_pipelined<L: ControlLaw>(
    plant: &SimPlant,
    controller: &mut Controller<L>,
    settings: &SimSettings,
    metric_settings: &MetricSettings,
    scratch: &mut MetricScratch,
) -> Result<StreamedRun> {
    check_step(plant, settings)?;
    metric_settings.validate()?;
    run_pipelined(plant, controller, settings, metric_settings, scratch)
}
