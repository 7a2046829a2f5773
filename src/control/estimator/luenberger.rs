//! The Luenberger observer in current-estimate form, its error poles placed on the dual system.
//!
//! The prediction error `e_k = x_k - x_(k|k-1)` evolves as `e_(k+1) = (Ad - Ad M C) e_k`. With
//! several measurements and a single-input placement, the observer uses one combination of
//! them, `w^T y` with `w_i = 1 / sigma_i` (each channel scaled by its noise, the sensors' or
//! `estimator.measurement_noise`, so that a radian and a strain are made comparable): placing
//! the poles of the dual pair `(Ad^T, C^T w)` gives k with `Ad^T - C^T w k^T` having them, so
//! the predictor gain is `L = k w^T` and the current-estimate gain `M = Ad^-1 L` (Ad = e^(A h)
//! is invertible). The poles are `estimator.poles` (rad/s, mapped by `z = e^(s h)`), by default
//! the Kalman filter's error poles.

use nalgebra::{Complex, DMatrix, DVector};

use super::{measurement_covariance, EstimatorDesign, EstimatorSpec};
use crate::error::{Error, Result};
use crate::linalg::place;
use crate::linalg::statespace::try_eigenvalues;

/// Fills in the observer's gain and error poles.
pub(super) fn design(
    spec: &EstimatorSpec,
    d: &mut EstimatorDesign,
    variances: &[f64],
) -> Result<()> {
    let n = d.ad.nrows();
    let rn = measurement_covariance(spec, variances)?;
    let poles: Vec<Complex<f64>> = match &spec.poles {
        Some(p) if p.len() != n => {
            return Err(Error::DimensionMismatch {
                field: "estimator.poles".into(),
                expected: n,
                found: p.len(),
                why: "one error pole per state of the design model".into(),
            })
        }
        Some(p) => p
            .iter()
            .map(|&[re, im]| (Complex::new(re, im) * d.period).exp())
            .collect(),
        None => {
            let mut k = d.clone();
            super::kalman::design(spec, &mut k, variances)?;
            k.error_poles
        }
    };
    let w = DVector::from_fn(rn.nrows(), |i, _| 1.0 / rn[(i, i)].sqrt());
    let b = d.c.transpose() * &w;
    // The dual pair's controllability is the channels' observability: say so, not that "the
    // model" is uncontrollable.
    let placed = place(&d.ad.transpose(), &b, &poles).map_err(|e| match e {
        Error::NotControllable {
            rank, n, margin, ..
        } => Error::Numerical {
            routine: "luenberger".into(),
            detail: format!(
                "the measurement channels, weighted by 1/noise, do not observe the state to \
                 working precision: the observability rank of (Ad, w^T C) is {rank} of {n} \
                 (smallest staircase step {margin:.3e})"
            ),
        },
        e => e,
    })?;
    let predictor: DMatrix<f64> = &placed.gain * w.transpose();
    let m =
        d.ad.clone()
            .lu()
            .solve(&predictor)
            .ok_or_else(|| Error::Numerical {
                routine: "luenberger".into(),
                detail: "Ad is singular".into(),
            })?;
    d.error_poles = try_eigenvalues(&(&d.ad - &d.ad * &m * &d.c))?;
    d.r = Some(rn);
    d.gain = Some(m);
    Ok(())
}
