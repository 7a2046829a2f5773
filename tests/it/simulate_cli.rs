//! `flexlink simulate` on long runs (issues 5 and 6): `--summary-only` takes the streaming
//! path and reports the same summary; Ctrl-C stops a run cleanly and writes nothing.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn simulate(scenario: &Path, out: &Path, summary_only: bool) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flexlink"));
    c.args([
        "simulate".as_ref(),
        scenario.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    if summary_only {
        c.arg("--summary-only");
    }
    c.output().unwrap()
}

/// The summary of `--summary-only` (metrics streamed, signals not kept) is the summary of the
/// full run, byte for byte, for both laws, a diverging run and a saturated actuator; and only
/// `summary.json` is written.
#[test]
fn summary_only_writes_the_same_summary() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        "[simulation]\nduration = 0.7\n",
        "[simulation]\nduration = 0.7\n[control]\nlaw = \"switching-gain\"\n[plant]\ncoefficient_change = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]\n",
        "[simulation]\nduration = 3.0\n[plant]\ncoefficient_change = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]\n",
        "[simulation]\nduration = 0.5\n[actuator]\nvoltage_limit = 0.3\n",
    ];
    let mut diverged = 0;
    for (i, text) in cases.iter().enumerate() {
        let f = dir.path().join(format!("s{i}.toml"));
        std::fs::write(&f, text).unwrap();
        let (full, short) = (
            dir.path().join(format!("full{i}")),
            dir.path().join(format!("short{i}")),
        );
        for (out, only) in [(&full, false), (&short, true)] {
            let o = simulate(&f, out, only);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let a = std::fs::read_to_string(full.join("summary.json")).unwrap();
        let b = std::fs::read_to_string(short.join("summary.json")).unwrap();
        assert_eq!(a, b, "{text}");
        assert!(full.join("timeseries.csv").exists());
        let names: Vec<_> = std::fs::read_dir(&short)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, ["summary.json"], "{text}");
        diverged += usize::from(a.contains("\"diverged\": true"));
    }
    assert_eq!(diverged, 1, "exactly one case diverges");
}

/// SIGINT during a long run: exit status 2, a message saying where the simulation stopped and
/// that nothing was written, the earlier output untouched and no staging left behind.
#[test]
fn sigint_stops_a_long_simulation_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("long.toml");
    // 5e6 steps: long enough to be interrupted, small enough for the signals' memory.
    std::fs::write(
        &f,
        "[simulation]\nduration = 50.0\nstep = 1e-5\n[output]\nevery = 100000\n",
    )
    .unwrap();
    let mut interrupted = 0;
    for summary_only in [false, true] {
        for delay_ms in [30u64, 100, 300] {
            let out = dir.path().join(format!("out-{summary_only}-{delay_ms}"));
            std::fs::create_dir_all(&out).unwrap();
            std::fs::write(out.join("summary.json"), b"earlier summary").unwrap();
            let mut c = Command::new(env!("CARGO_BIN_EXE_flexlink"));
            c.args([
                "simulate".as_ref(),
                f.as_os_str(),
                "-o".as_ref(),
                out.as_os_str(),
            ]);
            if summary_only {
                c.arg("--summary-only");
            }
            let child = c
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            std::thread::sleep(Duration::from_millis(delay_ms));
            let _ = Command::new("kill")
                .args(["-INT", &child.id().to_string()])
                .status();
            let o = child.wait_with_output().unwrap();
            let names: Vec<String> = std::fs::read_dir(&out)
                .unwrap()
                .map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect();
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(!err.contains("panicked"), "{err}");
            if o.status.success() {
                // Finished before the signal: a complete summary replaced the earlier one.
                let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
                assert!(s.trim_end().ends_with('}'), "{s}");
                continue;
            }
            interrupted += 1;
            assert_eq!(o.status.code(), Some(2), "{err}");
            assert!(
                err.contains("interrupted")
                    && err.contains("the simulation stopped at t =")
                    && err.contains("nothing was written"),
                "{err}"
            );
            // The steps done are stated, and fewer than the run's.
            assert!(err.contains("of 5000000 steps"), "{err}");
            assert_eq!(names, ["summary.json"], "{err}");
            assert_eq!(
                std::fs::read(out.join("summary.json")).unwrap(),
                b"earlier summary"
            );
        }
    }
    assert!(interrupted >= 2, "no signal arrived while a simulation ran");
}

/// The rows of the README's key table: (section, key, default, meaning). `[plant.arm]`-style
/// rows are the keys `arm`, `motor`, `model` of `[plant]`; a row of several keys is one per key;
/// `[sweep]` is a declaration for `flexlink sweep`, not a run's setting, and ends the table.
pub(crate) fn readme_keys() -> Vec<(String, String, String, String)> {
    let readme = include_str!("../../README.md");
    let start = readme
        .find("| key | unit | default | meaning |")
        .expect("the key table");
    let mut section = String::new();
    let mut section_is_rig = false;
    let mut out = Vec::new();
    for line in readme[start..].lines().skip(2) {
        if !line.starts_with('|') {
            break;
        }
        // An escaped `\|` (|a_i|) is not a cell boundary.
        let line = line.replace("\\|", "¦");
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        let key = cells[0];
        if let Some(name) = key
            .strip_prefix("**`[")
            .and_then(|k| k.strip_suffix("]`**"))
        {
            if name == "sweep" {
                break;
            }
            section = name.to_string();
            section_is_rig = cells[3].starts_with("rig:");
            continue;
        }
        for k in key.split(", ") {
            let k = k.trim_matches('`');
            let (sec, k) = match k.strip_prefix("[plant.") {
                Some(rest) => ("plant".to_string(), rest.trim_end_matches(']').to_string()),
                None => (section.clone(), k.to_string()),
            };
            let meaning = if section_is_rig {
                format!("rig: {}", cells[3])
            } else {
                cells[3].to_string()
            };
            out.push((sec, k, cells[2].to_string(), meaning));
        }
    }
    out
}

