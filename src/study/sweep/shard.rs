//! Shards: slices of one sweep run apart (`--shard K/N`), their `shard.json`, and their merge
//! into exactly the result of a single run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::meta::SweepMeta;
use super::plan::{fits, record_bytes, spec_hash};
use super::records::{columns, read_samples, SampleRecord};
use crate::error::{Error, Result};
use crate::output::atomic::INTERRUPTED_DIR;
use crate::output::checksum::sha256_file;
use crate::scenario::sweep_spec::MAX_SAMPLES;

/// Format tag of `shard.json`.
/// Version 2 added the checksums of the files.
pub(crate) const SHARD_FORMAT: &str = "flexlink-sweep-shard/2";

/// Slice `index` (1-based) of `count`: the samples `i` with `i mod count = index - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, from 1 to `count`.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl Shard {
    /// The whole sweep, 1/1.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parses `K/N` with `1 <= K <= N`.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = || {
            Error::invalid(
                "--shard",
                text,
                "must be K/N with integers 1 <= K <= N, e.g. 2/8 for the second of eight slices",
            )
        };
        let (k, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index < 1 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether `1 <= K <= N` (as [`Shard::parse`] makes them); a shard that is not has no
    /// samples.
    fn is_valid(&self) -> bool {
        1 <= self.index && self.index <= self.count
    }

    /// Number of the `total` samples in this shard.
    pub fn len(&self, total: usize) -> usize {
        let first = self.index.wrapping_sub(1);
        if !self.is_valid() || first >= total {
            0
        } else {
            (total - first).div_ceil(self.count)
        }
    }

    /// Whether this shard has no samples of `total`.
    pub fn is_empty(&self, total: usize) -> bool {
        self.len(total) == 0
    }

    /// The sample number of the shard's `local`-th sample (meaningful for `local` below
    /// [`len`](Shard::len); saturates beyond).
    pub fn sample(&self, local: usize) -> usize {
        self.index
            .saturating_sub(1)
            .saturating_add(local.saturating_mul(self.count))
    }

    /// Whether sample `i` is in this shard.
    pub fn contains(&self, i: usize) -> bool {
        self.is_valid() && i % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// `shard.json`: the sweep and which of its samples a directory holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct ShardManifest {
    /// [`SHARD_FORMAT`].
    pub(crate) format: String,
    /// The shard (1/1 for a whole sweep or a merge).
    pub(crate) shard: Shard,
    /// Which samples: `i mod N = K - 1`.
    pub(crate) indices: String,
    /// Samples of the shard.
    pub(crate) planned: usize,
    /// Samples written.
    pub(crate) completed: usize,
    /// Whether all were (false after an interrupt).
    pub(crate) complete: bool,
    /// The sweep.
    pub(crate) sweep: SweepMeta,
    /// The SHA-256 (hex) of every other file of the directory, by name.
    pub(crate) files: BTreeMap<String, String>,
}

impl ShardManifest {
    /// The manifest of `completed` of the `planned` samples of `shard` of sweep `meta`.
    pub(crate) fn new(
        meta: &SweepMeta,
        shard: Shard,
        planned: usize,
        completed: usize,
        files: BTreeMap<String, String>,
    ) -> Self {
        Self {
            format: SHARD_FORMAT.into(),
            shard,
            indices: format!("i mod {} = {}", shard.count, shard.index - 1),
            planned,
            completed,
            complete: completed == planned,
            sweep: meta.clone(),
            files,
        }
    }
}

fn read_manifest(dir: &Path) -> Result<ShardManifest> {
    let path = dir.join("shard.json");
    let text = std::fs::read_to_string(&path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound if dir.join(INTERRUPTED_DIR).join("shard.json").is_file() => {
            Error::invalid(
                "merge",
                dir.display(),
                format!(
                    "has no shard.json, only {}: the sweep was interrupted; run it again",
                    dir.join(INTERRUPTED_DIR).display()
                ),
            )
        }
        std::io::ErrorKind::NotFound => Error::invalid(
            "merge",
            dir.display(),
            "has no shard.json: it is not the output of `flexlink sweep`",
        ),
        _ => Error::io(&path, e),
    })?;
    let m: ShardManifest = serde_json::from_str(&text).map_err(|e| {
        Error::invalid(
            "merge",
            path.display(),
            format!("is not a valid shard.json: {e}"),
        )
    })?;
    if m.format != SHARD_FORMAT {
        return Err(Error::invalid(
            "merge",
            path.display(),
            format!(
                "has format `{}`; this flexlink reads `{SHARD_FORMAT}`",
                m.format
            ),
        ));
    }
    validate(&m).map_err(|why| {
        Error::invalid(
            "merge",
            path.display(),
            format!("is not a valid shard.json: {why}"),
        )
    })?;
    Ok(m)
}

