//! `flexlink sweep` and `flexlink merge`: a robustness sweep (or one shard of it) and the
//! merge of shards, run and written.
//!
//! The sweep itself (the plan, its samples, shards, statistics) is [`crate::study::sweep`];
//! this module stages its outputs (`samples.csv`, `summary.json`, `shard.json`, plots) and
//! commits them all together, or parks what an interrupted run completed in
//! `OUT/interrupted/` (see `Staging::commit_or_park`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::progress;
use crate::error::{Error, Result};
use crate::figure::Rendered;
use crate::format::{percent, percent_range};
use crate::interrupt::interrupted;
use crate::output::atomic::{Committed, Staging, INTERRUPTED_DIR};
use crate::output::checksum::sha256_file;
use crate::output::lock::OutputLock;
use crate::scenario::Scenario;
use crate::study::sweep::{
    self as study_sweep, figures, summarize, write_samples, Plan, SampleRecord, Shard,
    ShardManifest, SweepMeta, SweepSummary,
};

/// The page of a sweep: `sweep.html`.
pub(crate) const SWEEP_PAGE: &str = "sweep.html";

/// The sweep's figures, rendered, and its page from its summary (the JSON of `summary.json`).
pub(crate) fn sweep_figures_and_page(
    meta: &SweepMeta,
    records: &[SampleRecord],
    summary: &serde_json::Value,
) -> Result<(Vec<Rendered>, String)> {
    let mut rendered = Vec::new();
    for (stem, fig) in figures(meta, records) {
        rendered.push(Rendered {
            stem,
            title: fig.title.clone(),
            svg: crate::presentation::plot::render_svg(&fig)?,
            png: crate::presentation::plot::render_png(&fig)?,
        });
    }
    let page = crate::presentation::report::sweep_page(summary, &rendered);
    Ok((rendered, page))
}

/// Computes and stages the outputs of `records` in `out`, leaving the caller to choose where
/// they are committed; `plots` adds the figures and the page.
fn stage_outputs(
    meta: &SweepMeta,
    shard: Shard,
    planned: usize,
    records: &[SampleRecord],
    lock: OutputLock,
    plots: bool,
) -> Result<(Staging, SweepSummary)> {
    let out = lock.target().to_path_buf();
    let complete = records.len() == planned;
    let summary = summarize(meta, shard, complete, records);
    let (rendered, page) = if plots {
        let value = serde_json::to_value(&summary).map_err(|e| Error::Output {
            what: "summary.json".into(),
            detail: e.to_string(),
        })?;
        let (r, page) = sweep_figures_and_page(meta, records, &value)?;
        (r, Some(page))
    } else {
        (Vec::new(), None)
    };
    let mut stage = Staging::with_lock(lock)?;
    let (_, file) = stage.create("samples.csv")?;
    let mut buffered = std::io::BufWriter::new(file);
    write_samples(&mut buffered, meta, records)?;
    let file = buffered
        .into_inner()
        .map_err(|e| Error::io(out.join("samples.csv"), e.into_error()))?;
    file.sync_all()
        .map_err(|e| Error::io(out.join("samples.csv"), e))?;
    stage.write(
        "summary.json",
        crate::output::json::to_json(&summary)?.as_bytes(),
    )?;
    // The checksums of the data on disk, so that merge can tell the files from edited ones.
    // The figures and the page are drawn from them and can be drawn again (`flexlink plot`),
    // so they are not vouched for.
    let mut files = std::collections::BTreeMap::new();
    for name in stage.files() {
        files.insert(name.clone(), sha256_file(&stage.staged_path(name))?);
    }
    for r in &rendered {
        stage.write(&format!("{}.svg", r.stem), r.svg.as_bytes())?;
        stage.write(&format!("{}.png", r.stem), &r.png)?;
    }
    if let Some(page) = &page {
        stage.write(SWEEP_PAGE, page.as_bytes())?;
    }
    let manifest = ShardManifest::new(meta, shard, planned, records.len(), files);
    stage.write(
        "shard.json",
        crate::output::json::to_json(&manifest)?.as_bytes(),
    )?;
    Ok((stage, summary))
}

fn percent_or_dash(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| percent(v, 1))
}

/// The text report of a summary.
fn report(summary: &SweepSummary, files: &[PathBuf]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "sweep: {} samples ({} per grid point x {} grid points), seed {}{}{}",
        summary.completed_samples,
        summary.samples_per_point,
        summary.grid_points,
        summary.seed,
        summary
            .shard
            .map(|s| format!(", shard {s}"))
            .unwrap_or_default(),
        if summary.complete { "" } else { ", INCOMPLETE" }
    );
    for (law, g) in &summary.by_law {
        let ci = g
            .stability_ci95
            .map(|[a, b]| format!(" (95 % CI {})", percent_range(a, b)))
            .unwrap_or_default();
        let iae = g
            .metrics
            .get("iae")
            .copied()
            .flatten()
            .map(|s| format!(", median IAE {:.3e} rad s", s.p50))
            .unwrap_or_default();
        let tv = g
            .metrics
            .get("total_variation_rate")
            .copied()
            .flatten()
            .map(|s| format!(", median TV(u) {:.3e} V/s", s.p50))
            .unwrap_or_default();
        let _ = writeln!(
            t,
            "  law {law}: stable {}/{} = {}{ci}{iae}{tv}{}",
            g.stable,
            g.runs,
            percent_or_dash(g.stability_rate),
            if g.errors > 0 {
                format!(", {} samples could not run", g.errors)
            } else {
                String::new()
            }
        );
    }
    t.push_str(&super::wrote(files));
    t.trim_end().to_string()
}

