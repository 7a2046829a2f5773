//! flexlink's integration tests, as one test binary: one link instead of one per file, which is
//! most of the time a cold `cargo test` takes.

mod bad_input;
mod cli;
mod design_orders;
mod fuzz;
mod interrupt;
mod laws;
mod laws_compare;
mod linalg;
mod merge_fuzz;
mod merge_memory;
mod model;
mod paper;
mod ranges;
mod rig;
mod rig_study;
mod run_figures;
mod simulate_cli;
mod simulation;
mod streaming;
mod sweep;
