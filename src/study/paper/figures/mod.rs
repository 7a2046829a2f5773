//! The study's figures, one entry each in [`FIGURES`].
//!
//! An entry holds everything about its figure: the scenario files it draws on, the paper's
//! caption and claim (for the paper's own figures), the rule for its verdict, its panels, and
//! what the report says about it (as data: paragraphs, tables, metric columns). The CLI writes
//! the figures in table order; the report renders each entry with one generic layout; the
//! verdicts in `summary.json` and on the terminal follow the same order. Adding a figure is
//! adding an entry (and the module with its three functions).

use crate::error::Result;
use crate::figure::Figure;
use crate::format::short;
use serde::Serialize;

use super::Study;

mod fig2;
mod fig3;
mod fig4;
mod fig4_designs;
mod fig5;
mod fig6;
mod fig6_gain;
mod panels;
pub(crate) mod words;

pub(crate) use panels::{ZOOM_LENGTH, ZOOM_START};

/// Whether a figure shows the paper's claim, and why, from the metrics.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// Figure file stem (`fig2`, ..., `fig4_designs`, `fig6_gain`).
    pub figure: &'static str,
    /// Whether the paper's claim holds in this run.
    pub holds: bool,
    /// One line with the key numbers (terminal summary).
    pub line: String,
    /// One sentence for the report.
    pub sentence: String,
    /// What `holds` means for this figure, in a few words (terminal summary).
    pub status: String,
}

/// What a verdict rule finds: [`Verdict`] without the words that depend only on the entry.
#[derive(Debug, Clone)]
pub(crate) struct Judgement {
    /// Whether the claim holds.
    pub(crate) holds: bool,
    /// One line with the key numbers (terminal summary).
    pub(crate) line: String,
    /// One sentence for the report (also the end of the figure's caption).
    pub(crate) sentence: String,
}

/// A figure of the paper: its caption and the claim the study checks, quoted.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PaperFigure {
    /// The caption, as printed.
    pub(crate) caption: &'static str,
    /// The claim of section 4 that the figure illustrates, quoted or closely paraphrased.
    pub(crate) claim: &'static str,
}

/// The few words that say what a verdict's `holds` means for a figure.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Status {
    /// When the rule holds.
    pub(crate) holds: &'static str,
    /// When it does not.
    pub(crate) fails: &'static str,
}

/// The status of a figure that checks a claim of the paper.
const CLAIM: Status = Status {
    holds: "shows the paper's claim",
    fails: "does NOT show the paper's claim",
};

/// A group of figures that the report shows under one heading.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Part {
    /// The heading.
    pub(crate) heading: &'static str,
    /// Paragraphs under the heading, before the first figure.
    pub(crate) intro: fn() -> Vec<String>,
}

/// Figures 2-6 of the paper.
const PAPER_FIGURES: Part = Part {
    heading: "Figures 2-6",
    intro: || {
        vec![format!(
            "Each figure is one or more scenario files under scenarios/, embedded in the binary: `flexlink simulate scenarios/fig5.toml` reproduces the run behind Fig. 5. The zoom panels show every controller period of a {} ms window from t = {} s, where the switching that the full-scale panels draw as a band becomes visible.",
            short(ZOOM_LENGTH * 1e3),
            short(ZOOM_START)
        )]
    },
};

/// The study's own figures, where a claim of the paper depends on a choice.
const CHOICES: Part = Part {
    heading: "Where a claim depends on a choice",
    intro: Vec::new,
};

/// One block of the report's text about a figure, after the figure itself.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Block {
    /// A table of text: the header and the rows (each row's first cell labels it).
    Table {
        /// Column headings.
        header: Vec<String>,
        /// The rows.
        rows: Vec<Vec<String>>,
    },
    /// The metric table of some runs: one column per run, its label and scenario file.
    Metrics(Vec<(String, &'static str)>),
}

/// What the report says about a figure besides its caption, claim and verdict.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct FigureText {
    /// Paragraphs between the heading and the verdict; `code` spans in backticks.
    pub(crate) intro: Vec<String>,
    /// Blocks after the figure.
    pub(crate) after: Vec<Block>,
}