/// `flexlink sweep`: runs the scenario's sweep (or one shard of it) and writes its outputs
/// into `out`; returns the report to print.
///
/// Errors: an invalid scenario or override, output failures, and [`Error::Interrupted`] after
/// Ctrl-C: the completed samples are then written to `out/interrupted`, marked incomplete, and
/// the files directly in `out` are left as they were (see the [module documentation](self)).
pub fn sweep(
    s: &Scenario,
    samples: Option<usize>,
    seed: Option<u64>,
    shard: Option<Shard>,
    out: &Path,
) -> Result<String> {
    sweep_with(s, samples, seed, shard, out, true)
}

/// [`sweep()`], with the figures and the page (`sweep.html`) only if `plots` (`--no-plots`
/// skips them).
pub fn sweep_with(
    s: &Scenario,
    samples: Option<usize>,
    seed: Option<u64>,
    shard: Option<Shard>,
    out: &Path,
    plots: bool,
) -> Result<String> {
    if s.sweep.is_none() {
        return Err(Error::invalid(
            "[sweep]",
            "(missing)",
            "`flexlink sweep` needs a [sweep] section in the scenario, saying which keys vary \
             and how (e.g. `[sweep.parameters]`); `flexlink simulate` runs the scenario once",
        ));
    }
    let plan = Plan::new(s, samples, seed)?;
    // Before the work: a second run into `out` refuses at once.
    let lock = OutputLock::acquire(out)?;
    let shard = shard.unwrap_or(Shard::ALL);
    let planned = shard.len(plan.total_samples());
    plan.check_record_memory(planned)?;
    let bar = progress::bar(
        planned,
        "sweep",
        "{pos}/{len} samples, {per_sec}, {elapsed} elapsed, ETA {eta}",
    );
    let outcome = plan.run(shard, Some(&bar));
    bar.finish_and_clear();
    let ran = outcome.records.len();
    if !outcome.complete && ran == 0 {
        return Err(Error::Interrupted {
            completed: format!(
                "0 of the {planned} samples of shard {shard} had run; nothing was written ({} is as it was)",
                out.display()
            ),
        });
    }
    let (stage, summary) =
        stage_outputs(plan.meta(), shard, planned, &outcome.records, lock, plots)?;
    // The last poll: a Ctrl-C while the plots were drawn keeps `out` as it was too.
    let stopped = !outcome.complete || interrupted();
    let (files, note) = match stage.commit_or_park(!stopped)? {
        Committed::Complete { files, note } => (files, note),
        Committed::Parked { files, .. } => (files, String::new()),
    };
    let secs = outcome.elapsed.as_secs_f64();
    // Steps executed: a diverged run stops at its divergence time.
    let (h, duration) = (
        plan.scenario().simulation.step,
        plan.scenario().simulation.duration,
    );
    let steps: f64 = outcome
        .records
        .iter()
        .filter(|r| r.diverged.is_some())
        .map(|r| (r.diverged_at.unwrap_or(duration) / h).round())
        // From +0, not `sum`'s -0: no sample ran is "0 steps/s", not "-0".
        .fold(0.0, |a, b| a + b);
    let mut text = report(&summary, &files);
    let _ =
        write!(
        text,
        "\n{}{} sample{} in {:.2} s on {} thread{}: {:.3e} samples/s, {:.3e} closed-loop steps/s",
        note,
        ran,
        if ran == 1 { "" } else { "s" },
        secs,
        rayon::current_num_threads(),
        if rayon::current_num_threads() == 1 { "" } else { "s" },
        ran as f64 / secs.max(1e-9),
        steps / secs.max(1e-9)
    );
    if stopped {
        let dir = out.join(INTERRUPTED_DIR);
        let what = if outcome.complete {
            format!(
                "all {planned} samples of shard {shard} had run, but the run was stopped while \
                 its outputs were written; they were written, complete, to {}",
                dir.display()
            )
        } else {
            format!(
                "{ran} of the {planned} samples of shard {shard} had run (its first {ran}); they \
                 were written with their statistics to {}, where shard.json marks them \
                 incomplete (merge refuses them): run the command again for the whole shard",
                dir.display()
            )
        };
        return Err(Error::Interrupted {
            completed: format!(
                "{what}; the files directly in {} were not changed\n{text}",
                out.display()
            ),
        });
    }
    Ok(text)
}

/// `flexlink merge DIR... -o OUT`: checks that the directories are the complete shards of one
/// sweep, each once, and writes the results of a single run into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<String> {
    let target = out.canonicalize().ok();
    for d in dirs {
        if target.is_some() && d.canonicalize().ok() == target {
            return Err(Error::invalid(
                "-o",
                out.display(),
                "is one of the shard directories; merge into another directory",
            ));
        }
    }
    let lock = OutputLock::acquire(out)?;
    let (meta, records) = study_sweep::merge(dirs)?;
    let total = meta.total_samples;
    let (stage, summary) = stage_outputs(&meta, Shard::ALL, total, &records, lock, true)?;
    // A merge is quick to redo: an interrupt before its commit keeps nothing.
    if interrupted() {
        return Err(Error::Interrupted {
            completed: format!(
                "the merge was stopped before its files were moved into place; nothing was \
                 written ({} is as it was)",
                out.display()
            ),
        });
    }
    let (files, note) = match stage.commit_or_park(true)? {
        Committed::Complete { files, note } => (files, note),
        Committed::Parked { files, .. } => (files, String::new()),
    };
    Ok(format!(
        "merged {} shards\n{note}{}",
        dirs.len(),
        report(&summary, &files)
    ))
}
