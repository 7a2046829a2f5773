//! The laws side by side: `flexlink compare SCENARIO`.
//!
//! Each law a scenario can name runs on the same plant in three conditions, nominal (the
//! scenario's plant without `[plant]` changes), the paper's perturbation (its relative changes
//! of the canonical coefficients, eq. 34, on top of the scenario's plant) and the rig loop
//! (sensors, estimator, delay and a plant with more modes than the design, [`rig_scenario`]),
//! and in a Monte Carlo sweep of physical uncertainty through the sweep machinery (the
//! scenario's own `[sweep.parameters]` if it has them, else [`DEFAULT_PARAMETERS`]), which gives
//! each law's stability rate with its Wilson 95 % interval. The first two conditions and the
//! sweep run the paper's loop: the scenario's rig keys, if any, are used by the rig condition
//! only.
//!
//! # The rig condition
//!
//! Every law runs on the same rig: the scenario's `[sensors]`, `[estimator]` and `[plant.model]`
//! (with its `simulation.controller_period`, `delay` and `actuator.dac_resolution`) if it sets
//! any of them, else [`DEFAULT_RIG`]: a 4096-count encoder and a root strain gauge (RMS noise
//! 1e-6) read by the steady-state Kalman filter at 1 kHz (the plant propagated exactly at the
//! controller's period, `simulation.step = 1e-3`), with a one-period computation delay, on a
//! 6-mode clamped-free plant. The design is then the two-mode clamped-free model: the paper's
//! polynomial model puts its second mode at 46.4 Hz where the beam has it at 29.5 Hz, and its
//! equivalent control makes every plant with more modes diverge (spillover; the rig loop's
//! tests measure it), while the clamped-free design has both frequencies right and holds on
//! plants of 3 to 6 clamped-free modes.
//!
//! # Tuning
//!
//! The comparison is fair by construction of the defaults, and says so in its output
//! ([`TUNING`]): the three sliding-mode laws share the scenario's PI surface, so their designed
//! sliding dynamics (the rigid mode's closed-loop poles included) are the same; the LQR's default
//! weights put its slowest closed-loop pole (-6.7 1/s) next to the surface's slowest (-6 1/s),
//! the rigid mode's bandwidth. The LQR poles the run used are in the output next to the
//! surface's, so a scenario with other poles or weights shows how far it is from that match.

use serde::Serialize;

use crate::error::Result;
use crate::figure::{Figure, Panel, Series};
use crate::pipeline::{run_scenario, ScenarioRun};
use crate::scenario::{LawKind, Scenario};
use crate::sim::Metrics;
use crate::study::sweep::{GroupSummary, Plan, Shard};

/// The laws compared, in the order of the table.
pub const LAWS: [LawKind; 4] = [
    LawKind::Sign,
    LawKind::SwitchingGain,
    LawKind::SuperTwisting,
    LawKind::Lqr,
];

/// The paper's relative changes of a_0..a_5 (eq. 34), for the two-mode model.
pub const PAPER_CHANGE: [f64; 6] = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40];

/// The Monte Carlo uncertainty when the scenario declares none: payload up to 10 g, motor
/// inertia and Young's modulus within +-10 %, as `[sweep.parameters]` TOML.
pub const DEFAULT_PARAMETERS: &str = "\"plant.arm.payload_mass\" = { uniform = [0.0, 0.01] }\n\
     \"plant.motor.inertia\" = { uniform = [-0.1, 0.1], relative = true }\n\
     \"plant.arm.youngs_modulus\" = { uniform = [-0.1, 0.1], relative = true }\n";

/// Monte Carlo samples per law when neither the scenario nor the caller says.
pub const DEFAULT_SAMPLES: usize = 100;

/// The rig of the rig condition when the scenario sets none (see the
/// [module documentation](self)), as TOML merged over the scenario.
pub const DEFAULT_RIG: &str = "[model]\nbasis = \"clamped-free\"\n\
     [plant.model]\nmodes = 6\nbasis = \"clamped-free\"\n\
     [simulation]\nstep = 1e-3\ndelay = 1\n\
     [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\nseed = 1\n\
     [estimator]\nkind = \"kalman\"\n";

