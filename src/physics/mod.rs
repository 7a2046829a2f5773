//! Physics: parameters (Table 1), the beam by assumed modes (eqs. 1-9), exact Euler-Bernoulli
//! frequencies, the DC motor (eqs. 10-12) and the plant's state space (eqs. 13-15).

pub mod basis;
pub mod exact;
pub mod params;
pub mod plant;

pub use basis::Basis;
pub use exact::exact_frequencies;
pub use params::{ArmParams, MotorParams};
pub use plant::{ModelOptions, Plant, StiffnessForm};
