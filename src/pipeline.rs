//! From a scenario to a design, a simulated plant, a closed-loop run and its metrics.

use crate::control::estimator::{design_estimator, AnyEstimator, Estimator, EstimatorDesign};
use crate::control::{
    design_surface, AnyLaw, Controller, LqrLaw, LqrWeights, SignLaw, SlidingSurface,
    SuperTwistingGains, SuperTwistingLaw, Switching, SwitchingGainLaw,
};
use crate::error::{Error, Result};
use crate::linalg::c2d;
use crate::physics::{exact_frequencies, Plant};
use crate::scenario::{LawKind, Scenario};
use crate::sim::engine::{
    simulate_blocks, simulate_with_metrics_pipelined, MetricScratch, Sink, StreamedRun,
};
use crate::sim::rig::{
    simulate_rig, simulate_rig_blocks, DesignOutputs, RigMetrics, RigPlant, RigSettings, RigTrace,
    Sensors,
};
use crate::sim::{
    apply_coefficient_change, simulate, MetricSettings, Metrics, Run, SimPlant, SimSettings,
};

/// The design model with its surface.
#[derive(Debug, Clone)]
pub struct Designed {
    /// The design model (built from `[arm]`, `[motor]`, `[model]`).
    pub plant: Plant,
    /// The surface designed on it.
    pub surface: SlidingSurface,
    /// Exact Euler-Bernoulli frequencies of the same arm, rad/s.
    pub exact_frequencies: Vec<f64>,
    /// The rig's estimator, designed on the design model at the controller period (`None`
    /// unless the scenario runs the rig's loop, [`Scenario::is_rig`]).
    pub estimator: Option<EstimatorDesign>,
}

/// Designs the scenario's surface on its design model, with the exact Euler-Bernoulli
/// frequencies of the same arm (which reports compare the model's with).
pub fn design(s: &Scenario) -> Result<Designed> {
    let mut designed = design_for_run(s)?;
    let count = (s.model.modes + 2).max(4);
    designed.exact_frequencies = exact_frequencies(&s.arm, s.motor.inertia, count)?;
    Ok(designed)
}

/// As [`design`] without the exact frequencies (`exact_frequencies` is empty): what a
/// closed-loop run needs, without the root finding that only reports use. Sweeps design this
/// way, once per sample when their random keys change the design.
pub(crate) fn design_for_run(s: &Scenario) -> Result<Designed> {
    let plant = Plant::new(s.arm, s.motor, s.model)?;
    let surface = design_on(s, &plant)?;
    let estimator = estimator_for(s, &plant)?;
    Ok(Designed {
        plant,
        surface,
        exact_frequencies: Vec::new(),
        estimator,
    })
}

/// The scenario's design model with the exact Euler-Bernoulli frequencies of the same arm,
/// rad/s: what `flexlink design` shows before the controller, whether or not one can be
/// designed.
pub fn design_model(s: &Scenario) -> Result<(Plant, Vec<f64>)> {
    let plant = Plant::new(s.arm, s.motor, s.model)?;
    let count = (s.model.modes + 2).max(4);
    let exact = exact_frequencies(&s.arm, s.motor.inertia, count)?;
    Ok((plant, exact))
}

/// The scenario's sliding surface on its design model `plant`: the model's conditioning and
/// controllability are checked, the poles resolved and placed.
pub fn design_on(s: &Scenario, plant: &Plant) -> Result<SlidingSurface> {
    plant.check_conditioning()?;
    // Checked before the poles are resolved: an uncontrollable model (the printed stiffness) has
    // modes without frequency, and "not controllable, rank r" is the message that explains it.
    let test = crate::linalg::controllability(&plant.ss.a, &plant.ss.b)?;
    if !test.is_controllable() {
        return Err(test.refusal());
    }
    let poles = s.design.resolve(plant)?;
    design_surface(&plant.ss.a, &plant.ss.b, &poles)
}

