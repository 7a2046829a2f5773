//! The paper's study: Figures 2-6 of Rachidi and Bououlid Idrissi (2014), reproduced, checked
//! against the paper's claims, plotted and reported.
//!
//! `flexlink` with no arguments (or `flexlink paper [-o DIR]`) calls
//! [`commands::paper`](crate::commands::paper()), which runs
//! every scenario of [`SCENARIOS`], analyses the results and writes into the output directory
//! (default `out/`):
//!
//! | file | what it shows |
//! |------|---------------|
//! | `fig2.svg/png` | Fig. 2: exact model, law 1, M = 0.001: hub angle against the reference, tip position of the beam against the rigid body, tip deflection and tracking error |
//! | `fig3.svg/png` | Fig. 3: exact model, law 1: motor voltage for M = 0.001, 0.1 and 1, full run and a 5 ms zoom (every sample) |
//! | `fig4.svg/png` | Fig. 4: perturbed plant, law 1, M = 0.001: hub angle diverging, and the tracking error on a log scale |
//! | `fig5.svg/png` | Fig. 5: perturbed plant, law 1, M = 1: motor voltage (full and 5 ms zoom), hub angle, tracking error near the end |
//! | `fig6.svg/png` | Fig. 6: perturbed plant, law 2, M = 0.001: the same four panels as Fig. 5 |
//! | `fig4_designs.svg/png` | docs/paper-notes.md, note 10: Fig. 4's run for the default design (diverges) and for `mode_frequency_scale = [1.0, 0.6]` (bounded), with the roots of `c_i + Delta a_i` |
//! | `fig6_gain.svg/png` | docs/paper-notes.md, note 7: law 2's switching amplitude `M + sum delta_(i-1) abs(X_i)` over the Fig. 6 run, against Fig. 5's constant M = 1 |
//! | `compare.svg/png` | every law (1, 2, super-twisting, LQR) on Fig. 2's scenario: nominal, the paper's perturbation and the rig loop, overlaid ([`crate::study::compare`], the same as `flexlink compare scenarios/fig2.toml`) |
//! | `summary.json` | every scenario's resolved parameters, poles and metrics; the design report once; the analyses |
//! | `report.html` | one self-contained page: parameters, model, design, each figure with its metrics and a verdict, the laws compared, the reading notes |
//!
//! # Choices where the paper is silent (docs/paper-notes.md, notes 8-10)
//!
//! All are library defaults, so the scenario files only carry what differs per figure:
//! theta_c = 0.5 rad and tau = 0.5 s for the reference of eq. 17; a 5 s run at a 10 kHz
//! controller rate (h = 1e-4 s) with the plant propagated exactly (zero-order hold); the
//! integral state started so that s(0) = 0 (the reference's velocity jump would otherwise
//! leave the loop off the surface for |s(0)|/M, 4.5 s of the 5 s run at M = 0.001); the
//! desired poles `rigid = [-6, -7.5]`, `mode_damping = [0.7, 0.5]`,
//! `mode_frequency_scale = [1.0, 0.25]` (see [`crate::control::poles`]). The slow second mode
//! is deliberate: it is a design for which Fig. 4 happens. The study shows the other case too
//! (`fig4_designs`).
//!
//! # Where the paper's claims hold only in part
//!
//! - Fig. 4 (law 1 with M = 0.001 diverges under the perturbation) depends on the poles: with
//!   the switching term negligible the loop is left with the characteristic coefficients
//!   `c_i + Delta a_i`, Hurwitz for some designs and not for others (docs/paper-notes.md, note 10).
//! - Law 2 (Fig. 6) is law 1 with the state-dependent gain `M + sum delta_(i-1) |X_i|` of
//!   eq. 36 (docs/paper-notes.md, note 7): its switching amplitude is that gain, not M; it chatters less
//!   than Fig. 5 because the gain shrinks with the state (`fig6_gain`).
//!
//! # Verdicts
//!
//! Each figure gets one [`Verdict`], computed from the metrics, never written in advance: if a
//! change of defaults made Fig. 4 stop diverging, the report would say that it no longer
//! reproduces the paper. The rules:
//! - Fig. 2 holds if the run is bounded, |final error| <= 1e-4 |theta_c| and the residual tip
//!   RMS is at most 1 % of the peak deflection;
//! - Fig. 3 if the total variation rate of u and its power fraction above the chattering cutoff
//!   both grow strictly with M;
//! - Fig. 4 if the run diverged;
//! - Fig. 5 if it stayed bounded and chatters more than Fig. 2 (total variation rate);
//! - Fig. 6 if it stayed bounded and chatters less than Fig. 5 (total variation rate and
//!   high-frequency fraction);
//! - `fig4_designs` (note 10) if the default design diverges, the fast one stays bounded, and
//!   the sign of the roots' largest real part predicts both;
//! - `fig6_gain` (note 7) if the effective gain is at least M throughout, exceeds it during the
//!   run, and matches the library's `equivalent_gain` to 1e-9 (relative).
//!
//! Each figure is one entry of the study's figure table (module `figures`): its scenario
//! files, the paper's caption and claim, the rule for its verdict, its panels and the report's
//! words about it. The files are written, staged and committed by
//! [`commands::paper`](crate::commands::paper()), which also says what an interrupt keeps.

use crate::error::{Error, Result};
use crate::pipeline::{run_scenario, ScenarioRun};
use crate::scenario::Scenario;
use crate::sim::{Metrics, Run};
use crate::study::compare::{self, ComparisonRuns};
use crate::summary::DesignReport;

mod analyses;
mod figures;
mod scenarios;
mod summary;

