//! The paper study (issue 4): the claims behind Figures 2-6, checked from the metrics of the
//! shipped scenarios; the figures and the report written; every shipped scenario file run
//! through the real binary.

use std::path::{Path, PathBuf};
use std::process::Command;

use flexlink::control::AnyLaw;
use flexlink::control::Controller;
use flexlink::linalg::poly::poly_roots;
use flexlink::pipeline::{build_law, design};
use flexlink::pipeline::{run_scenario, ScenarioRun};
use flexlink::scenario::Scenario;
use flexlink::study::paper::{self, SCENARIOS};

fn run(file: &str) -> ScenarioRun {
    run_scenario(&paper::scenario(file).unwrap()).unwrap()
}

fn tv(r: &ScenarioRun) -> f64 {
    r.metrics.total_variation_rate.unwrap()
}

fn hf(r: &ScenarioRun) -> f64 {
    r.metrics.high_frequency_power_fraction.unwrap()
}

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// Fig. 3: on the exact model, the chattering of law 1 grows with M, by every measure that sees
/// the switching: the total variation of u and its power above the chattering cutoff.
#[test]
fn fig3_chattering_grows_with_m() {
    let runs: Vec<ScenarioRun> = ["fig3_m0p001", "fig3_m0p1", "fig3_m1"]
        .iter()
        .map(|f| run(f))
        .collect();
    let gains: Vec<f64> = ["fig3_m0p001", "fig3_m0p1", "fig3_m1"]
        .iter()
        .map(|f| paper::scenario(f).unwrap().control.gain)
        .collect();
    assert_eq!(gains, [0.001, 0.1, 1.0]);
    for f in ["fig3_m0p001", "fig3_m0p1", "fig3_m1"] {
        assert!(
            paper::scenario(f)
                .unwrap()
                .plant
                .coefficient_change
                .is_none(),
            "{f}: exact model"
        );
    }
    for (r, m) in runs.iter().zip(&gains) {
        assert!(!r.run.diverged, "M = {m} diverged");
        // All three track: chattering is the difference, not the tracking.
        assert!(
            r.metrics.final_error.unwrap().abs() < 1e-5,
            "M = {m}: {:?}",
            r.metrics.final_error
        );
    }
    for w in runs.windows(2) {
        assert!(
            tv(&w[1]) > 5.0 * tv(&w[0]),
            "TV(u) {} -> {}",
            tv(&w[0]),
            tv(&w[1])
        );
        assert!(
            hf(&w[1]) > hf(&w[0]),
            "HF fraction {} -> {}",
            hf(&w[0]),
            hf(&w[1])
        );
    }
    // With M = 1 nearly all the power of u is switching.
    assert!(hf(&runs[2]) > 0.9, "{}", hf(&runs[2]));
}