/// The rig's estimator for a rig scenario ([`Scenario::is_rig`]) on its design model `plant`;
/// `None` for the paper's loop.
pub fn estimator_for(s: &Scenario, plant: &Plant) -> Result<Option<EstimatorDesign>> {
    if s.is_rig() {
        rig_estimator(s, plant).map(Some)
    } else {
        Ok(None)
    }
}

/// The rig's estimator on the design model `plant` at the controller period.
fn rig_estimator(s: &Scenario, plant: &Plant) -> Result<EstimatorDesign> {
    let sensors = s.sensors.unwrap_or_default();
    let spec = s.estimator.clone().unwrap_or_default();
    let period = s.controller_period()?;
    let d = c2d(&plant.ss.a, &plant.ss.b, period)?;
    let c = crate::sim::rig::sensors::design_output_matrix(&sensors, plant);
    design_estimator(
        &spec,
        &d.ad,
        &d.bd,
        &c,
        &sensors.variances(),
        period,
        plant.n_modes() + 1,
    )
    .map_err(|e| s.estimator_error(e))
}

/// The rig's plant: `[arm]`, `[motor]`, `[model]` with `[plant.arm]`, `[plant.motor]`,
/// `[plant.model]` applied, at the plant step, mapped to the coordinates of the design `d`.
///
/// `plant.coefficient_change` (eq. 34's matched uncertainty) is applied to the plant's
/// continuous model before it is discretised, as for the paper's loop: the scenario's
/// validation admits it only when the plant has the design model's structure (`[plant.model]`
/// absent or equal to `[model]`), the one case where the canonical coefficients a_0..a_(n-1)
/// it changes are those of the model the law was designed on.
pub fn rig_plant(s: &Scenario, d: &Designed) -> Result<RigPlant> {
    let plant = Plant::new(s.plant_arm()?, s.plant_motor()?, s.plant_model()?)?;
    let ss = match &s.plant.coefficient_change {
        Some(change) => apply_coefficient_change(&plant.ss, change)?,
        None => plant.ss.clone(),
    };
    RigPlant::new(&d.plant, &plant, &ss, s.simulation.step).map_err(|e| s.sampling_error(e))
}

/// What a rig run adds to [`ScenarioRun`].
#[derive(Debug, Clone)]
pub struct RigOutcome {
    /// The estimator's name.
    pub estimator: &'static str,
    /// Measured and estimated signals.
    pub trace: RigTrace,
    /// The rig's metrics.
    pub metrics: RigMetrics,
    /// Number of states of the simulated plant.
    pub plant_states: usize,
    /// Arm length of the simulated plant, m.
    pub plant_length: f64,
}

/// Runs the rig's loop of a rig scenario on its design.
fn run_rig(s: &Scenario, d: &Designed, settings: SimSettings) -> Result<(Run, RigOutcome)> {
    run_rig_on(s, d, &rig_plant(s, d)?, settings)
}

/// A rig sample of a sweep: whether it diverged, when, and its metrics.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RigSample {
    /// Whether the run diverged.
    pub(crate) diverged: bool,
    /// When, s.
    pub(crate) diverged_at: Option<f64>,
    /// The paper's metrics, as [`run_scenario`] computes them.
    pub(crate) metrics: Metrics,
    /// The rig's metrics.
    pub(crate) rig: RigMetrics,
}

/// Runs the rig's loop of rig scenario `s` on its design `d` and plant `plant` (which a sweep
/// may share between samples) for its metrics: the same operations as [`run_scenario`], so the
/// metrics are the same bits, and no signal is kept (the metrics are computed as the run
/// proceeds).
pub(crate) fn run_rig_sample(s: &Scenario, d: &Designed, plant: &RigPlant) -> Result<RigSample> {
    let settings = SimSettings {
        record_every: usize::MAX,
        ..sim_settings(s, false)
    };
    let (run, rig, _) = run_rig_blocks(s, d, plant, settings, &mut |_| Ok(()))?;
    Ok(RigSample {
        diverged: run.diverged,
        diverged_at: run.diverged_at,
        metrics: run.metrics,
        rig,
    })
}

