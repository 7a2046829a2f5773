//! The sweep's figures, described with [`crate::figure`] (the presentation layer renders
//! them): histograms of key metrics per law, chattering against
//! tracking error, and the stability rate and median IAE over the grid.

use super::meta::SweepMeta;
use super::records::SampleRecord;
use super::stats::GroupSummary;
use crate::figure::{Figure, Panel, Series};
use crate::sim::Metrics;

const HISTOGRAMS: [(&str, &str); 4] = [
    ("iae", "IAE [rad s]"),
    ("max_abs_deflection", "max |tip deflection| [m]"),
    ("residual_rms_deflection", "residual RMS tip deflection [m]"),
    ("total_variation_rate", "total variation rate of u [V/s]"),
];

fn metric_index(name: &str) -> usize {
    Metrics::NAMES
        .iter()
        .position(|m| *m == name)
        .expect("a listed metric")
}

fn sized(fig: Figure, columns: usize, panels: usize) -> Figure {
    let columns = columns.max(1);
    let rows = panels.div_ceil(columns).max(1) as u32;
    let width = if columns == 1 {
        1000
    } else {
        (520 * columns as u32).min(2600)
    };
    fig.with_columns(columns)
        .with_size(width, (130 + 330 * rows).min(8000))
}

/// The sweep's figures, by file stem.
pub(crate) fn figures(meta: &SweepMeta, records: &[SampleRecord]) -> Vec<(&'static str, Figure)> {
    let laws = meta.laws();
    let mut out = vec![
        ("histograms", histograms(&laws, records)),
        ("chattering", chattering(&laws, records)),
    ];
    out.extend(grid_figure(meta, records));
    out
}

/// The runs of `law` that did not diverge.
fn stable<'a>(
    records: &'a [SampleRecord],
    law: &'a str,
) -> impl Iterator<Item = &'a SampleRecord> + 'a {
    records
        .iter()
        .filter(move |r| r.law == law && r.diverged == Some(false))
}

/// Histograms of key metrics, one column per law, and of the divergence times if any run
/// diverged.
fn histograms(laws: &[&str], records: &[SampleRecord]) -> Figure {
    let mut panels = Vec::new();
    for (name, label) in HISTOGRAMS {
        let k = metric_index(name);
        // Spread over more than two decades (positive values): histogram of log10.
        let all: Vec<f64> = records
            .iter()
            .filter(|r| r.diverged == Some(false))
            .filter_map(|r| r.metrics.values()[k])
            .collect();
        let (lo, hi) = all
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let log = lo > 0.0 && hi / lo > 100.0;
        for law in laws {
            let values: Vec<f64> = stable(records, law)
                .filter_map(|r| r.metrics.values()[k])
                .map(|v| if log { v.log10() } else { v })
                .collect();
            let x_label = if log {
                format!("log10 {label}")
            } else {
                label.to_string()
            };
            panels.push(Panel::histogram(
                format!("{name}, law {law}"),
                x_label,
                // The panel title names the law.
                "stable runs".to_string(),
                values,
                0,
            ));
        }
    }
    let any_diverged = records.iter().any(|r| r.diverged == Some(true));
    if any_diverged {
        for law in laws {
            let times: Vec<f64> = records
                .iter()
                .filter(|r| r.law == *law)
                .filter_map(|r| r.diverged_at)
                .collect();
            panels.push(Panel::histogram(
                format!("divergence time, law {law}"),
                "time of divergence [s]",
                "diverged runs".to_string(),
                times,
                0,
            ));
        }
    }
    let n = panels.len();
    let caption = format!(
        "{} samples; histograms over the runs that did not diverge{}. Metric definitions: flexlink::sim::metrics.",
        records.len(),
        if any_diverged { ", and the divergence times of those that did" } else { "" }
    );
    sized(
        Figure::new("Sweep: distributions of key metrics", panels).with_caption(caption),
        laws.len(),
        n,
    )
}

/// Chattering (total variation rate of u) against tracking error (IAE), one series per law.
fn chattering(laws: &[&str], records: &[SampleRecord]) -> Figure {
    let (iae, tv) = (metric_index("iae"), metric_index("total_variation_rate"));
    let series: Vec<Series> = laws
        .iter()
        .enumerate()
        .map(|(c, law)| {
            let (x, y): (Vec<f64>, Vec<f64>) = stable(records, law)
                .filter_map(|r| {
                    let m = r.metrics.values();
                    Some((m[iae].filter(|v| *v > 0.0)?.log10(), m[tv]?))
                })
                .unzip();
            Series::points(format!("law {law}"), x, y).with_color(c)
        })
        .collect();
    let panel = Panel::xy(
        "Chattering against tracking error (stable runs)",
        "log10 IAE [rad s]",
        "total variation rate of u [V/s], log scale",
        series,
    )
    .with_log_y();
    Figure::new("Sweep: chattering against tracking error, per law", vec![panel])
        .with_caption("Each point is one sample that did not diverge: its integral of |θ_r − θ| and the total variation of the voltage per second, a measure of chattering.")
        .with_size(1000, 620)
}