/// Checks every field of a manifest read back against the others and against what the sweep
/// writes, so that nothing read from it is used out of range; returns why not.
fn validate(m: &ShardManifest) -> std::result::Result<(), String> {
    let meta = &m.sweep;
    let total = meta.total_samples;
    if meta.samples_per_point == 0 || meta.points.is_empty() {
        return Err("a sweep has at least one grid point and one sample per point".into());
    }
    if meta.samples_per_point.checked_mul(meta.points.len()) != Some(total) {
        return Err(format!(
            "total_samples {total} is not samples_per_point {} x {} grid points",
            meta.samples_per_point,
            meta.points.len()
        ));
    }
    if total > MAX_SAMPLES {
        return Err(format!(
            "total_samples {total} is more than a sweep has ({MAX_SAMPLES})"
        ));
    }
    let keys = meta.grid_keys.len();
    if let Some((g, p)) = meta
        .points
        .iter()
        .enumerate()
        .find(|(_, p)| p.values.len() != keys || p.cells.len() != keys)
    {
        return Err(format!(
            "grid point {g} has {} values and {} cells for {keys} grid keys",
            p.values.len(),
            p.cells.len()
        ));
    }
    if columns(&meta.grid_keys, &meta.drawn_columns).ok().as_ref() != Some(&meta.columns) {
        return Err("columns are not those of its grid keys and drawn columns".into());
    }
    if spec_hash(&meta.flexlink_version, &meta.scenario) != meta.spec_hash {
        return Err(format!(
            "spec_hash {} is not the hash of its version and scenario (edited?)",
            meta.spec_hash
        ));
    }
    // The counts are the resolved scenario's, which the hash covers.
    let sweep = &meta.scenario["sweep"];
    if sweep["samples"].as_u64() != u64::try_from(meta.samples_per_point).ok()
        || sweep["seed"].as_u64() != Some(meta.seed)
    {
        return Err(format!(
            "samples_per_point {} and seed {} are not the scenario's sweep.samples {} and \
             sweep.seed {}",
            meta.samples_per_point, meta.seed, sweep["samples"], sweep["seed"]
        ));
    }
    let shard = m.shard;
    if shard.index < 1 || shard.index > shard.count {
        return Err(format!("shard {shard} is not K/N with 1 <= K <= N"));
    }
    if shard.count > total {
        return Err(format!(
            "shard {shard} splits {total} samples into more shards than samples"
        ));
    }
    let indices = format!("i mod {} = {}", shard.count, shard.index - 1);
    if m.indices != indices {
        return Err(format!(
            "indices `{}` are not those of shard {shard} (`{indices}`)",
            m.indices
        ));
    }
    if m.planned != shard.len(total) {
        return Err(format!(
            "planned {} is not the {} samples of shard {shard} of {total}",
            m.planned,
            shard.len(total)
        ));
    }
    // `complete: false` with every sample is an interrupt after the samples (refused later as
    // one); `complete: true` without them is a contradiction.
    if m.completed > m.planned || (m.complete && m.completed != m.planned) {
        return Err(format!(
            "completed {} and complete {} do not agree with planned {}",
            m.completed, m.complete, m.planned
        ));
    }
    if !m.files.contains_key("samples.csv") {
        return Err("files has no checksum of samples.csv".into());
    }
    for (name, sum) in &m.files {
        let plain = !name.is_empty()
            && !name.starts_with('.')
            && !name.contains(['/', '\\'])
            && name != "shard.json";
        if !plain {
            return Err(format!(
                "files names `{name}`, which is not a file the sweep writes"
            ));
        }
        if sum.len() != 64 || !sum.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(format!("the checksum of {name} is not a SHA-256"));
        }
    }
    Ok(())
}

