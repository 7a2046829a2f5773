//! The rig's closed loop: sensors, estimator, controller, delay and DAC on a plant that need not
//! be the design model.
//!
//! # Semantics
//!
//! The plant is propagated exactly (ZOH matrices computed once) over plant steps of `h`; the
//! controller runs every `m` plant steps, at `t_k = k m h` (its period `H = m h`). At `t_k`:
//! 1. the sensors read the plant's state `x_p` ([`Sensors::read`]);
//! 2. the estimator turns the readings into `x_hat_k`, an estimate of the design model's state
//!    (the full-state "estimator" returns `T x_p`, the design's coordinates of the plant's
//!    state, [`RigPlant::projection`]);
//! 3. the controller computes `u_k` from `x_hat_k` and `z_k`; the DAC rounds it to a multiple
//!    of its resolution (then clamps it to the voltage limit, which rounding can pass by half a
//!    step);
//! 4. the input applied over `[t_k, t_(k+1))` is `u_k`, or with a one-period computation delay
//!    `u_(k-1)` (`u_(-1) = 0`): u computed from `y_k` reaches the plant at `t_(k+1)`, as
//!    real-time code does;
//! 5. the estimator is told the applied input (it knows the delay: the input over the period is
//!    the one it sent a period earlier); the integral state is `z_(k+1) = z_k + H (theta_r(t_k) -
//!    theta_hat_k)`.
//!
//! Divergence is tested at the controller's samples, as in [`simulate`](crate::sim::simulate),
//! on the plant's true angle and the controller's output. Every plant step records the true
//! `theta`, `theta_r`, the true tip deflection, the applied input and the held `s_k`, so the
//! [`Run`] is that of [`simulate`](crate::sim::simulate) on the plant's grid; the measured and
//! estimated signals are held between controller samples ([`RigTrace`]).
//!
//! With the design model as plant, `m = 1`, ideal sensors, the full-state estimator, no delay
//! and no DAC, every operation is that of [`simulate`](crate::sim::simulate) in the same order,
//! so the run is the same bit for bit (a test checks it). Per step, nothing is allocated.
//!
//! # Two builds of the loop
//!
//! For the sizes of the designs and plants in use the loop runs with the sizes as type
//! parameters (the private module `fixed`); other sizes run it on slices. Both perform the same
//! operations in the same order, so they give the same bits ([`force_slice_loop`] selects the
//! slices, for the test that checks it).

use std::sync::atomic::{AtomicBool, Ordering};

use super::plant::RigPlant;
use super::record::FullRecorder;
pub(super) use super::record::{RigRecorder, StepRecord};
use super::sensors::{Reading, Sensors};
use crate::control::controller::ControlOutput;
use crate::control::estimator::{Estimator, Measurement};
use crate::control::{ControlLaw, Controller, ReferenceSpec};
use crate::error::{Error, Result};
use crate::interrupt::interrupted;
use crate::sim::engine::{diverges, propagate, sample_count, Blocks, Sink, StreamedRun};
use crate::sim::metrics::{MetricAccumulator, MetricSettings};
use crate::sim::{InitialIntegral, Run, SimSettings};

/// The rig's timing and actuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigSettings {
    /// The run's settings; `step` is the plant step h, `duration` the simulated time.
    pub sim: SimSettings,
    /// Plant steps per controller period, m (>= 1).
    pub substeps: usize,
    /// A one-period computation delay.
    pub delay: bool,
    /// DAC resolution, V (`None`: no rounding).
    pub dac_resolution: Option<f64>,
    /// The actuator's voltage limit, V, which the DAC's output respects.
    pub voltage_limit: Option<f64>,
}

/// The measured and estimated signals of a rig run, one entry per plant step (held between
/// controller samples); empty when the run keeps no signals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RigTrace {
    /// The encoder's angle, rad.
    pub theta_measured: Vec<f64>,
    /// The strain gauge's reading.
    pub strain: Vec<f64>,
    /// The estimated hub angle, rad.
    pub theta_hat: Vec<f64>,
    /// The estimated tip position `L theta_hat + sum phi_i(L) q_hat_i` (design model), m.
    pub tip_hat: Vec<f64>,
}

