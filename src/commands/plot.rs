//! `flexlink plot DIR`: the figure and the page of a run, drawn again from the files
//! `flexlink simulate` wrote (`timeseries.csv`, read a row at a time through the same
//! envelopes as the run's, and `summary.json`); and the writing of both, which `simulate`
//! shares.

use std::path::Path;

use serde_json::Value;

use super::Printed;
use crate::error::{Error, Result};
use crate::figure::Rendered;
use crate::output::atomic::Staging;
use crate::output::lock::OutputLock;
use crate::presentation::plot::{render_png, render_svg};
use crate::presentation::report::run_page;
use crate::study::run::RunPlot;

/// The stem of the run's figure files.
pub const RUN_FIGURE: &str = "run";

/// Renders the run's figure and page into `stage`: `run.svg`, `run.png`, `run.html`.
pub(crate) fn write_run_figures(
    stage: &mut Staging,
    plot: &RunPlot,
    summary: &Value,
) -> Result<()> {
    let name = summary["scenario"]["name"].as_str().unwrap_or("a scenario");
    let law = summary["law"].as_str().unwrap_or("?");
    let fig = plot.figure(&format!("{name}: law {law}"))?;
    let rendered = Rendered {
        stem: RUN_FIGURE,
        title: fig.title.clone(),
        svg: render_svg(&fig)?,
        png: render_png(&fig)?,
    };
    stage.write(&format!("{RUN_FIGURE}.svg"), rendered.svg.as_bytes())?;
    stage.write(&format!("{RUN_FIGURE}.png"), &rendered.png)?;
    stage.write("run.html", run_page(summary, &[rendered]).as_bytes())?;
    Ok(())
}

/// The controller period h of the summary's scenario, s.
fn controller_period(summary: &Value) -> Result<f64> {
    summary["scenario"]["simulation"]["step"]
        .as_f64()
        .filter(|h| h.is_finite() && *h > 0.0)
        .ok_or_else(|| {
            Error::invalid(
                "summary.json",
                "scenario.simulation.step",
                "is missing or not a positive number",
            )
        })
}

/// The number of samples the summary's scenario plans, `round(duration / h)`.
fn planned_samples(summary: &Value, h: f64) -> Result<usize> {
    let duration = summary["scenario"]["simulation"]["duration"]
        .as_f64()
        .ok_or_else(|| {
            Error::invalid(
                "summary.json",
                "scenario.simulation.duration",
                "is missing or not a number",
            )
        })?;
    crate::sim::engine::sample_count(h, duration).map_err(|e| e.within("summary.json"))
}

/// Feeds the rows of `timeseries.csv` to the figure's envelopes, one at a time (its memory
/// does not grow with the file); each time is put back on the controller's grid, `t_k = k h`
/// with `k = round(t / h)` (the CSV rounds it to 15 digits), so the figure is drawn at the
/// times the run had.
fn read_plot(path: &Path, h: f64, summary: &Value) -> Result<RunPlot> {
    let bad = |detail: String| Error::Input {
        what: path.display().to_string(),
        detail,
    };
    let mut r = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
    let header = r.headers().map_err(|e| bad(e.to_string()))?.clone();
    let names = ["t", "theta", "theta_ref", "deflection", "u", "s"];
    let mut at = [0usize; 6];
    for (slot, name) in at.iter_mut().zip(names) {
        *slot = header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| bad(format!("has no column `{name}` (a timeseries.csv of flexlink simulate has t, theta, theta_ref, deflection, u, s)")))?;
    }
    // A rig run's columns, read when all three the figure draws are there.
    let rig_names = ["theta_measured", "theta_hat", "tip_hat"];
    let rig_at: Option<Vec<usize>> = rig_names
        .iter()
        .map(|name| header.iter().position(|h| h == *name))
        .collect();
    let length = match rig_at {
        Some(_) => Some(arm_length(summary)?),
        None => None,
    };
    let mut plot = RunPlot::new(h, planned_samples(summary, h)?, length);
    let mut rec = csv::StringRecord::new();
    let mut line = 1;
    let mut values = [0.0; 9];
    loop {
        match r.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(bad(e.to_string())),
        }
        line += 1;
        let wanted = at
            .iter()
            .zip(names)
            .chain(rig_at.iter().flatten().zip(rig_names));
        for (v, (&i, name)) in values.iter_mut().zip(wanted) {
            let cell = rec.get(i).unwrap_or("");
            *v = cell.parse().map_err(|_| {
                bad(format!(
                    "row {line}: column `{name}` holds `{cell}`, not a number"
                ))
            })?;
        }
        let [t, theta, theta_ref, deflection, u, s, measured, theta_hat, tip_hat] = values;
        let t = (t / h).round() * h;
        let rig = rig_at.is_some().then_some([measured, theta_hat, tip_hat]);
        plot.push(t, [theta, theta_ref, deflection, u, s], rig);
    }
    Ok(plot)
}

