//! The figure of one run of a user's scenario (`flexlink simulate`, `flexlink plot`): the hub
//! angle against the reference, the tracking error, the tip deflection, the motor voltage with a
//! zoom on single controller periods, and the sliding variable.

use std::collections::VecDeque;

use super::envelope::Envelope;
use crate::error::Result;
use crate::figure::{Figure, Panel, Series};
use crate::format::short;
use crate::sim::engine::Block;

/// Controller periods shown in the zoom on u: enough to see single switching steps.
pub const ZOOM_PERIODS: usize = 50;
/// Where the zoom on u starts, as a fraction of the run: early in the move, where the
/// equivalent control is still large (the paper's zoom is at 1 s of 5 s).
pub const ZOOM_AT: f64 = 0.2;

/// Samples the zoom keeps: those of one window of [`ZOOM_PERIODS`] periods, ends included.
const ZOOM_SAMPLES: usize = ZOOM_PERIODS + 2;

/// What the figure of a run draws, gathered sample by sample in fixed memory: each signal's
/// min/max [`Envelope`] and the samples of the zoom on u. Fed from a run's [`Block`]s as it
/// proceeds (`flexlink simulate`) or from the rows of its `timeseries.csv` (`flexlink plot`):
/// the same samples give the same figure, bit for bit.
///
/// The zoom on u covers [`ZOOM_PERIODS`] controller periods from [`ZOOM_AT`] of the planned
/// run (or [`ZOOM_PERIODS`] before the planned end, if that is earlier); a run that ends
/// before that window does (it diverged) is zoomed on its last [`ZOOM_PERIODS`] periods
/// instead, and a run shorter than two windows has no zoom.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPlot {
    step: f64,
    count: usize,
    times: [f64; 2],
    last_t: f64,
    theta_ref: Envelope,
    theta: Envelope,
    error: Envelope,
    deflection: Envelope,
    u: Envelope,
    s: Envelope,
    zoom: Zoom,
    rig: Option<RigPlot>,
}

/// The rig's signals as the figure draws them: what its controller saw, and the simulated
/// arm's length, which gives the true tip `L θ + deflection` beside its estimate.
#[derive(Debug, Clone, PartialEq)]
struct RigPlot {
    length: f64,
    theta_measured: Envelope,
    theta_hat: Envelope,
    tip: Envelope,
    tip_hat: Envelope,
}

/// The samples of u in the zoom's window: those of the planned window, and the last ones
/// seen, for a run that ends before it.
#[derive(Debug, Clone, PartialEq)]
struct Zoom {
    /// Length of the window, s.
    len: f64,
    planned: Option<(f64, f64)>,
    inside: Vec<(f64, f64)>,
    last: VecDeque<(f64, f64)>,
}

/// The zoom window `[t0, t0 + len]` of a run whose last sample is at `end`, inside the run;
/// `None` for a run too short to zoom into.
fn zoom_window(end: f64, len: f64) -> Option<(f64, f64)> {
    if !(len > 0.0 && end > 2.0 * len) {
        return None;
    }
    let t0 = (ZOOM_AT * end).min(end - len);
    Some((t0, t0 + len))
}

impl Zoom {
    fn new(len: f64, planned_end: f64) -> Self {
        Self {
            len,
            planned: zoom_window(planned_end, len),
            inside: Vec::with_capacity(ZOOM_SAMPLES),
            last: VecDeque::with_capacity(ZOOM_SAMPLES),
        }
    }

    #[inline]
    fn push(&mut self, t: f64, u: f64) {
        if let Some((lo, hi)) = self.planned {
            if t >= lo && t <= hi && self.inside.len() < ZOOM_SAMPLES {
                self.inside.push((t, u));
            }
        }
        if self.last.len() == ZOOM_SAMPLES {
            self.last.pop_front();
        }
        self.last.push_back((t, u));
    }

