//! Panels that several figures share: the motor voltage with its zoom, the hub angle against
//! the reference, the tracking error near the end.

use crate::figure::{Panel, Series};
use crate::format::short;
use crate::sim::Run;

use super::super::StudyRun;

/// Start of the zoom window on u, s: mid-move, where u_eq is still large.
pub(crate) const ZOOM_START: f64 = 1.0;
/// Length of the zoom window on u, s: 5 ms, 50 controller periods, so single switching steps
/// are visible.
pub(crate) const ZOOM_LENGTH: f64 = 0.005;

pub(super) fn slice(t: &[f64], y: &[f64], lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let i0 = t.partition_point(|v| *v < lo);
    let i1 = t.partition_point(|v| *v <= hi);
    (t[i0..i1].to_vec(), y[i0..i1].to_vec())
}

pub(super) fn error(r: &Run) -> Vec<f64> {
    r.theta_ref
        .iter()
        .zip(&r.theta)
        .map(|(a, b)| a - b)
        .collect()
}

pub(super) fn u_panels(r: &StudyRun, label: &str, color: usize) -> (Panel, Panel) {
    let t = r.times();
    let u = &r.run().u;
    let full = Panel::xy(
        format!("motor voltage u, {label}"),
        "time t [s]",
        "u [V]",
        vec![Series::step(format!("u ({label})"), t.clone(), u.clone()).with_color(color)],
    );
    let (zt, zu) = slice(&t, u, ZOOM_START, ZOOM_START + ZOOM_LENGTH);
    let zoom = Panel::xy(
        format!(
            "u, {label}: {} ms zoom from t = {} s",
            short(ZOOM_LENGTH * 1e3),
            short(ZOOM_START)
        ),
        "time t [s]",
        "u [V]",
        vec![Series::step(
            format!("u ({label}), every controller period"),
            zt,
            zu.clone(),
        )
        .with_color(color)],
    )
    .with_x_range(ZOOM_START, ZOOM_START + ZOOM_LENGTH)
    .with_legend_headroom(&zu);
    (full, zoom)
}

pub(super) fn angle_panel(r: &StudyRun, title: &str) -> Panel {
    let t = r.times();
    Panel::xy(
        title,
        "time t [s]",
        "hub angle [rad]",
        vec![
            Series::line(
                "reference θ_r (eq. 17)",
                t.clone(),
                r.run().theta_ref.clone(),
            )
            .with_color(1)
            .with_dashes(),
            Series::line("hub angle θ", t, r.run().theta.clone()).with_color(0),
        ],
    )
}

pub(super) fn end_error_panel(r: &StudyRun) -> Panel {
    let t = r.times();
    let e = error(r.run());
    let end = r.run().t_end;
    let lo = (end - 1.0).max(0.0);
    let (zt, ze) = slice(&t, &e, lo, end);
    Panel::xy(
        format!(
            "tracking error near the end, t = {}..{} s",
            short(lo),
            short(end)
        ),
        "time t [s]",
        "θ_r − θ [rad]",
        vec![Series::line("θ_r − θ", zt, ze).with_color(2)],
    )
    .with_x_range(lo, end)
}

/// Replaces a panel's title (the shared panels come with a generic one).
pub(super) trait WithTitle {
    fn with_title(self, title: impl Into<String>) -> Self;
}

impl WithTitle for Panel {
    fn with_title(mut self, title: impl Into<String>) -> Self {
        self.title = title.into();
        self
    }
}
