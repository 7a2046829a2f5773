//! One sample's result, and `samples.csv`: one row per sample, written and read back.

use std::path::Path;

use super::meta::SweepMeta;
use crate::error::{Error, Result};
use crate::format::exact;
use crate::sim::Metrics;

/// The columns of `samples.csv` between the drawn values and the metrics.
pub(crate) const RECORD_COLUMNS: [&str; 4] = ["law", "diverged", "diverged_at", "error"];
/// The columns of `samples.csv` before the grid values.
pub(crate) const INDEX_COLUMNS: [&str; 3] = ["index", "grid_point", "draw"];

/// One sample's result.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRecord {
    /// Sample number i.
    pub index: usize,
    /// Grid point g.
    pub grid_point: usize,
    /// Draw j (i = g S + j).
    pub draw: usize,
    /// The drawn values, in the drawn columns' order.
    pub values: Vec<f64>,
    /// The law's name.
    pub law: String,
    /// Whether the run diverged (`None` if it could not run).
    pub diverged: Option<bool>,
    /// When it diverged, s.
    pub diverged_at: Option<f64>,
    /// Why the sample could not run.
    pub error: Option<String>,
    /// The metrics (all `None` if it could not run).
    pub metrics: Metrics,
}

fn fmt_cell(x: Option<f64>) -> String {
    x.map(exact).unwrap_or_default()
}

/// A grid value as its `samples.csv` cell.
pub(crate) fn value_cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(x) => exact(*x),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// The header of `samples.csv`; a swept key may not take a reserved column's name.
pub(super) fn columns(grid_keys: &[String], drawn_columns: &[String]) -> Result<Vec<String>> {
    let columns: Vec<String> = INDEX_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(grid_keys.iter().cloned())
        .chain(drawn_columns.iter().cloned())
        .chain(RECORD_COLUMNS.iter().map(|s| s.to_string()))
        .chain(Metrics::NAMES.iter().map(|s| s.to_string()))
        .collect();
    if let Some(dup) = columns
        .iter()
        .enumerate()
        .find(|(i, c)| columns[..*i].contains(c))
        .map(|(_, c)| c.clone())
    {
        return Err(Error::invalid(
            "sweep",
            dup,
            "is a reserved column name of samples.csv and cannot be a swept key",
        ));
    }
    Ok(columns)
}

fn row(meta: &SweepMeta, r: &SampleRecord) -> Vec<String> {
    let mut cells = Vec::with_capacity(meta.columns.len());
    cells.push(r.index.to_string());
    cells.push(r.grid_point.to_string());
    cells.push(r.draw.to_string());
    cells.extend(meta.points[r.grid_point].cells.iter().cloned());
    cells.extend(r.values.iter().map(|&x| exact(x)));
    cells.push(r.law.clone());
    cells.push(r.diverged.map(|d| d.to_string()).unwrap_or_default());
    cells.push(fmt_cell(r.diverged_at));
    cells.push(r.error.clone().unwrap_or_default());
    cells.extend(r.metrics.values().iter().map(|&m| fmt_cell(m)));
    cells
}

fn csv_error(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Output {
        what: what.into(),
        detail: e.to_string(),
    }
}

/// Writes `samples.csv`.
pub fn write_samples<W: std::io::Write>(
    out: W,
    meta: &SweepMeta,
    records: &[SampleRecord],
) -> Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(&meta.columns)
        .map_err(|e| csv_error("samples.csv", e))?;
    for r in records {
        w.write_record(row(meta, r))
            .map_err(|e| csv_error("samples.csv", e))?;
    }
    w.flush().map_err(|e| csv_error("samples.csv", e))?;
    Ok(())
}

/// Reads `samples.csv` written for `meta`; checks the header and that every row is exactly
/// what the writer produces from its values.
pub(crate) fn read_samples(path: &Path, meta: &SweepMeta) -> Result<Vec<SampleRecord>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    read_samples_from(
        std::io::BufReader::new(file),
        &path.display().to_string(),
        meta,
    )
}