    /// The window and its samples, for a run whose last sample is at `end`.
    fn window(&self, end: f64) -> Option<(f64, f64, Vec<f64>, Vec<f64>)> {
        let split = |v: &mut dyn Iterator<Item = &(f64, f64)>| -> (Vec<f64>, Vec<f64>) {
            v.map(|&(t, u)| (t, u)).unzip()
        };
        match self.planned {
            Some((lo, hi)) if end >= hi => {
                let (t, u) = split(&mut self.inside.iter());
                Some((lo, hi, t, u))
            }
            _ => {
                let (lo, hi) = (end - self.len, end);
                zoom_window(end, self.len)?;
                let (t, u) = split(&mut self.last.iter().filter(|(t, _)| *t >= lo && *t <= hi));
                Some((lo, hi, t, u))
            }
        }
    }
}

impl RunPlot {
    /// An empty plot of a run with controller period (or plant step) `step`, s, planned for
    /// `samples` samples; `rig_length` is the simulated arm's length, m, for a rig run (whose
    /// figure adds the rig's signals).
    pub fn new(step: f64, samples: usize, rig_length: Option<f64>) -> Self {
        let planned_end = samples.saturating_sub(1) as f64 * step;
        Self {
            step,
            count: 0,
            times: [f64::NAN; 2],
            last_t: f64::NAN,
            theta_ref: Envelope::new(),
            theta: Envelope::new(),
            error: Envelope::new(),
            deflection: Envelope::new(),
            u: Envelope::new(),
            s: Envelope::new(),
            zoom: Zoom::new(ZOOM_PERIODS as f64 * step, planned_end),
            rig: rig_length.map(|length| RigPlot {
                length,
                theta_measured: Envelope::new(),
                theta_hat: Envelope::new(),
                tip: Envelope::new(),
                tip_hat: Envelope::new(),
            }),
        }
    }

    /// Whether it draws the rig's signals.
    pub fn is_rig(&self) -> bool {
        self.rig.is_some()
    }

    /// Number of samples fed.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether no sample was fed.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The next sample, at time `t`: `theta, theta_ref, deflection, u, s`, and for a rig run
    /// the encoder's angle, the estimated angle and the estimated tip (ignored otherwise).
    #[inline]
    pub fn push(&mut self, t: f64, v: [f64; 5], rig: Option<[f64; 3]>) {
        let [theta, theta_ref, deflection, u, s] = v;
        if self.count < 2 {
            self.times[self.count] = t;
        }
        self.count += 1;
        self.last_t = t;
        self.theta_ref.push(t, theta_ref);
        self.theta.push(t, theta);
        self.error.push(t, theta_ref - theta);
        self.deflection.push(t, deflection);
        self.u.push(t, u);
        self.s.push(t, s);
        self.zoom.push(t, u);
        if let (Some(r), Some([measured, theta_hat, tip_hat])) = (&mut self.rig, rig) {
            r.theta_measured.push(t, measured);
            r.theta_hat.push(t, theta_hat);
            r.tip.push(t, r.length * theta + deflection);
            r.tip_hat.push(t, tip_hat);
        }
    }

    /// Every sample of a run's block, at `t_k = k h`.
    ///
    /// Errors: a block that does not pass [`Block::check`].
    pub fn push_block(&mut self, b: &Block) -> Result<()> {
        b.check()?;
        let rig = !b.rig[0].is_empty();
        for i in 0..b.len() {
            let t = (b.start + i) as f64 * self.step;
            let v = [b.theta[i], b.theta_ref[i], b.deflection[i], b.u[i], b.s[i]];
            let r = rig.then(|| [b.rig[0][i], b.rig[2][i], b.rig[3][i]]);
            self.push(t, v, r);
        }
        Ok(())
    }

    /// The capacities of every buffer it holds, fixed when it is made (a test checks that a
    /// run of any length leaves them as they were).
    pub fn capacities(&self) -> Vec<usize> {
        let mut c: Vec<usize> = [
            &self.theta_ref,
            &self.theta,
            &self.error,
            &self.deflection,
            &self.u,
            &self.s,
        ]
        .iter()
        .map(|e| e.capacity())
        .collect();
        if let Some(r) = &self.rig {
            c.extend(
                [&r.theta_measured, &r.theta_hat, &r.tip, &r.tip_hat]
                    .iter()
                    .map(|e| e.capacity()),
            );
        }
        c.push(self.zoom.inside.capacity());
        c.push(self.zoom.last.capacity());
        c
    }

