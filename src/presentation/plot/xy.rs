//! The x-y panel: line, marker and staircase series on shared axes.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{finite_range, fixed_or_fit};
use super::chart::{draw_frame, draw_note, numeric_chart};
use super::clip::clip_polyline;
use super::context::Context;
use super::legend::{draw_legend, legend_label, LegendEntry};
use super::series::{prepare_series, Prepared};
use super::text::Sizes;
use crate::error::Result;
use crate::figure::{Panel, Series, SeriesKind};

/// A dashed path longer than this (pixels) is drawn solid: plotters emits one element per
/// dash, and a dashed chattering signal would produce hundreds of thousands of them.
const MAX_DASHED_PIXELS: f64 = 40_000.0;

/// Draws an x-y panel: fitted (or the given) ranges, every series clipped to the frame, the
/// legend, and a note if nothing could be drawn.
pub(super) fn draw_xy<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    series: &[Series],
    sz: &Sizes,
    what: &str,
) -> Result<()> {
    let prepared: Vec<Prepared> = series
        .iter()
        .enumerate()
        .map(|(i, s)| prepare_series(i, s, panel.x_range, panel.log_y))
        .collect();
    let x_fit = finite_range(prepared.iter().flat_map(|p| p.points.iter().map(|q| q.0)));
    let y_fit = finite_range(
        prepared
            .iter()
            .filter_map(|p| p.y_fit)
            .flat_map(|(a, b)| [a, b]),
    );
    let (x0, x1) = fixed_or_fit(panel.x_range, x_fit, false);
    let (y0, y1) = fixed_or_fit(panel.y_range, y_fit, panel.log_y);

    let (mut chart, bounds) = numeric_chart(area, panel, (x0, x1), (y0, y1), sz, what)?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();

    let mut all_runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut entries = Vec::new();
    let mut drew_any = false;
    for p in &prepared {
        // Thin lines for long series: a 2-px chattering band would hide its own structure.
        let width = if p.points.len() > 1500 { 1 } else { 2 };
        let style = ShapeStyle::from(p.color).stroke_width(width);
        let first_run = all_runs.len();
        match p.kind {
            SeriesKind::Points => {
                // A few markers (a grid's values) are read one by one and must show beside
                // the line through them; a scatter of thousands stays fine-grained.
                let scale = if p.points.len() <= 50 { 3.0 } else { 6.0 };
                let r = (sz.tick / scale).max(2.0) as i32;
                let marks: Vec<(f64, f64)> = p
                    .points
                    .iter()
                    .copied()
                    .filter(|q| q.0.is_finite() && q.1.is_finite() && bounds.contains(*q))
                    .collect();
                chart
                    .draw_series(
                        marks
                            .iter()
                            .map(|q| Circle::new(*q, r, p.color.mix(0.8).filled())),
                    )
                    .ctx(what)?;
                drew_any |= !marks.is_empty();
                all_runs.extend(marks.into_iter().map(|q| vec![q]));
            }
            SeriesKind::Line | SeriesKind::Step => {
                let runs = clip_polyline(&p.points, &bounds);
                let pixel_len: f64 = runs
                    .iter()
                    .flat_map(|r| r.windows(2))
                    .map(|w| {
                        let ux = (w[1].0 - w[0].0) / (bounds.x1 - bounds.x0) * f64::from(pw);
                        let uy = (w[1].1 - w[0].1) / (bounds.y1 - bounds.y0) * f64::from(ph);
                        ux.hypot(uy)
                    })
                    .sum();
                let dashed = p.dashed && pixel_len <= MAX_DASHED_PIXELS;
                for run in &runs {
                    if run.len() == 1 {
                        chart
                            .draw_series(std::iter::once(Circle::new(run[0], 1, style.filled())))
                            .ctx(what)?;
                    } else if dashed {
                        chart
                            .draw_series(DashedLineSeries::new(run.iter().copied(), 8, 5, style))
                            .ctx(what)?;
                    } else {
                        chart
                            .draw_series(LineSeries::new(run.iter().copied(), style))
                            .ctx(what)?;
                    }
                }
                drew_any |= !runs.is_empty();
                all_runs.extend(runs);
            }
        }
        if !p.label.is_empty() {
            let mut text = legend_label(&p.label, p.dropped, p.nonpositive);
            if all_runs.len() == first_run {
                text.push_str(" (not in view)");
            }
            entries.push(LegendEntry {
                text,
                kind: p.kind,
                style: ShapeStyle::from(p.color).stroke_width(2),
                dashed: p.dashed,
                bar: false,
            });
        }
    }
    if !drew_any {
        let note = if series.iter().all(|s| s.x.is_empty()) {
            "no data"
        } else {
            "no finite data in view"
        };
        draw_note(&chart, &bounds, note, sz, what)?;
    }
    let ink: Vec<&[(f64, f64)]> = all_runs.iter().map(Vec::as_slice).collect();
    draw_legend(&mut chart, &entries, &ink, &bounds, sz, what)?;
    draw_frame(&chart, what)
}
