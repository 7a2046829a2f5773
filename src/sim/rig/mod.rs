//! From the paper to the rig: the controller sees measurements, and the plant has modes the
//! design lacks.
//!
//! The paper's loop ([`engine`](super::engine)) simulates the design model and gives the
//! controller its exact state. The rig's loop, beside it, simulates a plant built from
//! `[plant.model]` (up to 10 modes, its own basis, the armature current)
//! ([`plant`]), reads it through an encoder, a root strain gauge and optional tachometer and tip
//! sensor with seeded noise ([`sensors`]), estimates the design model's state from the readings
//! ([`estimator`](crate::control::estimator)), and applies the controller's output through a
//! DAC, optionally a period late, with the controller's period a multiple of the plant's step
//! ([`run`]). With none of that configured it is the paper's loop, bit for bit.

mod fixed;
pub mod plant;
mod record;
pub mod run;
pub mod sensors;

pub use plant::{projection, RigPlant};
pub use run::{
    force_slice_loop, simulate_rig, simulate_rig_blocks, DesignOutputs, RigMetrics, RigRun,
    RigSettings, RigTrace,
};
pub use sensors::{Channel, Reading, SensorSpec, Sensors};
