//! The library's one error type.
//!
//! Every variant carries the values that went wrong, so a message can name the field, the value
//! and what is allowed without the caller having to reconstruct it.

use crate::format::{exact, written};
use thiserror::Error;

/// Everything that can go wrong in flexlink's library.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside its allowed range.
    #[error("invalid value for `{field}`: {value} ({allowed})")]
    InvalidParameter {
        /// Dotted path of the field, e.g. `arm.length`.
        field: String,
        /// The value as given, formatted.
        value: String,
        /// What is allowed, in words.
        allowed: String,
    },

    /// Two quantities that must agree in size do not.
    #[error("`{field}` has {found} entries, expected {expected} ({why})")]
    DimensionMismatch {
        /// The field with the wrong length.
        field: String,
        /// Expected number of entries.
        expected: usize,
        /// Number of entries found.
        found: usize,
        /// Where the expected number comes from.
        why: String,
    },

    /// A scenario file could not be read or parsed.
    #[error("{path}: {message}")]
    Scenario {
        /// The file, or `<built-in>`.
        path: String,
        /// Location (line:column) and description.
        message: String,
    },

    /// A dotted scenario key (`plant.arm.payload_mass`, `design.mode_frequency_scale[1]`, as
    /// `[sweep]` names them) that is not well formed or does not lead to a value.
    #[error(transparent)]
    KeyPath(#[from] KeyPathError),

    /// A scenario's TOML tree (a scenario with swept values applied) that does not read back as
    /// a scenario.
    #[error("{message}")]
    Deserialize {
        /// The deserializer's message, e.g. "unknown variant `sgn`, expected `sign` or
        /// `switching-gain`".
        message: String,
    },

    /// The scenario made of one sample's drawn values is not valid.
    #[error("the drawn scenario is invalid: {inner}")]
    InvalidDraw {
        /// Why (the scenario's own validation).
        inner: Box<Error>,
    },

    /// No draw of a truncated normal distribution fell between its bounds.
    #[error(
        "no draw of the truncated normal fell in [{}, {}] in {tries} tries",
        bound(*.min),
        bound(*.max)
    )]
    TruncationFailed {
        /// Smallest accepted value (none: unbounded below).
        min: Option<f64>,
        /// Largest accepted value (none: unbounded above).
        max: Option<f64>,
        /// Draws made.
        tries: usize,
    },

    /// The pair (A, B) is not controllable to working precision.
    #[error(
        "the model is not controllable: controllability rank {rank} of {n} \
         (smallest staircase step {margin:.3e} relative to ||A|| of the balanced pair, \
         tolerance {tolerance:.1e})"
    )]
    NotControllable {
        /// Dimension of the controllable subspace (staircase rank).
        rank: usize,
        /// Number of states.
        n: usize,
        /// Smallest step of the controller-Hessenberg staircase of the balanced pair, relative to
        /// its ||A|| (without units).
        margin: f64,
        /// Tolerance used for the rank decision.
        tolerance: f64,
    },

    /// A transform or a linear system is too ill-conditioned to be computed reliably.
    #[error("{what} is too ill-conditioned: condition number {condition:.3e} exceeds the limit {limit:.1e} ({consequence})")]
    IllConditioned {
        /// What was being computed.
        what: String,
        /// Its 2-norm condition number.
        condition: f64,
        /// The limit in force.
        limit: f64,
        /// What this means for the user.
        consequence: String,
    },

    /// Pole placement did not achieve the requested poles to tolerance.
    #[error("pole placement missed the requested poles: largest relative error {error:.3e} exceeds {tolerance:.3e}, the most that rounding allows for poles whose closed-loop eigenvector basis has condition number {eigenvector_condition:.2e}")]
    PlacementFailed {
        /// Largest relative pole error achieved.
        error: f64,
        /// The error double precision allows (the placement's sensitivity bound).
        tolerance: f64,
        /// Condition number of the closed-loop eigenvector basis, the problem's sensitivity.
        eigenvector_condition: f64,
    },

    /// A numerical routine failed (singular matrix, no convergence, ...).
    #[error("numerical failure in {routine}: {detail}")]
    Numerical {
        /// The routine that failed.
        routine: String,
        /// What happened.
        detail: String,
    },

    /// Input/output failure, with the path involved.
    #[error("{path}: {source}")]
    Io {
        /// The path being read or written.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// The run was interrupted (Ctrl-C) before it completed.
    #[error("interrupted: {completed}")]
    Interrupted {
        /// What was completed and kept.
        completed: String,
    },

    /// A run needs more memory than the system would allocate.
    #[error("{what} needs {bytes} bytes ({:.1} GB), more than the system would allocate: {remedy}", *.bytes as f64 / 1e9)]
    OutOfMemory {
        /// What the memory is for.
        what: String,
        /// How many bytes it needs.
        bytes: usize,
        /// Which setting to change.
        remedy: String,
    },

    /// An error in the work on one input (a scenario file, the built-in scenario), naming it.
    #[error("{origin}: {inner}")]
    In {
        /// The input, e.g. `scenario fig5.toml`.
        origin: String,
        /// What went wrong (shown in this error's message, not as its source, so a printer
        /// that walks sources does not repeat it).
        inner: Box<Error>,
    },

    /// A file an earlier run wrote (`summary.json`, `timeseries.csv`, `samples.csv`) that
    /// does not read back as flexlink writes it, or a path that is not such a run's directory.
    #[error("{what}: {detail}")]
    Input {
        /// The file (with the record or row and column where there is one).
        what: String,
        /// What is wrong with it.
        detail: String,
    },

    /// Output formatting failed (CSV, JSON, plot).
    #[error("could not write {what}: {detail}")]
    Output {
        /// What was being written.
        what: String,
        /// Why it failed.
        detail: String,
    },

    /// The output directory is held by another run (its lock).
    #[error("output directory {dir} is in use: {detail}")]
    OutputInUse {
        /// The output directory, as written.
        dir: String,
        /// Who holds it and what to do.
        detail: String,
    },

    /// A quantity derived from several keys cannot be computed from their values (no one of
    /// them is out of range alone).
    #[error("invalid values for {}: {what}", listed(.keys))]
    Derived {
        /// The keys it came from, each with its value as written.
        keys: Vec<(String, String)>,
        /// What cannot be computed, and why.
        what: String,
    },
}

