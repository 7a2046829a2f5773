//! Fig. 3: the exact model, law 1, M = 0.001, 0.1 and 1: the motor voltage chatters more as M
//! grows.

use super::panels::{u_panels, WithTitle, ZOOM_LENGTH, ZOOM_START};
use super::words::{hf, reproduces, run_label, tv};
use super::{Block, FigureText, Judgement};
use crate::error::Result;
use crate::figure::Figure;
use crate::format::{percent, short};

use super::super::{Study, StudyRun};

/// The three runs, in increasing M.
pub(super) const SCENARIOS: [&str; 3] = ["fig3_m0p001.toml", "fig3_m0p1.toml", "fig3_m1.toml"];

fn runs(st: &Study) -> Result<Vec<&StudyRun>> {
    SCENARIOS.iter().map(|f| st.run(f)).collect()
}

/// Holds if no run diverges and the total variation rate of u and its power fraction above
/// the chattering cutoff both grow strictly with M.
pub(super) fn verdict(st: &Study) -> Result<Judgement> {
    let r3 = runs(st)?;
    let tvs: Vec<f64> = r3.iter().map(|r| tv(r)).collect();
    let hfs: Vec<f64> = r3.iter().map(|r| hf(r)).collect();
    let gains: Vec<String> = r3.iter().map(|r| short(r.scenario.control.gain)).collect();
    let increasing = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0]);
    let holds = increasing(&tvs) && increasing(&hfs) && r3.iter().all(|r| !r.run().diverged);
    let list = |v: &[f64]| v.iter().map(|x| short(*x)).collect::<Vec<_>>().join(", ");
    let cutoff = short(r3[0].scenario.metrics.chattering_cutoff_hz);
    Ok(Judgement {
        holds,
        line: format!(
            "Fig. 3  exact model, law 1, M = {}: TV(u) {} V/s, power above {} Hz {}",
            gains.join(", "),
            list(&tvs),
            cutoff,
            hfs.iter().map(|x| percent(*x, 1)).collect::<Vec<_>>().join(", ")
        ),
        sentence: format!(
            "For M = {} the total variation of u is {} V/s and the fraction of its power above {} Hz is {}: chattering {} with M, which {} the paper's claim.",
            gains.join(", "),
            list(&tvs),
            cutoff,
            hfs.iter().map(|x| percent(*x, 2)).collect::<Vec<_>>().join(", "),
            if holds { "grows" } else { "does not grow monotonically" },
            reproduces(holds)
        ),
    })
}

/// For each M, the motor voltage over the run (left) and every sample of the zoom window
/// (right).
pub(super) fn panels(st: &Study) -> Result<Figure> {
    let mut panels = Vec::new();
    let letters = [("a", "b"), ("c", "d"), ("e", "f")];
    for (i, (r, (full_letter, zoom_letter))) in runs(st)?.into_iter().zip(letters).enumerate() {
        let label = format!("M = {}", short(r.scenario.control.gain));
        let (full, zoom) = u_panels(r, &label, i);
        panels.push(full.with_title(format!("({full_letter}) motor voltage u, {label}")));
        panels.push(zoom.with_title(format!(
            "({zoom_letter}) {label}: {} ms zoom from t = {} s",
            short(ZOOM_LENGTH * 1e3),
            short(ZOOM_START)
        )));
    }
    Ok(Figure::new(
        "Fig. 3 — Motor voltage for M = 0.001, 0.1 and 1, exact model, law 1",
        panels,
    )
    .with_columns(2)
    .with_size(1400, 1150)
    .with_caption(format!(
        "scenarios/{}; right: every controller period of a {} ms window, where the switching is visible.",
        SCENARIOS.join(", "),
        short(ZOOM_LENGTH * 1e3)
    )))
}

/// The three runs' metrics.
pub(super) fn text(st: &Study) -> Result<FigureText> {
    Ok(FigureText {
        intro: Vec::new(),
        after: vec![Block::Metrics(
            runs(st)?
                .into_iter()
                .map(|r| (run_label(r), r.file))
                .collect(),
        )],
    })
}
