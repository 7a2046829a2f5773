//! Output: atomic files and directories, CSV/JSON, text tables, plots and the HTML report.

pub mod atomic;
pub mod csv;
pub mod json;
pub mod plot;
pub mod report;
pub mod tables;
