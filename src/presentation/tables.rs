//! Readable text tables for the terminal.

use std::fmt::Write;

use crate::physics::{Basis, StiffnessForm};
use crate::scenario::Scenario;
use crate::summary::{DesignReport, ModelReport, RefusedDesign, RunSummary};

fn opt(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.4e}"))
}

fn pole(p: &[f64; 2]) -> String {
    if p[1] == 0.0 {
        format!("{:.4}", p[0])
    } else {
        format!(
            "{:.4} {} {:.4}i",
            p[0],
            if p[1] < 0.0 { '-' } else { '+' },
            p[1].abs()
        )
    }
}

/// The design as tables: the model (modes, poles, controllability, canonical form), then the
/// sliding surface.
pub fn design_tables(s: &Scenario, r: &DesignReport) -> String {
    let mut o = model_tables(s, &r.model);
    canonical_lines(&mut o, r);
    surface_lines(&mut o, r);
    o
}

/// The model of a design the controller was refused for, then the refusal.
pub fn refused_design_tables(s: &Scenario, r: &RefusedDesign) -> String {
    let mut o = model_tables(s, &r.model);
    let _ = writeln!(o, "\nno controller: {}", r.refusal);
    o
}

/// The name of a basis as prose.
fn basis_name(b: Basis) -> &'static str {
    match b {
        Basis::Polynomial => "polynomial basis (x/L)^(i+1)",
        Basis::ClampedFree => "clamped-free beam eigenfunctions",
    }
}

/// The name of a stiffness form as prose.
fn stiffness_name(k: StiffnessForm) -> &'static str {
    match k {
        StiffnessForm::Derived => "stiffness derived from the basis",
        StiffnessForm::AsPrinted => "stiffness as printed in eq. 9",
    }
}

