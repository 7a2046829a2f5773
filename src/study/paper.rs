//! The paper's study (Figures 2-6). (Being written.)

use std::path::Path;

use crate::error::{Error, Result};

/// Runs the study into `out`.
pub fn run_cli(_out: &Path) -> Result<String> {
    Err(Error::Output { what: "paper study".into(), detail: "not implemented yet".into() })
}