/// What the rig adds to the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct RigMetrics {
    /// RMS of `theta - theta_hat` over the controller samples, rad.
    pub rms_theta_estimation_error: Option<f64>,
    /// RMS of `tip - tip_hat` over the controller samples, m.
    pub rms_tip_estimation_error: Option<f64>,
    /// RMS over the plant steps of the tip deflection carried by what the design model's
    /// coordinates do not represent (the plant's deflection minus that of `T x_p`: the modes the
    /// design lacks, and with another basis the part of the shape outside it), m.
    pub rms_unmodelled_deflection: Option<f64>,
    /// Largest absolute value of the same, m.
    pub max_abs_unmodelled_deflection: Option<f64>,
}

/// A rig run.
#[derive(Debug, Clone, PartialEq)]
pub struct RigRun {
    /// The run on the plant's grid (see the [module documentation](self)).
    pub run: Run,
    /// Measured and estimated signals.
    pub trace: RigTrace,
    /// The rig's metrics.
    pub metrics: RigMetrics,
}

/// What the loop needs of the design model.
#[derive(Debug, Clone, Copy)]
pub struct DesignOutputs<'a> {
    /// Arm length of the design model, m.
    pub length: f64,
    /// `phi_i(L)` of the design model.
    pub tip_shape: &'a [f64],
}

/// Steps between two looks at the interrupt flag (controller samples).
pub(super) const POLL_EVERY: usize = 1 << 16;

/// Runs the rig's loop from rest (see the [module documentation](self)).
///
/// Errors: a controller or estimator not for the design's size of `plant.projection`, a plant
/// whose discretisation step is not `settings.sim.step`, bad timing values, the memory for the
/// signals, and an interrupt ([`Error::Interrupted`]) when `settings.sim.interruptible`.
pub fn simulate_rig<L: ControlLaw, E: Estimator>(
    plant: &RigPlant,
    sensors: &mut Sensors,
    estimator: &mut E,
    controller: &mut Controller<L>,
    design: DesignOutputs,
    channels: usize,
    settings: &RigSettings,
) -> Result<RigRun> {
    let st = &settings.sim;
    let h = st.step;
    let np = plant.n_states();
    check(plant, controller, design, settings)?;
    let samples = sample_count(h, st.duration)?;
    let every = st.record_every.max(1);

    let mut run = Run {
        step: h,
        ..Default::default()
    };
    let mut trace = RigTrace::default();
    if st.keep_signals {
        let records = samples / every + 1;
        let fail = || Error::OutOfMemory {
            what: format!("keeping the signals of {samples} steps of {h:e} s"),
            bytes: (9 * samples + records * np) * size_of::<f64>(),
            remedy: "shorten `simulation.duration` or lengthen `simulation.step`".into(),
        };
        for v in [
            &mut run.theta,
            &mut run.theta_ref,
            &mut run.deflection,
            &mut run.u,
            &mut run.s,
            &mut trace.theta_measured,
            &mut trace.strain,
            &mut trace.theta_hat,
            &mut trace.tip_hat,
        ] {
            v.try_reserve_exact(samples).map_err(|_| fail())?;
        }
        run.states
            .try_reserve_exact(records * np)
            .map_err(|_| fail())?;
        run.state_index
            .try_reserve_exact(records)
            .map_err(|_| fail())?;
    }
    let mut rec = FullRecorder {
        run: &mut run,
        trace: &mut trace,
        every,
        keep: st.keep_signals,
    };
    let end = run_with(
        plant, sensors, estimator, controller, design, channels, settings, samples, &mut rec,
    )?;
    let LoopEnd {
        done,
        diverged_at,
        z,
        x,
        sums,
    } = end;
    let periods_done = done.div_ceil(settings.substeps);
    run.samples = done;
    run.diverged = diverged_at.is_some();
    run.diverged_at = diverged_at;
    run.t_end = done as f64 * h;
    run.z_end = z;
    run.x_end = x;
    Ok(RigRun {
        run,
        trace,
        metrics: sums.metrics(periods_done, done),
    })
}

