//! `flexlink compare SCENARIO [-o DIR]`: every law on the same plant, side by side
//! ([`crate::study::compare`]), written as `compare.csv`, `compare.json`, the overlaid runs
//! `compare.svg`/`compare.png` and the report section `compare.html`.

use std::fmt::Write as _;
use std::path::Path;

use super::{origin, Printed};
use crate::error::Result;
use crate::output::atomic::Staging;
use crate::output::json::to_json;
use crate::output::lock::OutputLock;
use crate::presentation::plot::{render_png, render_svg};
use crate::scenario::Scenario;
use crate::sim::Metrics;
use crate::study::compare::{self, Comparison, ConditionResult, TABLE_METRICS};

fn value(c: &ConditionResult, name: &str) -> Option<f64> {
    Metrics::NAMES
        .iter()
        .position(|n| *n == name)
        .and_then(|k| c.metrics.values()[k])
}

fn cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v:e}"))
}

/// `compare.csv`: one row per law and condition (`nominal`, `perturbed`, `rig`), the metrics of
/// [`TABLE_METRICS`], then the law's Monte Carlo stability rate and its 95 % interval.
pub fn table_csv(c: &Comparison) -> String {
    let mut o = String::from("law,condition,diverged");
    for m in TABLE_METRICS {
        let _ = write!(o, ",{m}");
    }
    o.push_str(",stability_rate,stability_ci95_low,stability_ci95_high,monte_carlo_runs\n");
    for l in &c.laws {
        for (name, r) in [
            ("nominal", &l.nominal),
            ("perturbed", &l.perturbed),
            ("rig", &l.rig),
        ] {
            let _ = write!(o, "{},{name},{}", l.law, r.diverged);
            for m in TABLE_METRICS {
                let _ = write!(o, ",{}", cell(value(r, m)));
            }
            let ci = l.stability_ci95;
            let _ = writeln!(
                o,
                ",{},{},{},{}",
                cell(l.stability_rate),
                cell(ci.map(|c| c[0])),
                cell(ci.map(|c| c[1])),
                l.monte_carlo_runs
            );
        }
    }
    o
}

/// The terminal table and the winners.
pub fn table_text(c: &Comparison) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "tuning: {}", c.tuning);
    let _ = writeln!(o, "rig: {}", c.rig);
    let _ = write!(o, "{:<15} {:<10}", "law", "condition");
    let short = [
        "IAE",
        "t_settle",
        "resid.tip",
        "max|u|",
        "energy",
        "TV(u)/s",
        "HF frac",
    ];
    for s in short {
        let _ = write!(o, " {s:>10}");
    }
    let _ = writeln!(o, " {:>24}", "stable (95 % CI)");
    for l in &c.laws {
        for (name, r) in [
            ("nominal", &l.nominal),
            ("perturbed", &l.perturbed),
            ("rig", &l.rig),
        ] {
            let _ = write!(o, "{:<15} {:<10}", l.law, name);
            if r.diverged {
                let _ = write!(
                    o,
                    " diverged at {:.4} s{}",
                    r.diverged_at.unwrap_or(f64::NAN),
                    " ".repeat(10 * 7 - 24)
                );
            } else {
                for m in TABLE_METRICS {
                    let v = value(r, m).map_or("-".to_string(), |v| format!("{v:.3e}"));
                    let _ = write!(o, " {v:>10}");
                }
            }
            if name == "nominal" {
                let rate = match (l.stability_rate, l.stability_ci95) {
                    (Some(r), Some([lo, hi])) => format!(
                        "{}/{} = {:.2} [{lo:.2}, {hi:.2}]",
                        l.monte_carlo_stable, l.monte_carlo_runs, r
                    ),
                    _ => "-".into(),
                };
                let _ = write!(o, " {rate:>24}");
            }
            o.push('\n');
        }
    }
    let _ = writeln!(
        o,
        "Monte Carlo: {} samples per law, seed {}",
        c.samples_per_law, c.seed
    );
    o.push_str("best (lowest; highest stability rate), among the runs that did not diverge:\n");
    for w in &c.winners {
        let _ = writeln!(
            o,
            "  {:<11} {:<30} {:<15} {:.4e}",
            w.condition, w.metric, w.law, w.value
        );
    }
    o
}

/// `flexlink compare SCENARIO -o OUT [--samples N] [--seed S]`.
pub fn compare(
    path: &Path,
    out: &Path,
    samples: Option<usize>,
    seed: Option<u64>,
) -> Result<Printed> {
    let s = Scenario::load(path)?;
    let lock = OutputLock::acquire(out)?;
    let c = compare::compare(&s, samples, seed).map_err(|e| e.within(origin(Some(path))))?;
    let fig = compare::figure(&c);
    let (svg, png) = (render_svg(&fig)?, render_png(&fig)?);
    let mut stage = Staging::with_lock(lock)?;
    stage.write("compare.csv", table_csv(&c.comparison).as_bytes())?;
    stage.write("compare.json", to_json(&c.comparison)?.as_bytes())?;
    stage.write(
        "compare.html",
        crate::presentation::report::compare_page(&c.comparison, &svg).as_bytes(),
    )?;
    stage.write("compare.svg", svg.as_bytes())?;
    stage.write("compare.png", &png)?;
    let files = stage.commit()?;
    let mut stdout = table_text(&c.comparison);
    stdout.push_str(&super::wrote(&files));
    Ok(Printed {
        stdout,
        warnings: Vec::new(),
        refused: None,
    })
}
