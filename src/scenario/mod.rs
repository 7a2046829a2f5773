//! Scenario files (TOML): everything a run needs, each value with a documented default.
//!
//! Sections: `[arm]`, `[motor]`, `[model]`, `[design]`, `[reference]`, `[control]`, `[plant]`
//! (with `[plant.arm]`, `[plant.motor]`), `[actuator]`, `[simulation]`, `[metrics]`,
//! `[output]` and `[sweep]`. Unknown keys are errors. See the README for the table of keys and
//! units.

pub mod diagnostics;
pub(crate) mod keypath;
pub mod sweep_spec;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::control::estimator::EstimatorSpec;
use crate::control::{PoleSpec, ReferenceSpec};
use crate::error::{Error, Result};
use crate::physics::{ArmParams, ModelOptions, MotorParams};
use crate::sim::rig::SensorSpec;
use crate::sim::InitialIntegral;

/// Which control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LawKind {
    /// Law 1, eq. 32: `u = u_eq + M sign(s)`.
    #[default]
    Sign,
    /// Law 2, eqs. 37-38: switching state gains on the canonical state.
    SwitchingGain,
    /// The super-twisting algorithm on the same surface (`[control.super_twisting]`).
    SuperTwisting,
    /// LQR with integral action on the sampled design model (`[control.lqr]`).
    Lqr,
}

impl LawKind {
    /// The name a scenario writes (`control.law`).
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Sign => "sign",
            LawKind::SwitchingGain => "switching-gain",
            LawKind::SuperTwisting => "super-twisting",
            LawKind::Lqr => "lqr",
        }
    }
}

/// Default bound L on the perturbation's derivative for the super-twisting gains, V/s.
pub const DEFAULT_RATE_BOUND: f64 = 10.0;

/// `[control.super_twisting]`: the gains of the super-twisting law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuperTwistingSpec {
    /// Bound L on |d'|, the derivative of the perturbation of s' = -w + d, V/s: the gains are
    /// derived from it (k1 = 1.5 sqrt(L), k2 = 1.1 (L + 2 L^2/k1^2), 10 % above a sufficient condition) unless given, and
    /// checked against it (k2 > L) when given.
    pub rate_bound: f64,
    /// Gain k1 of `|s|^(1/2) sign(s)`; with `k2`, replaces the derived gains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k1: Option<f64>,
    /// Gain k2 of the integrated sign(s), V/s; with `k1`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k2: Option<f64>,
}

impl Default for SuperTwistingSpec {
    fn default() -> Self {
        Self {
            rate_bound: DEFAULT_RATE_BOUND,
            k1: None,
            k2: None,
        }
    }
}

/// Default weight of the hub angle in the LQR cost, 1/rad^2.
pub const DEFAULT_LQR_ANGLE_WEIGHT: f64 = 100.0;
/// Default weight of the integral of the tracking error, 1/(rad s)^2.
pub const DEFAULT_LQR_INTEGRAL_WEIGHT: f64 = 4000.0;
/// Default weight of the input, 1/V^2.
pub const DEFAULT_LQR_INPUT_WEIGHT: f64 = 1.0;

/// `[control.lqr]`: the weights of the LQR law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrSpec {
    /// Diagonal of the state weight, one entry per state (>= 0). Default: the hub angle
    /// weighted by [`DEFAULT_LQR_ANGLE_WEIGHT`], every other state 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_weights: Option<Vec<f64>>,
    /// Weight of the integral of the tracking error (> 0).
    pub integral_weight: f64,
    /// Weight of the input (> 0), 1/V^2.
    pub input_weight: f64,
}

impl Default for LqrSpec {
    fn default() -> Self {
        Self {
            state_weights: None,
            integral_weight: DEFAULT_LQR_INTEGRAL_WEIGHT,
            input_weight: DEFAULT_LQR_INPUT_WEIGHT,
        }
    }
}

impl LqrSpec {
    /// The state weights for a model of `n` states: the given ones, or the default.
    pub fn state_weights_for(&self, n: usize) -> Vec<f64> {
        self.state_weights.clone().unwrap_or_else(|| {
            let mut w = vec![0.0; n];
            if let Some(first) = w.first_mut() {
                *first = DEFAULT_LQR_ANGLE_WEIGHT;
            }
            w
        })
    }
}

