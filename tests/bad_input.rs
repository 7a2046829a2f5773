//! Bad input (issue 6): every file in `tests/bad_scenarios/` is refused with a clear message and
//! exit status 2, never a panic, and a failed run leaves earlier results alone.
//!
//! Each corpus file starts with `# expect: a | b | c`: fragments the message must contain.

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
    assert_eq!(before.len(), 2);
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
