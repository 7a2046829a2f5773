//! State estimators: what the controller uses for the state when it has only measurements.
//!
//! The paper's laws need the full state (its conclusion leaves estimation to future work). An
//! estimator turns the measurements `y_k` of one controller sample into an estimate of the
//! design model's state, `x_hat_k`, which the [`Controller`](crate::control::Controller) reads in
//! place of the state; the integral state of eq. 23 stays in the controller. Four kinds, one file
//! each, behind [`Estimator`]:
//! - [`FullState`]: the design model's coordinates of the plant's state, exactly (the paper's
//!   loop, the default);
//! - [`kalman`]: the steady-state discrete Kalman filter on the design model at the controller
//!   period, in current-estimate form;
//! - [`luenberger`]: the same current-estimate observer with its error poles placed on the dual
//!   system;
//! - [`FilteredDerivative`]: positions from the sensors, rates from "dirty" derivatives.
//!
//! Design ([`design_estimator`]) works on matrices, so that this layer knows nothing of the
//! sensors; the simulator builds `C` and the noise variances from them. Per sample, nothing is
//! allocated.

pub mod filtered_derivative;
pub mod full_state;
pub mod kalman;
pub mod luenberger;
pub mod observer;

use nalgebra::{Complex, DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{require_positive, Error, Result};
use crate::format::written;

/// Checks an RMS noise whose square is a channel's variance: it must be a positive double that
/// neither overflows nor underflows (1e-150 to 1e150).
pub fn require_noise(field: &str, v: f64) -> Result<()> {
    require_positive(field, v)?;
    if (1e-150..=1e150).contains(&v) {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            written(v),
            "must be from 1e-150 to 1e150: its square is the channel's variance, which beyond \
             overflows to inf or underflows to 0",
        ))
    }
}

/// The largest magnitude of an error pole's real or imaginary part, rad/s (that of
/// `design.poles`).
const ESTIMATOR_POLE_MAX: f64 = 1e5;

pub use filtered_derivative::FilteredDerivative;
pub use full_state::FullState;
pub use observer::{Observer, ObserverKernel, MAX_CHANNELS};

/// Which estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorKind {
    /// The design model's coordinates of the plant's state (no estimation).
    #[default]
    FullState,
    /// Steady-state discrete Kalman filter, current-estimate form.
    Kalman,
    /// Current-estimate observer with poles placed on the dual system.
    Luenberger,
    /// Positions from the sensors, rates from high-pass derivatives.
    FilteredDerivative,
}

impl EstimatorKind {
    /// The name used in scenario files and reports.
    pub fn name(self) -> &'static str {
        match self {
            EstimatorKind::FullState => "full-state",
            EstimatorKind::Kalman => "kalman",
            EstimatorKind::Luenberger => "luenberger",
            EstimatorKind::FilteredDerivative => "filtered-derivative",
        }
    }
}

/// `[estimator]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSpec {
    /// `"full-state"` (default), `"kalman"`, `"luenberger"` or `"filtered-derivative"`.
    pub kind: EstimatorKind,
    /// Kalman: RMS of the input-equivalent voltage disturbance held over each period, V.
    pub process_noise: f64,
    /// Kalman: RMS noise of each measurement channel, in the channel's unit; overrides the
    /// sensors' own (the encoder's quantisation `q / sqrt(12)`, the others' `*_noise`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measurement_noise: Option<Vec<f64>>,
    /// Luenberger: continuous-time error poles `[re, im]`, rad/s (mapped by `z = e^(s h)`);
    /// default: the Kalman filter's error poles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub poles: Option<Vec<[f64; 2]>>,
    /// Filtered derivative: cut-off of the high-pass derivatives, Hz.
    pub cutoff_hz: f64,
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self {
            kind: EstimatorKind::FullState,
            process_noise: 0.1,
            measurement_noise: None,
            poles: None,
            cutoff_hz: 100.0,
        }
    }
}

