//! Interrupted runs (issue 6): a SIGINT sent by the test stops the paper study or a sweep
//! cleanly. The files directly in the output directory (earlier results, the user's own) are
//! left byte for byte as they were; what the run completed goes, as complete files, to
//! `OUT/interrupted/`, and the message names it; no staging directory is left anywhere.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The tests time their signals from a complete run; run side by side on a small machine they
/// would slow each other down by a factor that changes while they run.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn flexlink(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs flexlink and sends it SIGINT after `delay`.
fn interrupted_after(args: &[&std::ffi::OsStr], delay: Duration) -> Output {
    signalled_after(args, delay, "INT", &[])
}

/// Runs flexlink with the environment `env` and sends it `signal` after `delay`.
fn signalled_after(
    args: &[&std::ffi::OsStr],
    delay: Duration,
    signal: &str,
    env: &[(&str, &str)],
) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(delay);
    let _ = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status();
    child.wait_with_output().unwrap()
}

/// The files directly in `dir` with their bytes, except the `interrupted` subdirectory.
fn top_level(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let bytes = if p.is_file() {
                std::fs::read(&p).unwrap()
            } else {
                b"<dir>".to_vec()
            };
            (p.file_name().unwrap().to_string_lossy().into_owned(), bytes)
        })
        .filter(|(n, _)| n != "interrupted")
        .collect();
    v.sort();
    v
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Every path under `dir` whose name starts with `.staging` (or is a staging tree or lock of
/// an output directory), at any depth, and those of `dir` beside it, in its parent.
fn staging_under(dir: &Path) -> Vec<PathBuf> {
    let mut found = staging_inside(dir);
    if let Some(parent) = dir.parent() {
        for e in std::fs::read_dir(parent).unwrap() {
            let p = e.unwrap().path();
            if p.file_name()
                .unwrap()
                .to_string_lossy()
                .contains(".flexlink-")
            {
                found.push(p);
            }
        }
    }
    found
}

fn staging_inside(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with(".staging")
            || p.file_name()
                .unwrap()
                .to_string_lossy()
                .contains(".flexlink-")
        {
            found.push(p.clone());
        }
        if p.is_dir() {
            found.extend(staging_inside(&p));
        }
    }
    found
}

/// Asserts that a written file is complete for its format, as far as its bytes can tell.
fn assert_complete(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let name = path.display();
    match path.extension().and_then(|e| e.to_str()) {
        Some("png") => {
            assert!(
                bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
                "{name}: no PNG magic"
            );
            // The IEND chunk: zero length, type, CRC.
            assert!(
                bytes.ends_with(b"\0\0\0\0IEND\xae\x42\x60\x82"),
                "{name}: does not end with the IEND chunk"
            );
        }
        Some("svg") => {
            let text = String::from_utf8(bytes).unwrap();
            assert!(text.trim_end().ends_with("</svg>"), "{name}: cut short");
        }
        Some("html") => {
            let text = String::from_utf8(bytes).unwrap();
            assert!(text.trim_end().ends_with("</html>"), "{name}: cut short");
        }
        Some("json") => {
            serde_json::from_slice::<serde_json::Value>(&bytes)
                .unwrap_or_else(|e| panic!("{name}: not complete JSON: {e}"));
        }
        Some("csv") => {
            let text = String::from_utf8(bytes).unwrap();
            assert!(text.ends_with('\n'), "{name}: the last row is cut");
            let mut lines = text.lines();
            let columns = lines.next().unwrap().split(',').count();
            for (k, l) in lines.enumerate() {
                assert_eq!(l.split(',').count(), columns, "{name}: row {k} is cut: {l}");
            }
        }
        _ => panic!("{name}: a file the runs do not write"),
    }
}

/// The file names listed in `wrote A, B, C to DIR`.
fn listed(message: &str) -> Vec<String> {
    let rest = message
        .split_once("wrote ")
        .unwrap_or_else(|| panic!("no `wrote` in: {message}"))
        .1;
    let list = rest.split_once(" to ").unwrap().0;
    let mut v: Vec<String> = list.split(", ").map(str::to_string).collect();
    v.sort();
    v
}

