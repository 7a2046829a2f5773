//! Interrupted runs (issue 6): a SIGINT sent by the test stops the study cleanly, leaves earlier
//! results as they were, and leaves no half-written or staging files behind.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

fn entries(dir: &Path) -> Vec<(String, Vec<u8>)> {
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
        .collect();
    v.sort();
    v
}

#[test]
fn sigint_during_the_study_keeps_earlier_results_and_writes_nothing_partial() {
    let mut interrupted = 0;
    // The study takes under a second; signals at several delays make sure at least one lands
    // while it runs, whatever the machine's speed.
    for delay_ms in [20u64, 60, 150, 400] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("report.html"), b"earlier report").unwrap();
        std::fs::write(out.join("notes.txt"), b"the user's file").unwrap();
        let before = entries(&out);
        let child = Command::new(env!("CARGO_BIN_EXE_flexlink"))
            .args(["paper".as_ref(), "-o".as_ref(), out.as_os_str()])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let result = child.wait_with_output().unwrap();
        let after = entries(&out);
        assert!(
            !after.iter().any(|(n, _)| n.starts_with(".staging")),
            "staging left behind: {after:?}"
        );
        assert!(after
            .iter()
            .any(|(n, b)| n == "notes.txt" && b == b"the user's file"));
        if result.status.success() {
            // Finished before the signal: every file is complete.
            let report = std::fs::read_to_string(out.join("report.html")).unwrap();
            assert!(report.contains("</html>"));
            let png = std::fs::read(out.join("fig2.png")).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        } else {
            interrupted += 1;
            let err = String::from_utf8_lossy(&result.stderr);
            assert!(err.contains("interrupted"), "{err}");
            assert!(!err.contains("panicked"), "{err}");
            // Earlier results are untouched and nothing new appeared.
            assert_eq!(after, before, "delay {delay_ms} ms");
        }
    }
    assert!(interrupted >= 1, "no signal arrived while the study ran");
}
