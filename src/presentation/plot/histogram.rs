//! The histogram panel: equal-width bins over the finite values, bars from zero.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{finite_range, pad_range};
use super::chart::{draw_frame, draw_note, numeric_chart};
use super::context::Context;
use super::legend::{draw_legend, legend_label, LegendEntry};
use super::palette::PALETTE;
use super::text::Sizes;
use crate::error::Result;
use crate::figure::{Panel, SeriesKind};

/// Draws a histogram of `values` in `bins` bins (0: the square root of the count), labelled
/// `label` in the legend with the count of finite values.
pub(super) fn draw_histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    label: &str,
    values: &[f64],
    bins: usize,
    sz: &Sizes,
    what: &str,
) -> Result<()> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let dropped = values.len() - finite.len();
    let bins = if bins == 0 {
        ((finite.len() as f64).sqrt().ceil() as usize).clamp(5, 100)
    } else {
        bins.min(10_000)
    };
    let data_range = finite_range(finite.iter().copied());
    // All-equal samples get one unit-wide (or 10 %-wide) bin range centred on the value.
    let (lo, hi) = match data_range {
        Some((lo, hi)) if hi - lo > lo.abs().max(hi.abs()) * 1e-12 => (lo, hi),
        Some((v, _)) => {
            let half = if v == 0.0 { 0.5 } else { v.abs() * 0.05 };
            (v - half, v + half)
        }
        None => (0.0, 1.0),
    };
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for v in &finite {
        let k = (((v - lo) / width) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let max_count = counts.iter().copied().max().unwrap_or(0);

    let (x0, x1) = match panel.x_range {
        Some(r) => r,
        None => pad_range((lo, hi), 1.0),
    };
    let (y0, y1) = match (panel.y_range, panel.log_y) {
        (Some((a, b)), true) => (a.log10(), b.log10()),
        (Some(r), false) => r,
        // Bars start at zero, so only the top gets padding: a third of the tallest bar, room
        // for a one-line legend above every bar (the legend goes to the emptiest corner).
        (None, false) => (0.0, (max_count.max(1) as f64) * 1.35),
        (None, true) => (-0.2, (max_count.max(1) as f64).log10() + 0.25),
    };
    let (mut chart, bounds) = numeric_chart(area, panel, (x0, x1), (y0, y1), sz, what)?;
    let color = PALETTE[0];
    let mut ink = Vec::new();
    for (k, &c) in counts.iter().enumerate() {
        if c == 0 {
            continue;
        }
        let top = if panel.log_y {
            (c as f64).log10()
        } else {
            c as f64
        };
        let base = if panel.log_y { bounds.y0 } else { 0.0 };
        let (a, b) = (lo + k as f64 * width, lo + (k + 1) as f64 * width);
        let (a, b) = (a.max(bounds.x0), b.min(bounds.x1));
        let (base, top) = (base.max(bounds.y0), top.min(bounds.y1));
        if a >= b || base >= top {
            continue;
        }
        chart
            .draw_series([
                Rectangle::new([(a, base), (b, top)], color.mix(0.75).filled()),
                Rectangle::new(
                    [(a, base), (b, top)],
                    ShapeStyle::from(WHITE).stroke_width(1),
                ),
            ])
            .ctx(what)?;
        ink.push(vec![
            (a, top),
            (b, top),
            (a, 0.5 * (base + top)),
            (b, 0.5 * (base + top)),
        ]);
    }
    if finite.is_empty() {
        let note = if values.is_empty() {
            "no data"
        } else {
            "no finite values"
        };
        draw_note(&chart, &bounds, note, sz, what)?;
    }
    let mut text = legend_label(label, dropped, 0);
    text.push_str(&format!(" (n = {})", finite.len()));
    let entries = [LegendEntry {
        text,
        kind: SeriesKind::Line,
        style: ShapeStyle::from(color.mix(0.75)),
        dashed: false,
        bar: true,
    }];
    let ink: Vec<&[(f64, f64)]> = ink.iter().map(Vec::as_slice).collect();
    draw_legend(&mut chart, &entries, &ink, &bounds, sz, what)?;
    draw_frame(&chart, what)
}
