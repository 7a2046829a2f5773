//! Bad input (issue 6): every file in `tests/bad_scenarios/` is refused with a clear message and
//! exit status 2, never a panic, and a failed run leaves earlier results alone.
//!
//! Each corpus file starts with `# expect: a | b | c`: fragments the message must contain; an
//! optional second line `# not: d | e` lists fragments it must not contain.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn flexlink(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .output()
        .unwrap()
}

fn corpus() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenarios");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_bad_scenario_is_refused_clearly() {
    let files = corpus();
    assert!(files.len() >= 30, "corpus has {} files", files.len());
    let out_dir = tempfile::tempdir().unwrap();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect: Vec<&str> = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{} has no `# expect:` line", f.display()))
            .split(" | ")
            .collect();
        for cmd in ["design", "simulate"] {
            let mut args: Vec<&std::ffi::OsStr> = vec![cmd.as_ref(), f.as_os_str()];
            if cmd == "simulate" {
                args.extend([
                    std::ffi::OsStr::new("-o"),
                    out_dir.path().as_os_str(),
                    "--summary-only".as_ref(),
                ]);
            }
            let out = flexlink(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            let name = f.file_name().unwrap().to_string_lossy();
            assert_eq!(
                out.status.code(),
                Some(2),
                "{name} ({cmd}): status {:?}, stderr {err}",
                out.status
            );
            assert!(!err.contains("panicked"), "{name} ({cmd}) panicked: {err}");
            assert!(
                err.contains(&*name),
                "{name} ({cmd}): the message does not name the file: {err}"
            );
            for e in &expect {
                assert!(err.contains(e), "{name} ({cmd}): expected `{e}` in: {err}");
            }
            // `# not: a | b` on the second line: fragments (keys the user never wrote) the
            // message must not contain.
            let not = text.lines().nth(1).and_then(|l| l.strip_prefix("# not: "));
            for e in not.into_iter().flat_map(|l| l.split(" | ")) {
                assert!(!err.contains(e), "{name} ({cmd}): `{e}` in: {err}");
            }
        }
    }
    // Nothing was written by the refused runs.
    assert_eq!(std::fs::read_dir(out_dir.path()).unwrap().count(), 0);
}

