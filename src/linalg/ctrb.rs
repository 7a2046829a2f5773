//! Controllability: the controllability matrix, its rank and a conditioning figure.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::hessenberg::ControllerHessenberg;

/// Relative tolerance for the rank decision: a staircase step `|H[k+1,k]|` (or `|beta|`) below
/// `RANK_TOLERANCE * ||[A b]||_F` counts as zero.
pub const RANK_TOLERANCE: f64 = 1e-10;

/// The controllability matrix `[b, Ab, ..., A^(n-1) b]` (python-control's `ctrb`).
///
/// Its columns grow like powers of the largest pole, so it is given for reference and for the
/// canonical form; the rank decision uses the staircase form instead (see [`Controllability`]).
pub fn ctrb(a: &DMatrix<f64>, b: &DVector<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let mut m = DMatrix::zeros(n, n);
    let mut col = b.clone();
    for k in 0..n {
        m.set_column(k, &col);
        col = a * &col;
    }
    m
}

/// Result of a controllability test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Controllability {
    /// Number of states.
    pub n: usize,
    /// Dimension of the controllable subspace (staircase rank).
    pub rank: usize,
    /// Tolerance used, relative to `||[A b]||_F`.
    pub tolerance: f64,
    /// Smallest staircase step `min(|beta|, |H[k+1,k]|)` relative to `||[A b]||_F`: the distance
    /// (to first order) to an uncontrollable pair, so small values warn of a fragile design.
    pub margin: f64,
    /// 2-norm condition number of the controllability matrix after scaling each column to unit
    /// length (a second, coarser figure, familiar from textbooks).
    pub ctrb_condition: f64,
}

impl Controllability {
    /// Whether the pair is controllable to the stated tolerance.
    pub fn is_controllable(&self) -> bool {
        self.rank == self.n
    }
}

/// Tests controllability of (A, b) through the controller-Hessenberg (staircase) form.
pub fn controllability(a: &DMatrix<f64>, b: &DVector<f64>) -> Controllability {
    let n = a.nrows();
    let scale = (a.norm_squared() + b.norm_squared())
        .sqrt()
        .max(f64::MIN_POSITIVE);
    let f = ControllerHessenberg::new(a, b);
    let steps: Vec<f64> = std::iter::once(f.beta)
        .chain(f.subdiagonal())
        .map(|v| v.abs() / scale)
        .collect();
    let rank = steps.iter().position(|&s| s <= RANK_TOLERANCE).unwrap_or(n);
    let margin = steps.iter().copied().fold(f64::INFINITY, f64::min);
    let mut c = ctrb(a, b);
    for mut col in c.column_iter_mut() {
        let norm = col.norm();
        if norm > 0.0 {
            col /= norm;
        }
    }
    Controllability {
        n,
        rank,
        tolerance: RANK_TOLERANCE,
        margin: if margin.is_finite() { margin } else { 0.0 },
        ctrb_condition: super::condition_number(&c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_integrator_is_controllable() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DVector::from_column_slice(&[0.0, 1.0]);
        let c = controllability(&a, &b);
        assert!(c.is_controllable());
        assert_eq!(
            ctrb(&a, &b),
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0])
        );
    }

    #[test]
    fn repeated_decoupled_modes_are_not_controllable() {
        // Two identical decoupled first-order modes driven by one input: rank 1 of 2.
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]);
        let b = DVector::from_column_slice(&[1.0, 1.0]);
        let c = controllability(&a, &b);
        assert_eq!(c.rank, 1);
        assert!(!c.is_controllable());
    }
}