/// The number before `what` in the message, e.g. 3 in "3 of 7 figures".
fn number_before(message: &str, what: &str) -> usize {
    let head = message
        .split_once(what)
        .unwrap_or_else(|| panic!("no `{what}` in: {message}"))
        .0;
    head.rsplit(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|e| panic!("no number before `{what}` in: {message}: {e}"))
}

#[test]
fn sigint_during_the_study_keeps_earlier_results_and_writes_the_completed_figures_apart() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();

    // A complete run, timed, into a directory left by an earlier interrupted run: it
    // supersedes and removes `interrupted/`, and leaves the user's file alone.
    let full = dir.path().join("full");
    std::fs::create_dir_all(full.join("interrupted")).unwrap();
    std::fs::write(full.join("interrupted/fig2.svg"), b"<svg>stale</svg>").unwrap();
    std::fs::write(full.join("notes.txt"), b"the user's file").unwrap();
    let start = Instant::now();
    let complete = flexlink(&["paper".as_ref(), "-o".as_ref(), full.as_os_str()]);
    let took = start.elapsed();
    let stdout = String::from_utf8_lossy(&complete.stdout);
    assert!(
        complete.status.success(),
        "{}",
        String::from_utf8_lossy(&complete.stderr)
    );
    assert!(
        stdout.contains("removed") && stdout.contains("interrupted"),
        "{stdout}"
    );
    assert!(!full.join("interrupted").exists());
    assert_eq!(
        std::fs::read(full.join("notes.txt")).unwrap(),
        b"the user's file"
    );
    // Seven figures and the comparison's, each as SVG and PNG; summary.json, report.html and
    // the user's notes.txt.
    assert_eq!(names(&full).len(), 2 * (7 + 1) + 3, "{:?}", names(&full));
    for (n, _) in top_level(&full) {
        if n != "notes.txt" {
            assert_complete(&full.join(n));
        }
    }

    // Signals spread over the length of a run land in every phase, whatever the machine's
    // speed: while the scenarios run (nothing complete), while the figures are rendered, after.
    let (mut interrupted, mut kept_figures) = (0, 0);
    for fraction in [0.02, 0.1, 0.3, 0.5, 0.7, 0.85, 0.95] {
        let out = dir.path().join(format!("out-{fraction}"));
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("report.html"), b"earlier report").unwrap();
        std::fs::write(out.join("notes.txt"), b"the user's file").unwrap();
        let before = top_level(&out);
        let result = interrupted_after(
            &["paper".as_ref(), "-o".as_ref(), out.as_os_str()],
            took.mul_f64(fraction),
        );
        let err = String::from_utf8_lossy(&result.stderr);
        let case = format!("signal at {fraction} of a run: {err}");
        assert!(
            staging_under(&out).is_empty(),
            "{case}: {:?}",
            staging_under(&out)
        );
        assert!(!err.contains("panicked"), "{case}");
        assert_eq!(
            std::fs::read(out.join("notes.txt")).unwrap(),
            b"the user's file"
        );
        match result.status.code() {
            // Finished before the signal: a complete run, every file complete.
            Some(0) => {
                assert!(!out.join("interrupted").exists(), "{case}");
                for (n, _) in top_level(&out) {
                    if n != "notes.txt" {
                        assert_complete(&out.join(n));
                    }
                }
            }
            Some(2) => {
                interrupted += 1;
                assert!(err.contains("interrupted"), "{case}");
                // Earlier results are untouched and nothing new appeared beside them.
                assert_eq!(top_level(&out), before, "{case}");
                let sub = out.join("interrupted");
                if sub.exists() {
                    kept_figures += 1;
                    let written = names(&sub);
                    assert_eq!(listed(&err), written, "{case}");
                    for n in &written {
                        assert_complete(&sub.join(n));
                    }
                    let figures = number_before(&err, " of 8 figures were rendered");
                    let images = written
                        .iter()
                        .filter(|n| n.ends_with(".svg") || n.ends_with(".png"))
                        .count();
                    assert_eq!(images, 2 * figures, "{case}");
                    assert!(written.contains(&"summary.json".to_string()), "{case}");
                    if written.contains(&"report.html".to_string()) {
                        // Stopped between the last file and the commit: all were complete.
                        assert_eq!(figures, 8, "{case}");
                    } else {
                        assert!(err.contains("not produced: "), "{case}");
                    }
                } else {
                    assert!(err.contains("nothing was written"), "{case}");
                    assert!(err.contains("scenarios had run"), "{case}");
                }
            }
            // Killed before the handler was installed: nothing was started.
            None => assert_eq!(top_level(&out), before, "{case}"),
            Some(code) => panic!("{case}: exit status {code}"),
        }
    }
    assert!(interrupted >= 1, "no signal arrived while the study ran");
    assert!(
        kept_figures >= 1,
        "no signal arrived while the figures were rendered (the longest phase)"
    );
}