/// Everything about one figure of the study.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FigureEntry {
    /// File stem: written as `<stem>.svg` and `<stem>.png`; the report's anchor.
    pub(crate) stem: &'static str,
    /// The report's part that shows it.
    pub(crate) part: Part,
    /// Its name in the report's summary.
    pub(crate) name: &'static str,
    /// Its heading in the report.
    pub(crate) heading: &'static str,
    /// The scenario files whose runs it draws on (figure, verdict, report text), its own first.
    pub(crate) scenarios: &'static [&'static str],
    /// The paper's caption and claim, for a figure of the paper.
    pub(crate) paper: Option<PaperFigure>,
    /// The reading note (docs/paper-notes.md) whose content the figure's section is.
    pub(crate) note: Option<u32>,
    /// What the verdict's `holds` means.
    pub(crate) status: Status,
    /// The rule for its verdict ([`FigureEntry::judge`]).
    pub(crate) rule: fn(&Study) -> Result<Judgement>,
    /// Its panels; the caption holds the study's own words, which [`FigureEntry::figure`]
    /// completes with the paper's and the verdict.
    pub(crate) panels: fn(&Study) -> Result<Figure>,
    /// What the report says about it ([`FigureEntry::text`]).
    pub(crate) words: fn(&Study) -> Result<FigureText>,
}

/// The study's figures, in the order they are written and reported.
pub(crate) const FIGURES: &[FigureEntry] = &[
    FigureEntry {
        stem: "fig2",
        part: PAPER_FIGURES,
        name: "Fig. 2",
        heading: "Fig. 2: exact model, law 1, M = 0.001",
        scenarios: &["fig2.toml"],
        paper: Some(PaperFigure {
            caption: "Figure 2. Hub Angle and Tip Deviation M=0.001 (Exact model-1st Control Law)",
            claim: "The motor angle tracks exactly the reference that is the first order system step response. The comparison between the tip deviations of both the beam and the rigid body shows that the vibration was almost canceled.",
        }),
        note: None,
        status: CLAIM,
        rule: fig2::verdict,
        panels: fig2::panels,
        words: fig2::text,
    },
    FigureEntry {
        stem: "fig3",
        part: PAPER_FIGURES,
        name: "Fig. 3",
        heading: "Fig. 3: exact model, law 1, M = 0.001, 0.1, 1",
        scenarios: &fig3::SCENARIOS,
        paper: Some(PaperFigure {
            caption: "Figure 3. Motor Voltage in the Cases M=0.001, 0.1 and 1 (Exact Model-1st Control Law)",
            claim: "We can see the obvious fact that more M increases, the chattering increases.",
        }),
        note: None,
        status: CLAIM,
        rule: fig3::verdict,
        panels: fig3::panels,
        words: fig3::text,
    },
    FigureEntry {
        stem: "fig4",
        part: PAPER_FIGURES,
        name: "Fig. 4",
        heading: "Fig. 4: perturbed plant, law 1, M = 0.001",
        scenarios: &["fig4.toml"],
        paper: Some(PaperFigure {
            caption: "Figure 4. Hub Angle in the Case M=0.001 (Uncertain Model-1st Control Law)",
            claim: "By using the first control law, changing the values of system parameters around their nominal values leads to instability.",
        }),
        note: None,
        status: CLAIM,
        rule: fig4::verdict,
        panels: fig4::panels,
        words: fig4::text,
    },
    FigureEntry {
        stem: "fig5",
        part: PAPER_FIGURES,
        name: "Fig. 5",
        heading: "Fig. 5: perturbed plant, law 1, M = 1",
        scenarios: &["fig5.toml", "fig2.toml"],
        paper: Some(PaperFigure {
            caption: "Figure 5. Motor Voltage and Hub Angle in the Case M=1 (Uncertain Model-1st Control Law)",
            claim: "To regain stability, we had to increase M but this amplifies chattering.",
        }),
        note: None,
        status: CLAIM,
        rule: fig5::verdict,
        panels: fig5::panels,
        words: fig5::text,
    },
    FigureEntry {
        stem: "fig6",
        part: PAPER_FIGURES,
        name: "Fig. 6",
        heading: "Fig. 6: perturbed plant, law 2, M = 0.001",
        scenarios: &["fig6.toml", "fig5.toml"],
        paper: Some(PaperFigure {
            // The paper prints "Figure. 6".
            caption: "Figure. 6 Motor Voltage and Hub Angle in the Case M=0.001 (Uncertain Model-2nd Control Law)",
            claim: "The dynamic response is stable and the chattering has been reduced to an acceptable level.",
        }),
        note: None,
        status: CLAIM,
        rule: fig6::verdict,
        panels: fig6::panels,
        words: fig6::text,
    },
    FigureEntry {
        stem: "fig4_designs",
        part: CHOICES,
        name: "Fig. 4 and the poles (note 10)",
        heading: "Fig. 4 depends on the poles (reading note 10)",
        scenarios: &["fig4.toml", "fig4_fast_design.toml"],
        paper: None,
        note: Some(10),
        status: Status {
            holds: "Fig. 4's instability holds only for some designs",
            fails: "the dependence on the design is NOT shown",
        },
        rule: fig4_designs::verdict,
        panels: fig4_designs::panels,
        words: fig4_designs::text,
    },
    FigureEntry {
        stem: "fig6_gain",
        part: CHOICES,
        name: "Law 2's gain (note 7)",
        heading: "Law 2 is law 1 with a state-dependent gain (reading note 7)",
        scenarios: &["fig6.toml", "fig5.toml"],
        paper: None,
        note: Some(7),
        status: Status {
            holds: "law 2's switching amplitude is this gain, not M",
            fails: "the gain identity is NOT confirmed",
        },
        rule: fig6_gain::verdict,
        panels: fig6_gain::panels,
        words: fig6_gain::text,
    },
];