/// As [`simulate_rig`], with the paper's metrics computed on the fly (the same bits as
/// [`metrics::compute`](crate::sim::metrics::compute) on the recorded signals) and the signals
/// handed to `sink` in [`Block`](crate::sim::engine::Block)s of [`BLOCK_SAMPLES`](crate::sim::engine::BLOCK_SAMPLES) as
/// they are produced, with the rig's columns and every `record_every`-th state of the plant:
/// nothing grows with the run's length. If `sink` fails, no further block is handed on, the
/// loop stops within 65,536 controller periods and the run returns the sink's first error.
/// `settings.sim.keep_signals` is ignored.
///
/// Errors: as [`simulate_rig`] (without the memory), invalid metric settings, and the sink's.
#[allow(clippy::too_many_arguments)]
pub fn simulate_rig_blocks<L: ControlLaw, E: Estimator>(
    plant: &RigPlant,
    sensors: &mut Sensors,
    estimator: &mut E,
    controller: &mut Controller<L>,
    design: DesignOutputs,
    channels: usize,
    settings: &RigSettings,
    metric_settings: &MetricSettings,
    sink: &mut Sink<'_>,
) -> Result<(StreamedRun, RigMetrics)> {
    let st = &settings.sim;
    let h = st.step;
    check(plant, controller, design, settings)?;
    metric_settings.validate()?;
    let samples = sample_count(h, st.duration)?;
    let mut acc = MetricAccumulator::new(h, metric_settings)?;
    let mut blocks = Blocks::new(plant.n_states(), st.record_every, true, &mut acc, sink);
    let end = run_with(
        plant,
        sensors,
        estimator,
        controller,
        design,
        channels,
        settings,
        samples,
        &mut blocks,
    )?;
    blocks.finish()?;
    let metrics = acc.finish();
    let periods_done = end.done.div_ceil(settings.substeps);
    Ok((
        StreamedRun {
            samples: end.done,
            diverged: end.diverged_at.is_some(),
            diverged_at: end.diverged_at,
            t_end: end.done as f64 * h,
            z_end: end.z,
            x_end: end.x,
            metrics,
        },
        end.sums.metrics(periods_done, end.done),
    ))
}

/// The checks of [`simulate_rig`] before the run.
fn check<L: ControlLaw>(
    plant: &RigPlant,
    controller: &Controller<L>,
    design: DesignOutputs,
    settings: &RigSettings,
) -> Result<()> {
    let h = settings.sim.step;
    let nd = plant.projection.nrows();
    if controller.n_states() != nd || design.tip_shape.len() + 1 > nd {
        return Err(Error::invalid(
            "controller",
            controller.n_states(),
            format!("must be designed for the {nd} states of the design model"),
        ));
    }
    if (plant.discrete.step - h).abs() > 1e-15 * h {
        return Err(Error::invalid(
            "simulation.step",
            h,
            format!(
                "must equal the step the plant was discretised at ({})",
                plant.discrete.step
            ),
        ));
    }
    if settings.substeps == 0 {
        return Err(Error::invalid(
            "simulation.controller_period",
            0,
            "must be at least one plant step",
        ));
    }
    if let Some(r) = settings.dac_resolution {
        if !(r.is_finite() && r > 0.0) {
            return Err(Error::invalid(
                "actuator.dac_resolution",
                r,
                "must be finite and > 0",
            ));
        }
    }
    Ok(())
}

