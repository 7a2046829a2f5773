//! Linear-systems toolkit for single-input state-space models.
//!
//! One file per algorithm, results named for the mathematical object, `try_` where a
//! computation can fail numerically (after nalgebra's `linalg`). Names follow python-control
//! (`StateSpace`, `poles`, `ctrb`, `place`, `reachable_form`, `c2d`).

pub mod canonical;
pub mod ctrb;
pub mod hessenberg;
pub mod place;
pub mod poly;
pub mod statespace;
pub mod zoh;

pub use canonical::{reachable_form, ReachableForm};
pub use ctrb::{controllability, ctrb, Controllability};
pub use hessenberg::ControllerHessenberg;
pub use place::{place, Placement};
pub use poly::{char_poly, match_poles, poly_from_roots};
pub use statespace::StateSpace;
pub use zoh::{c2d, Discrete};

/// 2-norm condition number of a square matrix from its singular values (infinite if singular).
pub fn condition_number(m: &nalgebra::DMatrix<f64>) -> f64 {
    let sv = m.clone().singular_values();
    let max = sv.max();
    let min = sv.min();
    if min > 0.0 && max.is_finite() {
        max / min
    } else {
        f64::INFINITY
    }
}