/// The keys of [`Error::Derived`] as its message writes them: "`a` = 1, `b` = [2, 3]".
fn listed(keys: &[(String, String)]) -> String {
    keys.iter()
        .map(|(k, v)| format!("`{k}` = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What is wrong with a dotted scenario key ([`Error::KeyPath`]).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum KeyPathError {
    /// Nothing was written.
    #[error("is empty")]
    Empty,
    /// A part is empty or has a character other than letters, digits, `_` and `-`.
    #[error("`{key}` is not a dotted key such as \"plant.arm.payload_mass\" or \"design.mode_frequency_scale[1]\"")]
    NotDotted {
        /// The key as written.
        key: String,
    },
    /// A `[` without its `]`.
    #[error("`{key}` has an unclosed `[`")]
    Unclosed {
        /// The key as written.
        key: String,
    },
    /// Brackets around something other than a list index.
    #[error("`{key}`: `[{index}]` is not a list index")]
    NotAnIndex {
        /// The key as written.
        key: String,
        /// What the brackets hold.
        index: String,
    },
    /// Text after an index that is not a dot and a key.
    #[error("`{key}` is not a dotted key")]
    NoDotAfterIndex {
        /// The key as written.
        key: String,
    },
    /// A leading part of the key holds a value that is not a table.
    #[error("`{at}` is not a table")]
    NotATable {
        /// The leading part.
        at: String,
    },
    /// A leading part of the key, followed by an index, holds a value that is not a list.
    #[error("`{at}` is not a list")]
    NotAList {
        /// The leading part.
        at: String,
    },
    /// The index is past the end of the list.
    #[error("`{at}` has {len} entries, so index {index} does not exist")]
    NoEntry {
        /// The list's key.
        at: String,
        /// Its number of entries.
        len: usize,
        /// The index asked for.
        index: usize,
    },
    /// An entry of a list the scenario does not set (and that has no default list).
    #[error("`{at}` is not set in the scenario, so it has no entry to sweep; give the whole list")]
    ListNotSet {
        /// The list's key.
        at: String,
    },
}

/// A bound of [`Error::TruncationFailed`] as its message writes it.
fn bound(v: Option<f64>) -> String {
    v.map_or_else(|| "-inf/inf".to_string(), exact)
}

/// Shorthand for results with [`Error`](enum@Error).
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Builds an [`Error::InvalidParameter`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            value: as_written(value.to_string()),
            allowed: allowed.into(),
        }
    }

    /// This error, as the error of the work on `origin` ([`Error::In`]).
    pub fn within(self, origin: impl Into<String>) -> Self {
        Error::In {
            origin: origin.into(),
            inner: Box::new(self),
        }
    }

    /// Builds an [`Error::Io`] for `path`.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}

/// A number's text as a user would write it: `f64`'s `Display` spells 1e308 with 309 digits
/// and 5e-324 with 324 decimals, which no message should show. Other text is kept, and so are
/// integers (up to u64's 20 digits, which exponent form would round).
fn as_written(value: String) -> String {
    match value.parse::<f64>() {
        Ok(v) if value.contains('.') || value.len() > 20 => written(v),
        _ => value,
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            written(value),
            "must be finite and > 0",
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn require_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            written(value),
            "must be finite and >= 0",
        ))
    }
}

/// Checks that `value` lies in the open interval (0, 1].
pub(crate) fn require_fraction(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 && value <= 1.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, written(value), "must be in (0, 1]"))
    }
}

/// Checks that `value` lies in `[low, high]`: the range in which the quantities computed from
/// it stay finite and meaningful in double precision (`unit` is appended to the bounds).
pub(crate) fn require_in_range(
    field: &str,
    value: f64,
    low: f64,
    high: f64,
    unit: &str,
) -> Result<()> {
    // A value of the wrong sign gets the message of the sign check, which says more.
    if low > 0.0 {
        require_positive(field, value)?;
    } else if low == 0.0 {
        require_non_negative(field, value)?;
    }
    if value.is_finite() && low <= value && value <= high {
        Ok(())
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(Error::invalid(
            field,
            written(value),
            format!(
                "must be from {}{unit} to {}{unit}: beyond, the model's quantities overflow or \
                 lose their precision",
                written(low),
                written(high)
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_shown_as_written() {
        let shown = |v: f64| match Error::invalid("k", v, "") {
            Error::InvalidParameter { value, .. } => value,
            _ => unreachable!(),
        };
        assert_eq!(shown(1e308), "1e308");
        assert_eq!(shown(-1e308), "-1e308");
        assert_eq!(shown(5e-324), "5e-324");
        assert_eq!(shown(0.25), "0.25");
        assert_eq!(shown(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(shown(-0.0), "-0");
        assert_eq!(shown(f64::NAN), "NaN");
        // Integers keep every digit, and text is text.
        let value = |e: Error| e.to_string();
        assert!(value(Error::invalid("k", u64::MAX, "")).contains("18446744073709551615"));
        assert!(value(Error::invalid("k", "(not set)", "")).contains("(not set)"));
    }
}