/// Fig. 4: law 1 with M = 0.001 diverges under the paper's perturbation (default design); the
/// same run with the faster second mode of docs/paper-notes.md, note 10 stays bounded, and the roots of
/// c_i + Delta a_i predict both.
#[test]
fn fig4_diverges_with_the_default_design_and_survives_with_the_fast_one() {
    let slow = run("fig4");
    assert!(slow.run.diverged);
    let t = slow.run.diverged_at.unwrap();
    assert!((0.5..0.9).contains(&t), "diverged at {t}");

    let fast = run("fig4_fast_design");
    assert!(!fast.run.diverged);
    assert!(
        fast.metrics.final_error.unwrap().abs() < 0.01,
        "{:?}",
        fast.metrics.final_error
    );
    // It survives without sliding: M = 0.001 cannot hold the surface, the equivalent control
    // alone is stable.
    assert!(fast.metrics.sliding_fraction.unwrap() < 0.5);

    let change = paper::scenario("fig4")
        .unwrap()
        .plant
        .coefficient_change
        .unwrap();
    let max_re = |r: &ScenarioRun| {
        let s = &r.designed.surface;
        let c: Vec<f64> = s
            .desired_poly
            .iter()
            .zip(&s.char_poly)
            .zip(&change)
            .map(|((c, a), d)| c + d * a)
            .collect();
        poly_roots(&c)
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(max_re(&slow) > 0.0, "default design: {}", max_re(&slow));
    assert!(max_re(&fast) < 0.0, "fast design: {}", max_re(&fast));
}

#[test]
fn poly_roots_finds_the_roots_of_a_known_polynomial() {
    // (s + 1)(s + 2)(s^2 + 2s + 5) = s^4 + 5 s^3 + 13 s^2 + 19 s + 10: roots -1, -2, -1 +- 2i.
    let roots = poly_roots(&[10.0, 19.0, 13.0, 5.0]);
    assert_eq!(roots.len(), 4);
    for (re, im) in [(-2.0, 0.0), (-1.0, -2.0), (-1.0, 0.0), (-1.0, 2.0)] {
        let found = roots
            .iter()
            .filter(|z| (z.re - re).abs() < 1e-9 && (z.im - im).abs() < 1e-9)
            .count();
        assert_eq!(found, 1, "{re} {im:+}i in {roots:?}");
    }
}

/// Fig. 5: law 1 with M = 1 stays bounded under the same perturbation, at the price of
/// chattering (far more than Fig. 2's M = 0.001 on the exact model).
#[test]
fn fig5_law1_with_m_1_stays_bounded() {
    let r = run("fig5");
    assert!(!r.run.diverged);
    assert_eq!(r.run.samples, 50_000);
    assert_eq!(r.metrics.sliding_fraction, Some(1.0));
    assert!(
        r.metrics.final_error.unwrap().abs() < 1e-3,
        "{:?}",
        r.metrics.final_error
    );
    assert!(r.metrics.max_abs_u.unwrap() < 2.0);
    assert!(tv(&r) > 100.0 * tv(&run("fig2")));
}

/// Fig. 6: law 2 with M = 0.001 stays bounded under the perturbation and chatters less than
/// Fig. 5.
#[test]
fn fig6_law2_stays_bounded_and_chatters_less_than_fig5() {
    let r6 = run("fig6");
    let r5 = run("fig5");
    assert!(!r6.run.diverged);
    assert_eq!(r6.law, "switching-gain");
    assert!(
        r6.metrics.final_error.unwrap().abs() < 1e-5,
        "{:?}",
        r6.metrics.final_error
    );
    assert!(
        tv(&r6) < 0.1 * tv(&r5),
        "TV(u): law 2 {} vs law 1 M = 1 {}",
        tv(&r6),
        tv(&r5)
    );
    assert!(hf(&r6) < hf(&r5));
    assert!(r6.metrics.max_abs_u.unwrap() < r5.metrics.max_abs_u.unwrap());
}

fn sign(s: f64) -> f64 {
    if s > 0.0 {
        1.0
    } else if s < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// docs/paper-notes.md, note 7 on the Fig. 6 run: at every recorded state, law 2's output is
/// u_eq + g sign(s) with g = M + sum delta_(i-1) |X_i|, X = P^-1 x, delta_i = bound |a_i|; and
/// that gain is at least M everywhere and far above it during the move.
#[test]
fn law2_is_law1_with_the_gain_m_plus_sum_delta_x_in_the_fig6_run() {
    let s: Scenario = paper::scenario("fig6").unwrap();
    let r = run_scenario(&s).unwrap();
    let d = design(&s).unwrap();
    let AnyLaw::SwitchingGain(law) = build_law(&s, &d).unwrap() else {
        panic!("fig6 uses law 2");
    };
    let p_inv = d.surface.canonical.p_inv.clone().unwrap();
    let n = d.plant.n_states();
    let delta: Vec<f64> = d
        .surface
        .char_poly
        .iter()
        .map(|a| s.control.bound * a.abs())
        .collect();
    assert_eq!(law.delta(), delta.as_slice());
    let mut ctl = Controller::new(
        &d.surface,
        &d.plant.ss.a,
        d.plant.theta_dot_index(),
        s.reference,
        AnyLaw::SwitchingGain(law.clone()),
        None,
    );
    let umax = r.metrics.max_abs_u.unwrap();
    let (mut largest, mut smallest) = (0.0_f64, f64::INFINITY);
    assert!(r.run.state_index.len() > 1000);
    for (rec, &k) in r.run.state_index.iter().enumerate() {
        let x = &r.run.states[rec * n..(rec + 1) * n];
        let canonical = &p_inv * nalgebra::DVector::from_column_slice(x);
        let g = s.control.gain + (0..n).map(|i| delta[i] * canonical[i].abs()).sum::<f64>();
        assert!(
            (law.equivalent_gain(x) - g).abs() <= 1e-12 * g,
            "record {rec}"
        );
        // u_eq does not depend on the integral state, so z = 0 will do.
        let u_eq = ctl.output(k as f64 * r.run.step, x, 0.0).u_eq;
        let u = u_eq + g * sign(r.run.s[k]);
        assert!(
            (u - r.run.u[k]).abs() <= 1e-9 * umax,
            "sample {k}: {u} vs {}",
            r.run.u[k]
        );
        largest = largest.max(g);
        smallest = smallest.min(g);
    }
    assert!(smallest >= s.control.gain);
    assert!(largest > 100.0 * s.control.gain, "largest gain {largest}");
    // ... and still below Fig. 5's constant M = 1: the amplitude shrinks with the state.
    assert!(largest < paper::scenario("fig5").unwrap().control.gain);
}

const STEMS: [&str; 7] = [
    "fig2",
    "fig3",
    "fig4",
    "fig5",
    "fig6",
    "fig4_designs",
    "fig6_gain",
];

/// The study writes every figure (SVG and PNG), summary.json and report.html, and every
/// verdict, computed from the metrics, finds the paper's claim (or the note) shown.
#[test]
fn the_study_writes_every_figure_and_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let text = flexlink::commands::paper(&out).unwrap();
    assert_eq!(
        text.lines().last().unwrap(),
        format!("report: {}", out.join("report.html").display())
    );
    for stem in STEMS.iter().chain(&["compare"]) {
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.len() > 1000 && svg.contains("<svg"), "{stem}.svg");
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap();
        assert!(
            png.len() > 1000 && png.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{stem}.png"
        );
    }
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    // The study's figures, the comparison's, summary.json and report.html.
    assert_eq!(names.len(), 2 * (STEMS.len() + 1) + 2, "{names:?}");

    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(
        !html.contains("NaN") && !html.contains("inf "),
        "a non-finite number reached the report"
    );
    for external in [
        "<script", "<link", "<img", "<iframe", "src=", "url(", "@import",
    ] {
        assert!(
            !html.contains(external),
            "the report must be self-contained: {external}"
        );
    }
    let mut log = |_: &str| Ok(());
    let study = paper::run_study(&mut log).unwrap();
    let figs = paper::figures(&study).unwrap();
    assert_eq!(figs.iter().map(|(s, _)| *s).collect::<Vec<_>>(), STEMS);
    for (stem, fig) in &figs {
        let title = flexlink::presentation::report::escape(&fig.title);
        assert!(
            html.contains(&title),
            "report lacks the title of {stem}: {title}"
        );
        assert_eq!(
            html.matches(&format!("<figure id=\"{stem}\">")).count(),
            1,
            "{stem}"
        );
    }
    for v in &study.verdicts {
        assert!(v.holds, "{}: {}", v.figure, v.sentence);
        assert!(text.contains(&v.line), "summary lacks {}", v.figure);
    }

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let runs = json["scenarios"].as_array().unwrap();
    assert_eq!(runs.len(), SCENARIOS.len());
    for r in runs {
        assert!(r["metrics"]["max_abs_u"].is_number(), "{}", r["file"]);
        assert!(r["scenario"]["simulation"]["step"].is_number());
        assert!(r["poles"].as_array().unwrap().len() == 6);
    }
    assert!(json["design"]["canonical_condition"].as_f64().unwrap() > 1e8);
    let fig4 = runs.iter().find(|r| r["file"] == "fig4.toml").unwrap();
    assert_eq!(fig4["diverged"], true);

    // The laws compared: the section, and the numbers of `flexlink compare` on Fig. 2's file.
    assert_eq!(html.matches("<h2>The laws compared</h2>").count(), 1);
    let laws = json["comparison"]["laws"].as_array().unwrap();
    let names: Vec<&str> = laws.iter().map(|l| l["law"].as_str().unwrap()).collect();
    assert_eq!(names, ["sign", "switching-gain", "super-twisting", "lqr"]);
    let s = flexlink::scenario::Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/fig2.toml"
    )))
    .unwrap();
    let alone = flexlink::study::compare::compare(&s, None, None).unwrap();
    assert_eq!(
        json["comparison"],
        serde_json::to_value(&alone.comparison).unwrap(),
        "the report's comparison is flexlink compare's on scenarios/fig2.toml"
    );
    for l in &alone.comparison.laws {
        let row = format!("<th scope=\"row\">{}</th>", l.law);
        assert!(html.contains(&row), "{}", l.law);
    }
}