/// Entry points for the fuzz targets of `fuzz/` (cargo-fuzz): merge's readers on bytes.
#[doc(hidden)]
pub mod fuzzing {
    use super::{validate, ShardManifest};
    use crate::study::sweep::meta::{PointMeta, SweepMeta};
    use crate::study::sweep::records::{columns, read_samples_from};

    /// The bytes of a `shard.json`, parsed and checked field by field as merge does; why not,
    /// if they are refused.
    pub fn shard_json(bytes: &[u8]) -> Result<(), String> {
        let m: ShardManifest = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
        validate(&m)
    }

    /// The bytes of a `samples.csv`, read as merge reads a shard's, for a sweep of one grid
    /// point, one drawn value and law 1; the number of records read, or why they are refused.
    pub fn samples_csv(bytes: &[u8]) -> Result<usize, String> {
        let drawn = vec!["control.gain".to_string()];
        let meta = SweepMeta {
            flexlink_version: env!("CARGO_PKG_VERSION").into(),
            spec_hash: String::new(),
            scenario: serde_json::Value::Null,
            seed: 0,
            samples_per_point: 4,
            total_samples: 4,
            grid_keys: Vec::new(),
            points: vec![PointMeta {
                values: Vec::new(),
                cells: Vec::new(),
                law: "sign".into(),
            }],
            columns: columns(&[], &drawn).map_err(|e| e.to_string())?,
            drawn_columns: drawn,
        };
        read_samples_from(bytes, "samples.csv", &meta)
            .map(|r| r.len())
            .map_err(|e| e.to_string())
    }
}

/// Refuses a directory whose files are not those its `shard.json` lists, byte for byte.
fn verify_checksums(dir: &Path, m: &ShardManifest) -> Result<()> {
    // samples.csv, the file merge reads, first; then the others, which must be there too.
    let order = m
        .files
        .iter()
        .filter(|(n, _)| *n == "samples.csv")
        .chain(m.files.iter().filter(|(n, _)| *n != "samples.csv"));
    for (name, sum) in order {
        let path = dir.join(name);
        let actual = sha256_file(&path)?;
        if !actual.eq_ignore_ascii_case(sum) {
            return Err(Error::invalid(
                "merge",
                path.display(),
                format!(
                    "was changed after the sweep wrote it: its SHA-256 is {actual}, shard.json \
                     records {sum}; run the shard again"
                ),
            ));
        }
    }
    Ok(())
}

/// Merges the outputs of the shards of one sweep (see [`commands::merge`](crate::commands::merge())); returns the merged
/// records in index order with the sweep's description.
pub fn merge(dirs: &[PathBuf]) -> Result<(SweepMeta, Vec<SampleRecord>)> {
    if dirs.is_empty() {
        return Err(Error::invalid(
            "merge",
            "(none)",
            "give the output directories of the shards",
        ));
    }
    let manifests = dirs
        .iter()
        .map(|d| read_manifest(d))
        .collect::<Result<Vec<_>>>()?;
    check_same_sweep(dirs, &manifests)?;
    check_each_shard_once(dirs, &manifests)?;
    let meta = manifests[0].sweep.clone();
    let total = meta.total_samples;
    // Every shard's records are kept until the statistics and samples.csv are written: asked
    // of the system before any samples.csv is read, as a sweep does before its samples run.
    let memory = || {
        let (per, bytes) = record_bytes(&meta, total);
        let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
        Error::OutOfMemory {
            what: format!(
                "merging the records of the {total} samples ({per} bytes each) of the shards {}",
                names.join(", ")
            ),
            bytes,
            remedy: "merge on a machine with more memory (the records are kept until the \
                     statistics and samples.csv are written), or run a sweep of fewer samples"
                .into(),
        }
    };
    if !fits(record_bytes(&meta, total).1) {
        return Err(memory());
    }
    let mut records = Vec::new();
    records.try_reserve_exact(total).map_err(|_| memory())?;
    for (dir, m) in dirs.iter().zip(&manifests) {
        verify_checksums(dir, m)?;
        let rs = read_samples(&dir.join("samples.csv"), &meta)?;
        let expected = m.shard.len(total);
        if rs.len() != expected
            || rs
                .iter()
                .enumerate()
                .any(|(l, r)| r.index != m.shard.sample(l))
        {
            return Err(Error::invalid(
                "merge",
                dir.join("samples.csv").display(),
                format!(
                    "does not hold exactly the {expected} samples of shard {} in order",
                    m.shard
                ),
            ));
        }
        // What the sample number fixes: its grid point, its draw and the point's law.
        let per_point = meta.samples_per_point;
        if let Some(r) = rs.iter().find(|r| {
            r.draw >= per_point
                || r.grid_point
                    .checked_mul(per_point)
                    .and_then(|g| g.checked_add(r.draw))
                    != Some(r.index)
                || meta.points.get(r.grid_point).map(|p| p.law.as_str()) != Some(r.law.as_str())
        }) {
            return Err(Error::invalid(
                "merge",
                dir.join("samples.csv").display(),
                format!(
                    "sample {} (grid point {}, draw {}, law {}) is not sample {} of this sweep",
                    r.index, r.grid_point, r.draw, r.law, r.index
                ),
            ));
        }
        records.extend(rs);
    }
    records.sort_by_key(|r| r.index);
    Ok((meta, records))
}