impl EstimatorSpec {
    /// Checks every field that can be checked without the model.
    pub fn validate(&self) -> Result<()> {
        require_positive("estimator.process_noise", self.process_noise)?;
        if let Some(m) = &self.measurement_noise {
            for (i, &v) in m.iter().enumerate() {
                require_noise(&format!("estimator.measurement_noise[{i}]"), v)?;
            }
        }
        if let Some(p) = &self.poles {
            let shown = |re: f64, im: f64| format!("[{}, {}]", written(re), written(im));
            for (i, &[re, im]) in p.iter().enumerate() {
                if !(re.is_finite() && im.is_finite() && re < 0.0) {
                    return Err(Error::invalid(
                        format!("estimator.poles[{i}]"),
                        shown(re, im),
                        "must be finite with a negative real part (a stable error pole, rad/s)",
                    ));
                }
                // At 1e308, e^(s h) is 0 or its angle im h is all rounding, and the placement
                // reports z-plane values nobody wrote.
                if re.abs().max(im.abs()) > ESTIMATOR_POLE_MAX {
                    return Err(Error::invalid(
                        format!("estimator.poles[{i}]"),
                        shown(re, im),
                        "each part must be within 1e5 rad/s of 0, as for design.poles: a \
                         faster pole is beyond the sampled loop's Nyquist frequency (pi/h, \
                         31416 rad/s at the default step), where z = e^(s h) aliases it",
                    ));
                }
            }
            // Checked here, on the poles as written: once mapped by e^(s h), an unpaired pole
            // would be reported as a z-plane value the user never wrote.
            for (i, &[re, im]) in p.iter().enumerate() {
                if im != 0.0 && !p.iter().any(|&[r, m]| r == re && m == -im) {
                    let all: Vec<String> = p.iter().map(|&[r, m]| shown(r, m)).collect();
                    return Err(Error::invalid(
                        "estimator.poles",
                        format!("[{}]", all.join(", ")),
                        format!(
                            "complex poles must come in conjugate pairs: entry {i}, {}, has no \
                             partner {}",
                            shown(re, im),
                            shown(re, -im)
                        ),
                    ));
                }
            }
        }
        require_positive("estimator.cutoff_hz", self.cutoff_hz)?;
        Ok(())
    }
}

/// The model an estimator is designed on and what the design gives.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatorDesign {
    /// The kind.
    pub kind: EstimatorKind,
    /// The design model's ZOH matrices at the controller period.
    pub ad: DMatrix<f64>,
    /// Input column of the same.
    pub bd: DVector<f64>,
    /// Measurement matrix of the design model (p x n): `y = C x`.
    pub c: DMatrix<f64>,
    /// Controller period h, s.
    pub period: f64,
    /// Number of position coordinates (`theta, q_1..q_n`); the rates follow them.
    pub positions: usize,
    /// Kalman: process-noise covariance on the state, `bd QN bd^T`.
    pub q: Option<DMatrix<f64>>,
    /// Kalman: measurement-noise covariance RN.
    pub r: Option<DMatrix<f64>>,
    /// Current-estimate gain M (n x p): `x_(k|k) = x_(k|k-1) + M (y_k - C x_(k|k-1))`.
    pub gain: Option<DMatrix<f64>>,
    /// Eigenvalues of the estimation-error dynamics, z-plane: `Ad - Ad M C` for the observers,
    /// the derivative filters' poles `1 / (1 + omega_c h)` for the filtered derivative.
    pub error_poles: Vec<Complex<f64>>,
    /// Filtered derivative: cut-off, Hz.
    pub cutoff_hz: Option<f64>,
}

/// What the estimator reads at one sample.
#[derive(Debug, Clone, Copy)]
pub struct Measurement<'a> {
    /// The measurement vector y_k (one entry per channel, in the order of C's rows).
    pub y: &'a [f64],
    /// The design model's coordinates of the plant's state: read only by [`FullState`].
    pub state: &'a [f64],
}

/// A state estimator of the design model, run once per controller period.
pub trait Estimator {
    /// Short name for reports.
    fn name(&self) -> &'static str;
    /// The estimate of `x_k` from the sample's measurements, written into `x_hat`.
    fn update(&mut self, m: &Measurement, x_hat: &mut [f64]);
    /// The input applied over `[t_k, t_(k+1))` (after any delay and DAC rounding).
    fn predict(&mut self, u: f64);
    /// Whether [`update`](Self::update) reads [`Measurement::state`] (the simulator forms it
    /// only then).
    fn reads_state(&self) -> bool {
        false
    }
    /// The current-estimate [`Observer`] this estimator is, if it is one (the simulator then
    /// runs its [`kernel`](Observer::kernel)).
    fn observer(&mut self) -> Option<&mut Observer> {
        None
    }
}

/// Every estimator, for static dispatch in the loop.
#[derive(Debug, Clone)]
pub enum AnyEstimator {
    /// See [`FullState`].
    FullState(FullState),
    /// Kalman or Luenberger: a current-estimate [`Observer`].
    Observer(Observer),
    /// See [`FilteredDerivative`].
    FilteredDerivative(FilteredDerivative),
}

impl AnyEstimator {
    /// The estimator of a design, starting from the arm at rest.
    ///
    /// Errors: a gain missing from an observer's design, or a filtered derivative whose
    /// positions cannot be read from the measurements (see [`FilteredDerivative::new`]).
    pub fn new(d: &EstimatorDesign) -> Result<Self> {
        Ok(match d.kind {
            EstimatorKind::FullState => AnyEstimator::FullState(FullState),
            EstimatorKind::Kalman | EstimatorKind::Luenberger => {
                AnyEstimator::Observer(Observer::new(d)?)
            }
            EstimatorKind::FilteredDerivative => {
                AnyEstimator::FilteredDerivative(FilteredDerivative::new(d)?)
            }
        })
    }
}