/// The loop of a checked run of `samples` plant steps, recorded by `rec`: on fixed sizes where
/// they are compiled, else on slices.
#[allow(clippy::too_many_arguments)]
fn run_with<L: ControlLaw, E: Estimator, K: RigRecorder>(
    plant: &RigPlant,
    sensors: &mut Sensors,
    estimator: &mut E,
    controller: &mut Controller<L>,
    design: DesignOutputs,
    channels: usize,
    settings: &RigSettings,
    samples: usize,
    rec: &mut K,
) -> Result<LoopEnd> {
    let st = &settings.sim;
    let nd = plant.projection.nrows();
    // The tip deflection of the part of the plant's state that T x_p does not represent,
    // per flexible coordinate of the plant: phi_p(L) - sum_i phi_d,i(L) T_(q_i, q_j).
    let unmodelled: Vec<f64> = (0..plant.n_modes)
        .map(|j| {
            let mut v = plant.tip_shape[j];
            for (i, phi) in design.tip_shape.iter().enumerate() {
                v -= phi * plant.projection[(1 + i, 1 + j)];
            }
            v
        })
        .collect();
    controller.reset();
    let z0 = match st.initial_integral {
        InitialIntegral::OnSurface => controller.on_surface_integral(&vec![0.0; nd]),
        InitialIntegral::Zero => 0.0,
    };
    let mut job = Job {
        plant,
        sensors,
        estimator,
        controller,
        design,
        channels,
        settings,
        samples,
        unmodelled: &unmodelled,
        z0,
        rec,
    };
    let fixed = if SLICE_LOOP_ONLY.load(Ordering::Relaxed) {
        None
    } else {
        super::fixed::try_run(&mut job)
    };
    match fixed {
        Some(end) => end,
        None => generic_loop(&mut job),
    }
}

static SLICE_LOOP_ONLY: AtomicBool = AtomicBool::new(false);

/// Runs every later rig loop on slices even for the sizes the fixed-size loop is compiled for
/// (for the test that both give the same bits, and for benchmarks); returns the previous
/// setting.
pub fn force_slice_loop(slices: bool) -> bool {
    SLICE_LOOP_ONLY.swap(slices, Ordering::Relaxed)
}

/// What both loops (the fixed-size one of [`fixed`](super::fixed) and [`generic_loop`]) are
/// given.
pub(super) struct Job<'a, L, E, K> {
    pub(super) plant: &'a RigPlant,
    pub(super) sensors: &'a mut Sensors,
    pub(super) estimator: &'a mut E,
    pub(super) controller: &'a mut Controller<L>,
    pub(super) design: DesignOutputs<'a>,
    pub(super) channels: usize,
    pub(super) settings: &'a RigSettings,
    pub(super) samples: usize,
    /// Per flexible coordinate of the plant, the tip deflection that `T x_p` does not carry.
    pub(super) unmodelled: &'a [f64],
    /// The integral state at t = 0.
    pub(super) z0: f64,
    /// What is done with each plant step's signals.
    pub(super) rec: &'a mut K,
}

/// How a loop ended.
pub(super) struct LoopEnd {
    pub(super) done: usize,
    pub(super) diverged_at: Option<f64>,
    pub(super) z: f64,
    pub(super) x: Vec<f64>,
    pub(super) sums: MetricSums,
}

/// The sums behind [`RigMetrics`]: the one place where both loops accumulate the rig's
/// metrics.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct MetricSums {
    theta: f64,
    tip: f64,
    unmodelled: f64,
    max_unmodelled: f64,
}

impl MetricSums {
    /// The estimation errors at a controller sample.
    #[inline(always)]
    pub(super) fn sample(&mut self, e_theta: f64, e_tip: f64) {
        self.theta += e_theta * e_theta;
        self.tip += e_tip * e_tip;
    }

    /// The unmodelled tip deflection at a plant step.
    #[inline(always)]
    pub(super) fn step(&mut self, du: f64) {
        self.unmodelled += du * du;
        self.max_unmodelled = self.max_unmodelled.max(du.abs());
    }