/// Refuses shards of different versions or sweeps, or split differently, than the first.
fn check_same_sweep(dirs: &[PathBuf], manifests: &[ShardManifest]) -> Result<()> {
    let first = &manifests[0];
    for (dir, m) in dirs.iter().zip(manifests).skip(1) {
        if m.sweep.flexlink_version != first.sweep.flexlink_version {
            return Err(Error::invalid("merge", dir.display(), format!("was written by flexlink {} and {} by {}; run every shard with the same version", m.sweep.flexlink_version, dirs[0].display(), first.sweep.flexlink_version)));
        }
        if m.sweep.spec_hash != first.sweep.spec_hash || m.sweep != first.sweep {
            return Err(Error::invalid(
                "merge",
                dir.display(),
                format!(
                    "is a shard of another sweep than {} (scenario hash {} vs {}, seed {} vs {}, {} vs {} samples): merge only shards of one scenario, seed and sample count",
                    dirs[0].display(),
                    m.sweep.spec_hash,
                    first.sweep.spec_hash,
                    m.sweep.seed,
                    first.sweep.seed,
                    m.sweep.total_samples,
                    first.sweep.total_samples
                ),
            ));
        }
        if m.shard.count != first.shard.count {
            return Err(Error::invalid(
                "merge",
                dir.display(),
                format!(
                    "is shard {} but {} is shard {}: all shards must split the sweep the same way",
                    m.shard,
                    dirs[0].display(),
                    first.shard
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a shard given twice, an interrupted one, or a missing one.
fn check_each_shard_once(dirs: &[PathBuf], manifests: &[ShardManifest]) -> Result<()> {
    let count = manifests[0].shard.count;
    // By index; `count` comes from a file, so nothing of its size is allocated.
    let mut seen: BTreeMap<usize, &PathBuf> = BTreeMap::new();
    for (dir, m) in dirs.iter().zip(manifests) {
        if let Some(other) = seen.get(&m.shard.index) {
            return Err(Error::invalid(
                "merge",
                dir.display(),
                format!(
                    "holds shard {} like {}: give each shard once",
                    m.shard,
                    other.display()
                ),
            ));
        }
        seen.insert(m.shard.index, dir);
        if !m.complete {
            return Err(Error::invalid(
                "merge",
                dir.display(),
                format!(
                    "holds an interrupted shard {} ({} of {} samples): run it again",
                    m.shard, m.completed, m.planned
                ),
            ));
        }
    }
    // At most `dirs.len()` indices are seen, so this looks at no more than that plus ten.
    const LISTED: usize = 10;
    let missing: Vec<String> = (1..=count)
        .filter(|k| !seen.contains_key(k))
        .take(LISTED + 1)
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        let n_missing = count - seen.len();
        let mut list = missing[..missing.len().min(LISTED)].join(", ");
        if n_missing > LISTED {
            list.push_str(&format!(" and {} more", n_missing - LISTED));
        }
        return Err(Error::invalid(
            "merge",
            format!("{} directories", dirs.len()),
            format!(
                "shard{} {list} {} missing",
                if n_missing > 1 { "s" } else { "" },
                if n_missing > 1 { "are" } else { "is" }
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_not_made_by_parse_hold_no_samples_rather_than_panic() {
        for shard in [
            Shard { index: 0, count: 0 },
            Shard { index: 0, count: 3 },
            Shard { index: 4, count: 3 },
        ] {
            assert_eq!(shard.len(10), 0, "{shard}");
            assert!(shard.is_empty(10));
            assert!(!(0..10).any(|i| shard.contains(i)), "{shard}");
        }
        // 10 samples in 3 interleaved shards: 4, 3, 3 (i = 0, 3, 6, 9 in the first).
        let lens: Vec<usize> = (1..=3)
            .map(|k| Shard { index: k, count: 3 }.len(10))
            .collect();
        assert_eq!(lens, [4, 3, 3]);
        assert_eq!(Shard { index: 1, count: 3 }.sample(3), 9);
        assert_eq!(Shard { index: 2, count: 3 }.sample(usize::MAX), usize::MAX);
    }

    /// The description of a sweep of one grid point (law 1) and `samples` samples.
    fn meta(samples: usize) -> SweepMeta {
        let version: String = env!("CARGO_PKG_VERSION").into();
        let scenario =
            serde_json::json!({ "name": "t", "sweep": { "samples": samples, "seed": 0 } });
        SweepMeta {
            spec_hash: spec_hash(&version, &scenario),
            flexlink_version: version,
            scenario,
            seed: 0,
            samples_per_point: samples,
            total_samples: samples,
            grid_keys: Vec::new(),
            points: vec![super::super::meta::PointMeta {
                values: Vec::new(),
                cells: Vec::new(),
                law: "1".into(),
            }],
            drawn_columns: Vec::new(),
            columns: columns(&[], &[]).unwrap(),
        }
    }

    #[test]
    fn hand_edited_shard_files_are_refused_with_a_reason() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("samples.csv");
        std::fs::write(&csv, "index\n0\n").unwrap();
        let sum = || BTreeMap::from([("samples.csv".to_string(), sha256_file(&csv).unwrap())]);
        let refused = |m: &ShardManifest| {
            std::fs::write(
                dir.path().join("shard.json"),
                serde_json::to_string(m).unwrap(),
            )
            .unwrap();
            merge(&[dir.path().to_path_buf()]).unwrap_err().to_string()
        };
        let good = ShardManifest::new(&meta(1), Shard::ALL, 1, 1, sum());
        // Shard 0/1: no such slice.
        let mut m = good.clone();
        m.shard = Shard { index: 0, count: 1 };
        let e = refused(&m);
        assert!(e.contains("shard 0/1 is not K/N"), "{e}");
        // A count far beyond the samples, which would size a table.
        let mut m = good.clone();
        m.shard = Shard {
            index: 1,
            count: usize::MAX,
        };
        let e = refused(&m);
        assert!(e.contains("more shards than samples"), "{e}");
        // A total that is not samples x points, and one beyond any sweep.
        let mut m = good.clone();
        m.sweep.total_samples = 2;
        assert!(refused(&m).contains("total_samples 2 is not"));
        let mut m = good.clone();
        m.sweep.samples_per_point = usize::MAX;
        m.sweep.total_samples = usize::MAX;
        assert!(refused(&m).contains("more than a sweep has"));
        // An edited scenario no longer matches its hash.
        let mut m = good.clone();
        m.sweep.scenario = serde_json::json!({ "name": "u" });
        assert!(refused(&m).contains("spec_hash"));
        // A grid point with a value for a key that does not exist.
        let mut m = good.clone();
        m.sweep.points[0].values.push(serde_json::json!(1.0));
        assert!(refused(&m).contains("grid point 0 has 1 values"));
        // A file name that leaves the directory.
        let mut m = good.clone();
        m.files.insert("../elsewhere".into(), "0".repeat(64));
        assert!(refused(&m).contains("not a file the sweep writes"));
        // samples.csv changed after its checksum was taken: refused, naming the file.
        let mut m = good.clone();
        m.files.insert("samples.csv".into(), "0".repeat(64));
        let e = refused(&m);
        assert!(
            e.contains("samples.csv") && e.contains("was changed after the sweep wrote it"),
            "{e}"
        );
        // Columns that do not hold the sample's fields, matched by the CSV's header.
        let e = refused(&good);
        assert!(e.contains("the header differs"), "{e}");
    }
}
