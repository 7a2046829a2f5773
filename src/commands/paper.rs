//! `flexlink paper`: the paper study, run, rendered and written.
//!
//! Everything is computed in memory first and staged (`Staging`); nothing reaches the
//! output directory until the last file is written, and a run that fails leaves it as it was.
//!
//! An interrupt (Ctrl-C, polled with [`interrupted`] between units of work) stops the run with
//! [`Error::Interrupted`], whose message names what was completed and where it went. The files
//! directly in the output directory `OUT` (earlier results, the user's own) are never touched
//! by an interrupted run:
//! - while the scenarios run, no figure is complete and nothing is written;
//! - once they have run, `summary.json` is complete, and so is each figure rendered: these
//!   (with `report.html` if the interrupt came after it) are written to `OUT/interrupted/`,
//!   which they replace as a whole (`Staging::commit_as_subdir`), so no file of an earlier
//!   interrupted run mixes in.
//!
//! A complete run removes a stale `OUT/interrupted/` once its own files are in place.

use std::path::{Path, PathBuf};

use indicatif::ProgressBar;

use super::progress;
use crate::error::{Error, Result};
use crate::figure::Rendered;
use crate::interrupt::interrupted;
use crate::output::atomic::{Committed, Staging};
use crate::output::lock::OutputLock;
use crate::presentation::plot::{render_png, render_svg};
use crate::presentation::report::paper_report;
use crate::study::compare;
use crate::study::paper::{figures, run_study, summary, Study, COMPARE_STEM, FIGURES, SCENARIOS};

/// `flexlink paper -o OUT`: runs the study into `out` and returns the summary to print; its last line names the
/// report. See the [module documentation](self) for what an interrupt keeps.
pub fn paper(out: &Path) -> Result<String> {
    // Scenarios, the three analysis steps of run_study (the last is the comparison), the
    // figures with the comparison's, the report, the commit.
    let units = SCENARIOS.len() + 3 + FIGURES.len() + 1 + 2;
    let bar = progress::bar(units, "paper study", "{pos}/{len} {msg}");
    let result = OutputLock::acquire(out).and_then(|lock| run_and_write(lock, &bar));
    bar.finish_and_clear();
    let (study, files, removed) = result?;
    let mut text = String::new();
    text.push_str(&format!(
        "flexlink paper study: Rachidi & Bououlid Idrissi (2014), {} scenarios\n",
        study.runs.len()
    ));
    for v in &study.verdicts {
        text.push_str(&format!("{}  [{}]\n", v.line, v.status));
    }
    text.push_str(&format!(
        "wrote {} files to {}\n",
        files.len(),
        out.display()
    ));
    text.push_str(&removed);
    text.push_str(&format!("report: {}", out.join("report.html").display()));
    Ok(text)
}

/// Runs the study and writes it; returns the study, the files written and a note on a removed
/// `out/interrupted` (see [`Staging::commit_or_park`]).
fn run_and_write(lock: OutputLock, bar: &ProgressBar) -> Result<(Study, Vec<PathBuf>, String)> {
    let out = lock.target().to_path_buf();
    let mut done: Vec<String> = Vec::new();
    let result = run_study(&mut |what| {
        done.push(what.to_string());
        bar.inc(1);
        bar.set_message(format!("done: {what}"));
        if interrupted() {
            // Replaced below by a message that says what had run.
            return Err(Error::Interrupted {
                completed: String::new(),
            });
        }
        Ok(())
    });
    let study = match result {
        Ok(study) => study,
        Err(Error::Interrupted { .. }) => {
            let scenarios = done.iter().filter(|w| w.ends_with(".toml")).count();
            return Err(Error::Interrupted {
                completed: format!(
                    "stopped after {}: {scenarios} of {} scenarios had run; no figure was \
                     complete, so nothing was written ({} is as it was)",
                    done.join(", "),
                    SCENARIOS.len(),
                    out.display()
                ),
            });
        }
        Err(e) => return Err(e),
    };
    // The summary only needs the study, so it is complete from here on and kept on an
    // interrupt, like every figure rendered.
    let json = crate::output::json::to_json(&summary(&study)?)?;
    let mut figs = figures(&study)?;
    figs.push((COMPARE_STEM, compare::figure(&study.comparison)));
    let mut rendered = Vec::with_capacity(figs.len());
    for (stem, fig) in &figs {
        if interrupted() {
            break;
        }
        rendered.push(Rendered {
            stem,
            title: fig.title.clone(),
            svg: render_svg(fig)?,
            png: render_png(fig)?,
        });
        bar.inc(1);
        bar.set_message(format!("done: {stem}.svg/png"));
    }
    let html = if rendered.len() == figs.len() && !interrupted() {
        Some(paper_report(&study, &rendered)?)
    } else {
        None
    };
    bar.inc(1);
    let mut stage = Staging::with_lock(lock)?;
    for r in &rendered {
        stage.write(&format!("{}.svg", r.stem), r.svg.as_bytes())?;
        stage.write(&format!("{}.png", r.stem), &r.png)?;
    }
    stage.write("summary.json", json.as_bytes())?;
    if let Some(html) = &html {
        stage.write("report.html", html.as_bytes())?;
    }
    // The last poll: past the commit an interrupt no longer changes the outcome.
    let names = stage.files().join(", ");
    let dir = match stage.commit_or_park(html.is_some() && !interrupted())? {
        Committed::Complete { files, note } => {
            bar.inc(1);
            return Ok((study, files, note));
        }
        Committed::Parked { dir, .. } => dir,
    };
    let mut missing: Vec<&str> = figs.iter().skip(rendered.len()).map(|(s, _)| *s).collect();
    if html.is_none() {
        missing.push("report.html");
    }
    let missing = if missing.is_empty() {
        "every file of a complete run".to_string()
    } else {
        format!("not produced: {}", missing.join(", "))
    };
    Err(Error::Interrupted {
        completed: format!(
            "{} of {} figures were rendered; wrote {names} to {} ({missing}); the files \
             directly in {} were not changed",
            rendered.len(),
            figs.len(),
            dir.display(),
            out.display()
        ),
    })
}