/// The rig's sensors, estimator and controller of scenario `s` on its design `d` and plant
/// `plant`, and its timing, handed to `f` with the outputs of the design model and the number
/// of measurement channels; with the estimator's name.
fn with_rig<T>(
    s: &Scenario,
    d: &Designed,
    plant: &RigPlant,
    settings: SimSettings,
    f: impl FnOnce(
        &mut Sensors,
        &mut AnyEstimator,
        &mut Controller<AnyLaw>,
        DesignOutputs,
        usize,
        &RigSettings,
    ) -> Result<T>,
) -> Result<(T, &'static str)> {
    let sensor_spec = s.sensors.unwrap_or_default();
    let mut sensors = Sensors::new(sensor_spec, plant);
    let Some(design) = &d.estimator else {
        return Err(Error::invalid(
            "estimator",
            "(none)",
            "the design has no estimator: it was not made for a rig scenario",
        ));
    };
    let mut estimator = AnyEstimator::new(design)?;
    let mut ctl = build_controller(s, d)?;
    let rig = RigSettings {
        sim: settings,
        substeps: s.substeps()?,
        delay: s.simulation.delay == Some(1),
        dac_resolution: s.actuator.dac_resolution,
        voltage_limit: s.actuator.voltage_limit,
    };
    let out = f(
        &mut sensors,
        &mut estimator,
        &mut ctl,
        DesignOutputs {
            length: d.plant.arm.length,
            tip_shape: d.plant.tip_shape.as_slice(),
        },
        sensor_spec.channels().len(),
        &rig,
    )?;
    Ok((out, estimator.name()))
}

/// Runs the rig's loop of a rig scenario on its design and the plant `plant`.
fn run_rig_on(
    s: &Scenario,
    d: &Designed,
    plant: &RigPlant,
    settings: SimSettings,
) -> Result<(Run, RigOutcome)> {
    let (out, estimator) = with_rig(
        s,
        d,
        plant,
        settings,
        |sensors, est, ctl, outputs, ch, rig| {
            simulate_rig(plant, sensors, est, ctl, outputs, ch, rig)
        },
    )?;
    Ok((
        out.run,
        RigOutcome {
            estimator,
            trace: out.trace,
            metrics: out.metrics,
            plant_states: plant.n_states(),
            plant_length: plant.length,
        },
    ))
}

/// Runs the rig's loop of a rig scenario on its design and the plant `plant`, its signals
/// handed to `sink` in blocks ([`simulate_rig_blocks`]); with the estimator's name.
fn run_rig_blocks(
    s: &Scenario,
    d: &Designed,
    plant: &RigPlant,
    settings: SimSettings,
    sink: &mut Sink<'_>,
) -> Result<(StreamedRun, RigMetrics, &'static str)> {
    let ms = metric_settings(s);
    let ((run, rig), estimator) = with_rig(
        s,
        d,
        plant,
        settings,
        |sensors, est, ctl, outputs, ch, rig| {
            simulate_rig_blocks(plant, sensors, est, ctl, outputs, ch, rig, &ms, sink)
        },
    )?;
    Ok((run, rig, estimator))
}

/// The simulated plant: `[arm]`/`[motor]` with `[plant.arm]`/`[plant.motor]` applied, then the
/// coefficient changes, discretised at the controller period.
///
/// Errors: a scenario for the rig's loop ([`Scenario::is_rig`]), whose plant is
/// [`rig_plant`]'s, not this one (simulation, sweeps and the study run it through
/// [`run_scenario`] and the sweep's samples, which take the rig's plant).
pub fn sim_plant(s: &Scenario) -> Result<SimPlant> {
    if s.is_rig() {
        return Err(Error::invalid(
            "simulated plant",
            "(a rig scenario)",
            "a scenario with [plant.model], [sensors], [estimator], simulation.controller_period, simulation.delay or actuator.dac_resolution runs the rig's loop, whose plant is built by `rig_plant` (a program error: please report it)",
        ));
    }
    let plant = Plant::new(s.plant_arm()?, s.plant_motor()?, s.model)?;
    let ss = match &s.plant.coefficient_change {
        Some(change) => apply_coefficient_change(&plant.ss, change)?,
        None => plant.ss.clone(),
    };
    let discrete = c2d(&ss.a, &ss.b, s.simulation.step).map_err(|e| match s.sampling_error(e) {
        named @ Error::Derived { .. } => named,
        e => e.within("the simulated plant sampled at simulation.step"),
    })?;
    Ok(SimPlant {
        discrete,
        tip_shape: plant.tip_shape.as_slice().to_vec(),
    })
}