/// The simulated arm's length L of the summary's scenario, m: `[plant.arm]` laid over `[arm]`.
fn arm_length(summary: &Value) -> Result<f64> {
    let s = &summary["scenario"];
    s["plant"]["arm"]["length"]
        .as_f64()
        .or_else(|| s["arm"]["length"].as_f64())
        .filter(|l| l.is_finite() && *l > 0.0)
        .ok_or_else(|| Error::Input {
            what: "summary.json".into(),
            detail: "has no scenario.arm.length, a length > 0 in m (the tip of a rig run is L θ + deflection)".into(),
        })
}

/// `flexlink plot DIR`: reads `DIR/timeseries.csv` and `DIR/summary.json` and writes the run's
/// figure and page into `DIR` again (only those three files are replaced).
pub fn plot(dir: &Path) -> Result<Printed> {
    // The directory itself first, so that a mistyped one is named as such and not as a
    // missing summary.json inside it.
    let meta = std::fs::metadata(dir).map_err(|e| Error::io(dir, e))?;
    if !meta.is_dir() {
        return Err(Error::Input {
            what: dir.display().to_string(),
            detail: "is a file, not a directory: flexlink plot takes the output directory of a run or a sweep (-o of simulate or sweep)".into(),
        });
    }
    // A sweep's directory has its manifest; a run's has none.
    if dir.join("shard.json").is_file() {
        return plot_sweep(dir);
    }
    let summary_path = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary_path).map_err(|e| Error::io(&summary_path, e))?;
    let summary: Value = serde_json::from_str(&text).map_err(|e| Error::Input {
        what: summary_path.display().to_string(),
        detail: format!("is not the JSON flexlink simulate writes: {e}"),
    })?;
    let lock = OutputLock::acquire(dir)?;
    let h = controller_period(&summary)?;
    let plot = read_plot(&dir.join("timeseries.csv"), h, &summary)?;
    let mut stage = Staging::with_lock(lock)?;
    write_run_figures(&mut stage, &plot, &summary)?;
    Ok(Printed {
        stdout: super::wrote(&stage.commit()?),
        warnings: Vec::new(),
        refused: None,
    })
}

/// `flexlink plot DIR` on a sweep's directory: its figures and `sweep.html` drawn again from
/// `samples.csv`, `summary.json` and `shard.json` (checked as `merge` checks a shard); only
/// those files are replaced.
fn plot_sweep(dir: &Path) -> Result<Printed> {
    let lock = OutputLock::acquire(dir)?;
    let (meta, records) = crate::study::sweep::merge(&[dir.to_path_buf()])?;
    let summary_path = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary_path).map_err(|e| Error::io(&summary_path, e))?;
    let summary: Value = serde_json::from_str(&text).map_err(|e| Error::Input {
        what: summary_path.display().to_string(),
        detail: format!("is not the JSON flexlink sweep writes: {e}"),
    })?;
    let (rendered, page) = super::sweep::sweep_figures_and_page(&meta, &records, &summary)?;
    let mut stage = Staging::with_lock(lock)?;
    for r in &rendered {
        stage.write(&format!("{}.svg", r.stem), r.svg.as_bytes())?;
        stage.write(&format!("{}.png", r.stem), &r.png)?;
    }
    stage.write(super::sweep::SWEEP_PAGE, page.as_bytes())?;
    Ok(Printed {
        stdout: super::wrote(&stage.commit()?),
        warnings: Vec::new(),
        refused: None,
    })
}
