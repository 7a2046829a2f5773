//! `flexlink simulate`: one closed-loop run of a scenario, written as `timeseries.csv`,
//! `summary.json`, the run's figure (`run.svg`, `run.png`) and its page (`run.html`).

use std::path::Path;

use super::design::conditioning_warnings;
use super::{origin, Printed};
use crate::error::{Error, Result};
use crate::interrupt::{interrupted, InterruptibleWriter};
use crate::output::atomic::Staging;
use crate::output::failpoint::fail_point;
use crate::output::json::to_json;
use crate::output::lock::OutputLock;
use crate::pipeline;
use crate::presentation::tables;
use crate::presentation::timeseries::TimeseriesWriter;
use crate::scenario::Scenario;
use crate::study::run::RunPlot;
use crate::summary::RunSummary;

/// `flexlink simulate SCENARIO -o OUT [--summary-only] [--no-plots]`.
///
/// `--summary-only` keeps no signals, so it writes neither the figure nor the page;
/// `--no-plots` writes the CSV and the summary without them. A full run writes its CSV and
/// gathers its figure's envelopes as it proceeds ([`PreparedRun::run_blocks`]): its memory
/// does not grow with its length, and the disk is the limit.
///
/// [`PreparedRun::run_blocks`]: crate::pipeline::PreparedRun::run_blocks
///
/// An interrupt stops the run (within [`SimSettings::interruptible`]'s polling interval) and
/// nothing is written: a part of a run is not a result.
///
/// [`SimSettings::interruptible`]: crate::sim::SimSettings::interruptible
pub fn simulate(path: &Path, out: &Path, summary_only: bool, no_plots: bool) -> Result<Printed> {
    let s = Scenario::load(path)?;
    // Before the work: a second run into `out` refuses at once.
    let lock = OutputLock::acquire(out)?;
    let nothing = |e: Error| match e {
        Error::Interrupted { completed } => Error::Interrupted {
            completed: format!("{completed}; nothing was written to {}", out.display()),
        },
        e => e,
    };
    let with_origin = |e: Error| e.within(origin(Some(path)));
    let mut stage;
    let line;
    let warnings;
    if summary_only {
        // The streaming path: the same metrics, without keeping the signals.
        let r = pipeline::run_scenario_metrics(&s, true)
            .map_err(nothing)
            .map_err(with_origin)?;
        warnings = conditioning_warnings(&s, &r.designed);
        // The run computes its metrics after the last step, without polling.
        if interrupted() {
            return Err(stopped_after(&s, "its metrics were computed", out));
        }
        let summary = RunSummary::from_metrics(&s, &r);
        stage = Staging::with_lock(lock)?;
        stage.write("summary.json", to_json(&summary)?.as_bytes())?;
        line = tables::run_line(&summary);
    } else {
        let designed = pipeline::design(&s).map_err(with_origin)?;
        let prepared = pipeline::prepare(&s, designed).map_err(with_origin)?;
        // The files are written as the run proceeds: the staging holds them until the commit,
        // so a failure or an interrupt leaves `out` as it was.
        stage = Staging::with_lock(lock)?;
        let (_, file) = stage.create("timeseries.csv")?;
        let h = s.simulation.step;
        let samples = crate::sim::engine::sample_count(h, s.simulation.duration)?;
        let mut csv = TimeseriesWriter::new(
            InterruptibleWriter::new(file),
            prepared.recorded_states(),
            prepared.is_rig(),
            prepared.tip_length(),
            h,
        )?;
        let rig_length = prepared.is_rig().then(|| prepared.tip_length());
        let mut plot = (!no_plots).then(|| RunPlot::new(h, samples, rig_length));
        let settings = pipeline::sim_settings(&s, false);
        let mut simulated = 0;
        let ran = prepared.run_blocks(&s, settings, true, &mut |b| {
            simulated = b.start + b.len();
            csv.write_block(b)?;
            if let Some(p) = &mut plot {
                p.push_block(b)?;
            }
            Ok(())
        });
        let r = match ran {
            // The CSV's writer saw the interrupt before the loop did: worded as the loop's.
            Err(e) if interrupted() && !matches!(e, Error::Interrupted { .. }) => {
                return Err(nothing(Error::Interrupted {
                    completed: format!(
                        "the simulation stopped at t = {} s of {} s ({simulated} of {samples} \
                         steps)",
                        crate::format::six_digits(simulated as f64 * h),
                        crate::format::six_digits(samples as f64 * h)
                    ),
                }))
            }
            r => r.map_err(nothing).map_err(with_origin)?,
        };
        let written = csv.finish();
        if interrupted() {
            return Err(stopped_after(&s, "timeseries.csv was being written", out));
        }
        written?;
        warnings = conditioning_warnings(&s, &r.designed);
        let summary = RunSummary::from_metrics(&s, &r);
        let json = to_json(&summary)?;
        stage.write("summary.json", json.as_bytes())?;
        if let Some(plot) = &plot {
            let value: serde_json::Value =
                serde_json::from_str(&json).map_err(|e| Error::Output {
                    what: "summary.json".into(),
                    detail: e.to_string(),
                })?;
            super::plot::write_run_figures(&mut stage, plot, &value)?;
        }
        line = tables::run_line(&summary);
    }
    fail_point("simulate-staged");
    // The last poll: past it the commit runs to its end.
    if interrupted() {
        return Err(stopped_after(&s, "its files were staged", out));
    }
    let files = stage.commit()?;
    let stdout = line + &super::wrote(&files);
    Ok(Printed {
        stdout,
        warnings,
        refused: None,
    })
}

/// The interrupt of a run that had reached its last step, stopped while `phase`; worded like
/// the simulation loop's own interrupt, with all its steps done.
fn stopped_after(s: &Scenario, phase: &str, out: &Path) -> Error {
    let (h, duration) = (s.simulation.step, s.simulation.duration);
    let samples = crate::sim::engine::sample_count(h, duration).unwrap_or(0);
    Error::Interrupted {
        completed: format!(
            "the simulation stopped at t = {} s of {} s ({samples} of {samples} steps), after \
             its last step, when {phase}; nothing was written to {} (its files are as they \
             were)",
            crate::format::six_digits(samples as f64 * h),
            crate::format::six_digits(samples as f64 * h),
            out.display()
        ),
    }
}