/// The law the scenario names, built on the design.
pub fn build_law(s: &Scenario, d: &Designed) -> Result<AnyLaw> {
    let switching = match s.control.boundary_layer {
        Some(width) => Switching::Saturation { width },
        None => Switching::Sign,
    };
    Ok(match s.control.law {
        LawKind::Sign => AnyLaw::Sign(SignLaw {
            gain: s.control.gain,
            switching,
        }),
        LawKind::SwitchingGain => {
            let canon = &d.surface.canonical;
            let Some(p_inv) = &canon.p_inv else {
                return Err(Error::IllConditioned {
                    what: "the canonical transform P (eq. 20) that law 2 switches on".into(),
                    condition: canon.condition,
                    limit: crate::control::surface::CANONICAL_CONDITION_LIMIT,
                    consequence:
                        "law 2 (switching-gain) needs X = P^-1 x; use law = \"sign\" or fewer modes"
                            .into(),
                });
            };
            let n = d.plant.n_states();
            let delta = match &s.control.delta {
                Some(v) if v.len() != n => {
                    return Err(Error::DimensionMismatch {
                        field: "control.delta".into(),
                        expected: n,
                        found: v.len(),
                        why: "one bound per canonical coefficient a_0..a_(n-1)".into(),
                    })
                }
                Some(v) => v.clone(),
                None => d
                    .surface
                    .char_poly
                    .iter()
                    .map(|a| s.control.bound * a.abs())
                    .collect(),
            };
            AnyLaw::SwitchingGain(SwitchingGainLaw::new(
                s.control.gain,
                delta,
                switching,
                p_inv,
            )?)
        }
        LawKind::SuperTwisting => {
            let st = &s.control.super_twisting;
            let gains = match (st.k1, st.k2) {
                (Some(k1), Some(k2)) => SuperTwistingGains::given(k1, k2, st.rate_bound)?,
                _ => SuperTwistingGains::from_rate_bound(st.rate_bound)?,
            };
            AnyLaw::SuperTwisting(SuperTwistingLaw::new(gains, s.controller_period()?)?)
        }
        LawKind::Lqr => {
            let n = d.plant.n_states();
            let weights = LqrWeights {
                state: s.control.lqr.state_weights_for(n),
                integral: s.control.lqr.integral_weight,
                input: s.control.lqr.input_weight,
            };
            AnyLaw::Lqr(LqrLaw::try_new(
                &d.plant.ss.a,
                &d.plant.ss.b,
                s.controller_period()?,
                d.plant.theta_dot_index(),
                &weights,
            )?)
        }
    })
}

/// Simulation settings from a scenario.
pub fn sim_settings(s: &Scenario, keep_signals: bool) -> SimSettings {
    SimSettings {
        step: s.simulation.step,
        duration: s.simulation.duration,
        record_every: s.output.every,
        initial_integral: s.control.initial_integral,
        max_tracking_error: s.simulation.max_tracking_error,
        max_voltage: s.simulation.max_voltage,
        keep_signals,
        interruptible: false,
    }
}

/// Metric settings from a scenario.
pub fn metric_settings(s: &Scenario) -> MetricSettings {
    MetricSettings {
        target: s.reference.target,
        reference_settled_at: s.reference.settled_at(),
        settling_band: s.metrics.settling_band,
        chattering_cutoff_hz: s.metrics.chattering_cutoff_hz,
        sliding_band: s.metrics.sliding_band,
    }
}

