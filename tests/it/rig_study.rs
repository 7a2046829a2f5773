//! From the paper to the rig (issue 14, part 6): sweeps that run the rig's loop, and the study's
//! scenarios, verdicts and report section.

use std::path::Path;

use flexlink::pipeline::run_scenario;
use flexlink::scenario::Scenario;
use flexlink::study::sweep::{Plan, SampleRecord, Shard};
use rand::RngCore;
use rand::SeedableRng;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, "<test>").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The clamped-free two-mode design on a 3-mode clamped-free plant, read by an encoder and a
/// noisy strain gauge through a Kalman filter at 1 kHz (the plant at 10 kHz), for `extra`.
fn rig(extra: &str) -> Scenario {
    scenario(&format!(
        "[model]\nbasis = \"clamped-free\"\n[plant.model]\nmodes = 3\n\
         [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-5\n\
         [estimator]\nkind = \"kalman\"\n\
         [simulation]\nduration = 0.3\nstep = 1e-4\ncontroller_period = 1e-3\n{extra}"
    ))
}

fn bits(r: &SampleRecord) -> Vec<u64> {
    r.metrics
        .values()
        .iter()
        .map(|m| m.map_or(u64::MAX, f64::to_bits))
        .collect()
}

/// SplitMix64's first output from `x` and FNV-1a, written again from their definitions, to
/// derive the documented noise seed independently of the library.
fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[test]
fn a_rig_sweep_is_reproducible_by_seed_and_its_samples_get_their_own_noise() {
    // No random key: the noise alone makes the samples differ, so samples > 1 is allowed.
    let s = rig("[sweep]\nsamples = 3\nseed = 11\n");
    let plan = Plan::new(&s, None, None).unwrap();
    // Nothing random touches the design or the plant: both are shared, the table is not used.
    assert_eq!(plan.shared(), (true, true, false));
    let a = plan.run(Shard::ALL, None);
    let b = Plan::new(&s, None, None).unwrap().run(Shard::ALL, None);
    assert!(a.complete && a.records.len() == 3);
    assert_eq!(a.records, b.records);
    for (x, y) in a.records.iter().zip(&b.records) {
        assert_eq!(bits(x), bits(y), "sample {}", x.index);
    }
    for r in &a.records {
        assert_eq!(r.error, None, "sample {}", r.index);
        assert_eq!(r.diverged, Some(false), "sample {}", r.index);
    }
    // Two samples see different noise, so different runs.
    assert_ne!(a.records[0].metrics, a.records[1].metrics);
    assert_ne!(a.records[1].metrics, a.records[2].metrics);
    // Another sweep seed, another noise.
    let c = Plan::new(&s, None, Some(12)).unwrap().run(Shard::ALL, None);
    assert_ne!(a.records[0].metrics, c.records[0].metrics);
    // The noise seed of draw j is as documented: the first output of Xoshiro256++ seeded
    // (SplitMix64 expansion) with mix(mix(mix(seed) ^ fnv1a("sensors.seed")) ^ j), XOR the
    // scenario's own sensors.seed (0 here).
    for j in 0..3 {
        let (sample, _) = plan.sample_scenario(j).unwrap();
        let state = splitmix(splitmix(splitmix(11) ^ fnv1a("sensors.seed")) ^ j as u64);
        let expected = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(state).next_u64();
        assert_eq!(sample.sensors.unwrap().seed, expected, "draw {j}");
    }
}

#[test]
fn a_rig_sample_longer_than_the_old_cap_runs() {
    // 1300 s at 1e-4 s: 1.3e7 plant steps, beyond the 1.25e7 a rig sample was once limited to
    // when it kept nine signals a step (936 MB here). It streams them to its metrics now.
    let mut s = rig("[sweep]\nsamples = 1\n");
    s.simulation.duration = 1300.0;
    let out = Plan::new(&s, None, None).unwrap().run(Shard::ALL, None);
    let r = &out.records[0];
    assert_eq!(r.error, None);
    assert_eq!(r.diverged, Some(false));
    assert!(r.metrics.values().iter().flatten().all(|m| m.is_finite()));
}