/// 8000 samples of 0.2 s on their own plants: about a second on two cores.
const SWEEP: &str = "[simulation]\nduration = 0.2\n\
    [sweep]\nsamples = 8000\nseed = 3\n\
    [sweep.parameters]\n\
    \"plant.arm.payload_mass\" = { uniform = [0.0, 0.01] }\n\
    \"control.gain\" = { log_uniform = [1e-3, 0.1] }\n";

#[test]
fn sigint_during_a_sweep_keeps_the_earlier_sweep_and_writes_the_completed_samples_apart() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("sweep.toml");
    std::fs::write(&scenario, SWEEP).unwrap();
    let out = dir.path().join("out");
    let full_args: [&std::ffi::OsStr; 4] = [
        "sweep".as_ref(),
        scenario.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    let start = Instant::now();
    let complete = flexlink(&full_args);
    let took = start.elapsed();
    assert!(
        complete.status.success(),
        "{}",
        String::from_utf8_lossy(&complete.stderr)
    );
    std::fs::write(out.join("notes.txt"), b"the user's file").unwrap();
    // A stale file of an earlier interrupted run, which must not mix with the new one.
    std::fs::create_dir_all(out.join("interrupted")).unwrap();
    std::fs::write(out.join("interrupted/grid.svg"), b"<svg>stale</svg>").unwrap();
    let before = top_level(&out);
    assert!(before.iter().any(|(n, _)| n == "samples.csv"), "{before:?}");

    let mut checked = false;
    for fraction in [0.5, 0.3, 0.7, 0.15, 0.9] {
        let result = interrupted_after(&full_args, took.mul_f64(fraction));
        let err = String::from_utf8_lossy(&result.stderr);
        let case = format!("signal at {fraction} of a run: {err}");
        assert!(
            staging_under(&out).is_empty(),
            "{case}: {:?}",
            staging_under(&out)
        );
        assert!(!err.contains("panicked"), "{case}");
        // Complete reruns are bit-identical, so this holds whether the signal arrived or not.
        assert_eq!(top_level(&out), before, "{case}");
        if result.status.code() != Some(2) {
            continue;
        }
        assert!(err.contains("interrupted"), "{case}");
        if err.contains("all 8000 samples") {
            // Stopped while the plots were drawn: the whole set, complete, but kept apart.
            let shard = std::fs::read_to_string(out.join("interrupted/shard.json")).unwrap();
            assert!(shard.contains("\"complete\": true"), "{case}");
            continue;
        }
        let ran = number_before(&err, " of the 8000 samples");
        if ran == 0 {
            assert!(err.contains("nothing was written"), "{case}");
            continue;
        }
        let sub = out.join("interrupted");
        let written = names(&sub);
        assert!(
            !written.contains(&"grid.svg".to_string()),
            "{case}: {written:?}"
        );
        for f in [
            "samples.csv",
            "summary.json",
            "shard.json",
            "histograms.png",
        ] {
            assert!(written.contains(&f.to_string()), "{case}: {written:?}");
        }
        for n in &written {
            assert_complete(&sub.join(n));
        }
        let csv = std::fs::read_to_string(sub.join("samples.csv")).unwrap();
        let indices: Vec<usize> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(indices, (0..ran).collect::<Vec<_>>(), "{case}");
        let shard: serde_json::Value =
            serde_json::from_slice(&std::fs::read(sub.join("shard.json")).unwrap()).unwrap();
        assert_eq!(shard["complete"], false, "{case}");
        assert_eq!(shard["completed"], ran, "{case}");
        assert_eq!(shard["planned"], 8000, "{case}");

        let merged = dir.path().join("merged");
        let refused = flexlink(&[
            "merge".as_ref(),
            sub.as_os_str(),
            "-o".as_ref(),
            merged.as_os_str(),
        ]);
        let e = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{e}");
        assert!(
            e.contains("interrupted") && e.contains(&format!("{ran} of 8000")),
            "{e}"
        );
        assert!(!merged.exists());
        checked = true;
        break;
    }
    assert!(checked, "no signal arrived while the samples ran");
}