impl Estimator for AnyEstimator {
    fn name(&self) -> &'static str {
        match self {
            AnyEstimator::FullState(e) => e.name(),
            AnyEstimator::Observer(e) => e.name(),
            AnyEstimator::FilteredDerivative(e) => e.name(),
        }
    }
    #[inline]
    fn update(&mut self, m: &Measurement, x_hat: &mut [f64]) {
        match self {
            AnyEstimator::FullState(e) => e.update(m, x_hat),
            AnyEstimator::Observer(e) => e.update(m, x_hat),
            AnyEstimator::FilteredDerivative(e) => e.update(m, x_hat),
        }
    }
    #[inline]
    fn predict(&mut self, u: f64) {
        match self {
            AnyEstimator::FullState(e) => e.predict(u),
            AnyEstimator::Observer(e) => e.predict(u),
            AnyEstimator::FilteredDerivative(e) => e.predict(u),
        }
    }
    fn reads_state(&self) -> bool {
        matches!(self, AnyEstimator::FullState(_))
    }
    fn observer(&mut self) -> Option<&mut Observer> {
        match self {
            AnyEstimator::Observer(e) => Some(e),
            _ => None,
        }
    }
}

/// Designs the estimator of `spec` on the discrete design model `(ad, bd)` at period `period`,
/// measured through `c` with channel noise variances `variances` (the sensors'), `positions`
/// the number of position coordinates of the state.
///
/// Errors: sizes that do not agree ([`Error::DimensionMismatch`]); a Kalman filter with a
/// channel of zero noise and no `estimator.measurement_noise`; `estimator.poles` without one
/// pole per state; and the numerical failures of [`dlqe`](crate::linalg::dlqe()) and
/// [`place`](crate::linalg::place()).
pub fn design_estimator(
    spec: &EstimatorSpec,
    ad: &DMatrix<f64>,
    bd: &DVector<f64>,
    c: &DMatrix<f64>,
    variances: &[f64],
    period: f64,
    positions: usize,
) -> Result<EstimatorDesign> {
    let n = ad.nrows();
    let p = c.nrows();
    if ad.ncols() != n || bd.len() != n || c.ncols() != n {
        return Err(Error::DimensionMismatch {
            field: "estimator model".into(),
            expected: n,
            found: if bd.len() != n { bd.len() } else { c.ncols() },
            why: "Ad n x n, bd n, C p x n".into(),
        });
    }
    if variances.len() != p {
        return Err(Error::DimensionMismatch {
            field: "sensor variances".into(),
            expected: p,
            found: variances.len(),
            why: "one per measurement channel".into(),
        });
    }
    let mut d = EstimatorDesign {
        kind: spec.kind,
        ad: ad.clone(),
        bd: bd.clone(),
        c: c.clone(),
        period,
        positions,
        q: None,
        r: None,
        gain: None,
        error_poles: Vec::new(),
        cutoff_hz: None,
    };
    match spec.kind {
        EstimatorKind::FullState => {}
        EstimatorKind::Kalman => kalman::design(spec, &mut d, variances)?,
        EstimatorKind::Luenberger => luenberger::design(spec, &mut d, variances)?,
        EstimatorKind::FilteredDerivative => filtered_derivative::design(spec, &mut d)?,
    }
    Ok(d)
}

/// The measurement-noise covariance RN: `estimator.measurement_noise` squared if given, else
/// the sensors' variances, every one of which must then be positive.
pub(crate) fn measurement_covariance(
    spec: &EstimatorSpec,
    variances: &[f64],
) -> Result<DMatrix<f64>> {
    let p = variances.len();
    let v: Vec<f64> = match &spec.measurement_noise {
        Some(m) if m.len() != p => {
            return Err(Error::DimensionMismatch {
                field: "estimator.measurement_noise".into(),
                expected: p,
                found: m.len(),
                why: "one RMS noise per measurement channel (the encoder, then the strain gauge, tachometer and tip sensor that are on)".into(),
            })
        }
        Some(m) => m.iter().map(|s| s * s).collect(),
        None => {
            if let Some(i) = variances.iter().position(|&v| v.is_nan() || v <= 0.0) {
                return Err(Error::invalid(
                    "estimator.measurement_noise",
                    "(not set)",
                    format!(
                        "must be given: measurement channel {i} is noise-free (an encoder without `sensors.encoder_counts`, or a sensor without noise), and the Kalman filter needs a positive noise on every channel"
                    ),
                ));
            }
            variances.to_vec()
        }
    };
    Ok(DMatrix::from_diagonal(&DVector::from_vec(v)))
}

#[cfg(test)]
mod tests;