/// One scenario, designed and simulated.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The design.
    pub designed: Designed,
    /// The law's name.
    pub law: &'static str,
    /// The law as built, before the run (its gains and design).
    pub built_law: AnyLaw,
    /// The recorded run.
    pub run: Run,
    /// Its metrics.
    pub metrics: Metrics,
    /// What the rig's loop adds (`None` for the paper's loop).
    pub rig: Option<RigOutcome>,
}

/// Designs, builds the plant and the law, simulates and computes the metrics.
pub fn run_scenario(s: &Scenario) -> Result<ScenarioRun> {
    let designed = design(s)?;
    run_designed(s, designed, false)
}

/// As [`run_scenario`], reusing a design; `interruptible` as [`SimSettings::interruptible`].
pub fn run_designed(s: &Scenario, designed: Designed, interruptible: bool) -> Result<ScenarioRun> {
    if s.is_rig() {
        let settings = SimSettings {
            interruptible,
            ..sim_settings(s, true)
        };
        let (run, rig) = run_rig(s, &designed, settings)?;
        let metrics = crate::sim::metrics::compute(&run.signals(), &metric_settings(s))?;
        let built_law = build_law(s, &designed)?;
        return Ok(ScenarioRun {
            law: crate::control::ControlLaw::name(&built_law),
            built_law,
            designed,
            run,
            metrics,
            rig: Some(rig),
        });
    }
    let plant = sim_plant(s)?;
    let mut ctl = build_controller(s, &designed)?;
    let name = crate::control::ControlLaw::name(ctl.law());
    let built_law = ctl.law().clone();
    let settings = SimSettings {
        interruptible,
        ..sim_settings(s, true)
    };
    let run = simulate(&plant, &mut ctl, &settings)?;
    let metrics = crate::sim::metrics::compute(&run.signals(), &metric_settings(s))?;
    Ok(ScenarioRun {
        designed,
        law: name,
        built_law,
        run,
        metrics,
        rig: None,
    })
}

/// The scenario's controller on its design: the surface, the reference, the law of
/// `[control]` ([`build_law`]) and the actuator's voltage limit.
///
/// Errors: as [`build_law`].
pub fn build_controller(s: &Scenario, d: &Designed) -> Result<Controller<AnyLaw>> {
    Ok(Controller::new(
        &d.surface,
        &d.plant.ss.a,
        d.plant.theta_dot_index(),
        s.reference,
        build_law(s, d)?,
        s.actuator.voltage_limit,
    ))
}

/// One scenario, designed and simulated for its metrics only (`simulate --summary-only`).
#[derive(Debug, Clone)]
pub struct ScenarioMetrics {
    /// The design.
    pub designed: Designed,
    /// The law's name.
    pub law: &'static str,
    /// The law as built, before the run (its gains and design).
    pub built_law: AnyLaw,
    /// The run, summarised.
    pub run: StreamedRun,
    /// The rig's metrics (`None` for the paper's loop).
    pub rig: Option<RigMetrics>,
}

/// As [`run_scenario`] without keeping the signals: the metrics come from
/// [`simulate_with_metrics_pipelined`] (on a second thread), equal bit for bit to those of
/// [`run_scenario`], in a fraction of the time and without the memory of the signals. `interruptible` as
/// [`SimSettings::interruptible`].
pub fn run_scenario_metrics(s: &Scenario, interruptible: bool) -> Result<ScenarioMetrics> {
    let designed = design(s)?;
    if s.is_rig() {
        // The rig's loop computes its metrics as it proceeds, its blocks handed to no one.
        let settings = SimSettings {
            record_every: usize::MAX,
            ..sim_settings(s, false)
        };
        return prepare(s, designed)?.run_blocks(s, settings, interruptible, &mut |_| Ok(()));
    }
    let plant = sim_plant(s)?;
    let mut ctl = build_controller(s, &designed)?;
    let name = crate::control::ControlLaw::name(ctl.law());
    let built_law = ctl.law().clone();
    let settings = SimSettings {
        interruptible,
        ..sim_settings(s, false)
    };
    let run = simulate_with_metrics_pipelined(
        &plant,
        &mut ctl,
        &settings,
        &metric_settings(s),
        &mut MetricScratch::default(),
    )?;
    Ok(ScenarioMetrics {
        designed,
        law: name,
        built_law,
        run,
        rig: None,
    })
}