#[test]
fn missing_file_and_output_at_a_file_are_errors_before_work() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.toml");
    let out = flexlink(&["simulate".as_ref(), missing.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.toml"));

    let good = dir.path().join("good.toml");
    std::fs::write(&good, "[simulation]\nduration = 0.1\n").unwrap();
    let file = dir.path().join("a_file");
    std::fs::write(&file, b"keep me").unwrap();
    let out = flexlink(&[
        "simulate".as_ref(),
        good.as_os_str(),
        "-o".as_ref(),
        file.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("-o") && err.contains("not a file"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), b"keep me");
}

#[test]
fn a_failing_run_leaves_an_earlier_output_directory_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("results");
    let good = dir.path().join("good.toml");
    std::fs::write(&good, "[simulation]\nduration = 0.2\n").unwrap();
    let ok = flexlink(&[
        "simulate".as_ref(),
        good.as_os_str(),
        "-o".as_ref(),
        out_dir.as_os_str(),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let snapshot = |d: &Path| {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| {
                let p = e.unwrap().path();
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    };
    let before = snapshot(&out_dir);
    // timeseries.csv, summary.json and the run's figure and page.
    assert_eq!(before.len(), 5);
    // Law 2 on a 3-mode model: refused after the scenario was read, when the design is built.
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[model]\nmodes = 3\n[control]\nlaw = \"switching-gain\"\n",
    )
    .unwrap();
    let failed = flexlink(&[
        "simulate".as_ref(),
        bad.as_os_str(),
        "-o".as_ref(),
        out_dir.as_os_str(),
    ]);
    assert_eq!(failed.status.code(), Some(2));
    assert_eq!(snapshot(&out_dir), before);
}

#[test]
fn a_run_failing_while_it_writes_leaves_the_earlier_outputs_as_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("results");
    let sweep = |name: &str, grid: &str| {
        let path = dir.path().join(name);
        std::fs::write(
            &path,
            format!(
                "[simulation]\nduration = 0.05\n[sweep]\nsamples = 4\n\
                 [sweep.parameters]\n\"plant.arm.payload_mass\" = {{ uniform = [0.0, 0.01] }}\n{grid}"
            ),
        )
        .unwrap();
        flexlink(&[
            "sweep".as_ref(),
            path.as_os_str(),
            "-o".as_ref(),
            out_dir.as_os_str(),
        ])
    };
    let first = sweep("first.toml", "");
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    // A directory of the user's where the second sweep's last plot is to go: the run does all
    // its work and fails when it moves its files into place. samples.csv, summary.json and
    // shard.json come before grid.png; moved one by one, they would be replaced already.
    std::fs::create_dir_all(out_dir.join("grid.png")).unwrap();
    std::fs::write(out_dir.join("grid.png/mine.txt"), b"the user's").unwrap();
    let snapshot = |d: &Path| {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| {
                let p = e.unwrap().path();
                let bytes = std::fs::read(&p).unwrap_or_else(|_| b"<dir>".to_vec());
                (p.file_name().unwrap().to_string_lossy().into_owned(), bytes)
            })
            .collect();
        v.sort();
        v
    };
    let before = snapshot(&out_dir);
    let failed = sweep(
        "second.toml",
        "[sweep.grid]\n\"control.gain\" = [0.01, 0.1]\n",
    );
    let err = String::from_utf8_lossy(&failed.stderr);
    assert_eq!(failed.status.code(), Some(2), "{err}");
    assert!(
        err.contains("grid.png") && err.contains("in the way"),
        "{err}"
    );
    assert_eq!(snapshot(&out_dir), before);
    assert_eq!(
        std::fs::read(out_dir.join("grid.png/mine.txt")).unwrap(),
        b"the user's"
    );
}

/// A run whose signals would not fit in memory streams within it: an address-space limit
/// (`ulimit -v`, 2 GB) stands for a small machine, where 1e8 steps would need 4.8 GB of
/// signals. The full run writes its CSV and figures as it proceeds (its memory does not grow
/// with its length), with the summary of `--summary-only`, byte for byte. (Before the CSV was
/// streamed, this run was refused for memory.)
#[cfg(target_os = "linux")]
#[test]
fn a_run_longer_than_memory_would_hold_streams_within_it() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("long.toml");
    std::fs::write(
        &scenario,
        "[simulation]\nduration = 100.0\nstep = 1e-6\n[output]\nevery = 1000000\n",
    )
    .unwrap();
    let run = |summary_only: bool, out_dir: &Path| {
        Command::new("sh")
            .arg("-c")
            .arg(r#"ulimit -v 2000000 && exec "$@""#)
            .arg("sh")
            .arg(env!("CARGO_BIN_EXE_flexlink"))
            .args(["simulate".as_ref(), scenario.as_os_str()])
            .args(["-o".as_ref(), out_dir.as_os_str()])
            .args(summary_only.then_some("--summary-only"))
            .output()
            .unwrap()
    };
    let (full, short) = (dir.path().join("full"), dir.path().join("short"));
    for (only, out_dir) in [(false, &full), (true, &short)] {
        let out = run(only, out_dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{err}");
    }
    let summary = std::fs::read(full.join("summary.json")).unwrap();
    assert_eq!(summary, std::fs::read(short.join("summary.json")).unwrap());
    let summary: serde_json::Value = serde_json::from_slice(&summary).unwrap();
    assert_eq!(summary["steps"], 100_000_000, "{summary}");
    // The header and one row per 1e6 steps.
    let csv = std::fs::read_to_string(full.join("timeseries.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 100,
        "{}",
        &csv[..200.min(csv.len())]
    );
    assert!(full.join("run.png").is_file() && full.join("run.html").is_file());
}

/// `flexlink sweep` on a scenario without `[sweep]` is refused, naming the section, instead of
/// running one sample.
#[test]
fn a_sweep_without_a_sweep_section_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("plain.toml");
    std::fs::write(&f, "[simulation]\nduration = 0.05\n").unwrap();
    let out_dir = dir.path().join("out");
    let out = flexlink(&[
        "sweep".as_ref(),
        f.as_os_str(),
        "-o".as_ref(),
        out_dir.as_os_str(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("[sweep]") && err.contains("needs a [sweep] section"),
        "{err}"
    );
    assert!(!out_dir.exists());
}

/// Hostile files (issue 17): 90,000 levels of nesting are an error, not a stack overflow
/// (exit 134); a file above the documented size (16 MiB) is refused before it is read.
#[test]
fn deep_nesting_and_oversized_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let deep = dir.path().join("deep.toml");
    let depth = 90_000;
    std::fs::write(
        &deep,
        format!("x = {}1{}\n", "[".repeat(depth), "]".repeat(depth)),
    )
    .unwrap();
    let out = flexlink(&["design".as_ref(), deep.as_os_str()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("deep.toml") && !err.contains("panicked"),
        "{err}"
    );

    let big = dir.path().join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(16 * 1024 * 1024 + 1).unwrap();
    let out = flexlink(&["design".as_ref(), big.as_os_str()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("big.toml") && err.contains("16777217 bytes") && err.contains("16 MiB"),
        "{err}"
    );
}

/// A sweep whose records would not fit in memory is refused before any sample runs, with the
/// bytes it needs and the keys that set them (here under a 2 GB address-space limit).
#[test]
fn a_sweep_too_large_for_memory_is_refused_before_any_sample_runs() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("sweep.toml");
    std::fs::write(
        &scenario,
        "[simulation]\nduration = 0.01\n[sweep]\nsamples = 10\nseed = 1\n\
         [sweep.parameters]\n\"control.gain\" = { log_uniform = [1e-3, 1.0] }\n",
    )
    .unwrap();
    let out_dir = dir.path().join("out");
    let out = Command::new("sh")
        .arg("-c")
        .arg(r#"ulimit -v 2000000 && exec "$@""#)
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_flexlink"))
        .args(["sweep".as_ref(), scenario.as_os_str()])
        .args(["--samples", "10000000", "-o"])
        .arg(&out_dir)
        // Had a sample run, the commit would panic (exit 70) at this point.
        .env("FLEXLINK_FAIL_POINT", "commit:panic")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    // 850 bytes a record and 8 per drawn value (one here), for 1e7 samples: 8.58 GB.
    let bytes = format!("{} bytes", 10_000_000_u64 * (850 + 8));
    for fragment in [
        "10000000 samples",
        &bytes,
        "GB",
        "sweep.samples",
        "--samples",
        "--shard",
    ] {
        assert!(err.contains(fragment), "{fragment:?} missing from: {err}");
    }
    assert!(!out_dir.exists());
}

/// The pole-pair check holds for poles set through a sweep: a grid value with a triple is
/// refused naming `design.poles[0]`, not run with its third number dropped.
#[test]
fn a_pole_triple_set_through_a_sweep_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("sweep.toml");
    std::fs::write(
        &scenario,
        "[simulation]\nduration = 0.01\n[sweep]\nsamples = 1\n[sweep.grid]\n\
         \"design.poles\" = [[[-6, 0, 1], [-7.5, 0], [-10, 5], [-10, -5], [-20, 3], [-20, -3]]]\n",
    )
    .unwrap();
    let out_dir = dir.path().join("out");
    let out = flexlink(&[
        "sweep".as_ref(),
        scenario.as_os_str(),
        "-o".as_ref(),
        out_dir.as_os_str(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("design.poles[0]")
            && err.contains("must be a pair")
            && err.contains("3 numbers"),
        "{err}"
    );
    assert!(!out_dir.exists());
}