#[test]
fn a_rig_sample_equals_flexlink_simulate_on_its_scenario() {
    // The sweep shares the design and the plant (or not, with a random sensor key) and keeps
    // no states; `run_scenario` does neither. They must agree bit for bit.
    for extra in [
        "[sweep]\nsamples = 2\nseed = 3\n[sweep.parameters]\n\"control.gain\" = { log_uniform = [1e-3, 1e-1] }\n",
        "[sweep]\nsamples = 2\nseed = 3\n[sweep.parameters]\n\"sensors.strain_noise\" = { log_uniform = [1e-7, 1e-4] }\n",
    ] {
        let plan = Plan::new(&rig(extra), None, None).unwrap();
        let random_sensor = extra.contains("sensors.");
        assert_eq!(
            plan.shared(),
            (!random_sensor, !random_sensor, false),
            "{extra}"
        );
        let out = plan.run(Shard::ALL, None);
        for r in &out.records {
            let (s, _) = plan.sample_scenario(r.index).unwrap();
            let single = run_scenario(&s).unwrap();
            assert!(single.rig.is_some());
            assert_eq!(single.metrics, r.metrics, "sample {} of {extra}", r.index);
            assert_eq!(Some(single.run.diverged), r.diverged);
            assert_eq!(single.run.diverged_at, r.diverged_at);
        }
        assert_ne!(out.records[0].metrics, out.records[1].metrics);
    }
}

#[test]
fn grid_keys_reach_the_rigs_settings() {
    // Controller period, delay, encoder counts and estimator: each grid point's samples run
    // with the values of the point, as `flexlink simulate` runs them.
    let s = rig(
        "[sweep.grid]\n\"simulation.controller_period\" = [1e-4, 1e-3]\n\"simulation.delay\" = [0, 1]\n\
         \"sensors.encoder_counts\" = [1024, 65536]\n\"estimator.kind\" = [\"kalman\", \"luenberger\"]\n",
    );
    let plan = Plan::new(&s, None, None).unwrap();
    assert_eq!(plan.meta().total_samples, 16);
    let out = plan.run(Shard::ALL, None);
    let mut distinct = Vec::new();
    for r in &out.records {
        assert_eq!(r.error, None, "sample {}", r.index);
        let (sample, _) = plan.sample_scenario(r.index).unwrap();
        // The grid value reached the scenario: point g in mixed radix, keys in alphabetical
        // order (estimator.kind, sensors.encoder_counts, controller_period, delay).
        let g = r.grid_point;
        let kind = if g / 8 == 0 { "kalman" } else { "luenberger" };
        assert_eq!(
            serde_json::to_value(sample.estimator.as_ref().unwrap().kind).unwrap(),
            kind
        );
        let counts = [1024, 65536][(g / 4) % 2];
        assert_eq!(sample.sensors.unwrap().encoder_counts, Some(counts));
        let period = [1e-4, 1e-3][(g / 2) % 2];
        assert_eq!(sample.simulation.controller_period, Some(period));
        assert_eq!(sample.simulation.delay, Some((g % 2) as u32));
        let single = run_scenario(&sample).unwrap();
        assert_eq!(single.metrics, r.metrics, "grid point {g}");
        if !distinct.contains(&bits(r)) {
            distinct.push(bits(r));
        }
    }
    // Every point is a different loop.
    assert_eq!(distinct.len(), 16);
}

