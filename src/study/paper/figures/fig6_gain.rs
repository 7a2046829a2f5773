//! docs/paper-notes.md, note 7: law 2 is law 1 with a state-dependent gain. Its switching
//! amplitude `M + sum delta_(i-1) |X_i|` over the Fig. 6 run, against Fig. 5's constant M = 1.

use super::{Block, FigureText, Judgement};
use crate::error::Result;
use crate::figure::{Figure, Panel, Series};
use crate::format::pretty_list;
use crate::format::{pretty, short};

use super::super::Study;

/// Largest relative difference between the independent gain and the library's for which the
/// identity counts as confirmed: rounding in `P^-1 x` over six states, far below any
/// difference a wrong formula would give.
const MISMATCH_TOLERANCE: f64 = 1e-9;

/// Holds if the effective gain never drops below M (it equals M only where X = 0, as at the
/// start from rest), exceeds it during the run, and the independent computation matches the
/// library's `equivalent_gain`.
pub(super) fn verdict(st: &Study) -> Result<Judgement> {
    let g = &st.gain;
    let min_gain = g.effective.iter().copied().fold(f64::INFINITY, f64::min);
    let holds =
        min_gain >= g.gain && g.max > g.gain && g.max_relative_mismatch < MISMATCH_TOLERANCE;
    Ok(Judgement {
        holds,
        line: format!(
            "Law 2 gain (docs/paper-notes.md, note 7): M + sum delta|X_i| = {} V at t = 0, max {} V at {} s, {} V at the end (M = {} V; Fig. 5: {} V)",
            short(g.at_start),
            short(g.max),
            short(g.max_at),
            short(g.at_end),
            short(g.gain),
            short(g.comparison_gain)
        ),
        sentence: format!(
            "Law 2's switching amplitude M + Σ δ_(i−1)|X_i| is {} V at the start, peaks at {} V ({} times M) at t = {} s and falls to {} V at the end, never below M = {} V: it is smaller than Fig. 5's constant M = {} V because it shrinks with the state, not because law 2 switches more gently than law 1.",
            short(g.at_start),
            short(g.max),
            short(g.max / g.gain),
            short(g.max_at),
            short(g.at_end),
            short(g.gain),
            short(g.comparison_gain)
        ),
    })
}

/// The effective gain against law 1's and law 2's constant M, and its terms, on log scales.
pub(super) fn panels(st: &Study) -> Result<Figure> {
    let g = &st.gain;
    let r6 = st.run(g.file)?;
    let n_t = g.t.len();
    let mut terms = Vec::new();
    for (i, term) in g.terms.iter().enumerate() {
        // The first record is the arm at rest (X = 0), not drawable on a log axis.
        if term.iter().any(|v| *v > 1e-6 * g.max) {
            terms.push(
                Series::line(
                    format!("δ_{i}|X_{}|", i + 1),
                    g.t.iter().skip(1).copied().collect(),
                    term.iter().skip(1).copied().collect(),
                )
                .with_color(i),
            );
        }
    }
    let t_end = g.t.last().copied().unwrap_or(1.0);
    let panels = vec![
        Panel::xy(
            "(a) switching amplitude: law 2 (Fig. 6) against law 1 (Fig. 5), log scale",
            "time t [s]",
            "switching amplitude [V]",
            vec![
                Series::line(
                    "law 2: M + Σ δ_(i−1)|X_i| (Fig. 6)",
                    g.t.clone(),
                    g.effective.clone(),
                )
                .with_color(0),
                Series::line(
                    format!("law 1: M = {} V (Fig. 5)", short(g.comparison_gain)),
                    vec![0.0, t_end],
                    vec![g.comparison_gain; 2],
                )
                .with_color(5)
                .with_dashes(),
                Series::line(
                    format!("law 2's own M = {} V", short(g.gain)),
                    vec![0.0, t_end],
                    vec![g.gain; 2],
                )
                .with_color(4)
                .with_dashes(),
            ],
        )
        .with_log_y()
        // Two decades of head room above law 1's M: the legend's place, off the lines.
        .with_y_range(
            0.5 * g.gain.min(g.comparison_gain),
            300.0 * g.comparison_gain.max(g.gain),
        ),
        terms_panel(terms),
    ];
    Ok(Figure::new("Law 2 is law 1 with a state-dependent gain (reading note 7)", panels)
        .with_size(1200, 1100)
        .with_caption(format!(
            "scenarios/{}: law 2's term K X with k_i = δ_(i−1) sign(X_i s) equals (Σ δ_(i−1)|X_i|) sign(s), so u = u_eq + (M + Σ δ_(i−1)|X_i|) sign(s): law 1 with the gain of eq. 36 (δ_i = {}|a_i|; {} recorded states, one every {} ms).",
            g.file,
            short(r6.scenario.control.bound),
            n_t,
            short(r6.scenario.output.every as f64 * r6.scenario.simulation.step * 1e3),
        )))
}

/// Panel (b). Five terms cross every corner of their own range (the noisy small ones fill the
/// bottom, the large ones start at the top left), so the range gets four decades of head room
/// above the largest term: the legend's place, at the top right, where the decayed terms are
/// far below it.
fn terms_panel(terms: Vec<Series>) -> Panel {
    let (lo, hi) = terms
        .iter()
        .flat_map(|s| s.y.iter().copied())
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let panel = Panel::xy(
        "(b) the terms δ_(i−1)|X_i| of (a), X = P⁻¹x the canonical state, log scale",
        "time t [s]",
        "term [V]",
        terms,
    )
    .with_log_y();
    if lo < hi {
        panel.with_y_range(lo, 1e4 * hi)
    } else {
        panel
    }
}

/// Why law 2's amplitude is this gain; the gain's statistics and the cross-check.
pub(super) fn text(st: &Study) -> Result<FigureText> {
    let g = &st.gain;
    let bound = short(st.run(g.file)?.scenario.control.bound);
    let row = |q: String, unit: &str, value: String| vec![q, unit.to_string(), value];
    let rows = vec![
        row("law 2's M".into(), "V", pretty(g.gain)),
        row(
            format!("δ_0..δ_{} = {bound} |a_i|", g.delta.len().saturating_sub(1)),
            "—",
            pretty_list(&g.delta),
        ),
        row("gain at t = 0".into(), "V", pretty(g.at_start)),
        row(
            "largest gain".into(),
            "V",
            format!("{} at t = {} s", pretty(g.max), pretty(g.max_at)),
        ),
        row("time-average gain".into(), "V", pretty(g.mean)),
        row("gain at the end".into(), "V", pretty(g.at_end)),
        row(
            "Fig. 5's constant M (law 1)".into(),
            "V",
            pretty(g.comparison_gain),
        ),
        row(
            "independent P⁻¹ computation against the library's equivalent_gain".into(),
            "relative",
            pretty(g.max_relative_mismatch),
        ),
    ];
    Ok(FigureText {
        intro: vec![format!(
            "With k_i = δ_(i−1) sign(X_i s) (eq. 38), each term k_i X_i equals δ_(i−1)|X_i| sign(s), so law 2 (eq. 37) is u = u_eq + (M + Σ δ_(i−1)|X_i|) sign(s): exactly law 1 with the state-dependent gain of eq. 36, which the paper set out to avoid. Its discontinuity amplitude is this gain, not M = {} V. It is smaller than Fig. 5's M = {} V because it shrinks with the canonical state, not because the switching is gentler.",
            pretty(g.gain),
            pretty(g.comparison_gain)
        )],
        after: vec![Block::Table {
            header: vec!["quantity".into(), "unit".into(), "value".into()],
            rows,
        }],
    })
}