/// [`read_samples`] on any input; `name` names it in messages.
pub(crate) fn read_samples_from(
    input: impl std::io::Read,
    name: &str,
    meta: &SweepMeta,
) -> Result<Vec<SampleRecord>> {
    let mut reader = csv::Reader::from_reader(input);
    let bad = |line: usize, why: String| Error::Input {
        what: format!("{name} (record {line})"),
        detail: why,
    };
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| bad(0, e.to_string()))?
        .iter()
        .map(|s| s.to_string())
        .collect();
    let n_drawn = meta.drawn_columns.len();
    let layout = INDEX_COLUMNS.len()
        + meta.grid_keys.len()
        + n_drawn
        + RECORD_COLUMNS.len()
        + Metrics::NAMES.len();
    if header != meta.columns || meta.columns.len() != layout {
        return Err(bad(
            0,
            "the header differs from the sweep's columns in shard.json".into(),
        ));
    }
    let first_metric = meta.columns.len() - Metrics::NAMES.len();
    let number = |s: &str, line: usize| -> Result<Option<f64>> {
        if s.is_empty() {
            return Ok(None);
        }
        s.parse::<f64>()
            .map(Some)
            .map_err(|_| bad(line, format!("`{s}` is not a number")))
    };
    let mut records = Vec::new();
    for (line, rec) in reader.records().enumerate() {
        let line = line + 1;
        let rec = rec.map_err(|e| bad(line, e.to_string()))?;
        let cells: Vec<&str> = rec.iter().collect();
        let int = |s: &str| {
            s.parse::<usize>()
                .map_err(|_| bad(line, format!("`{s}` is not an index")))
        };
        let (index, grid_point, draw) = (int(cells[0])?, int(cells[1])?, int(cells[2])?);
        if grid_point >= meta.points.len() {
            return Err(bad(line, format!("grid point {grid_point} does not exist")));
        }
        let at = INDEX_COLUMNS.len() + meta.grid_keys.len();
        let values = (0..n_drawn)
            .map(|k| number(cells[at + k], line).map(|v| v.unwrap_or(f64::NAN)))
            .collect::<Result<Vec<f64>>>()?;
        let at = at + n_drawn;
        let diverged = match cells[at + 1] {
            "" => None,
            "true" => Some(true),
            "false" => Some(false),
            other => {
                return Err(bad(
                    line,
                    format!("diverged `{other}` is not true or false"),
                ))
            }
        };
        let mut metrics = [None; Metrics::COUNT];
        for (k, m) in metrics.iter_mut().enumerate() {
            *m = number(cells[first_metric + k], line)?;
        }
        let r = SampleRecord {
            index,
            grid_point,
            draw,
            values,
            law: cells[at].to_string(),
            diverged,
            diverged_at: number(cells[at + 2], line)?,
            error: Some(cells[at + 3].to_string()).filter(|e| !e.is_empty()),
            metrics: Metrics::from_values(metrics),
        };
        if row(meta, &r) != cells {
            return Err(bad(
                line,
                "the row is not as flexlink wrote it (edited by hand?)".into(),
            ));
        }
        records.push(r);
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::super::streams::mix;
    use super::*;

    #[test]
    fn numbers_are_written_in_their_shortest_exact_form() {
        let mut x = 0x1234_5678_9abc_def0_u64;
        for _ in 0..20_000 {
            x = mix(x);
            let v = f64::from_bits(x);
            if v.is_finite() {
                let text = exact(v);
                assert_eq!(
                    text.parse::<f64>().unwrap().to_bits(),
                    v.to_bits(),
                    "{text}"
                );
            }
        }
        assert_eq!(exact(0.001), "0.001");
        assert_eq!(exact(1e-7), "1e-7");
        assert_eq!(exact(2.5e20), "2.5e20");
        assert_eq!(exact(-0.0), "-0");
    }
}