#[test]
fn a_paper_scenario_becomes_a_rig_scenario_by_a_swept_sensor_key() {
    // The encoder reaches the loop through an estimator that reads it (the full-state one
    // reads the state).
    let s = scenario(
        "[simulation]\nduration = 0.2\n[sweep.grid]\n\"sensors.encoder_counts\" = [4096]\n\
         \"estimator.kind\" = [\"kalman\"]\n",
    );
    let plan = Plan::new(&s, None, None).unwrap();
    let out = plan.run(Shard::ALL, None);
    assert_eq!(out.records[0].error, None);
    let (sample, _) = plan.sample_scenario(0).unwrap();
    assert!(sample.is_rig());
    let single = run_scenario(&sample).unwrap();
    assert_eq!(single.metrics, out.records[0].metrics);
    // The quantised angle changes the run against the exact state.
    let exact = run_scenario(&scenario("[simulation]\nduration = 0.2\n")).unwrap();
    assert_ne!(exact.metrics, out.records[0].metrics);
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_sharded_rig_sweep_merges_to_what_a_single_run_writes() {
    let s = scenario(
        "[model]\nbasis = \"clamped-free\"\n[plant.model]\nmodes = 3\n\
         [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-5\n\
         [estimator]\nkind = \"kalman\"\n\
         [simulation]\nduration = 0.2\nstep = 1e-4\ncontroller_period = 1e-3\n\
         [sweep]\nsamples = 3\nseed = 5\n\
         [sweep.grid]\n\"control.law\" = [\"sign\", \"switching-gain\"]\n",
    );
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    flexlink::commands::sweep(&s, None, None, None, &full).unwrap();
    let shards: Vec<_> = (1..=2)
        .map(|k| dir.path().join(format!("shard{k}")))
        .collect();
    for (k, d) in shards.iter().enumerate() {
        let shard = Shard::parse(&format!("{}/2", k + 1)).unwrap();
        flexlink::commands::sweep(&s, None, None, Some(shard), d).unwrap();
    }
    let merged = dir.path().join("merged");
    flexlink::commands::merge(&[shards[1].clone(), shards[0].clone()], &merged).unwrap();
    for f in [
        "samples.csv",
        "summary.json",
        "shard.json",
        "histograms.svg",
    ] {
        assert!(read(&full.join(f)) == read(&merged.join(f)), "{f} differs");
    }
    // Six samples ran the rig's loop: the three draws differ, and are common to both laws.
    let rows = String::from_utf8(read(&full.join("samples.csv"))).unwrap();
    assert_eq!(rows.lines().count(), 7);
}

#[test]
fn the_papers_perturbation_runs_in_the_rigs_loop() {
    // With ideal sensors and the full state, the rig's loop is the paper's bit for bit; with
    // the paper's coefficient change too (Fig. 4's plant), it must still be.
    let base = "[simulation]\nduration = 0.5\n[control]\ngain = 1.0\n\
                [plant]\ncoefficient_change = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]\n";
    let paper = run_scenario(&scenario(base)).unwrap();
    let rig = run_scenario(&scenario(&format!("{base}[sensors]\n[estimator]\n"))).unwrap();
    assert!(paper.rig.is_none() && rig.rig.is_some());
    assert_eq!(paper.run, rig.run);
    assert_eq!(paper.metrics, rig.metrics);
    // The change is applied: the nominal plant gives another run.
    let nominal = run_scenario(&scenario(
        "[simulation]\nduration = 0.5\n[control]\ngain = 1.0\n[sensors]\n",
    ))
    .unwrap();
    assert_ne!(nominal.metrics, rig.metrics);
    // A plant of another structure has other coefficients: refused, naming the key.
    let e = Scenario::from_toml(&format!("{base}[plant.model]\nmodes = 3\n"), "f.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plant.coefficient_change") && e.contains("[plant.model] differs from [model]"),
        "{e}"
    );
}

#[test]
fn the_rig_studys_scenarios_parse_validate_and_plan() {
    use flexlink::study::rig::{rig_scenario, RIG_SCENARIOS, STUDY_ENCODER_COUNTS};
    assert_eq!(RIG_SCENARIOS.len(), 5);
    for e in RIG_SCENARIOS {
        // The embedded text is the shipped file's.
        let on_disk = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("scenarios")
                .join(e.file),
        )
        .unwrap();
        assert_eq!(on_disk, e.text, "{}", e.file);
        let s = rig_scenario(e.file).unwrap();
        assert!(s.is_rig(), "{}", e.file);
        let sensors = s.sensors.unwrap();
        assert_eq!(
            sensors.encoder_counts,
            Some(STUDY_ENCODER_COUNTS),
            "{}",
            e.file
        );
        assert!(sensors.strain_gauge, "{}", e.file);
        assert_eq!(
            serde_json::to_value(s.estimator.as_ref().unwrap().kind).unwrap(),
            "kalman",
            "{}",
            e.file
        );
        // Every grid point is a valid scenario (Plan::new applies and validates each).
        let plan = Plan::new(&s, None, None).unwrap();
        assert!(plan.meta().total_samples >= 2, "{}", e.file);
    }
    // The two designs differ only in [model]'s basis: the paper's is the printed default.
    let paper = rig_scenario("rig_paper_design.toml").unwrap();
    let corrected = rig_scenario("rig_corrected_design.toml").unwrap();
    assert_eq!(paper.model, Scenario::from_toml("", "<t>").unwrap().model);
    assert_eq!(
        serde_json::to_value(corrected.model.basis).unwrap(),
        "clamped-free"
    );
    assert_eq!(
        paper.plant_model().unwrap(),
        corrected.plant_model().unwrap()
    );
    assert_eq!(paper.plant_model().unwrap().modes, 6);
    assert!(rig_scenario("fig2.toml").is_err());
}