    /// The figure: six panels in two columns (eight for a rig run). `title` names the run.
    pub fn figure(&self, title: &str) -> Result<Figure> {
        let line = |label: &str, e: &Envelope| {
            let (x, y) = e.points();
            Series::line(label, x, y)
        };
        let step = |label: &str, e: &Envelope| {
            let (x, y) = e.points();
            Series::step(label, x, y)
        };
        let mut panels = vec![
            Panel::xy(
                "hub angle θ against the reference θ_r",
                "time t [s]",
                "hub angle [rad]",
                vec![
                    line("reference θ_r", &self.theta_ref)
                        .with_color(1)
                        .with_dashes(),
                    line("hub angle θ", &self.theta).with_color(0),
                ],
            ),
            Panel::xy(
                "tracking error θ_r − θ",
                "time t [s]",
                "θ_r − θ [rad]",
                vec![line("θ_r − θ", &self.error).with_color(2)],
            ),
            Panel::xy(
                "tip deflection relative to the rigid body",
                "time t [s]",
                "deflection [m]",
                vec![line("tip deflection", &self.deflection).with_color(3)],
            ),
            Panel::xy(
                "motor voltage u",
                "time t [s]",
                "u [V]",
                vec![step("u", &self.u).with_color(0)],
            ),
        ];
        if self.count > 0 {
            if let Some((lo, hi, zt, zu)) = self.zoom.window(self.last_t) {
                panels.push(
                    Panel::xy(
                        format!(
                            "u: {ZOOM_PERIODS} controller periods from t = {} s",
                            short(lo)
                        ),
                        "time t [s]",
                        "u [V]",
                        vec![Series::step("u, every recorded point", zt, zu.clone()).with_color(0)],
                    )
                    .with_x_range(lo, hi)
                    .with_legend_headroom(&zu),
                );
            }
        }
        if let Some(rig) = &self.rig {
            panels.push(Panel::xy(
                "hub angle: the truth, the encoder and the estimate",
                "time t [s]",
                "hub angle [rad]",
                vec![
                    line("hub angle θ", &self.theta).with_color(0),
                    step("encoder", &rig.theta_measured).with_color(5),
                    line("estimate", &rig.theta_hat).with_color(1).with_dashes(),
                ],
            ));
            panels.push(Panel::xy(
                "tip position: the truth and the estimate",
                "time t [s]",
                "tip position [m]",
                vec![
                    line("tip", &rig.tip).with_color(3),
                    line("estimate", &rig.tip_hat).with_color(1).with_dashes(),
                ],
            ));
        }
        panels.push(Panel::xy(
            "sliding variable s (eq. 23)",
            "time t [s]",
            // sigma_x b = 1 (eq. 29) makes u's coefficient in s' one, so s is in V s.
            "s [V s]",
            vec![line("s", &self.s).with_color(4)],
        ));
        Ok(Figure::new(title, panels)
            .with_columns(2)
            .with_caption(self.caption()))
    }

