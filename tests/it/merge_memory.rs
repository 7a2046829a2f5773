//! `flexlink merge` checks its memory before the work (issue 17): the records of every shard
//! are kept until the statistics and `samples.csv` are written, so a merge whose shards'
//! `shard.json` count more samples than the system would allocate is refused before any
//! `samples.csv` is read, naming the shards and the bytes (here under a 2 GB address-space
//! limit, as the sweep's own check is tested in `bad_input.rs`).

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

/// The 64-bit FNV-1a hash, as `shard.json`'s `spec_hash` is computed (of the version, a newline
/// and the resolved scenario's JSON); checked below against a hash the sweep wrote.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn spec_hash(sweep: &Value) -> String {
    let version = sweep["flexlink_version"].as_str().unwrap();
    format!(
        "{:016x}",
        fnv1a(&format!("{version}\n{}", sweep["scenario"]))
    )
}

fn limited(args: &[&std::ffi::OsStr]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(r#"ulimit -v 2000000 && exec "$@""#)
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .output()
        .unwrap()
}

fn merge(shards: &[&Path], out: &Path) -> Output {
    let mut args: Vec<&std::ffi::OsStr> = vec!["merge".as_ref()];
    args.extend(shards.iter().map(|p| p.as_os_str()));
    args.extend(["-o".as_ref(), out.as_os_str()]);
    limited(&args)
}

#[test]
fn a_merge_too_large_for_memory_is_refused_before_reading_the_samples() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("sweep.toml");
    std::fs::write(
        &scenario,
        "[simulation]\nduration = 0.01\n[sweep]\nsamples = 4\nseed = 1\n\
         [sweep.parameters]\n\"control.gain\" = { log_uniform = [1e-3, 1.0] }\n",
    )
    .unwrap();
    let shards = [dir.path().join("a"), dir.path().join("b")];
    for (k, d) in shards.iter().enumerate() {
        let o = limited(&[
            "sweep".as_ref(),
            scenario.as_os_str(),
            "--shard".as_ref(),
            format!("{}/2", k + 1).as_ref(),
            "-o".as_ref(),
            d.as_os_str(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let refs: Vec<&Path> = shards.iter().map(|p| p.as_path()).collect();
    // Under the same limit, the real shards merge.
    let fine = dir.path().join("fine");
    let o = merge(&refs, &fine);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // Each shard.json rewritten, consistently, as a shard of a sweep of 10,000,000 samples:
    // 5,000,000 each (its samples.csv, and its checksum, are left as they are: the check
    // comes before either is read).
    let total = 10_000_000_u64;
    let originals: Vec<String> = shards
        .iter()
        .map(|d| std::fs::read_to_string(d.join("shard.json")).unwrap())
        .collect();
    for (d, text) in shards.iter().zip(&originals) {
        let mut m: Value = serde_json::from_str(text).unwrap();
        assert_eq!(
            spec_hash(&m["sweep"]),
            m["sweep"]["spec_hash"].as_str().unwrap(),
            "the hash is computed as the sweep computes it"
        );
        m["sweep"]["scenario"]["sweep"]["samples"] = total.into();
        m["sweep"]["samples_per_point"] = total.into();
        m["sweep"]["total_samples"] = total.into();
        m["planned"] = (total / 2).into();
        m["completed"] = (total / 2).into();
        let hash = spec_hash(&m["sweep"]);
        m["sweep"]["spec_hash"] = hash.into();
        std::fs::write(d.join("shard.json"), m.to_string()).unwrap();
    }
    let out = dir.path().join("out");
    let o = merge(&refs, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    // 850 bytes a record and 8 per drawn value (one here).
    let bytes = format!("{} bytes", total * (850 + 8));
    for fragment in [
        "merging the records of the 10000000 samples (858 bytes each)",
        &bytes,
        "GB",
        "more than the system would allocate",
        &shards[0].display().to_string(),
        &shards[1].display().to_string(),
        "more memory",
    ] {
        assert!(err.contains(fragment), "{fragment:?} missing from: {err}");
    }
    // Refused before the samples were read: not for their count, nor their checksum.
    assert!(
        !err.contains("does not hold exactly") && !err.contains("SHA-256"),
        "{err}"
    );
    assert!(!out.exists());

    // The counts are those of the scenario the hash covers: samples_per_point edited alone is
    // refused as an edit.
    for (d, text) in shards.iter().zip(&originals) {
        let mut m: Value = serde_json::from_str(text).unwrap();
        m["sweep"]["samples_per_point"] = total.into();
        m["sweep"]["total_samples"] = total.into();
        m["planned"] = (total / 2).into();
        m["completed"] = (total / 2).into();
        std::fs::write(d.join("shard.json"), m.to_string()).unwrap();
    }
    let o = merge(&refs, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("shard.json")
            && err.contains("samples_per_point 10000000")
            && err.contains("sweep.samples 4"),
        "{err}"
    );
    assert!(!out.exists());
}