/// `summary.json` holds every resolved value: each key of the README's key table is in its
/// `scenario`, with the value the run used. Only what is off or absent by default (`-`, none,
/// off, the exact encoder) may be null, and the rig's keys in the paper's loop. The resolved
/// pole spec read back designs the poles the run reports, bit for bit; law 2's resolved bounds
/// are bound |a_i| of the reported characteristic polynomial.
#[test]
fn summary_json_holds_every_resolved_value() {
    let keys = readme_keys();
    assert!(keys.len() > 60, "the table was read: {} keys", keys.len());
    assert!(keys
        .iter()
        .any(|(s, k, ..)| s == "control.super_twisting" && k == "k1"));
    assert!(keys.iter().any(|(s, k, ..)| s == "plant" && k == "model"));
    assert!(keys
        .iter()
        .any(|(s, k, ..)| s == "sensors" && k == "tip_noise"));
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("paper", "[simulation]\nduration = 0.2\n", false),
        (
            "rig",
            "[simulation]\nduration = 0.2\n[control]\nlaw = \"switching-gain\"\n\
             [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\n\
             [estimator]\nkind = \"luenberger\"\n",
            true,
        ),
    ];
    for (name, text, rig) in cases {
        let f = dir.path().join(format!("{name}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = dir.path().join(name);
        let o = simulate(&f, &out, true);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text_json = std::fs::read_to_string(out.join("summary.json")).unwrap();
        let summary: serde_json::Value = serde_json::from_str(&text_json).unwrap();
        let scenario = &summary["scenario"];
        for (section, key, default, meaning) in &keys {
            let mut sec = scenario;
            for part in section.split('.') {
                sec = &sec[part];
            }
            let rig_key = meaning.starts_with("rig:");
            if sec.is_null() && rig_key && !rig {
                continue; // [sensors], [estimator]: absent in the paper's loop
            }
            let obj = sec
                .as_object()
                .unwrap_or_else(|| panic!("{name}: [{section}] is {sec}"));
            let v = obj
                .get(key.as_str())
                .unwrap_or_else(|| panic!("{name}: {section}.{key} is missing from {sec}"));
            let may_be_null =
                ["-", "none", "off", "exact"].contains(&default.as_str()) || (rig_key && !rig);
            assert!(
                may_be_null || !v.is_null(),
                "{name}: {section}.{key} (default {default}) is null"
            );
        }
        assert_eq!(summary["steps"], 2000, "{name}: 0.2 s at h = 1e-4 s");
        assert!(summary.get("samples").is_none(), "{name}");

        // The resolved design keys, read back, design the run's poles.
        let design = &scenario["design"];
        assert_eq!(design["shaped_modes"], serde_json::json!([1, 2]), "{name}");
        assert_eq!(
            design["mode_frequency_scale"],
            serde_json::json!([1.0, 0.25])
        );
        let spec: flexlink::control::PoleSpec = serde_json::from_value(design.clone()).unwrap();
        let s = flexlink::scenario::Scenario {
            design: spec,
            ..Default::default()
        };
        let d = flexlink::pipeline::design(&s).unwrap();
        let poles: Vec<[f64; 2]> = d
            .surface
            .requested_poles
            .iter()
            .map(|z| [z.re, z.im])
            .collect();
        assert_eq!(
            serde_json::json!(poles),
            summary["design"]["requested_poles"],
            "{name}"
        );

        if rig {
            // delta_i = bound |a_i| (eq. 34 with the paper's 40 %), a_i of eq. 20.
            let a = summary["design"]["char_poly"].as_array().unwrap();
            let delta = scenario["control"]["delta"].as_array().unwrap();
            assert_eq!(a.len(), delta.len());
            for (ai, di) in a.iter().zip(delta) {
                let (ai, di) = (ai.as_f64().unwrap(), di.as_f64().unwrap());
                assert_eq!(di, 0.4 * ai.abs(), "{di} vs {ai}");
            }
            // The observer's resolved poles, mapped by z = e^(s h), are its error poles.
            let h = scenario["simulation"]["controller_period"]
                .as_f64()
                .unwrap();
            let s_poles = scenario["estimator"]["poles"].as_array().unwrap();
            let z_poles = summary["design"]["estimator"]["error_poles"]
                .as_array()
                .unwrap();
            assert_eq!(s_poles.len(), z_poles.len());
            for (sp, zp) in s_poles.iter().zip(z_poles) {
                let (re, im) = (sp[0].as_f64().unwrap(), sp[1].as_f64().unwrap());
                let (zr, zi) = (zp[0].as_f64().unwrap(), zp[1].as_f64().unwrap());
                let m = (re * h).exp();
                assert!((m * (im * h).cos() - zr).abs() < 1e-12, "{sp} vs {zp}");
                assert!((m * (im * h).sin() - zi).abs() < 1e-12, "{sp} vs {zp}");
            }
        } else {
            let o = scenario.as_object().unwrap();
            assert!(!o.contains_key("sensors") && !o.contains_key("estimator"));
            assert!(scenario["control"]["delta"].is_null(), "law 1 has no delta");
        }
    }
}