pub(crate) use analyses::{
    ConvergenceRow, Findings, GainTrace, RobustnessCheck, CONVERGENCE_MODES,
};
pub(crate) use figures::words::change_text;
pub use figures::{figures, Figures, Verdict};
pub(crate) use figures::{Block, FigureEntry, FIGURES};
pub use scenarios::{scenario, EmbeddedScenario, SCENARIOS};
pub(crate) use summary::summary;

/// The scenario whose design the study shares (all figures but `fig4_fast_design`'s) and whose
/// parameters the report lists: Fig. 2's.
pub(crate) const BASE: &str = "fig2.toml";
/// The file stem of the comparison's figure (`compare.svg/png`, as `flexlink compare` names it).
pub const COMPARE_STEM: &str = "compare";
/// The scenario that carries the paper's perturbation of Figs. 4-6: Fig. 4's.
pub(crate) const PERTURBED: &str = "fig4.toml";

/// One scenario of the study, run.
#[derive(Debug, Clone)]
pub(crate) struct StudyRun {
    /// Its file under `scenarios/`.
    pub(crate) file: &'static str,
    /// The parsed scenario, every default filled in.
    pub(crate) scenario: Scenario,
    /// Design, run and metrics.
    pub(crate) result: ScenarioRun,
}

impl StudyRun {
    /// Sample times t_k = k h, s.
    pub(crate) fn times(&self) -> Vec<f64> {
        let r = &self.result.run;
        (0..r.theta.len()).map(|k| k as f64 * r.step).collect()
    }

    /// The run.
    pub(crate) fn run(&self) -> &Run {
        &self.result.run
    }

    /// The metrics.
    pub(crate) fn metrics(&self) -> &Metrics {
        &self.result.metrics
    }
}

/// Everything the study computed.
#[derive(Debug, Clone)]
pub struct Study {
    /// The design shared by all figures but `fig4_fast_design`.
    pub(crate) design: DesignReport,
    /// The runs, in [`SCENARIOS`] order.
    pub(crate) runs: Vec<StudyRun>,
    /// docs/paper-notes.md, note 10: default design and fast design.
    pub(crate) robustness: Vec<RobustnessCheck>,
    /// Note 7.
    pub(crate) gain: GainTrace,
    /// Note 11, both bases, 1..6 modes.
    pub(crate) convergence: Vec<ConvergenceRow>,
    /// Note 11: exact frequencies, Hz.
    pub(crate) exact_frequencies_hz: Vec<f64>,
    /// Notes 1-6, 8.
    pub(crate) findings: Findings,
    /// One per figure, in the order the figures are written.
    pub verdicts: Vec<Verdict>,
    /// Every law on Fig. 2's scenario, side by side ([`crate::study::compare`]): the report's
    /// section "The laws compared" and `compare.svg/png`.
    pub(crate) comparison: ComparisonRuns,
}

impl Study {
    /// The run of a scenario file (`"fig5.toml"` or `"fig5"`).
    pub(crate) fn run(&self, file: &str) -> Result<&StudyRun> {
        find(&self.runs, file)
    }

    /// The run of [`BASE`].
    pub(crate) fn base(&self) -> Result<&StudyRun> {
        self.run(BASE)
    }

    /// The verdict of a figure.
    pub(crate) fn verdict(&self, figure: &str) -> Option<&Verdict> {
        self.verdicts.iter().find(|v| v.figure == figure)
    }
}

fn find<'a>(runs: &'a [StudyRun], file: &str) -> Result<&'a StudyRun> {
    runs.iter()
        .find(|r| r.file == file || r.file.strip_suffix(".toml") == Some(file))
        .ok_or_else(|| Error::invalid("scenario", file, "not run by the study"))
}

/// Runs every scenario and the analyses; `progress` is told what finished after each unit of
/// work and may return an error to stop (the CLI stops on Ctrl-C).
pub fn run_study(progress: &mut dyn FnMut(&str) -> Result<()>) -> Result<Study> {
    let mut runs = Vec::with_capacity(SCENARIOS.len());
    for e in SCENARIOS {
        let scenario = scenario(e.file)?;
        let result = run_scenario(&scenario).map_err(|err| Error::Scenario {
            path: scenarios::origin(e.file),
            message: err.to_string(),
        })?;
        runs.push(StudyRun {
            file: e.file,
            scenario,
            result,
        });
        progress(e.file)?;
    }
    let design = DesignReport::new(&find(&runs, BASE)?.result.designed);
    let robustness = vec![
        analyses::robustness(find(&runs, PERTURBED)?)?,
        analyses::robustness(find(&runs, "fig4_fast_design.toml")?)?,
    ];
    let gain = analyses::gain_trace(
        find(&runs, "fig6.toml")?,
        find(&runs, "fig5.toml")?.scenario.control.gain,
    )?;
    progress("analyses (items 7 and 10)")?;
    let base = find(&runs, BASE)?;
    let (convergence, exact_frequencies_hz) = analyses::convergence(&base.scenario)?;
    let findings = analyses::findings(base)?;
    progress("model checks (items 1-6, 8, 11)")?;
    // The comparison's defaults: its Monte Carlo sample count and seed, on Fig. 2's scenario,
    // so that `flexlink compare scenarios/fig2.toml` gives the same numbers.
    let comparison = compare::compare(&base.scenario, None, None)?;
    progress("the laws compared")?;
    let mut study = Study {
        design,
        runs,
        robustness,
        gain,
        convergence,
        exact_frequencies_hz,
        findings,
        verdicts: Vec::new(),
        comparison,
    };
    study.verdicts = figures::verdicts(&study)?;
    Ok(study)
}

#[cfg(test)]
pub(crate) mod test_study;
