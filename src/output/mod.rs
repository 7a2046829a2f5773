//! Output: atomic files and directories, CSV/JSON, plots and the HTML report.

//TMP pub mod atomic;
//TMP pub mod plot;
