//! The commands of the command-line tool, as library functions: each runs its work, writes its
//! outputs (staged, all or nothing) and returns the text to print.

pub mod compare;
pub mod design;
pub mod paper;
pub mod plot;
pub mod progress;
pub mod rig;
pub mod simulate;
pub mod sweep;

pub use crate::output::path::check_output_dir;
pub use compare::compare;
pub use design::design;
pub use paper::paper;
pub use plot::plot;
pub use rig::rig;
pub use simulate::simulate;
pub use sweep::{merge, sweep, sweep_with};

use std::path::Path;

/// What a command prints: its output for stdout, and warnings for stderr.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Printed {
    /// The text for standard output.
    pub stdout: String,
    /// Warnings, one line each, for standard error (printed with a `warning: ` prefix).
    pub warnings: Vec<String>,
    /// Why the command's work was refused after `stdout` was produced (printed as the error,
    /// exit status 2): `design` shows the model even when no controller can be designed.
    pub refused: Option<String>,
}

/// One line `wrote PATH` per file a command committed, in the order given.
fn wrote(files: &[std::path::PathBuf]) -> String {
    files
        .iter()
        .map(|f| format!("wrote {}\n", f.display()))
        .collect()
}

/// How errors name the scenario a command worked on.
fn origin(path: Option<&Path>) -> String {
    match path {
        Some(p) => format!("scenario {}", p.display()),
        None => "built-in paper scenario".to_string(),
    }
}