/// The unit of a scenario key that a grid sweeps, as the README's key table gives it; `None`
/// for a key without one (a ratio, a count, a law's name) or not listed.
fn key_unit(key: &str) -> Option<&'static str> {
    // An indexed key (`design.rigid[0]`) has its list's unit.
    let key = key.split('[').next().unwrap_or(key);
    Some(match key {
        "arm.length" | "plant.arm.length" => "m",
        "arm.density" | "plant.arm.density" => "kg/m³",
        "arm.youngs_modulus" | "plant.arm.youngs_modulus" => "Pa",
        "arm.area_moment" | "plant.arm.area_moment" => "m⁴",
        "arm.section_area" | "plant.arm.section_area" => "m²",
        "arm.payload_mass" | "plant.arm.payload_mass" => "kg",
        "arm.payload_inertia"
        | "plant.arm.payload_inertia"
        | "motor.inertia"
        | "plant.motor.inertia" => "kg m²",
        "arm.internal_damping" | "plant.arm.internal_damping" => "s",
        "motor.resistance" | "plant.motor.resistance" => "ohm",
        "motor.inductance" | "plant.motor.inductance" => "H",
        "motor.torque_constant" | "plant.motor.torque_constant" => "V s/rad",
        "motor.damping" | "plant.motor.damping" => "N m s/rad",
        "design.poles" | "design.rigid" => "rad/s",
        "reference.target" => "rad",
        "reference.time_constant" | "reference.move_time" | "reference.start_time" => "s",
        "control.gain" => "V",
        "control.super_twisting.rate_bound" | "control.super_twisting.k2" => "V/s",
        "actuator.voltage_limit" | "actuator.dac_resolution" => "V",
        "simulation.duration" | "simulation.step" | "simulation.controller_period" => "s",
        "simulation.max_tracking_error" => "rad",
        "simulation.max_voltage" => "V",
        "metrics.chattering_cutoff_hz" => "Hz",
        _ => return None,
    })
}

/// The distinct numeric values of grid key `k`, ascending; `None` if a value is not a
/// number.
fn axis_values(meta: &SweepMeta, k: usize) -> Option<Vec<f64>> {
    let mut v: Vec<f64> = meta
        .points
        .iter()
        .map(|p| p.values[k].as_f64())
        .collect::<Option<Vec<f64>>>()?;
    v.sort_by(f64::total_cmp);
    v.dedup();
    Some(v)
}