/// SIGTERM (a scheduler's cancellation) and SIGHUP (a closed terminal) stop a sweep like
/// SIGINT: the completed samples, the first of the shard, are kept apart in `interrupted/`.
#[test]
fn sigterm_and_sighup_during_a_sweep_keep_the_completed_samples() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("sweep.toml");
    std::fs::write(&scenario, SWEEP).unwrap();
    let timed = dir.path().join("timed");
    let args = |out: &Path| -> Vec<std::ffi::OsString> {
        vec![
            "sweep".into(),
            scenario.clone().into_os_string(),
            "-o".into(),
            out.as_os_str().to_owned(),
        ]
    };
    let start = Instant::now();
    let a = args(&timed);
    let refs: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
    assert!(flexlink(&refs).status.success());
    let took = start.elapsed();
    for signal in ["TERM", "HUP"] {
        let mut kept = false;
        for fraction in [0.5, 0.3, 0.7, 0.15] {
            let out = dir.path().join(format!("out-{signal}-{fraction}"));
            let a = args(&out);
            let refs: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
            let result = signalled_after(&refs, took.mul_f64(fraction), signal, &[]);
            let err = String::from_utf8_lossy(&result.stderr);
            let case = format!("SIG{signal} at {fraction} of a run: {err}");
            assert!(!err.contains("panicked"), "{case}");
            if result.status.code() != Some(2) || !err.contains(" of the 8000 samples") {
                // Finished first, or stopped before a sample or after all had run.
                continue;
            }
            let ran = number_before(&err, " of the 8000 samples");
            if ran == 0 {
                continue;
            }
            assert!(err.contains("interrupted"), "{case}");
            let csv = std::fs::read_to_string(out.join("interrupted/samples.csv")).unwrap();
            let indices: Vec<usize> = csv
                .lines()
                .skip(1)
                .map(|l| l.split(',').next().unwrap().parse().unwrap())
                .collect();
            assert_eq!(indices, (0..ran).collect::<Vec<_>>(), "{case}");
            assert!(staging_under(&out).is_empty(), "{case}");
            kept = true;
            break;
        }
        assert!(kept, "no SIG{signal} arrived while the samples ran");
    }
}

/// An interrupt after the last step of `simulate` (here while it waits, through the tests'
/// failure point, with its files staged) stops it too: nothing replaces the earlier files.
#[test]
fn an_interrupt_after_the_simulation_ran_writes_nothing() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, "[simulation]\nduration = 0.05\n").unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), b"earlier").unwrap();
    let before = top_level(&out);
    let result = signalled_after(
        &[
            "simulate".as_ref(),
            scenario.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        Duration::from_millis(3000),
        "TERM",
        &[("FLEXLINK_FAIL_POINT", "simulate-staged:sleep")],
    );
    let err = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(2), "{err}");
    assert!(
        err.contains("interrupted") && err.contains("its files were staged"),
        "{err}"
    );
    assert!(err.contains("nothing was written"), "{err}");
    assert_eq!(top_level(&out), before);
    assert!(staging_under(&out).is_empty());
}

/// Every entry under `dir`, at any depth: relative path -> bytes (`<dir>` for a directory).
fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().display().to_string();
            if p.is_dir() {
                out.insert(rel, b"<dir>".to_vec());
                stack.push(p);
            } else {
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Writes `t` as the directory `dir` (replacing what is there).
fn restore(dir: &Path, t: &std::collections::BTreeMap<String, Vec<u8>>) {
    if dir.exists() {
        std::fs::remove_dir_all(dir).unwrap();
    }
    std::fs::create_dir_all(dir).unwrap();
    for (rel, bytes) in t {
        let p = dir.join(rel);
        if bytes == b"<dir>" {
            std::fs::create_dir_all(&p).unwrap();
        } else {
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, bytes).unwrap();
        }
    }
}