/// How the laws are tuned against each other (written with the results).
pub const TUNING: &str = "the sliding-mode laws (sign, switching-gain, super-twisting) share the \
     scenario's PI surface, hence the same designed sliding dynamics; the LQR's default weights put \
     its slowest closed-loop pole (-6.7 1/s) next to the surface's slowest (-6 1/s): equal rigid-mode \
     closed-loop bandwidth, to the poles reported";

/// The metrics of the table, by their names in [`Metrics`].
pub const TABLE_METRICS: [&str; 7] = [
    "iae",
    "settling_time",
    "residual_rms_deflection",
    "max_abs_u",
    "control_energy",
    "total_variation_rate",
    "high_frequency_power_fraction",
];

/// One run of one law in one condition.
#[derive(Debug, Clone, Serialize)]
pub struct ConditionResult {
    /// Whether the run diverged.
    pub diverged: bool,
    /// When, s.
    pub diverged_at: Option<f64>,
    /// The metrics (null where undefined).
    pub metrics: Metrics,
}

/// One law's results.
#[derive(Debug, Clone, Serialize)]
pub struct LawResult {
    /// The law's name.
    pub law: String,
    /// The nominal run.
    pub nominal: ConditionResult,
    /// The run with the paper's perturbation.
    pub perturbed: ConditionResult,
    /// The run in the rig loop.
    pub rig: ConditionResult,
    /// Monte Carlo runs that ran.
    pub monte_carlo_runs: usize,
    /// Of those, the ones that did not diverge.
    pub monte_carlo_stable: usize,
    /// `stable / runs`.
    pub stability_rate: Option<f64>,
    /// Wilson score 95 % interval of the rate.
    pub stability_ci95: Option<[f64; 2]>,
    /// The slowest closed-loop pole of the law's design (real part, 1/s): the surface's slowest
    /// for the sliding-mode laws, the LQR's own for the LQR.
    pub slowest_pole: f64,
}

/// Which law does best on one metric, in one condition.
#[derive(Debug, Clone, Serialize)]
pub struct Winner {
    /// `"nominal"`, `"perturbed"`, `"rig"` or `"monte-carlo"`.
    pub condition: String,
    /// The metric's name.
    pub metric: String,
    /// The best law (lowest value; highest for the stability rate), among the runs that did not
    /// diverge.
    pub law: String,
    /// Its value.
    pub value: f64,
}

/// The comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// How the laws are tuned against each other.
    pub tuning: String,
    /// The Monte Carlo samples per law.
    pub samples_per_law: usize,
    /// The Monte Carlo seed.
    pub seed: u64,
    /// The Monte Carlo parameters, as `[sweep.parameters]` TOML.
    pub parameters: String,
    /// The rig condition's setup, in words.
    pub rig: String,
    /// Per law.
    pub laws: Vec<LawResult>,
    /// Per condition and metric, the best law.
    pub winners: Vec<Winner>,
}

/// The comparison with the runs it made (for figures).
#[derive(Debug, Clone)]
pub struct ComparisonRuns {
    /// The numbers.
    pub comparison: Comparison,
    /// Per law (in [`LAWS`] order), the nominal and the perturbed run.
    pub runs: Vec<(ScenarioRun, ScenarioRun)>,
    /// Per law (in [`LAWS`] order), the run in the rig loop.
    pub rig_runs: Vec<ScenarioRun>,
}

/// The scenario without its rig keys: what the paper's loop runs.
fn paper_loop(s: &Scenario) -> Scenario {
    let mut p = s.clone();
    p.plant.model = None;
    p.sensors = None;
    p.estimator = None;
    p.simulation.controller_period = None;
    p.simulation.delay = None;
    p.actuator.dac_resolution = None;
    p
}

/// The scenario of the rig condition (see the [module documentation](self)): `s` itself if it
/// sets `[sensors]`, `[estimator]` or `[plant.model]`, else `s` with [`DEFAULT_RIG`]; without
/// the paper's perturbation, which the rig loop does not apply.
///
/// Errors: the scenario's, validated with the rig's keys.
pub fn rig_scenario(s: &Scenario) -> Result<Scenario> {
    let mut r = s.clone();
    r.plant.coefficient_change = None;
    if s.sensors.is_none() && s.estimator.is_none() && s.plant.model.is_none() {
        let rig: Scenario = Scenario::from_toml(DEFAULT_RIG, "<compare: default rig>")?;
        r.model.basis = rig.model.basis;
        r.plant.model = rig.plant.model;
        r.simulation.step = rig.simulation.step;
        r.simulation.controller_period = None;
        r.simulation.delay = rig.simulation.delay;
        r.sensors = rig.sensors;
        r.estimator = rig.estimator;
    }
    r.validate()?;
    Ok(r)
}