/// The model: modes against the exact frequencies, poles, characteristic polynomial,
/// conditioning of M and controllability.
fn model_tables(s: &Scenario, r: &ModelReport) -> String {
    let mut o = String::new();
    let name = s.name.as_deref().unwrap_or("paper arm (Table 1)");
    let _ = writeln!(o, "flexlink design: {name}");
    let _ = writeln!(
        o,
        "model: {} modes, {}, {}, {}, {} states\n",
        s.model.modes,
        basis_name(s.model.basis),
        stiffness_name(s.model.stiffness),
        if s.model.inductance {
            "armature current as a state"
        } else {
            "armature inductance neglected (eq. 11)"
        },
        r.n_states
    );
    let _ = writeln!(
        o,
        "flexible modes (Hz)       assumed modes   exact (Euler-Bernoulli)   open-loop damping"
    );
    for (i, f) in r.natural_frequencies_hz.iter().enumerate() {
        let ex = r
            .exact_frequencies_hz
            .get(i)
            .map_or("-".into(), |v| format!("{v:.4}"));
        let z = r
            .open_loop_modes
            .get(i)
            .map_or("-".into(), |m| format!("{:.4}", m.damping));
        let _ = writeln!(
            o,
            "  mode {:<2}                {:>13.4}   {:>23}   {:>17}",
            i + 1,
            f,
            ex,
            z
        );
    }
    for (i, f) in r
        .exact_frequencies_hz
        .iter()
        .enumerate()
        .skip(r.natural_frequencies_hz.len())
    {
        let _ = writeln!(
            o,
            "  mode {:<2} (not modelled)  {:>13}   {:>23.4}",
            i + 1,
            "-",
            f
        );
    }
    let _ = writeln!(
        o,
        "\nopen-loop poles (rad/s): {}",
        r.open_loop_poles
            .iter()
            .map(pole)
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        o,
        "char. polynomial a_0..a_{}: {}",
        r.n_states - 1,
        r.char_poly
            .iter()
            .map(|a| format!("{a:.6e}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(o, "cond(M) = {:.3e}", r.mass_condition);
    let c = &r.controllability;
    let _ = writeln!(
        o,
        "controllability: rank {} of {} (staircase margin {:.2e} of the balanced pair, without units; tolerance {:.0e}; cond of normalised ctrb {})",
        c.rank,
        c.n,
        c.margin,
        c.tolerance,
        c.ctrb_condition.map_or("infinite".into(), |v| format!("{v:.2e}"))
    );
    o
}

/// The canonical form of eq. 20 and whether its route is available.
fn canonical_lines(o: &mut String, r: &DesignReport) {
    match r.canonical_condition {
        Some(c) => {
            let _ = writeln!(o, "canonical form: cond(P) = {c:.3e}");
        }
        None => {
            let _ = writeln!(
                o,
                "canonical form: P is numerically singular (cond(P) = inf)"
            );
        }
    }
    match &r.canonical_unavailable {
        Some(why) => {
            let _ = writeln!(o, "  canonical route unavailable: {why}");
        }
        None => {
            let _ = writeln!(
                o,
                "  canonical and physical routes agree to {}",
                opt(r.route_agreement)
            );
        }
    }
}

/// The sliding surface: poles asked for and achieved, the accuracy and its bound, sigma, lambda.
fn surface_lines(o: &mut String, r: &DesignReport) {
    let _ = writeln!(o, "\nsliding surface (eqs. 22-31)");
    let _ = writeln!(
        o,
        "  requested poles (rad/s): {}",
        r.requested_poles
            .iter()
            .map(pole)
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        o,
        "  achieved poles (rad/s):  {}",
        r.closed_loop_poles
            .iter()
            .map(pole)
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        o,
        "  max relative pole error: {:.3e}, within the {:.3e} double precision allows for these poles (eigenvector basis condition {:.3e})",
        r.max_pole_error, r.sensitivity_bound, r.eigenvector_condition
    );
    if let Some(sigma) = &r.sigma {
        let _ = writeln!(
            o,
            "  sigma (canonical coordinates X = P^-1 x, K2 = 1, V s per unit of X): {}",
            sigma
                .iter()
                .map(|v| format!("{v:.6e}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    } else {
        let _ = writeln!(o, "  sigma (canonical): unavailable");
    }
    let _ = writeln!(
        o,
        "  sigma_x (physical; V s/rad for theta, V s/m for q_i, V s^2/rad for theta', V s^2/m for q_i'{}): {}",
        if r.n_states % 2 == 1 { ", V s/A for i_m" } else { "" },
        r.sigma_x
            .iter()
            .map(|v| format!("{v:.6e}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(o, "  lambda: {:.6e} V/rad", r.lambda);
}

/// One line per run with the key results.
pub fn run_line(r: &RunSummary) -> String {
    let (s, m) = (r.scenario, r.metrics);
    // M is a gain of laws 1 and 2 only; the other laws' gains are in the design report.
    let gains = match (&r.design.super_twisting, &r.design.lqr) {
        (Some(st), _) => format!(
            "k1 = {}, k2 = {}",
            crate::format::written(st.k1),
            crate::format::written(st.k2)
        ),
        (None, Some(_)) => "LQR gain in summary.json".to_string(),
        (None, None) => format!("M = {} V", crate::format::written(s.control.gain)),
    };
    format!(
        "{}: law {}, {gains}, {} controller periods, {}; final error {}, max |u| {}, TV(u) {}, residual tip RMS {}\n",
        s.name.as_deref().unwrap_or("scenario"),
        r.law,
        r.steps,
        if r.diverged {
            format!(
                "DIVERGED at t = {:.4} s (the metrics are of the run up to there)",
                r.diverged_at.unwrap_or(r.t_end)
            )
        } else {
            "bounded".to_string()
        },
        with_unit(m.final_error, "rad"),
        with_unit(m.max_abs_u, "V"),
        with_unit(m.total_variation_rate, "V/s"),
        with_unit(m.residual_rms_deflection, "m"),
    )
}

/// A metric with its unit, or `-` (no unit) where it is undefined.
fn with_unit(v: Option<f64>, unit: &str) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.4e} {unit}"))
}