    /// The metrics over `periods` controller samples and `steps` plant steps.
    pub(super) fn metrics(&self, periods: usize, steps: usize) -> RigMetrics {
        let rms = |s: f64, n: usize| (n > 0).then(|| (s / n as f64).sqrt());
        RigMetrics {
            rms_theta_estimation_error: rms(self.theta, periods),
            rms_tip_estimation_error: rms(self.tip, periods),
            rms_unmodelled_deflection: rms(self.unmodelled, steps),
            max_abs_unmodelled_deflection: (steps > 0).then_some(self.max_unmodelled),
        }
    }
}

/// The estimation errors `theta - theta_hat` and `tip - tip_hat`, and `tip_hat`, at a sample.
#[inline(always)]
pub(super) fn estimation_errors(
    plant: &RigPlant,
    design: &DesignOutputs,
    x: &[f64],
    xh: &[f64],
) -> (f64, f64, f64) {
    let mut d_true = 0.0;
    for (phi, q) in plant.tip_shape.iter().zip(&x[1..]) {
        d_true += phi * q;
    }
    let mut d_hat = 0.0;
    for (phi, q) in design.tip_shape.iter().zip(&xh[1..]) {
        d_hat += phi * q;
    }
    let tip_hat = design.length * xh[0] + d_hat;
    let e_theta = x[0] - xh[0];
    let e_tip = (plant.length * x[0] + d_true) - tip_hat;
    (e_theta, e_tip, tip_hat)
}

/// The plant's tip deflection and the part of it that `T x_p` does not carry, at a step.
#[inline(always)]
pub(super) fn deflections(tip_shape: &[f64], unmodelled: &[f64], x: &[f64]) -> (f64, f64) {
    let mut d = 0.0;
    let mut du = 0.0;
    for ((phi, un), q) in tip_shape.iter().zip(unmodelled).zip(&x[1..]) {
        d += phi * q;
        du += un * q;
    }
    (d, du)
}

/// What both loops know of a controller period once the controller's output is computed.
#[derive(Debug, Clone, Copy)]
pub(super) struct Period<'a> {
    pub(super) plant: &'a RigPlant,
    pub(super) design: &'a DesignOutputs<'a>,
    pub(super) unmodelled: &'a [f64],
    pub(super) settings: &'a RigSettings,
    pub(super) reference: &'a ReferenceSpec,
    pub(super) samples: usize,
}

impl Period<'_> {
    /// The rest of controller period `k` (from plant step `i0 = k m`) after the controller's
    /// output `c`, computed from the estimate `xh` of the state `x` and the `reading`: the
    /// DAC and the delay, the estimation errors, then the plant steps to the next period, each
    /// recorded and propagated by `advance` (`x <- Ad x + bd u`). `u_prev` is the DAC's last
    /// output; returns the input applied and the plant steps done.
    ///
    /// The one per-step body of both loops (fixed sizes and slices), so that both perform the
    /// same operations in the same order.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn finish<X: AsRef<[f64]>, K: RigRecorder>(
        &self,
        i0: usize,
        c: &ControlOutput,
        reading: Reading,
        xh: &[f64],
        x: &mut X,
        u_prev: &mut f64,
        sums: &mut MetricSums,
        rec: &mut K,
        mut advance: impl FnMut(&mut X, f64),
    ) -> (f64, usize) {
        let (plant, settings) = (self.plant, self.settings);
        let h = settings.sim.step;
        let m = settings.substeps;
        let u = actuate(settings, c.u);
        let applied = if settings.delay { *u_prev } else { u };
        *u_prev = u;
        let (e_theta, e_tip, tip_hat) = estimation_errors(plant, self.design, x.as_ref(), xh);
        sums.sample(e_theta, e_tip);
        let mut done = i0;
        for s in 0..m.min(self.samples - i0) {
            let i = i0 + s;
            let (d, du) = deflections(&plant.tip_shape, self.unmodelled, x.as_ref());
            sums.step(du);
            if rec.wants_signals() {
                let theta_ref = if s == 0 {
                    c.theta_ref
                } else {
                    self.reference.eval(i as f64 * h).theta
                };
                let r = StepRecord {
                    theta_ref,
                    deflection: d,
                    applied,
                    s: c.s,
                    reading,
                    theta_hat: xh[0],
                    tip_hat,
                };
                rec.record(i, x.as_ref(), &r);
            }
            advance(x, applied);
            done = i + 1;
        }
        (applied, done)
    }
}