/// Every shipped scenario file is embedded in the study (and identical to what is embedded),
/// and runs with the real binary's `simulate`.
#[test]
fn every_shipped_scenario_file_runs_with_flexlink_simulate() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenarios_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= SCENARIOS.len());
    for e in SCENARIOS {
        let on_disk = std::fs::read_to_string(scenarios_dir().join(e.file)).unwrap();
        assert_eq!(on_disk, e.text, "{} differs from its embedded copy", e.file);
        let s = paper::scenario(e.file).unwrap();
        assert_eq!(
            s.name.as_deref(),
            e.file.strip_suffix(".toml"),
            "{}: name",
            e.file
        );
        assert!(s.description.is_some(), "{}: description", e.file);
    }
    let dir = tempfile::tempdir().unwrap();
    let mut ran = 0;
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("fig") || name.starts_with("paper_") {
            assert!(
                SCENARIOS.iter().any(|e| e.file == name),
                "{name} is shipped but not part of the paper study"
            );
        }
        let text = std::fs::read_to_string(f).unwrap();
        let table: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        if table.contains_key("sweep") {
            continue; // a sweep declaration, run by `flexlink sweep` and its tests
        }
        let out = dir.path().join(name.trim_end_matches(".toml"));
        let o = Command::new(env!("CARGO_BIN_EXE_flexlink"))
            .arg("simulate")
            .arg(f)
            .arg("-o")
            .arg(&out)
            .arg("--summary-only")
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert!(summary["metrics"].is_object(), "{name}");
        ran += 1;
    }
    assert!(ran >= SCENARIOS.len());
}

/// The embedded scenario behind a figure is the run the study reports: `flexlink simulate
/// scenarios/fig5.toml` reproduces Fig. 5's numbers exactly.
#[test]
fn simulate_reproduces_the_study_run_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .arg("simulate")
        .arg(scenarios_dir().join("fig5.toml"))
        .arg("-o")
        .arg(dir.path())
        .arg("--summary-only")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let r = run("fig5");
    assert_eq!(
        summary["metrics"]["total_variation_rate"].as_f64(),
        r.metrics.total_variation_rate
    );
    assert_eq!(
        summary["metrics"]["max_abs_u"].as_f64(),
        r.metrics.max_abs_u
    );
}
