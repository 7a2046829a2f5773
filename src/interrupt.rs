//! The process's Ctrl-C flag: set by the command line's signal handler, polled by long runs
//! (the simulation loop, the paper study, sweeps) between units of work.
//!
//! A library caller that wants to stop runs from another thread can call [`request_interrupt`]
//! too. Runs look at the flag only where they say so: a simulation with
//! [`SimSettings::interruptible`](crate::sim::SimSettings::interruptible), the paper study
//! and sweeps.

use std::sync::atomic::{AtomicBool, Ordering};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Marks the process as interrupted (called from the Ctrl-C handler).
pub fn request_interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Whether an interrupt has been requested.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}