/// `[control]`: the law and its gains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSpec {
    /// `"sign"` (law 1), `"switching-gain"` (law 2), `"super-twisting"` or `"lqr"`.
    pub law: LawKind,
    /// Discontinuity gain M, V (the paper's eta = 0.001).
    pub gain: f64,
    /// Law 2: relative bound on the canonical coefficients, delta_i = bound |a_i| (0.4 for the
    /// paper's 40 %).
    pub bound: f64,
    /// Law 2: explicit bounds delta_0..delta_(n-1); overrides `bound`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta: Option<Vec<f64>>,
    /// Boundary-layer width phi: sat(s/phi) replaces sign(s). Off by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary_layer: Option<f64>,
    /// `"on-surface"` (default, s(0) = 0) or `"zero"`.
    pub initial_integral: InitialIntegral,
    /// The super-twisting law's gains.
    pub super_twisting: SuperTwistingSpec,
    /// The LQR law's weights.
    pub lqr: LqrSpec,
}

impl Default for ControlSpec {
    fn default() -> Self {
        Self {
            law: LawKind::Sign,
            gain: 0.001,
            bound: 0.4,
            delta: None,
            boundary_layer: None,
            initial_integral: InitialIntegral::OnSurface,
            super_twisting: SuperTwistingSpec::default(),
            lqr: LqrSpec::default(),
        }
    }
}

/// `[plant]`: how the simulated plant differs from the design model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// Relative changes of the canonical coefficients a_0..a_(n-1) of the simulated plant
    /// (matched uncertainty, eq. 34): `[-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]` is the paper's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coefficient_change: Option<Vec<f64>>,
    /// Overrides of `[arm]` for the simulated plant (any subset of its keys).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arm: Option<toml::Table>,
    /// Overrides of `[motor]` for the simulated plant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor: Option<toml::Table>,
    /// Overrides of `[model]` for the simulated plant (`modes`, `basis`, `inductance`,
    /// `stiffness`): a plant that is not the design model, run by the rig's loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<toml::Table>,
}

/// `[actuator]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSpec {
    /// Voltage saturation |u| <= limit, V. Off by default, as in the paper.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub voltage_limit: Option<f64>,
    /// DAC resolution, V: the applied voltage is a multiple of it. Off by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dac_resolution: Option<f64>,
}

/// `[simulation]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    /// Simulated time, s (default 5 s).
    pub duration: f64,
    /// Controller period h, s (default 1e-4 s, 10 kHz); the plant's step when
    /// `controller_period` is set.
    pub step: f64,
    /// Controller period, s, a multiple of `step` (default: `step`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_period: Option<f64>,
    /// Computation delay in controller periods, 0 or 1 (default 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay: Option<u32>,
    /// Divergence bound on |theta - theta_r|, rad (default 10 rad).
    pub max_tracking_error: f64,
    /// Divergence bound on |u|, V (default 1e6 V).
    pub max_voltage: f64,
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            duration: 5.0,
            step: 1e-4,
            controller_period: None,
            delay: None,
            max_tracking_error: 10.0,
            max_voltage: 1e6,
        }
    }
}

/// `[metrics]`: settings of the metrics that are not derived from the reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsSpec {
    /// Settling band, fraction of the target (default 0.02).
    pub settling_band: f64,
    /// Chattering cutoff frequency, Hz (default 50 Hz, above the modelled modes' closed-loop
    /// bandwidth).
    pub chattering_cutoff_hz: f64,
    /// |s| below this counts as sliding (default 1e-3).
    pub sliding_band: f64,
}

