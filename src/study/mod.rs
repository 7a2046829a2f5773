//! Studies: the paper study, robustness sweeps and the figure of one run.

pub mod compare;
pub mod envelope;
pub mod paper;
pub mod rig;
pub mod run;
pub mod sweep;