/// Runs `simulate` with the failure point `point:action`; for `sleep`, waits until it says it
/// has paused there and kills it with SIGKILL (no handler, no destructor runs).
fn killed_at(args: &[&std::ffi::OsStr], point: &str, action: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .env("FLEXLINK_FAIL_POINT", format!("{point}:{action}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    if action == "sleep" {
        use std::io::BufRead;
        let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        loop {
            line.clear();
            assert!(
                err.read_line(&mut line).unwrap() > 0,
                "ended before {point}"
            );
            if line.contains("paused at failure point") {
                break;
            }
        }
        child.kill().unwrap();
    }
    child.wait_with_output().unwrap()
}

/// A kill at each step of the commit (before the new tree is complete, before the exchange,
/// just after it, before the earlier tree is removed; as an abort and as SIGKILL while paused
/// there) leaves OUT exactly the earlier result or exactly the new one, byte for byte, with
/// the user's other files in both. The next run removes what the killed one left beside OUT.
#[test]
fn a_kill_during_the_commit_leaves_out_exactly_old_or_exactly_new() {
    let _guard = serial();
    let dir = tempfile::tempdir().unwrap();
    let (old_s, new_s) = (dir.path().join("old.toml"), dir.path().join("s.toml"));
    std::fs::write(&old_s, "[simulation]\nduration = 0.04\n").unwrap();
    std::fs::write(&new_s, "[simulation]\nduration = 0.05\n").unwrap();
    let work = dir.path().join("work");
    std::fs::create_dir_all(&work).unwrap();
    let out = work.join("out");
    let run = |s: &Path, o: &Path| {
        let r = flexlink(&[
            "simulate".as_ref(),
            s.as_os_str(),
            "-o".as_ref(),
            o.as_os_str(),
            "--no-plots".as_ref(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    };
    run(&old_s, &out);
    std::fs::write(out.join("notes.txt"), b"the user's").unwrap();
    std::fs::create_dir_all(out.join("keep/deeper")).unwrap();
    std::fs::write(out.join("keep/deeper/x"), b"x").unwrap();
    let old = tree(&out);
    // The new result: the new run's files over the earlier tree.
    let reference = dir.path().join("reference");
    run(&new_s, &reference);
    let mut new = old.clone();
    for (k, v) in tree(&reference) {
        new.insert(k, v);
    }
    assert_ne!(old, new);
    let args = [
        "simulate".as_ref(),
        new_s.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--no-plots".as_ref(),
    ];
    for (point, swapped) in [
        ("commit", false),
        ("commit-swap", false),
        ("commit-swapped", true),
        ("commit-remove-old", true),
    ] {
        for action in ["abort", "sleep"] {
            restore(&out, &old);
            let r = killed_at(&args, point, action);
            assert!(!r.status.success(), "{point}:{action}");
            let after = tree(&out);
            let expected = if swapped { &new } else { &old };
            assert!(
                after == *expected,
                "{point}:{action}: OUT is neither exactly the old nor exactly the new result \
                 (or not the one expected): {:?}",
                after.keys().collect::<Vec<_>>()
            );
            // The next run removes what the killed one left, and commits.
            run(&new_s, &out);
            assert_eq!(tree(&out), new, "{point}:{action}");
            assert!(staging_under(&out).is_empty(), "{:?}", staging_under(&out));
        }
    }
    // A first run into an OUT that does not exist: killed before the rename, nothing; after
    // it (no earlier tree to remove), the new result.
    let fresh = work.join("fresh");
    let args = [
        "simulate".as_ref(),
        new_s.as_os_str(),
        "-o".as_ref(),
        fresh.as_os_str(),
        "--no-plots".as_ref(),
    ];
    for action in ["abort", "sleep"] {
        let r = killed_at(&args, "commit-swap", action);
        assert!(!r.status.success());
        assert!(!fresh.exists(), "{action}");
    }
    run(&new_s, &fresh);
    assert_eq!(tree(&fresh), tree(&reference));
    assert!(
        staging_under(&fresh).is_empty(),
        "{:?}",
        staging_under(&fresh)
    );
}