/// The rig condition's setup in words.
fn rig_words(r: &Scenario) -> String {
    let sensors = r.sensors.unwrap_or_default();
    let mut channels: Vec<String> = vec![match sensors.encoder_counts {
        Some(c) => format!("{c}-count encoder"),
        None => "exact hub angle".into(),
    }];
    if sensors.strain_gauge {
        channels.push(format!(
            "strain gauge (RMS noise {:e})",
            sensors.strain_noise
        ));
    }
    if sensors.tachometer {
        channels.push("tachometer".into());
    }
    if sensors.tip_sensor {
        channels.push("tip sensor".into());
    }
    let period = r.simulation.controller_period.unwrap_or(r.simulation.step);
    let modes = r
        .plant
        .model
        .as_ref()
        .and_then(|m| m.get("modes"))
        .and_then(|v| v.as_integer())
        .map_or_else(|| r.model.modes.to_string(), |m| m.to_string());
    format!(
        "{}; {} estimator; controller period {} s{}; {}-mode plant under the {}-mode {} design",
        channels.join(", "),
        r.estimator.clone().unwrap_or_default().kind.name(),
        crate::format::six_digits(period),
        if r.simulation.delay == Some(1) {
            ", one-period delay"
        } else {
            ""
        },
        modes,
        r.model.modes,
        match r.model.basis {
            crate::physics::Basis::Polynomial => "polynomial",
            crate::physics::Basis::ClampedFree => "clamped-free",
        }
    )
}

fn condition(r: &ScenarioRun) -> ConditionResult {
    ConditionResult {
        diverged: r.run.diverged,
        diverged_at: r.run.diverged_at,
        metrics: r.metrics.clone(),
    }
}

fn metric(m: &Metrics, name: &str) -> Option<f64> {
    Metrics::NAMES
        .iter()
        .position(|n| *n == name)
        .and_then(|k| m.values()[k])
}

fn slowest_pole(r: &ScenarioRun) -> f64 {
    let design = crate::summary::DesignReport::new(&r.designed).with_law(&r.built_law);
    let poles = match &design.lqr {
        Some(l) => l.closed_loop_poles_continuous.clone(),
        None => design.closed_loop_poles.clone(),
    };
    poles.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max)
}

