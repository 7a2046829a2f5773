//! `flexlink compare` (issue 15): every law on the same plant, nominal, perturbed and in a Monte
//! Carlo sweep; the table's numbers are those of the single runs and of the sweep.

use flexlink::pipeline::run_scenario;
use flexlink::scenario::Scenario;
use flexlink::study::compare::{compare, figure, PAPER_CHANGE, TABLE_METRICS};

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, "<test>").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

#[test]
fn the_comparison_is_the_single_runs_and_the_sweep() {
    let s = scenario("[simulation]\nduration = 1.0\n");
    let c = compare(&s, Some(3), Some(5)).unwrap();
    let laws: Vec<&str> = c.comparison.laws.iter().map(|l| l.law.as_str()).collect();
    assert_eq!(laws, ["sign", "switching-gain", "super-twisting", "lqr"]);
    for (l, kind) in c.comparison.laws.iter().zip(flexlink::study::compare::LAWS) {
        let mut single = s.clone();
        single.control.law = kind;
        let nominal = run_scenario(&single).unwrap();
        assert_eq!(nominal.metrics, l.nominal.metrics, "{}", l.law);
        single.plant.coefficient_change = Some(PAPER_CHANGE.to_vec());
        let perturbed = run_scenario(&single).unwrap();
        assert_eq!(perturbed.metrics, l.perturbed.metrics, "{}", l.law);
        assert_eq!(perturbed.run.diverged, l.perturbed.diverged, "{}", l.law);
        // The rig condition is the single rig run of the same law.
        let mut on_rig = flexlink::study::compare::rig_scenario(&s).unwrap();
        on_rig.control.law = kind;
        let rig = run_scenario(&on_rig).unwrap();
        assert!(rig.rig.is_some(), "{}", l.law);
        assert_eq!(rig.metrics, l.rig.metrics, "{}", l.law);
        assert_eq!(rig.run.diverged, l.rig.diverged, "{}", l.law);
        assert_eq!(l.monte_carlo_runs, 3, "{}", l.law);
        let rate = l.stability_rate.unwrap();
        assert_eq!(rate, l.monte_carlo_stable as f64 / 3.0);
        let [lo, hi] = l.stability_ci95.unwrap();
        assert!(
            lo <= rate && rate <= hi && lo >= 0.0 && hi <= 1.0,
            "{}",
            l.law
        );
        assert!(l.slowest_pole < 0.0, "{}", l.law);
    }
    // Law 1 with M = 0.001 diverges under the paper's perturbation (Fig. 4, at 0.678 s, within
    // this 1 s run); the super-twisting law does not.
    assert!(c.comparison.laws[0].perturbed.diverged);
    assert!(!c.comparison.laws[2].perturbed.diverged);
    // Each winner is the lowest value among the runs that did not diverge.
    for w in &c.comparison.winners {
        if w.condition == "monte-carlo" {
            let best = c
                .comparison
                .laws
                .iter()
                .filter_map(|l| l.stability_rate)
                .fold(0.0, f64::max);
            assert_eq!(w.value, best);
            continue;
        }
        let k = flexlink::sim::Metrics::NAMES
            .iter()
            .position(|n| *n == w.metric)
            .unwrap();
        let best = c
            .comparison
            .laws
            .iter()
            .map(|l| match w.condition.as_str() {
                "nominal" => &l.nominal,
                "rig" => &l.rig,
                _ => &l.perturbed,
            })
            .filter(|r| !r.diverged)
            .filter_map(|r| r.metrics.values()[k])
            .fold(f64::INFINITY, f64::min);
        assert_eq!(w.value, best, "{} {}", w.condition, w.metric);
    }
    assert!(c.comparison.winners.len() >= TABLE_METRICS.len());
    assert!(c.comparison.winners.iter().any(|w| w.condition == "rig"));
    let fig = figure(&c);
    assert_eq!(fig.panels.len(), 6);
    // The perturbed hub angle: law 1 diverges, so the y-range is that of the other laws' runs
    // (which it contains, with its margin), and a point on the edge marks where law 1 leaves.
    let panel = &fig.panels[2];
    assert!(panel.title.contains("perturbation"), "{}", panel.title);
    let (lo, hi) = panel.y_range.expect("clipped");
    let theta_max = c.runs[1..]
        .iter()
        .flat_map(|(_, p)| p.run.theta.iter().copied())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        hi >= theta_max && lo <= 0.0 && hi < 2.0 * theta_max,
        "{lo} {hi} {theta_max}"
    );
    let law1 = &c.runs[0].1.run.theta;
    assert!(law1.iter().any(|v| *v > hi || *v < lo));
    let flexlink::figure::PanelKind::Xy { series } = &panel.kind else {
        panic!("an xy panel")
    };
    let mark = series
        .iter()
        .find(|s| s.label.starts_with("sign leaves the axis at t = "))
        .expect("a mark where law 1 leaves the axis");
    assert!(mark.y[0] == lo || mark.y[0] == hi);
    // Law 1's line is drawn up to its exit and no further (after it, its diverging oscillation
    // would swing back through the panel as lines across it): only its last point is outside.
    let line = series.iter().find(|s| s.label == "sign").unwrap();
    let (last, before) = line.y.split_last().unwrap();
    assert!(!(lo..=hi).contains(last), "{last}");
    assert!(before.iter().all(|y| (lo..=hi).contains(y)));
    assert_eq!(*line.x.last().unwrap(), mark.x[0]);
    // The nominal panels, where no law diverges, keep their automatic range.
    assert!(fig.panels[0].y_range.is_none());
}

#[test]
fn the_command_writes_the_table_the_json_and_the_figures() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    std::fs::write(&path, "[simulation]\nduration = 0.5\n").unwrap();
    let out = dir.path().join("out");
    let printed = flexlink::commands::compare(&path, &out, Some(2), Some(0)).unwrap();
    for f in [
        "compare.csv",
        "compare.json",
        "compare.svg",
        "compare.png",
        "compare.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 * 3);
    assert!(csv.contains("\nlqr,rig,"), "{csv}");
    assert!(csv
        .lines()
        .nth(1)
        .unwrap()
        .starts_with("sign,nominal,false,"));
    assert!(printed.stdout.contains("tuning:"), "{}", printed.stdout);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["laws"].as_array().unwrap().len(), 4);
    assert_eq!(json["samples_per_law"], 2);
    let html = std::fs::read_to_string(out.join("compare.html")).unwrap();
    assert!(
        html.contains("The laws compared") && html.contains("<svg"),
        "{html}"
    );
    assert!(html.contains("super-twisting") && html.contains("Wilson 95 % interval"));
    // The paper's perturbation needs the two-mode model: another is refused, naming the key.
    std::fs::write(&path, "[model]\nmodes = 3\n").unwrap();
    let e = flexlink::commands::compare(&path, &dir.path().join("o3"), Some(2), Some(0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("model.modes") && e.contains("two-mode"), "{e}");
}