    /// How many samples the figure draws and how far apart, against the controller period.
    fn caption(&self) -> String {
        let h = self.step;
        let [t0, t1] = self.times;
        if self.count >= 2 && (t1 - t0 - h).abs() > 1e-9 * h {
            format!(
                "{} recorded points, {} s apart (the controller period h is {} s).",
                self.count,
                short(t1 - t0),
                short(h)
            )
        } else {
            format!(
                "{} recorded points, one per controller period h = {} s.",
                self.count,
                short(h)
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plot of `n` samples at `h` planned for `planned`, fed `theta = sin t`,
    /// `theta_ref = cos t`, a switching u, s = 1.
    fn plot(n: usize, planned: usize, h: f64, rig: Option<f64>) -> RunPlot {
        let mut p = RunPlot::new(h, planned, rig);
        for k in 0..n {
            let t = k as f64 * h;
            let v = [t.sin(), t.cos(), 0.0, (100.0 * t).sin().signum(), 1.0];
            p.push(t, v, Some([t.sin(), t.sin(), t.sin()]));
        }
        p
    }

    #[test]
    fn a_long_run_has_six_panels_with_the_zoom_inside_the_run() {
        let h = 1e-3;
        let f = plot(5000, 5000, h, None).figure("run").unwrap();
        assert_eq!(f.panels.len(), 6);
        let (lo, hi) = f.panels[4].x_range.unwrap();
        assert!((hi - lo - ZOOM_PERIODS as f64 * h).abs() < 1e-12);
        assert!(lo >= 0.0 && hi <= 4.999 + 1e-12);
        assert!((lo - ZOOM_AT * 4.999).abs() < 1e-12);
        // Every sample of the window, and none outside it.
        let crate::figure::PanelKind::Xy { series } = &f.panels[4].kind else {
            panic!("the zoom is an x-y panel");
        };
        let t = &series[0].x;
        assert!(t.iter().all(|t| *t >= lo && *t <= hi));
        assert!(
            t.len() == ZOOM_PERIODS || t.len() == ZOOM_PERIODS + 1,
            "{}",
            t.len()
        );
    }

    #[test]
    fn a_run_that_ends_before_the_zoom_is_zoomed_on_its_last_periods() {
        let h = 1e-3;
        // Planned for 5000 samples (zoom at about 1 s), stopped at 0.5 s.
        let f = plot(500, 5000, h, None).figure("run").unwrap();
        let (lo, hi) = f.panels[4].x_range.unwrap();
        assert!((hi - 0.499).abs() < 1e-12 && (hi - lo - ZOOM_PERIODS as f64 * h).abs() < 1e-12);
        let crate::figure::PanelKind::Xy { series } = &f.panels[4].kind else {
            panic!("the zoom is an x-y panel");
        };
        assert_eq!(*series[0].x.last().unwrap(), 499.0 * h);
        assert!(series[0].x.iter().all(|t| *t >= lo - 1e-15));
    }

    #[test]
    fn a_run_shorter_than_two_zoom_windows_has_no_zoom() {
        let h = 1e-3;
        let f = plot(60, 60, h, None).figure("run").unwrap();
        assert_eq!(f.panels.len(), 5);
        assert!(f.panels.iter().all(|p| p.x_range.is_none()));
    }

    /// The buffers are sized when the plot is made: a run 400 times longer than the
    /// envelopes' buckets leaves every capacity as it was.
    #[test]
    fn the_plot_of_a_long_run_keeps_its_memory() {
        let before = RunPlot::new(1e-4, 1_000_000, Some(0.5)).capacities();
        let p = plot(640_000, 1_000_000, 1e-4, Some(0.5));
        assert_eq!(p.capacities(), before);
        let f = p.figure("run").unwrap();
        for panel in &f.panels {
            let crate::figure::PanelKind::Xy { series } = &panel.kind else {
                panic!("x-y panels");
            };
            for s in series {
                assert!(s.x.len() <= 3 * super::super::envelope::MAX_BUCKETS + 2);
            }
        }
    }

    #[test]
    fn a_rig_run_adds_the_measured_and_estimated_signals() {
        let h = 1e-3;
        let p = plot(1000, 1000, h, Some(0.5));
        let f = p.figure("run").unwrap();
        assert_eq!(f.panels.len(), 8);
        // The true tip is L θ + deflection (here 0.5 θ, the deflection being 0).
        let crate::figure::PanelKind::Xy { series } = &f.panels[6].kind else {
            panic!("the tip panel is an x-y panel");
        };
        let (t, tip) = (&series[0].x, &series[0].y);
        assert_eq!(t.len(), 1000, "a short run is drawn whole");
        assert!(t.iter().zip(tip).all(|(t, p)| *p == 0.5 * t.sin()));
        // Without a length, the rig's signals are not drawn.
        assert_eq!(
            plot(1000, 1000, h, None)
                .figure("run")
                .unwrap()
                .panels
                .len(),
            6
        );
    }

    #[test]
    fn an_empty_plot_draws_panels_without_zoom() {
        let f = RunPlot::new(1e-3, 100, None).figure("run").unwrap();
        assert_eq!(f.panels.len(), 5);
    }
}