impl FigureEntry {
    /// Checks that the study ran every scenario the figure draws on.
    fn check_inputs(&self, st: &Study) -> Result<()> {
        for file in self.scenarios {
            st.run(file)
                .map_err(|e| e.within(format!("figure {}", self.stem)))?;
        }
        Ok(())
    }

    /// The figure's verdict.
    pub(crate) fn judge(&self, st: &Study) -> Result<Verdict> {
        self.check_inputs(st)?;
        let j = (self.rule)(st)?;
        Ok(Verdict {
            figure: self.stem,
            holds: j.holds,
            status: if j.holds {
                self.status.holds
            } else {
                self.status.fails
            }
            .to_string(),
            line: j.line,
            sentence: j.sentence,
        })
    }

    /// The figure, its caption completed: the paper's caption and claim (if it is a figure
    /// of the paper), the study's words, and the verdict's sentence.
    pub(crate) fn figure(&self, st: &Study) -> Result<Figure> {
        self.check_inputs(st)?;
        let mut fig = (self.panels)(st)?;
        let verdict = st
            .verdict(self.stem)
            .map(|v| v.sentence.as_str())
            .unwrap_or_default();
        fig.caption = match self.paper {
            Some(p) => format!(
                "Paper: “{}”. Claim: “{}”\nHere: {} {verdict}",
                p.caption, p.claim, fig.caption
            ),
            None => format!("{} {verdict}", fig.caption),
        };
        Ok(fig)
    }

    /// What the report says about the figure.
    pub(crate) fn text(&self, st: &Study) -> Result<FigureText> {
        self.check_inputs(st)?;
        (self.words)(st)
    }
}

/// The study's figures: file stem, figure.
pub type Figures = Vec<(&'static str, Figure)>;

/// Builds every figure of the study, in the order of the table; each is written as
/// `<stem>.svg` and `<stem>.png`.
pub fn figures(st: &Study) -> Result<Figures> {
    FIGURES
        .iter()
        .map(|e| Ok((e.stem, e.figure(st)?)))
        .collect()
}

/// Every figure's verdict, in the order of the table.
pub(super) fn verdicts(st: &Study) -> Result<Vec<Verdict>> {
    FIGURES.iter().map(|e| e.judge(st)).collect()
}

#[cfg(test)]
mod tests;
