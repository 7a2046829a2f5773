//! Studies: running scenarios, the paper study, sweeps, and scenario diagnostics.

pub mod diagnostics;
pub mod paper;
pub mod run;
pub mod sweep;

pub use run::{design, run_scenario, DesignReport, Designed, RunSummary, ScenarioRun};