impl Default for MetricsSpec {
    fn default() -> Self {
        Self {
            settling_band: 0.02,
            chattering_cutoff_hz: 50.0,
            sliding_band: 1e-3,
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Write every N-th sample to `timeseries.csv` (default 10).
    pub every: usize,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { every: 10 }
    }
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Short name (used in reports).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// One-line description.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The arm (Table 1).
    pub arm: ArmParams,
    /// The motor (Table 1).
    pub motor: MotorParams,
    /// Model structure.
    pub model: ModelOptions,
    /// Desired poles of the sliding dynamics.
    pub design: PoleSpec,
    /// Reference trajectory.
    pub reference: ReferenceSpec,
    /// Control law.
    pub control: ControlSpec,
    /// Simulated plant versus design model.
    pub plant: PlantSpec,
    /// Actuator limits.
    pub actuator: ActuatorSpec,
    /// Simulation settings.
    pub simulation: SimulationSpec,
    /// Metric settings.
    pub metrics: MetricsSpec,
    /// Output settings.
    pub output: OutputSpec,
    /// The rig's sensors (the exact state when absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorSpec>,
    /// The rig's estimator (full state when absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorSpec>,
    /// Monte Carlo / grid sweep declaration, used by `flexlink sweep` and parsed by
    /// [`SweepSpec`](sweep_spec::SweepSpec).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<toml::Table>,
}

impl Scenario {
    /// Parses a scenario from TOML text; `origin` names the file in messages.
    ///
    /// ```
    /// use flexlink::scenario::Scenario;
    /// let s = Scenario::from_toml("[control]\ngain = 1.0\n", "example.toml")?;
    /// assert_eq!(s.control.gain, 1.0);
    /// let err = Scenario::from_toml("[arm]\nlenght = 1\n", "example.toml").unwrap_err();
    /// assert!(err.to_string().contains("did you mean `length`"));
    /// # Ok::<(), flexlink::Error>(())
    /// ```
    pub fn from_toml(text: &str, origin: &str) -> Result<Self> {
        check_size(text.len(), origin)?;
        let scenario: Scenario = toml::from_str(text).map_err(|e| Error::Scenario {
            path: origin.to_string(),
            message: crate::scenario::diagnostics::describe_toml_error(&e, text),
        })?;
        let explicit_poles = scenario.design.poles.is_some()
            || scenario
                .estimator
                .as_ref()
                .is_some_and(|e| e.poles.is_some());
        let checked = if explicit_poles {
            check_pole_pairs(text)
        } else {
            Ok(())
        };
        checked
            .and_then(|()| scenario.validate())
            .map_err(|e| crate::scenario::diagnostics::locate(e, text, origin))?;
        Ok(scenario)
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Self> {
        // Refused before it is read: a file of gigabytes would be read whole first.
        if let Ok(m) = std::fs::metadata(path) {
            check_size(
                usize::try_from(m.len()).unwrap_or(usize::MAX),
                &path.display().to_string(),
            )?;
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// The simulated plant's arm: `[arm]` with `[plant.arm]` applied.
    pub fn plant_arm(&self) -> Result<ArmParams> {
        overlay(&self.arm, self.plant.arm.as_ref(), "plant.arm")
    }

    /// The simulated plant's motor: `[motor]` with `[plant.motor]` applied.
    pub fn plant_motor(&self) -> Result<MotorParams> {
        overlay(&self.motor, self.plant.motor.as_ref(), "plant.motor")
    }

    /// The simulated plant's model structure: `[model]` with `[plant.model]` applied.
    pub fn plant_model(&self) -> Result<ModelOptions> {
        overlay(&self.model, self.plant.model.as_ref(), "plant.model")
    }

    /// Whether the scenario runs the rig's loop (`[plant.model]`, `[sensors]`, `[estimator]`,
    /// `simulation.controller_period`, `simulation.delay` or `actuator.dac_resolution` set).
    pub fn is_rig(&self) -> bool {
        self.plant.model.is_some()
            || self.sensors.is_some()
            || self.estimator.is_some()
            || self.simulation.controller_period.is_some()
            || self.simulation.delay.is_some()
            || self.actuator.dac_resolution.is_some()
    }

    /// The controller's period: `simulation.step` times [`Scenario::substeps`] (exactly
    /// `simulation.step` in the paper's loop). Discrete laws and estimators are designed at it.
    pub fn controller_period(&self) -> Result<f64> {
        Ok(self.simulation.step * self.substeps()? as f64)
    }

    /// Plant steps per controller period: `controller_period / step`, checked to be a whole
    /// number (1 without `controller_period`).
    pub fn substeps(&self) -> Result<usize> {
        let s = &self.simulation;
        let Some(cp) = s.controller_period else {
            return Ok(1);
        };
        crate::error::require_positive("simulation.controller_period", cp)?;
        let ratio = cp / s.step;
        let m = ratio.round();
        if !(m >= 1.0 && (ratio - m).abs() <= 1e-9 * m && cp < s.duration) {
            return Err(Error::invalid(
                "simulation.controller_period",
                crate::format::written(cp),
                format!(
                    "must be a whole multiple of simulation.step = {} and shorter than simulation.duration",
                    crate::format::written(s.step)
                ),
            ));
        }
        Ok(m as usize)
    }

    /// Checks the rig's keys.
    fn validate_rig(&self) -> Result<()> {
        if let Some(sensors) = &self.sensors {
            sensors.validate()?;
        }
        if let Some(e) = &self.estimator {
            e.validate()?;
            self.validate_sensor_noises(e)?;
        }
        self.substeps()?;
        if let Some(d) = self.simulation.delay {
            if d > 1 {
                return Err(Error::invalid(
                    "simulation.delay",
                    d,
                    "must be 0 or 1 (controller periods)",
                ));
            }
        }
        if let Some(r) = self.actuator.dac_resolution {
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::invalid(
                    "actuator.dac_resolution",
                    r,
                    "must be finite and > 0",
                ));
            }
            // The applied voltage is round(u / r) r for every |u| up to the divergence bound.
            let v = self.simulation.max_voltage;
            if v / r > 1e300 {
                let w = crate::format::written;
                return Err(Error::Derived {
                    keys: vec![
                        ("actuator.dac_resolution".into(), w(r)),
                        ("simulation.max_voltage".into(), w(v)),
                    ],
                    what: "the number of DAC steps u / dac_resolution of a voltage up to the \
                           divergence bound overflows: the ratio max_voltage / dac_resolution \
                           may not exceed 1e300"
                        .into(),
                });
            }
        }
        let model = self.plant_model()?;
        let max = crate::physics::basis::MAX_MODES;
        if !(1..=max).contains(&model.modes) {
            return Err(Error::invalid(
                "plant.model.modes",
                model.modes,
                format!("must be an integer from 1 to {max}"),
            ));
        }
        if self.model.inductance && !model.inductance {
            return Err(Error::invalid(
                "plant.model.inductance",
                false,
                "must be true when model.inductance is: the controller reads the current, which a plant without it cannot give",
            ));
        }
        // Eq. 34's matched uncertainty changes the canonical coefficients a_0..a_(n-1) of the
        // model the law was designed on. A plant of another structure has another
        // characteristic polynomial (more coefficients, or other shapes), so the change has no
        // meaning there; with the design's structure it is the paper's perturbation.
        if self.is_rig() && self.plant.coefficient_change.is_some() && model != self.model {
            return Err(Error::invalid(
                "plant.coefficient_change",
                "(set)",
                "changes the canonical coefficients of the design model (eq. 34), so the rig's loop takes it only for a plant of the design's structure; [plant.model] differs from [model], and such a plant has other coefficients: remove one of the two",
            ));
        }
        Ok(())
    }

    /// The sensors' noises as an observer sees them: without `estimator.measurement_noise`,
    /// each channel's variance is its noise squared, which must be positive (a Kalman filter
    /// or a Luenberger observer weights each channel by it).
    fn validate_sensor_noises(&self, e: &EstimatorSpec) -> Result<()> {
        use crate::control::estimator::EstimatorKind;
        let (Some(s), None, EstimatorKind::Kalman | EstimatorKind::Luenberger) =
            (&self.sensors, &e.measurement_noise, e.kind)
        else {
            return Ok(());
        };
        // Only the observers read the variances (the noise itself is drawn for any estimator).
        for (on, key, v) in [
            (s.strain_gauge, "strain_noise", s.strain_noise),
            (s.tachometer, "tachometer_noise", s.tachometer_noise),
            (s.tip_sensor, "tip_noise", s.tip_noise),
        ] {
            if on && v != 0.0 {
                crate::control::estimator::require_noise(&format!("sensors.{key}"), v)?;
            }
            if on && v == 0.0 {
                return Err(Error::invalid(
                    format!("sensors.{key}"),
                    crate::format::written(v),
                    format!(
                        "must be > 0 for estimator.kind = \"{}\" without \
                         estimator.measurement_noise: the observer weights each channel by its \
                         noise, and a noise-free channel has none (or give \
                         estimator.measurement_noise)",
                        e.kind.name()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// An estimator design's failure that comes from the noises (the Kalman filter's Riccati
    /// equation, the noise covariances), as an error naming the keys they were set by:
    /// `estimator.process_noise` for a Kalman filter, and `estimator.measurement_noise` or else
    /// the noise of each sensor that is on. Other errors are returned as they are.
    pub fn estimator_error(&self, e: Error) -> Error {
        use crate::control::estimator::EstimatorKind;
        let from_noises = match &e {
            Error::Numerical { .. } => true,
            Error::InvalidParameter { field, .. } => field == "Q" || field == "R",
            _ => false,
        };
        let Some(spec) = &self.estimator else {
            return e;
        };
        if !from_noises || !matches!(spec.kind, EstimatorKind::Kalman | EstimatorKind::Luenberger) {
            return e;
        }
        let w = crate::format::written;
        let list = |v: &[f64]| {
            let shown: Vec<String> = v.iter().map(|&x| w(x)).collect();
            format!("[{}]", shown.join(", "))
        };
        let mut keys = Vec::new();
        // The Kalman filter's (and the Luenberger observer's default poles, which are the
        // Kalman filter's) process noise.
        if spec.kind == EstimatorKind::Kalman || spec.poles.is_none() {
            keys.push(("estimator.process_noise".to_string(), w(spec.process_noise)));
        }
        match (&spec.measurement_noise, &self.sensors) {
            (Some(m), _) => keys.push(("estimator.measurement_noise".into(), list(m))),
            (None, s) => {
                let s = (*s).unwrap_or_default();
                keys.push((
                    "sensors.encoder_counts".into(),
                    s.encoder_counts.map_or("(exact)".into(), |c| c.to_string()),
                ));
                for (on, key, v) in [
                    (s.strain_gauge, "strain_noise", s.strain_noise),
                    (s.tachometer, "tachometer_noise", s.tachometer_noise),
                    (s.tip_sensor, "tip_noise", s.tip_noise),
                ] {
                    if on {
                        keys.push((format!("sensors.{key}"), w(v)));
                    }
                }
            }
        }
        Error::Derived {
            keys,
            what: format!(
                "the estimator \"{}\" cannot be designed for these noises: {e}. Their squares are \
                 the filter's covariances, and their ratios decide its Riccati equation: \
                 bring them closer together",
                spec.kind.name()
            ),
        }
    }

    /// A failure to sample the simulated plant (its matrix exponential overflowing), as an
    /// error naming the keys it came from when `plant.coefficient_change` made the plant
    /// unstable: its growth over one step, e^(p h), is then beyond double precision. Other
    /// errors are returned as they are.
    pub fn sampling_error(&self, e: Error) -> Error {
        let (Error::Numerical { .. }, Some(change)) = (&e, &self.plant.coefficient_change) else {
            return e;
        };
        let w = crate::format::written;
        let shown: Vec<String> = change.iter().map(|&c| w(c)).collect();
        Error::Derived {
            keys: vec![
                (
                    "plant.coefficient_change".into(),
                    format!("[{}]", shown.join(", ")),
                ),
                ("simulation.step".into(), w(self.simulation.step)),
            ],
            what: format!(
                "the simulated plant cannot be sampled ({e}): the changed coefficients give it \
                 a pole p so far in the right half plane that its growth over one step, \
                 e^(p h), overflows; make the changes smaller, or the step"
            ),
        }
    }

    /// Checks every value that can be checked without building the model.
    pub fn validate(&self) -> Result<()> {
        self.arm.validate("arm")?;
        self.motor.validate("motor")?;
        let max = crate::physics::basis::MAX_MODES;
        if !(1..=max).contains(&self.model.modes) {
            return Err(Error::invalid(
                "model.modes",
                self.model.modes,
                format!("must be an integer from 1 to {max}"),
            ));
        }
        self.reference.validate()?;
        // A reference slower than this never settles within any simulation (1e9 steps of at
        // most the duration), and tau ln 50 would overflow near 1e308.
        if self.reference.kind == crate::control::ReferenceKind::FirstOrder {
            crate::error::require_in_range(
                "reference.time_constant",
                self.reference.time_constant,
                1e-9,
                1e9,
                "s",
            )?;
        }
        let c = &self.control;
        if !(c.gain.is_finite() && c.gain >= 0.0) {
            return Err(Error::invalid(
                "control.gain",
                c.gain,
                "must be finite and >= 0",
            ));
        }
        // delta_i = bound |a_i| must stay finite for every coefficient of the model.
        crate::error::require_in_range("control.bound", c.bound, 0.0, 1e6, "")?;
        if let Some(d) = &c.delta {
            for (i, &v) in d.iter().enumerate() {
                crate::error::require_non_negative(&format!("control.delta[{i}]"), v)?;
            }
        }
        if let (Some(d), LawKind::SwitchingGain) = (&c.delta, c.law) {
            let n = self.model.n_states();
            if d.len() != n {
                return Err(Error::DimensionMismatch {
                    field: "control.delta".into(),
                    expected: n,
                    found: d.len(),
                    why: "one bound per canonical coefficient a_0..a_(n-1)".into(),
                });
            }
        }
        if let Some(phi) = c.boundary_layer {
            if !(phi.is_finite() && phi > 0.0) {
                return Err(Error::invalid(
                    "control.boundary_layer",
                    phi,
                    "must be finite and > 0",
                ));
            }
            if matches!(c.law, LawKind::SuperTwisting | LawKind::Lqr) {
                return Err(Error::invalid(
                    "control.boundary_layer",
                    phi,
                    format!(
                        "applies to the laws \"sign\" and \"switching-gain\" only, not to control.law = \"{}\"",
                        c.law.name()
                    ),
                ));
            }
        }
        self.validate_super_twisting()?;
        self.validate_lqr()?;
        self.validate_design_ranges()?;
        if let Some(v) = self.actuator.voltage_limit {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    "actuator.voltage_limit",
                    v,
                    "must be finite and > 0",
                ));
            }
        }
        let s = &self.simulation;
        crate::error::require_positive("simulation.duration", s.duration)?;
        crate::error::require_positive("simulation.step", s.step)?;
        if s.step >= s.duration {
            // The pair is judged; the key named is the one that was changed, as far as the
            // values tell: a step at its default was most likely not written.
            if s.step == SimulationSpec::default().step && s.duration != s.step {
                return Err(Error::invalid(
                    "simulation.duration",
                    crate::format::written(s.duration),
                    format!(
                        "must be longer than simulation.step = {}",
                        crate::format::written(s.step)
                    ),
                ));
            }
            return Err(Error::invalid(
                "simulation.step",
                crate::format::written(s.step),
                format!(
                    "must be smaller than simulation.duration = {}",
                    crate::format::written(s.duration)
                ),
            ));
        }
        if s.step < 1e-7 {
            return Err(Error::invalid(
                "simulation.step",
                crate::format::written(s.step),
                "must be at least 1e-7 s (10 MHz); smaller steps only add rounding",
            ));
        }
        if s.duration / s.step > 1e9 {
            return Err(Error::invalid(
                "simulation.duration",
                s.duration,
                format!(
                    "gives {:.1e} steps of {} s; at most 1e9 are allowed",
                    s.duration / s.step,
                    crate::format::written(s.step)
                ),
            ));
        }
        crate::error::require_positive("simulation.max_tracking_error", s.max_tracking_error)?;
        crate::error::require_positive("simulation.max_voltage", s.max_voltage)?;
        crate::error::require_positive("metrics.settling_band", self.metrics.settling_band)?;
        crate::error::require_positive(
            "metrics.chattering_cutoff_hz",
            self.metrics.chattering_cutoff_hz,
        )?;
        crate::error::require_positive("metrics.sliding_band", self.metrics.sliding_band)?;
        if self.output.every == 0 {
            return Err(Error::invalid("output.every", 0, "must be an integer >= 1"));
        }
        if let Some(change) = &self.plant.coefficient_change {
            let n = self.model.n_states();
            if change.len() != n {
                return Err(Error::DimensionMismatch {
                    field: "plant.coefficient_change".into(),
                    expected: n,
                    found: change.len(),
                    why: format!(
                        "one relative change per coefficient a_0..a_{} of the {n}-state model",
                        n - 1
                    ),
                });
            }
        }
        self.plant_arm()?.validate("plant.arm")?;
        self.plant_motor()?.validate("plant.motor")?;
        self.validate_rig()?;
        if let Some(change) = &self.plant.coefficient_change {
            for (i, &c) in change.iter().enumerate() {
                // The plant's a_i (1 + c) must stay finite for every coefficient of the model
                // (|a_i| reaches 1e10 on the paper's arm), as delta_i = bound |a_i| must.
                if !(c.is_finite() && c.abs() <= COEFFICIENT_CHANGE_MAX) {
                    return Err(Error::invalid(
                        format!("plant.coefficient_change[{i}]"),
                        crate::format::written(c),
                        "must be from -1e6 to 1e6: beyond, the simulated plant's coefficient \
                         a_i (1 + change) and its exact discretisation overflow",
                    ));
                }
            }
        }
        // The poles are checked here, on the design model (microseconds), so that their errors
        // carry the file's line and column. An uncontrollable model is reported by the design
        // itself, with its rank, which explains more than a pole-shaping error would.
        let plant = crate::physics::Plant::new(self.arm, self.motor, self.model)?;
        if crate::linalg::controllability(&plant.ss.a, &plant.ss.b)?.is_controllable() {
            self.design.resolve(&plant)?;
        }
        if self.sweep.is_some() {
            sweep_spec::SweepSpec::from_scenario(self)?;
        }
        Ok(())
    }
}

/// The largest magnitude of a relative change of a canonical coefficient (that of
/// `control.bound`).
const COEFFICIENT_CHANGE_MAX: f64 = 1e6;

/// The largest LQR weight, and the inverse of the smallest positive one.
const LQR_WEIGHT_MAX: f64 = 1e6;
/// The largest magnitude of a requested pole's real or imaginary part, rad/s.
const POLE_MAX: f64 = 1e5;

/// The largest scenario file read, bytes (16 MiB: a scenario is a page; a sweep of many keys
/// a few hundred kB).
pub const MAX_SCENARIO_BYTES: usize = 16 << 20;

fn check_size(len: usize, origin: &str) -> Result<()> {
    if len > MAX_SCENARIO_BYTES {
        return Err(Error::Scenario {
            path: origin.to_string(),
            message: format!(
                "the file has {len} bytes; a scenario may have at most {MAX_SCENARIO_BYTES} \
                 (16 MiB)"
            ),
        });
    }
    Ok(())
}

/// Refuses `poles` entries that are not pairs: serde reads `[re, im]` from the first two
/// numbers of a longer list and would drop the rest without a word. Read again, as a tree, only
/// for scenarios that give explicit poles (`design.poles`, `estimator.poles`).
fn check_pole_pairs(text: &str) -> Result<()> {
    match text.parse::<toml::Table>() {
        Ok(table) => check_tree_pole_pairs(&toml::Value::Table(table)),
        // The scenario was read with its poles, so this cannot fail; if it did, the pairs
        // were read as the scenario says.
        Err(_) => Ok(()),
    }
}

/// [`check_pole_pairs`] on a scenario's tree (also a sweep's grid point or sample, whose poles
/// may be set through `[sweep]`): every entry of `design.poles` and `estimator.poles` a list
/// of two.
pub(crate) fn check_tree_pole_pairs(tree: &toml::Value) -> Result<()> {
    for table in ["design", "estimator"] {
        let Some(poles) = tree
            .get(table)
            .and_then(|d| d.get("poles"))
            .and_then(|p| p.as_array())
        else {
            continue;
        };
        for (i, p) in poles.iter().enumerate() {
            if let Some(p) = p.as_array().filter(|p| p.len() != 2) {
                let shown: Vec<String> = p.iter().map(|v| v.to_string()).collect();
                return Err(Error::invalid(
                    format!("{table}.poles[{i}]"),
                    format!("[{}]", shown.join(", ")),
                    format!(
                        "must be a pair [re, im] (the real and imaginary part): {} numbers given",
                        p.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl Scenario {
    fn validate_super_twisting(&self) -> Result<()> {
        let st = &self.control.super_twisting;
        crate::error::require_positive("control.super_twisting.rate_bound", st.rate_bound)?;
        // The derived gain k2 = 1.1 (L + 2 L^2/k1^2) = 2.08 L must stay finite.
        if st.rate_bound > 1e300 {
            return Err(Error::invalid(
                "control.super_twisting.rate_bound",
                crate::format::written(st.rate_bound),
                "must be at most 1e300 V/s: the gain derived from it, \
                 control.super_twisting.k2 = 2.08 rate_bound, would overflow",
            ));
        }
        for (key, v) in [("k1", st.k1), ("k2", st.k2)] {
            if let Some(v) = v {
                crate::error::require_positive(&format!("control.super_twisting.{key}"), v)?;
            }
        }
        match (st.k1, st.k2) {
            (Some(k1), None) => Err(Error::invalid(
                "control.super_twisting.k1",
                k1,
                "is given without control.super_twisting.k2: give both gains, or neither to derive them from rate_bound",
            )),
            (None, Some(k2)) => Err(Error::invalid(
                "control.super_twisting.k2",
                k2,
                "is given without control.super_twisting.k1: give both gains, or neither to derive them from rate_bound",
            )),
            _ => Ok(()),
        }
    }

    fn validate_lqr(&self) -> Result<()> {
        let l = &self.control.lqr;
        if let Some(w) = &l.state_weights {
            for (i, &v) in w.iter().enumerate() {
                crate::error::require_non_negative(&format!("control.lqr.state_weights[{i}]"), v)?;
            }
            let n = self.model.n_states();
            if w.len() != n {
                return Err(Error::DimensionMismatch {
                    field: "control.lqr.state_weights".into(),
                    expected: n,
                    found: w.len(),
                    why: "one weight per state of the design model".into(),
                });
            }
        }
        crate::error::require_positive("control.lqr.integral_weight", l.integral_weight)?;
        crate::error::require_positive("control.lqr.input_weight", l.input_weight)?;
        // Weights further apart than about 1e12 leave the discrete Riccati equation without a
        // solution double precision can find (1e8 against 1e-8 already fails on the paper's
        // arm; 1e6 against 1e-6 solves, in every corner of these ranges).
        if let Some(w) = &l.state_weights {
            for (i, &v) in w.iter().enumerate() {
                crate::error::require_in_range(
                    &format!("control.lqr.state_weights[{i}]"),
                    v,
                    0.0,
                    LQR_WEIGHT_MAX,
                    "",
                )?;
            }
        }
        crate::error::require_in_range(
            "control.lqr.integral_weight",
            l.integral_weight,
            1.0 / LQR_WEIGHT_MAX,
            LQR_WEIGHT_MAX,
            "",
        )?;
        crate::error::require_in_range(
            "control.lqr.input_weight",
            l.input_weight,
            1.0 / LQR_WEIGHT_MAX,
            LQR_WEIGHT_MAX,
            "",
        )
    }

    /// The magnitudes of the `[design]` keys: poles beyond 1e5 rad/s (a thousand times the
    /// 10 kHz controller's Nyquist frequency) or a scale outside 1e-2..1e2 make the pole
    /// placement overflow (a condition number of `inf` against a limit of `inf`) instead of
    /// refusing with a figure; a frequency scale outside 1e-3..1e3 likewise.
    fn validate_design_ranges(&self) -> Result<()> {
        let d = &self.design;
        let magnitude = |key: String, v: f64| {
            if v.is_finite() && v.abs() <= POLE_MAX {
                Ok(())
            } else {
                Err(Error::invalid(
                    key,
                    crate::format::written(v),
                    "must be within 1e5 rad/s of 0: beyond, the pole placement overflows",
                ))
            }
        };
        if let Some(poles) = &d.poles {
            for (i, [re, im]) in poles.iter().enumerate() {
                magnitude(format!("design.poles[{i}]"), *re)?;
                magnitude(format!("design.poles[{i}]"), *im)?;
            }
        }
        if let Some(rigid) = &d.rigid {
            for (i, &v) in rigid.iter().enumerate() {
                magnitude(format!("design.rigid[{i}]"), v)?;
            }
        }
        if let Some(m) = &d.mode_frequency_scale {
            for (i, &v) in m.iter().enumerate() {
                crate::error::require_in_range(
                    &format!("design.mode_frequency_scale[{i}]"),
                    v,
                    1e-3,
                    1e3,
                    "",
                )?;
            }
        }
        if let Some(k) = d.scale {
            crate::error::require_in_range("design.scale", k, 1e-2, 1e2, "")?;
        }
        Ok(())
    }
}

/// Applies a partial table of overrides to a parameter struct, through its serde form so that
/// unknown keys are caught by the struct's own `deny_unknown_fields`.
pub(crate) fn overlay<T>(base: &T, over: Option<&toml::Table>, field: &str) -> Result<T>
where
    T: Serialize + for<'de> Deserialize<'de> + Clone,
{
    let Some(over) = over else {
        return Ok(base.clone());
    };
    let table =
        toml::Table::try_from(base).map_err(|e| Error::invalid(field, "(table)", e.to_string()))?;
    let apply = |keys: &mut dyn Iterator<Item = (&String, &toml::Value)>| {
        let mut t = table.clone();
        for (k, v) in keys {
            t.insert(k.clone(), v.clone());
        }
        toml::Value::Table(t).try_into::<T>()
    };
    apply(&mut over.iter()).map_err(|e: toml::de::Error| {
        let msg = crate::scenario::diagnostics::as_written(e.message().trim());
        // A value of the wrong type is named by its key: the first override that fails alone.
        if let Some((k, v)) = over
            .iter()
            .find(|&(k, v)| table.contains_key(k) && apply(&mut std::iter::once((k, v))).is_err())
        {
            return Error::invalid(format!("{field}.{k}"), v, msg);
        }
        let hint = crate::scenario::diagnostics::suggestion(&msg)
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        Error::invalid(field, "(table)", format!("{msg}{hint}"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_gives_the_documented_defaults() {
        let s = Scenario::from_toml("", "<test>").unwrap();
        assert_eq!(s.arm, ArmParams::default());
        assert_eq!(s.simulation.step, 1e-4);
        assert_eq!(s.control.gain, 0.001);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_refused() {
        let e = Scenario::from_toml("[arm]\nlenght = 0.4\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("lenght") && e.contains("f.toml"), "{e}");
        let e = Scenario::from_toml("[simulation]\nstep = 1.0\nduration = 0.5\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("simulation.step"), "{e}");
        let e = Scenario::from_toml("[plant]\ncoefficient_change = [0.1]\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("plant.coefficient_change") && e.contains("expected 6"),
            "{e}"
        );
    }

    #[test]
    fn plant_overrides_apply_to_the_simulated_plant_only() {
        let s = Scenario::from_toml(
            "[plant.arm]\npayload_mass = 0.1\n[plant.motor]\ninertia = 3e-3\n",
            "f",
        )
        .unwrap();
        assert_eq!(s.arm.payload_mass, 0.0);
        assert_eq!(s.plant_arm().unwrap().payload_mass, 0.1);
        assert_eq!(s.plant_motor().unwrap().inertia, 3e-3);
        let e = Scenario::from_toml("[plant.arm]\nmass = 0.1\n", "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mass"), "{e}");
    }
}