/// Runs the comparison on scenario `s`: `samples` Monte Carlo samples per law (default: the
/// scenario's `[sweep] samples`, else [`DEFAULT_SAMPLES`]) with `seed` (default: the scenario's,
/// else 0).
///
/// Errors: the scenario's (a law that cannot be built on its design, a `[sweep]` that cannot
/// be read); a model other than the paper's six states (`model.modes` != 2, or the current
/// kept), on which the paper's perturbation is not defined.
pub fn compare(s: &Scenario, samples: Option<usize>, seed: Option<u64>) -> Result<ComparisonRuns> {
    if s.model.modes != 2 {
        return Err(crate::error::Error::invalid(
            "model.modes",
            s.model.modes,
            "must be 2 for flexlink compare: the paper's perturbation changes the coefficients a_0..a_5 of the two-mode model",
        ));
    }
    if s.model.inductance {
        return Err(crate::error::Error::invalid(
            "model.inductance",
            true,
            "must be false for flexlink compare: the paper's perturbation changes the six coefficients a_0..a_5 of the two-mode model without the current",
        ));
    }
    let paper = paper_loop(s);
    let mut base = paper.clone();
    base.plant.coefficient_change = None;
    let rig = rig_scenario(s)?;
    let mut runs = Vec::with_capacity(LAWS.len());
    let mut rig_runs = Vec::with_capacity(LAWS.len());
    for law in LAWS {
        let mut nominal = base.clone();
        nominal.control.law = law;
        let mut perturbed = paper.clone();
        perturbed.control.law = law;
        perturbed.plant.coefficient_change = Some(PAPER_CHANGE.to_vec());
        perturbed.validate()?;
        runs.push((run_scenario(&nominal)?, run_scenario(&perturbed)?));
        let mut on_rig = rig.clone();
        on_rig.control.law = law;
        rig_runs.push(run_scenario(&on_rig)?);
    }
    // The Monte Carlo sweep: the scenario's parameters (or the default ones), a grid over the laws.
    let own = s
        .sweep
        .as_ref()
        .and_then(|t| t.get("parameters"))
        .and_then(|p| p.as_table())
        .map(|p| toml::to_string(p).unwrap_or_default());
    let parameters = own.unwrap_or_else(|| DEFAULT_PARAMETERS.to_string());
    let samples = samples
        .or_else(|| {
            s.sweep
                .as_ref()
                .and_then(|t| t.get("samples"))
                .and_then(|v| v.as_integer())
                .and_then(|v| usize::try_from(v).ok())
        })
        .unwrap_or(DEFAULT_SAMPLES);
    let seed = seed
        .or_else(|| {
            s.sweep
                .as_ref()
                .and_then(|t| t.get("seed"))
                .and_then(|v| v.as_integer())
                .and_then(|v| u64::try_from(v).ok())
        })
        .unwrap_or(0);
    let laws: Vec<toml::Value> = LAWS
        .iter()
        .map(|l| toml::Value::String(l.name().into()))
        .collect();
    let mut sweep = toml::Table::new();
    sweep.insert(
        "parameters".into(),
        toml::Value::Table(toml::from_str(&parameters).map_err(|e| {
            crate::error::Error::invalid("sweep.parameters", "(table)", e.message().to_string())
        })?),
    );
    let mut grid = toml::Table::new();
    grid.insert("control.law".into(), toml::Value::Array(laws));
    sweep.insert("grid".into(), toml::Value::Table(grid));
    let mut mc = base.clone();
    mc.sweep = Some(sweep);
    let plan = Plan::new(&mc, Some(samples), Some(seed))?;
    let outcome = plan.run(Shard::ALL, None);
    let mut results = Vec::with_capacity(LAWS.len());
    for ((law, (nominal, perturbed)), on_rig) in LAWS.iter().zip(&runs).zip(&rig_runs) {
        let group = GroupSummary::of(outcome.records.iter().filter(|r| r.law == law.name()));
        results.push(LawResult {
            law: law.name().to_string(),
            nominal: condition(nominal),
            perturbed: condition(perturbed),
            rig: condition(on_rig),
            monte_carlo_runs: group.runs,
            monte_carlo_stable: group.stable,
            stability_rate: group.stability_rate,
            stability_ci95: group.stability_ci95,
            slowest_pole: slowest_pole(nominal),
        });
    }
    let winners = winners(&results);
    Ok(ComparisonRuns {
        comparison: Comparison {
            tuning: TUNING.into(),
            samples_per_law: samples,
            seed,
            parameters,
            rig: rig_words(&rig),
            laws: results,
            winners,
        },
        runs,
        rig_runs,
    })
}

