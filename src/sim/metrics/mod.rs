//! Performance metrics of one sampled closed-loop run: tracking, vibration, control effort,
//! chattering and sliding.
//!
//! # Conventions
//!
//! The run is sampled at `t_k = k h`, `k = 0, ..., N-1`, with the uniform step `h`
//! ([`Signals::step`]). The sampled-data loop holds the control `u_k` over `[t_k, t_k + h)`, so
//! each sample stands for an interval of length `h` and
//!
//! - integrals are rectangle (zero-order-hold) sums `h Σ_{k=0}^{N-1} x_k`: exact for the held
//!   input `u`, and the rule consistent with what the loop sees for the other signals;
//! - the duration of the run is `D = N h` (the last sample also holds for `h`); rates are counts
//!   or sums divided by `D`;
//! - RMS values are `sqrt((1/N) Σ x_k²)`;
//! - times from threshold crossings (rise and settling time) use the piecewise-linear
//!   interpolant of the samples, so they are not quantised to the step.
//!
//! # Undefined metrics
//!
//! Every metric is an `Option<f64>`; `None` (JSON `null`) means undefined, and no field is ever
//! NaN or infinite. A metric is `None` when
//! - the run is empty (`N = 0`: every metric is `None`; this is not an error);
//! - any sample it reads is non-finite (NaN or ±∞): each metric's documentation says which
//!   samples it reads, and the other metrics are still computed;
//! - its own condition fails (documented per field, e.g. a zero target for the rise time);
//! - its value would overflow to ±∞.

//!
//! # One pass, fixed memory
//!
//! Every metric is computed by [`MetricAccumulator`], fed one sample at a time as the run
//! proceeds (and adding them to its sums a block at a time, with the same bits): the loop's own path for runs that keep no signals, and [`compute`] for recorded
//! ones, so both give the same bits. Its definitions are streaming ones where an
//! after-the-fact one would need the whole signal first:
//! - sums of squares (the RMS values and the control energy) are kept in three ranges of
//!   magnitude (Blue's scaled sum of squares, as the reference BLAS's `dnrm2`) instead of
//!   dividing by the signal's maximum first: neither overflows nor underflows where the result
//!   is representable;
//! - the spectral estimate removes each Welch segment's own mean (scipy.signal.welch's
//!   default, `detrend='constant'`), not the mean of the whole run;
//! - the residual vibration starts at the first sample with `t_k >= reference_settled_at`, a
//!   time known from the scenario before the run.
//!
//! # Layout
//!
//! [`Metrics`] (the result, with [`Metrics::NAMES`] and [`Metrics::UNITS`]) and its
//! [`MetricSettings`]; the accumulator, and its running state advanced a block at a time
//! (`running`); its compensated sums (`sums`); the rise time, settling
//! time and overshoot (`step_response`); the Welch estimate (`spectrum`, on `realfft`).

use crate::error::Result;

mod accumulator;
#[cfg(target_arch = "x86_64")]
mod avx;
#[cfg(test)]
mod block_tests;
mod result;
mod running;
mod settings;
mod signals;
mod spectrum;
#[cfg(test)]
mod step_info_tests;
mod step_response;
mod sums;
#[cfg(test)]
mod tests;

pub use accumulator::MetricAccumulator;
pub use result::Metrics;
pub use settings::MetricSettings;
pub use signals::Signals;
pub use sums::{Neumaier, SumOfSquares};

/// Segment length of the Welch estimate behind
/// [`Metrics::high_frequency_power_fraction`] (a power of two).
pub const WELCH_SEGMENT_LEN: usize = 4096;

/// Computes all [`Metrics`] of one run from its recorded signals, by feeding them to a
/// [`MetricAccumulator`] (the same bits as the accumulator fed during the run).
///
/// Errors: [`Error::InvalidParameter`](crate::error::Error::InvalidParameter) for a step that
/// is not finite and > 0 or an invalid setting (see [`MetricSettings::validate`]),
/// [`Error::DimensionMismatch`](crate::error::Error::DimensionMismatch) if a signal's length
/// differs from that of `theta`. An empty run is not an error: every metric is `None`.
/// Non-finite samples are not an error either: the metrics reading them are `None`.
pub fn compute(signals: &Signals, settings: &MetricSettings) -> Result<Metrics> {
    settings.validate()?;
    signals.validate()?;
    let mut acc = MetricAccumulator::new(signals.step, settings)?;
    acc.push_slices(
        signals.theta,
        signals.theta_ref,
        signals.deflection,
        signals.u,
        signals.s,
    )?;
    Ok(acc.finish())
}

/// Total variation of a sampled signal, `Σ_{k=0}^{N-2} |u_{k+1} - u_k|` (0 for fewer than two
/// samples), in the units of `u`, compensated as the accumulator sums it.
///
/// Non-finite samples make the result non-finite (NaN or ∞).
pub fn total_variation(u: &[f64]) -> f64 {
    let mut sum = Neumaier::default();
    for w in u.windows(2) {
        sum.add((w[1] - w[0]).abs());
    }
    sum.value()
}

/// Number of sign changes of a sampled signal: the number of `k` in `0..N-1` with `s_k` and
/// `s_{k+1}` both nonzero and of opposite sign.
///
/// A pair with a zero (either sign of zero) or a NaN does not count, so a crossing through an
/// exact zero sample, `(+, 0, -)`, is not counted.
pub fn sign_changes(s: &[f64]) -> usize {
    s.windows(2)
        .filter(|w| (w[0] > 0.0 && w[1] < 0.0) || (w[0] < 0.0 && w[1] > 0.0))
        .count()
}

/// `Some(x)` if `x` is finite.
pub(crate) fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