#[test]
fn the_rig_study_judges_every_check_from_its_runs() {
    use flexlink::study::rig::{run_rig_study, tracks, CHECKS};
    let st = run_rig_study(&mut |_| Ok(())).unwrap();
    assert_eq!(st.verdicts.len(), CHECKS.len());
    for v in &st.verdicts {
        println!(
            "[{}] {}: {}",
            if v.holds { "holds" } else { "fails" },
            v.check,
            v.line
        );
    }
    // The verdicts are the rules applied to the runs, recomputed here from the points.
    let paper = st.points("rig_paper_design.toml").unwrap();
    assert_eq!(paper.len(), 8);
    assert_eq!(st.verdicts[0].holds, paper.iter().all(|p| p.diverged));
    let corrected = st.points("rig_corrected_design.toml").unwrap();
    assert_eq!(st.verdicts[1].holds, corrected.iter().all(tracks));
    // The spillover analysis (tests/it/rig.rs) predicts the paper's design diverges on the
    // 6-mode plant and the clamped-free one tracks: the study must find both.
    assert!(st.verdicts[0].holds, "{:?}", st.verdicts[0]);
    assert!(st.verdicts[1].holds, "{:?}", st.verdicts[1]);
    // Each run is the sweep's sample, which equals `flexlink simulate` on its scenario.
    let s = flexlink::study::rig::rig_scenario("rig_corrected_design.toml").unwrap();
    let plan = Plan::new(&s, None, None).unwrap();
    let (sample, _) = plan.sample_scenario(3).unwrap();
    assert_eq!(run_scenario(&sample).unwrap().metrics, corrected[3].metrics);
}

/// Every `name.ext` the page names (a figure, summary.json, a scenario file) exists: in the
/// output directory, or under `scenarios/` in the repository.
#[test]
fn flexlink_rig_writes_its_page_which_refers_only_to_files_that_exist() {
    use flexlink::study::rig::{CHECKS, RIG_FIGURES};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rig");
    let text = flexlink::commands::rig(&out).unwrap();
    assert_eq!(
        text.lines().last().unwrap(),
        format!("report: {}", out.join("report.html").display())
    );
    let mut expected: Vec<String> = RIG_FIGURES
        .iter()
        .flat_map(|s| [format!("{s}.svg"), format!("{s}.png")])
        .collect();
    expected.extend(["report.html".to_string(), "summary.json".to_string()]);
    expected.sort();
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, expected);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(!html.contains("NaN") && !html.contains("inf "));
    for external in [
        "<script", "<link", "<img", "<iframe", "src=", "url(", "@import",
    ] {
        assert!(!html.contains(external), "not self-contained: {external}");
    }
    // Every check has its verdict paragraph, and every figure is inlined and linked.
    for c in CHECKS {
        assert!(html.contains(&escape_html(c.question)), "{}", c.id);
    }
    for s in RIG_FIGURES {
        assert!(html.contains(&format!("<figure id=\"{s}\">")), "{s}");
    }
    // The file names the page mentions.
    let mut mentioned = Vec::new();
    let bytes = html.as_bytes();
    for ext in [".svg", ".png", ".toml", ".json"] {
        let mut from = 0;
        while let Some(k) = html[from..].find(ext) {
            let end = from + k;
            let mut start = end;
            while start > 0
                && (bytes[start - 1].is_ascii_alphanumeric() || b"_-/".contains(&bytes[start - 1]))
            {
                start -= 1;
            }
            // A bare extension is a pattern in the text (`rig_*.toml`), not a file.
            let name = &html[start..end + ext.len()];
            if !name.starts_with('.') {
                mentioned.push(name.to_string());
            }
            from = end + ext.len();
        }
    }
    assert!(
        mentioned.iter().any(|m| m == "scenarios/rig_gain.toml"),
        "{mentioned:?}"
    );
    assert!(
        mentioned.iter().any(|m| m == "rig_designs.svg"),
        "{mentioned:?}"
    );
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for m in &mentioned {
        let found = out.join(m).exists() || repo.join(m).exists();
        assert!(found, "the page names {m}, which does not exist");
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["verdicts"].as_array().unwrap().len(), CHECKS.len());
    assert_eq!(summary["sweeps"].as_array().unwrap().len(), 5);
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&#39;")
}