/// The best law per condition and metric (lowest value among the runs that did not diverge),
/// and the best stability rate.
fn winners(results: &[LawResult]) -> Vec<Winner> {
    let mut out = Vec::new();
    for (name, pick) in [
        (
            "nominal",
            (|r: &LawResult| &r.nominal) as fn(&LawResult) -> &ConditionResult,
        ),
        ("perturbed", |r: &LawResult| &r.perturbed),
        ("rig", |r: &LawResult| &r.rig),
    ] {
        for m in TABLE_METRICS {
            let best = results
                .iter()
                .filter(|r| !pick(r).diverged)
                .filter_map(|r| metric(&pick(r).metrics, m).map(|v| (r, v)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((r, v)) = best {
                out.push(Winner {
                    condition: name.into(),
                    metric: m.into(),
                    law: r.law.clone(),
                    value: v,
                });
            }
        }
    }
    if let Some((r, v)) = results
        .iter()
        .filter_map(|r| r.stability_rate.map(|v| (r, v)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        out.push(Winner {
            condition: "monte-carlo".into(),
            metric: "stability_rate".into(),
            law: r.law.clone(),
            value: v,
        });
    }
    out
}

/// Every `k`-th sample, at most about 2000 points per series.
fn thin(t: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let k = (t.len() / 2000).max(1);
    (
        t.iter().step_by(k).copied().collect(),
        y.iter().step_by(k).copied().collect(),
    )
}

/// The runs overlaid: hub angle and voltage in each condition (nominal, the paper's
/// perturbation, the rig loop), one colour per law.
///
/// Where some runs diverge and others do not, the y-range is that of the runs that do not
/// (with a 10 % margin), so that a diverging run does not flatten the others; a diverging run
/// is drawn up to where it first leaves the axis, and a point on the axis's edge, in the law's
/// colour, marks that place.
pub fn figure(c: &ComparisonRuns) -> Figure {
    let mut panels = Vec::new();
    for (title, which) in [("nominal", 0), ("paper's perturbation", 1), ("rig loop", 2)] {
        let mut theta = Vec::new();
        let mut u = Vec::new();
        for (i, (law, ((nominal, pert), on_rig))) in
            LAWS.iter().zip(c.runs.iter().zip(&c.rig_runs)).enumerate()
        {
            let r = [nominal, pert, on_rig][which];
            let t: Vec<f64> = (0..r.run.samples).map(|k| k as f64 * r.run.step).collect();
            let (x, y) = thin(&t, &r.run.theta);
            theta.push((Series::line(law.name(), x, y).with_color(i), r.run.diverged));
            let (x, y) = thin(&t, &r.run.u);
            u.push((Series::line(law.name(), x, y).with_color(i), r.run.diverged));
        }
        panels.push(clipped(format!("hub angle, {title}"), "theta [rad]", theta));
        panels.push(clipped(format!("motor voltage, {title}"), "u [V]", u));
    }
    Figure::new("The laws compared", panels)
        .with_columns(2)
        .with_caption(format!(
            "Tuning: {TUNING}. Where a run diverges, the y-range is that of the runs that do not; a point on the edge marks where the diverging run leaves the axis."
        ))
}

/// A time panel of `series` (each with whether its run diverged), its y-range clipped to the
/// runs that did not diverge when others did (see [`figure`]).
fn clipped(title: String, y_label: &str, series: Vec<(Series, bool)>) -> Panel {
    let bounded = series
        .iter()
        .filter(|(_, diverged)| !diverged)
        .flat_map(|(s, _)| s.y.iter().copied())
        .filter(|v| v.is_finite())
        .fold(None, |r: Option<(f64, f64)>, v| match r {
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
            None => Some((v, v)),
        });
    let any_diverged = series.iter().any(|(_, d)| *d);
    let mut out: Vec<Series> = Vec::with_capacity(series.len() + 4);
    let mut marks = Vec::new();
    let range = match bounded {
        Some((lo, hi)) if any_diverged => {
            let pad = if hi > lo {
                0.1 * (hi - lo)
            } else {
                (0.1 * hi.abs()).max(1e-9)
            };
            Some((lo - pad, hi + pad))
        }
        _ => None,
    };
    for (mut s, diverged) in series {
        if let (true, Some((lo, hi))) = (diverged, range) {
            let leaves = s.y.iter().position(|y| !(lo..=hi).contains(y));
            if let Some(k) = leaves {
                let (t, y) = (s.x[k], s.y[k]);
                // The run ends at the edge: what it does past its exit (a diverging oscillation
                // that swings back through the axis) would be drawn as lines across the panel.
                s.x.truncate(k + 1);
                s.y.truncate(k + 1);
                let edge = if y < lo { lo } else { hi };
                let mut mark = Series::points(
                    format!(
                        "{} leaves the axis at t = {} s",
                        s.label,
                        crate::format::six_digits(t)
                    ),
                    vec![t],
                    vec![edge],
                );
                mark.color = s.color;
                marks.push(mark);
            }
        }
        out.push(s);
    }
    out.extend(marks);
    let panel = Panel::xy(title, "time t [s]", y_label, out);
    match range {
        Some((lo, hi)) => panel.with_y_range(lo, hi),
        None => panel,
    }
}