/// The message of an interrupted run after `done` of `samples` steps.
pub(super) fn interrupted_error(done: usize, samples: usize, h: f64) -> Error {
    Error::Interrupted {
        completed: format!(
            "the simulation stopped at t = {} s of {} s ({done} of {samples} steps)",
            crate::format::six_digits(done as f64 * h),
            crate::format::six_digits(samples as f64 * h)
        ),
    }
}

/// The loop on slices, for any sizes (see the [module documentation](self)).
fn generic_loop<L: ControlLaw, E: Estimator, K: RigRecorder>(
    job: &mut Job<L, E, K>,
) -> Result<LoopEnd> {
    let Job {
        plant,
        sensors,
        estimator,
        controller,
        design,
        channels,
        settings,
        samples,
        unmodelled,
        z0,
        rec,
    } = job;
    let (plant, samples, channels) = (*plant, *samples, *channels);
    let st = &settings.sim;
    let h = st.step;
    let m = settings.substeps;
    let periods = samples.div_ceil(m);
    let np = plant.n_states();
    let nd = plant.projection.nrows();
    // Pre-sized buffers: nothing below allocates.
    let ad = plant.discrete.ad.as_slice();
    let bd = plant.discrete.bd.as_slice();
    let t = plant.projection.as_slice();
    let mut x = vec![0.0; np];
    let mut next = vec![0.0; np];
    let mut xd = vec![0.0; nd];
    let mut xh = vec![0.0; nd];
    let mut y = vec![0.0; channels];
    let reads_state = estimator.reads_state();
    let big_h = m as f64 * h;
    let reference = *controller.reference();
    let period = Period {
        plant,
        design,
        unmodelled,
        settings,
        reference: &reference,
        samples,
    };
    let mut z = *z0;
    let mut u_prev = 0.0;
    let mut sums = MetricSums::default();
    let mut done = 0;
    let mut diverged_at = None;
    for k in 0..periods {
        if k > 0 && k.is_multiple_of(POLL_EVERY) {
            if st.interruptible && interrupted() {
                return Err(interrupted_error(done, samples, h));
            }
            if rec.stop() {
                break;
            }
        }
        let i0 = k * m;
        let tk = i0 as f64 * h;
        let reading = sensors.read(&x);
        sensors.measurement(&reading, &mut y);
        if reads_state {
            for (r, o) in xd.iter_mut().enumerate() {
                let mut v = 0.0;
                for (j, xj) in x.iter().enumerate() {
                    v += t[r + j * nd] * xj;
                }
                *o = v;
            }
        }
        estimator.update(&Measurement { y: &y, state: &xd }, &mut xh);
        let r = reference.eval(tk);
        let c = controller.output_at(r, &xh, z);
        if diverges(&x, &c, st) {
            diverged_at = Some(tk);
            break;
        }
        let (applied, steps_done) = period.finish(
            i0,
            &c,
            reading,
            &xh,
            &mut x,
            &mut u_prev,
            &mut sums,
            &mut **rec,
            |x, u| {
                propagate(ad, bd, x, u, &mut next);
                std::mem::swap(x, &mut next);
            },
        );
        done = steps_done;
        z += big_h * (c.theta_ref - xh[0]);
        estimator.predict(applied);
    }
    Ok(LoopEnd {
        done,
        diverged_at,
        z,
        x,
        sums,
    })
}

/// The DAC: `u` rounded to a multiple of the resolution, then clamped to the voltage limit.
#[inline(always)]
pub(super) fn actuate(settings: &RigSettings, u: f64) -> f64 {
    match settings.dac_resolution {
        Some(res) => {
            let u = (u / res).round() * res;
            match settings.voltage_limit {
                Some(v) => u.clamp(-v, v),
                None => u,
            }
        }
        None => u,
    }
}