/// The plant a prepared run simulates.
#[derive(Debug, Clone)]
enum RunPlant {
    Paper(SimPlant),
    Rig(RigPlant),
}

/// A scenario ready to run: its design and the plant it simulates, built, so that what the
/// output needs to know before the run (the number of states, the arm's length) is known.
#[derive(Debug, Clone)]
pub struct PreparedRun {
    designed: Designed,
    plant: RunPlant,
}

/// Builds the plant scenario `s` simulates on its design `designed` (the paper's loop or the
/// rig's, [`Scenario::is_rig`]).
pub fn prepare(s: &Scenario, designed: Designed) -> Result<PreparedRun> {
    let plant = if s.is_rig() {
        RunPlant::Rig(rig_plant(s, &designed)?)
    } else {
        RunPlant::Paper(sim_plant(s)?)
    };
    Ok(PreparedRun { designed, plant })
}

impl PreparedRun {
    /// The design.
    pub fn designed(&self) -> &Designed {
        &self.designed
    }

    /// Whether it runs the rig's loop.
    pub fn is_rig(&self) -> bool {
        matches!(self.plant, RunPlant::Rig(_))
    }

    /// Number of states of the recorded states: the design model's for the paper's loop
    /// (which simulates a plant of the same structure), the simulated plant's for the rig.
    pub fn recorded_states(&self) -> usize {
        match &self.plant {
            RunPlant::Paper(_) => self.designed.plant.n_states(),
            RunPlant::Rig(p) => p.n_states(),
        }
    }

    /// The arm length the tip is computed with (`tip = L theta + deflection`), m: the design
    /// model's for the paper's loop, the simulated plant's for the rig.
    pub fn tip_length(&self) -> f64 {
        match &self.plant {
            RunPlant::Paper(_) => self.designed.plant.arm.length,
            RunPlant::Rig(p) => p.length,
        }
    }

    /// Runs the scenario `s` (the one it was prepared from) with `settings` (and
    /// `interruptible`), computing the metrics as the run proceeds (the same bits as
    /// [`run_scenario`] and [`run_scenario_metrics`]) and handing its signals to `sink` in
    /// [`Block`](crate::sim::engine::Block)s, with the rig's columns for the rig's loop
    /// ([`simulate_blocks`], [`simulate_rig_blocks`]): nothing grows with the run's length.
    ///
    /// Errors: those of the run and of the sink.
    pub fn run_blocks(
        self,
        s: &Scenario,
        settings: SimSettings,
        interruptible: bool,
        sink: &mut Sink<'_>,
    ) -> Result<ScenarioMetrics> {
        let settings = SimSettings {
            interruptible,
            ..settings
        };
        let Self { designed, plant } = self;
        let built_law = build_law(s, &designed)?;
        let law = crate::control::ControlLaw::name(&built_law);
        let (run, rig) = match &plant {
            RunPlant::Rig(p) => {
                let (run, rig, _) = run_rig_blocks(s, &designed, p, settings, sink)?;
                (run, Some(rig))
            }
            RunPlant::Paper(p) => {
                let mut ctl = build_controller(s, &designed)?;
                let run = simulate_blocks(p, &mut ctl, &settings, &metric_settings(s), sink)?;
                (run, None)
            }
        };
        Ok(ScenarioMetrics {
            designed,
            law,
            built_law,
            run,
            rig,
        })
    }
}
