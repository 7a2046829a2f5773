//! `summary.json`: every scenario's resolved parameters, poles and metrics, the shared design
//! report once, the verdicts and the analyses.

use serde::Serialize;

use super::{ConvergenceRow, Findings, GainTrace, RobustnessCheck, Study, Verdict};
use crate::error::Result;
use crate::scenario::Scenario;
use crate::sim::Metrics;
use crate::study::compare::Comparison;
use crate::summary::DesignReport;

/// One scenario in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct ScenarioSummary<'a> {
    /// File under `scenarios/`.
    pub(crate) file: &'static str,
    /// The scenario with every default filled in.
    pub(crate) scenario: &'a Scenario,
    /// The resolved desired poles `[re, im]`, rad/s.
    pub(crate) poles: Vec<[f64; 2]>,
    /// The law's name.
    pub(crate) law: &'static str,
    /// The metrics (null where undefined).
    pub(crate) metrics: &'a Metrics,
    /// Whether the run diverged.
    pub(crate) diverged: bool,
    /// When, s.
    pub(crate) diverged_at: Option<f64>,
    /// When the run ended, s.
    pub(crate) t_end: f64,
    /// Time steps executed (controller periods h).
    pub(crate) steps: usize,
    /// The design report, only where it differs from the study's (`design` at the top).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) design: Option<DesignReport>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct StudySummary<'a> {
    /// What this is.
    pub(crate) study: &'static str,
    /// flexlink's version.
    pub(crate) version: &'static str,
    /// The design shared by the figures.
    pub(crate) design: &'a DesignReport,
    /// Every scenario.
    pub(crate) scenarios: Vec<ScenarioSummary<'a>>,
    /// The verdicts.
    pub(crate) verdicts: &'a [Verdict],
    /// docs/paper-notes.md, note 10.
    pub(crate) robustness: &'a [RobustnessCheck],
    /// Note 7 (statistics; the trace is in the figure).
    pub(crate) law2_gain: &'a GainTrace,
    /// Note 11.
    pub(crate) convergence: &'a [ConvergenceRow],
    /// Note 11: exact frequencies, Hz.
    pub(crate) exact_frequencies_hz: &'a [f64],
    /// Notes 1-6, 8.
    pub(crate) findings: &'a Findings,
    /// The laws compared on Fig. 2's scenario (the numbers of `flexlink compare`'s `compare.json`).
    pub(crate) comparison: &'a Comparison,
}

/// The `summary.json` content of a study.
pub(crate) fn summary(st: &Study) -> Result<StudySummary<'_>> {
    let base = &st.base()?.scenario;
    let scenarios = st
        .runs
        .iter()
        .map(|r| {
            let s = &r.scenario;
            let same = s.arm == base.arm
                && s.motor == base.motor
                && s.model == base.model
                && s.design == base.design;
            ScenarioSummary {
                file: r.file,
                scenario: s,
                poles: r
                    .result
                    .designed
                    .surface
                    .requested_poles
                    .iter()
                    .map(|z| [z.re, z.im])
                    .collect(),
                law: r.result.law,
                metrics: &r.result.metrics,
                diverged: r.run().diverged,
                diverged_at: r.run().diverged_at,
                t_end: r.run().t_end,
                steps: r.run().samples,
                design: (!same).then(|| DesignReport::new(&r.result.designed)),
            }
        })
        .collect();
    Ok(StudySummary {
        study: "Rachidi & Bououlid Idrissi (2014), Figures 2-6",
        version: env!("CARGO_PKG_VERSION"),
        design: &st.design,
        scenarios,
        verdicts: &st.verdicts,
        robustness: &st.robustness,
        law2_gain: &st.gain,
        convergence: &st.convergence,
        exact_frequencies_hz: &st.exact_frequencies_hz,
        findings: &st.findings,
        comparison: &st.comparison.comparison,
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_study::study;
    use super::super::SCENARIOS;
    use super::*;

    #[test]
    fn every_scenario_is_listed_and_only_a_different_design_is_repeated() {
        let st = study();
        let s = summary(st).unwrap();
        let files: Vec<&str> = s.scenarios.iter().map(|r| r.file).collect();
        assert_eq!(files, SCENARIOS.iter().map(|e| e.file).collect::<Vec<_>>());
        for r in &s.scenarios {
            // Only fig4_fast_design.toml changes [design]; every other file shares Fig. 2's.
            assert_eq!(
                r.design.is_some(),
                r.file == "fig4_fast_design.toml",
                "{}",
                r.file
            );
            assert_eq!(r.poles.len(), 6, "{}", r.file);
            assert_eq!(r.diverged, r.file == "fig4.toml", "{}", r.file);
        }
        assert_eq!(s.verdicts.len(), st.verdicts.len());
        let json = serde_json::to_value(&s).unwrap();
        assert_eq!(json["design"]["n_states"], 6);
        assert!(json["robustness"].as_array().unwrap().len() == 2);
        // The traces are in the figure, not in the file.
        assert!(json["law2_gain"].get("effective").is_none());
    }
}