/// A line plot over one numeric grid key or heat maps over two, one series or map per
/// combination of the other grid keys (the law, typically).
fn grid_figure(meta: &SweepMeta, records: &[SampleRecord]) -> Option<(&'static str, Figure)> {
    let numeric: Vec<(usize, Vec<f64>)> = (0..meta.grid_keys.len())
        .filter_map(|k| {
            axis_values(meta, k)
                .filter(|v| v.len() >= 2)
                .map(|v| (k, v))
        })
        .collect();
    if numeric.is_empty() || numeric.len() > 2 {
        return None;
    }
    let mut per_point: Vec<Vec<&SampleRecord>> = vec![Vec::new(); meta.points.len()];
    for r in records {
        per_point[r.grid_point].push(r);
    }
    let summaries: Vec<GroupSummary> = per_point.into_iter().map(GroupSummary::of).collect();
    let median_iae = |g: &GroupSummary| {
        g.metrics
            .get("iae")
            .copied()
            .flatten()
            .map_or(f64::NAN, |s| s.p50)
    };
    let rate = |g: &GroupSummary| g.stability_rate.unwrap_or(f64::NAN);
    // The other keys' values identify a series (or a pair of maps).
    let others: Vec<usize> = (0..meta.grid_keys.len())
        .filter(|k| !numeric.iter().any(|(n, _)| n == k))
        .collect();
    let label = |g: usize| -> String {
        if others.is_empty() {
            "all samples".into()
        } else {
            others
                .iter()
                .map(|&k| format!("{} = {}", meta.grid_keys[k], meta.points[g].cells[k]))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for g in 0..meta.points.len() {
        let l = label(g);
        match groups.iter_mut().find(|(name, _)| *name == l) {
            Some((_, v)) => v.push(g),
            None => groups.push((l, vec![g])),
        }
    }
    if groups.len() > 8 {
        return None;
    }
    let value = |g: usize, k: usize| meta.points[g].values[k].as_f64().unwrap_or(f64::NAN);
    if let [(k, xs)] = &numeric[..] {
        let key = &meta.grid_keys[*k];
        // Positive values over two decades or more are drawn against log10 of the value (on a
        // linear axis, 1e-3 against 1e-1 sits on the axis's left end).
        let log_x = xs.first().is_some_and(|lo| *lo > 0.0)
            && xs
                .last()
                .zip(xs.first())
                .is_some_and(|(hi, lo)| hi / lo >= 100.0);
        let at = |v: f64| if log_x { v.log10() } else { v };
        let x_label = match (log_x, key_unit(key)) {
            (true, Some(u)) => format!("{key} [{u}], log10 scale"),
            (true, None) => format!("{key}, log10 scale"),
            (false, Some(u)) => format!("{key} [{u}]"),
            (false, None) => key.clone(),
        };
        let mut rate_series = Vec::new();
        let mut bars = Vec::new();
        let mut iae_series = Vec::new();
        for (c, (name, points)) in groups.iter().enumerate() {
            let mut pts: Vec<(f64, f64, f64, Option<[f64; 2]>)> = points
                .iter()
                .map(|&g| {
                    let s = &summaries[g];
                    (at(value(g, *k)), rate(s), median_iae(s), s.stability_ci95)
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
            // The Wilson 95 % interval of each point as an error bar: a vertical segment
            // with end caps a hundredth of the axis wide, in the series' colour and unlabelled
            // (one legend line per series).
            let span = x
                .last()
                .zip(x.first())
                .map_or(1.0, |(b, a)| (b - a).max(1e-300));
            let cap = 0.01 * span;
            for p in &pts {
                if let Some([lo, hi]) = p.3 {
                    for (bx, by) in [
                        (vec![p.0, p.0], vec![lo, hi]),
                        (vec![p.0 - cap, p.0 + cap], vec![lo, lo]),
                        (vec![p.0 - cap, p.0 + cap], vec![hi, hi]),
                    ] {
                        bars.push(Series::line("", bx, by).with_color(c));
                    }
                }
            }
            rate_series.push(
                Series::line(name.clone(), x.clone(), pts.iter().map(|p| p.1).collect())
                    .with_color(c),
            );
            rate_series.push(
                Series::points("", x.clone(), pts.iter().map(|p| p.1).collect()).with_color(c),
            );
            iae_series.push(
                Series::line(name.clone(), x.clone(), pts.iter().map(|p| p.2).collect())
                    .with_color(c),
            );
            iae_series.push(Series::points("", x, pts.iter().map(|p| p.2).collect()).with_color(c));
        }
        rate_series.extend(bars);
        let panels = vec![
            Panel::xy(
                format!("Stability rate against {key}, with its Wilson 95 % interval"),
                x_label.clone(),
                "stability rate",
                rate_series,
            )
            // Head room above 1 for the legend, off the data.
            .with_y_range(-0.02, 1.45),
            Panel::xy(
                format!("Median IAE of the stable runs against {key}"),
                x_label,
                "median IAE [rad s], log scale",
                iae_series,
            )
            .with_log_y(),
        ];
        return Some(("grid", Figure::new(format!("Sweep over {key}"), panels).with_caption("A marker per grid value; the stability rate is the share of the runs that did not diverge, its bar the Wilson score 95 % interval.")));
    }
    let (ky, ys) = &numeric[0];
    let (kx, xs) = &numeric[1];
    let mut panels = Vec::new();
    for (name, points) in &groups {
        let mut z_rate = vec![vec![f64::NAN; xs.len()]; ys.len()];
        let mut z_iae = vec![vec![f64::NAN; xs.len()]; ys.len()];
        for &g in points {
            let row = ys.iter().position(|&y| y == value(g, *ky))?;
            let col = xs.iter().position(|&x| x == value(g, *kx))?;
            z_rate[row][col] = rate(&summaries[g]);
            z_iae[row][col] = median_iae(&summaries[g]);
        }
        let with_unit = |key: &str| match key_unit(key) {
            Some(u) => format!("{key} [{u}]"),
            None => key.to_string(),
        };
        let (xl, yl) = (
            with_unit(&meta.grid_keys[*kx]),
            with_unit(&meta.grid_keys[*ky]),
        );
        panels.push(Panel::heat_map(
            format!("Stability rate, {name}"),
            xl.clone(),
            yl.clone(),
            xs.clone(),
            ys.clone(),
            z_rate,
            "stability rate",
        ));
        panels.push(Panel::heat_map(
            format!("Median IAE of stable runs, {name}"),
            xl,
            yl,
            xs.clone(),
            ys.clone(),
            z_iae,
            "median IAE [rad s]",
        ));
    }
    let n = panels.len();
    Some((
        "heatmap",
        sized(
            Figure::new(
                format!(
                    "Sweep over {} x {}",
                    meta.grid_keys[*ky], meta.grid_keys[*kx]
                ),
                panels,
            )
            .with_caption(
                "Each cell is one grid point; grey cells have no value (no stable run, or no run).",
            ),
            2,
            n,
        ),
    ))
}
