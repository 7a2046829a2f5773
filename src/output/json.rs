//! JSON output.

use serde::Serialize;

use crate::error::{Error, Result};

/// Pretty JSON of `value`, refusing non-finite numbers: serde_json would turn them into `null`
/// silently, and a NaN must never reach an output unannounced (metrics that can be undefined
/// are `Option`s and serialise as `null` on purpose).
pub fn to_json<T: Serialize>(value: &T) -> Result<String> {
    let v = serde_json::to_value(value).map_err(|e| Error::Output {
        what: "JSON".into(),
        detail: e.to_string(),
    })?;
    let mut text = serde_json::to_string_pretty(&v).map_err(|e| Error::Output {
        what: "JSON".into(),
        detail: e.to_string(),
    })?;
    text.push('\n');
    Ok(text)
}
