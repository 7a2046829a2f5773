//! The plan of a sweep: the `[sweep]` section as run, every grid point's scenario and what the
//! samples of a grid point share.

use std::sync::Arc;

use super::meta::{PointMeta, SweepMeta};
use super::records::{columns, value_cell};
use super::streams::fnv1a;
use crate::error::{Error, Result};
use crate::pipeline::{design_for_run, rig_plant, sim_plant, Designed};
use crate::scenario::keypath::{Draft, ScenarioTree};
use crate::scenario::sweep_spec::{inline, key_name, GridAxis, SweepSpec, MAX_SAMPLES};
use crate::scenario::{LawKind, Scenario};
use crate::sim::engine::{sample_count, ReferenceTable, SimPlant};
use crate::sim::rig::RigPlant;

/// A reference table is shared between samples when it has at most this many points (24 bytes
/// each); longer runs evaluate the reference at each step.
pub(crate) const MAX_TABLE_POINTS: usize = 4_000_000;
/// Peak bytes per sample of a sweep with one drawn value, measured: the slope of the maximum
/// resident set size (`/usr/bin/time -v`) between 20,000, 100,000 and 200,000 samples of a
/// 100-step scenario on one thread (846 to 850 bytes: the record, its statistics and its
/// `samples.csv` row); each further drawn value adds 8.
pub(crate) const BYTES_PER_RECORD: usize = 850;

/// A shared part of a grid point's samples: computed once, or its error, every sample's.
pub(super) type Shared<T> = Option<std::result::Result<Arc<T>, Arc<Error>>>;

/// What the samples of a grid point share.
pub(super) struct Point {
    /// The grid point's scenario (the samples' without their draws).
    pub(super) scenario: Scenario,
    /// The same as a tree, to which the draws are applied.
    pub(super) tree: ScenarioTree,
    /// The design, when no random key changes it.
    pub(super) design: Shared<Designed>,
    /// The simulated plant, when no random key changes it (the paper's loop).
    pub(super) plant: Shared<SimPlant>,
    /// The rig's plant, when no random key changes it or the design (the rig's loop).
    pub(super) rig_plant: Shared<RigPlant>,
    /// The reference at every sample time, when no random key changes it and it is short
    /// enough.
    pub(super) table: Option<Arc<ReferenceTable>>,
    /// Per random key: the length of its list (`None` for a number).
    pub(super) list_len: Vec<Option<usize>>,
    /// Per random key: its base value(s), for relative draws.
    pub(super) bases: Vec<Option<Vec<f64>>>,
}

/// Which costly parts the samples of a grid point share: those no random key touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Sharing {
    design: bool,
    plant: bool,
    table: bool,
}

impl Sharing {
    /// For a grid point of the paper's loop, or of the rig's (`rig`): there the design includes
    /// the estimator, designed from `[sensors]` and `[estimator]` at the controller period, and
    /// the plant is mapped to the design's coordinates, so it is shared only with the design.
    fn of(spec: &SweepSpec, rig: bool) -> Self {
        let touches = |tops: &[&str]| spec.parameters.iter().any(|p| tops.contains(&p.path.top()));
        if rig {
            let design = !touches(&[
                "arm",
                "motor",
                "model",
                "design",
                "sensors",
                "estimator",
                "simulation",
            ]);
            return Self {
                design,
                plant: design && !touches(&["plant"]),
                table: false,
            };
        }
        Self {
            design: !touches(&["arm", "motor", "model", "design"]),
            plant: !touches(&["arm", "motor", "model", "plant", "simulation"]),
            table: !touches(&["reference", "simulation"]),
        }
    }
}

/// A sweep ready to run: the spec, the grid points with what their samples share.
pub struct Plan {
    pub(super) spec: SweepSpec,
    pub(super) scenario: Scenario,
    pub(super) points: Vec<Point>,
    pub(super) meta: SweepMeta,
    sharing: Sharing,
}

impl std::fmt::Debug for Plan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plan")
            .field("spec", &self.spec)
            .field("meta", &self.meta)
            .finish_non_exhaustive()
    }
}

/// The name of a law in `samples.csv` and the statistics.
pub(super) fn law_name(k: LawKind) -> &'static str {
    k.name()
}

/// The reference table of scenario `s`, shared with an earlier grid point's when equal; `None`
/// when it would be longer than [`MAX_TABLE_POINTS`].
fn table_for(s: &Scenario, tables: &mut Vec<Arc<ReferenceTable>>) -> Option<Arc<ReferenceTable>> {
    let samples = sample_count(s.simulation.step, s.simulation.duration).ok()?;
    if samples > MAX_TABLE_POINTS {
        return None;
    }
    if let Some(t) = tables
        .iter()
        .find(|t| *t.spec() == s.reference && t.step() == s.simulation.step && t.len() == samples)
    {
        return Some(t.clone());
    }
    let t = Arc::new(ReferenceTable::new(s.reference, s.simulation.step, samples));
    tables.push(t.clone());
    Some(t)
}

/// The grid values of point `g`: mixed radix over the axes, the first slowest.
fn grid_values(grid: &[GridAxis], mut g: usize) -> Vec<&toml::Value> {
    let mut out = vec![None; grid.len()];
    for (k, axis) in grid.iter().enumerate().rev() {
        let n = axis.values.len();
        out[k] = Some(&axis.values[g % n]);
        g /= n;
    }
    out.into_iter()
        .map(|v| v.expect("every axis visited"))
        .collect()
}

/// The hash of `SweepMeta::spec_hash`: FNV-1a of the version and the resolved scenario's JSON.
pub(super) fn spec_hash(version: &str, scenario: &serde_json::Value) -> String {
    format!("{:016x}", fnv1a(&format!("{version}\n{scenario}")))
}

impl Plan {
    /// Prepares the sweep of scenario `s`, with `samples` and `seed` overriding the `[sweep]`
    /// section's: resolves every grid point and computes what their samples share.
    pub fn new(s: &Scenario, samples: Option<usize>, seed: Option<u64>) -> Result<Self> {
        let (spec, scenario) = resolve(with_overrides(s, samples, seed)?)?;
        let sharing = Sharing::of(&spec, scenario.is_rig());
        let base = Scenario {
            sweep: None,
            ..scenario.clone()
        };
        let base = Draft::new(&base)?;
        let mut tables = Vec::new();
        let (points, point_meta): (Vec<Point>, Vec<PointMeta>) = (0..spec.grid_points())
            .map(|g| grid_point(&spec, &base, g, &mut tables))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .unzip();
        let drawn_columns = drawn_columns(&spec, &points)?;
        let grid_keys: Vec<String> = spec
            .grid
            .iter()
            .map(|a| a.path.as_str().to_string())
            .collect();
        let columns = columns(&grid_keys, &drawn_columns)?;
        let scenario_json = serde_json::to_value(&scenario).map_err(|e| Error::Output {
            what: "the scenario as JSON".into(),
            detail: e.to_string(),
        })?;
        let version = env!("CARGO_PKG_VERSION").to_string();
        let spec_hash = spec_hash(&version, &scenario_json);
        let meta = SweepMeta {
            flexlink_version: version,
            spec_hash,
            scenario: scenario_json,
            seed: spec.seed,
            samples_per_point: spec.samples,
            total_samples: spec.total_samples(),
            grid_keys,
            points: point_meta,
            drawn_columns,
            columns,
        };
        Ok(Self {
            spec,
            scenario,
            points,
            meta,
            sharing,
        })
    }

    /// The resolved scenario.
    pub(crate) fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The description recorded in `shard.json`.
    pub fn meta(&self) -> &SweepMeta {
        &self.meta
    }

    /// Number of samples of the whole sweep.
    pub(crate) fn total_samples(&self) -> usize {
        self.meta.total_samples
    }

    /// Refuses, before any sample runs, a shard of `planned` samples whose records would not
    /// fit in memory: the records are kept until the statistics and `samples.csv` are written,
    /// 850 bytes each (measured) and 8 more per drawn value, asked of the system in one block
    /// (as a run's signals are, and for the same reason: see the README).
    pub fn check_record_memory(&self, planned: usize) -> Result<()> {
        let (per, bytes) = record_bytes(&self.meta, planned);
        if fits(bytes) {
            return Ok(());
        }
        Err(Error::OutOfMemory {
            what: format!("keeping the records of {planned} samples ({per} bytes each)"),
            bytes,
            remedy: "lower `sweep.samples` (or `--samples`) or the number of `[sweep.grid]` \
                     points, or run the sweep in shards (`--shard K/N`)"
                .into(),
        })
    }

    /// Which costly parts are computed once per grid point instead of per sample: the design,
    /// the simulated plant and the reference table.
    pub fn shared(&self) -> (bool, bool, bool) {
        (self.sharing.design, self.sharing.plant, self.sharing.table)
    }
}

/// The bytes a sweep keeps per record ([`BYTES_PER_RECORD`] and 8 per drawn value) and for
/// `records` of them (saturated at `usize::MAX`).
pub(crate) fn record_bytes(meta: &SweepMeta, records: usize) -> (u128, usize) {
    let per = BYTES_PER_RECORD as u128 + 8 * meta.drawn_columns.len() as u128;
    let bytes = usize::try_from(per * records as u128).unwrap_or(usize::MAX);
    (per, bytes)
}

/// Whether the system grants `bytes` in one block: asked for and given back at once, so that
/// a run that cannot fit is refused before its work, not killed while it fills its memory.
pub(crate) fn fits(bytes: usize) -> bool {
    Vec::<u8>::new().try_reserve_exact(bytes).is_ok()
}

/// Scenario `s` with the command line's `samples` and `seed` written into its `[sweep]`.
fn with_overrides(s: &Scenario, samples: Option<usize>, seed: Option<u64>) -> Result<Scenario> {
    let mut resolved = s.clone();
    let table = resolved.sweep.get_or_insert_with(toml::Table::new);
    if let Some(n) = samples {
        if n == 0 || n > MAX_SAMPLES {
            return Err(Error::invalid(
                "--samples",
                n,
                format!("must be an integer from 1 to {MAX_SAMPLES}"),
            ));
        }
        table.insert("samples".into(), toml::Value::Integer(n as i64));
    }
    if let Some(seed) = seed {
        let v = i64::try_from(seed).map_err(|_| {
            Error::invalid(
                "--seed",
                seed,
                "must be at most 9223372036854775807 (2^63 - 1)",
            )
        })?;
        table.insert("seed".into(), toml::Value::Integer(v));
    }
    Ok(resolved)
}

/// The `[sweep]` section of `resolved`, parsed, with its keys sorted; and the scenario with
/// the section's `samples` and `seed` as run written back, so that the recorded scenario is
/// the sweep as run.
fn resolve(mut resolved: Scenario) -> Result<(SweepSpec, Scenario)> {
    let mut spec = SweepSpec::from_scenario(&resolved)?;
    let table = resolved.sweep.get_or_insert_with(toml::Table::new);
    table.insert("samples".into(), toml::Value::Integer(spec.samples as i64));
    table.insert("seed".into(), toml::Value::Integer(spec.seed as i64));
    spec.parameters
        .sort_by(|a, b| a.path.as_str().cmp(b.path.as_str()));
    spec.grid
        .sort_by(|a, b| a.path.as_str().cmp(b.path.as_str()));
    Ok((spec, resolved))
}

/// Grid point `g`: its scenario (`base` with the point's grid values), checked, with what its
/// samples share.
fn grid_point(
    spec: &SweepSpec,
    base: &Draft,
    g: usize,
    tables: &mut Vec<Arc<ReferenceTable>>,
) -> Result<(Point, PointMeta)> {
    let values = grid_values(&spec.grid, g);
    let mut draft = base.clone();
    for (axis, value) in spec.grid.iter().zip(&values) {
        draft.set(&axis.path, (*value).clone()).map_err(|e| {
            Error::invalid(
                key_name("grid", axis.path.as_str()),
                inline(value),
                e.to_string(),
            )
        })?;
    }
    let scenario = draft.into_scenario().map_err(|e| {
        let described: Vec<String> = spec
            .grid
            .iter()
            .zip(&values)
            .map(|(a, v)| format!("{} = {}", a.path.as_str(), inline(v)))
            .collect();
        Error::invalid(
            "sweep.grid",
            format!("grid point {g} ({})", described.join(", ")),
            format!("is not a valid scenario: {e}"),
        )
    })?;
    let tree = ScenarioTree::new(&scenario)?;
    let list_len = spec
        .parameters
        .iter()
        .map(|p| tree.list_len(&p.path))
        .collect();
    let bases = spec.parameters.iter().map(|p| tree.base(&p.path)).collect();
    let rig = scenario.is_rig();
    let sharing = Sharing::of(spec, rig);
    let design = sharing
        .design
        .then(|| design_for_run(&scenario).map(Arc::new).map_err(Arc::new));
    let plant =
        (sharing.plant && !rig).then(|| sim_plant(&scenario).map(Arc::new).map_err(Arc::new));
    // Shared only with the design (`Sharing::of`), whose error it then is.
    let rig_plant = match (&design, sharing.plant && rig) {
        (Some(Ok(d)), true) => Some(rig_plant(&scenario, d).map(Arc::new).map_err(Arc::new)),
        (Some(Err(e)), true) => Some(Err(e.clone())),
        _ => None,
    };
    let table = if sharing.table {
        table_for(&scenario, tables)
    } else {
        None
    };
    let meta = PointMeta {
        values: values
            .iter()
            .map(|v| serde_json::to_value(v).unwrap_or(serde_json::Value::Null))
            .collect(),
        cells: values.iter().map(|v| value_cell(v)).collect(),
        law: law_name(scenario.control.law).to_string(),
    };
    let point = Point {
        scenario,
        tree,
        design,
        plant,
        rig_plant,
        table,
        list_len,
        bases,
    };
    Ok((point, meta))
}

/// The columns of the drawn values: one per scalar key, one per entry of a list key (which
/// must have the same length at every grid point).
fn drawn_columns(spec: &SweepSpec, points: &[Point]) -> Result<Vec<String>> {
    let mut drawn_columns = Vec::new();
    for (k, p) in spec.parameters.iter().enumerate() {
        let len = points[0].list_len[k];
        if let Some(g) = points.iter().position(|pt| pt.list_len[k] != len) {
            return Err(Error::invalid(
                key_name("parameters", p.path.as_str()),
                p.distribution.describe(),
                format!("is a list of {} entries at grid point 0 but {} at grid point {g}; sweep single entries (\"{}[i]\") instead", len.unwrap_or(1), points[g].list_len[k].unwrap_or(1), p.path.as_str()),
            ));
        }
        match len {
            None => drawn_columns.push(p.path.as_str().to_string()),
            Some(n) => drawn_columns.extend((0..n).map(|i| format!("{}[{i}]", p.path.as_str()))),
        }
    }
    Ok(drawn_columns)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::keypath::KeyPath;

    #[test]
    fn grid_points_count_in_mixed_radix_first_key_slowest() {
        let axis = |name: &str, n: i64| GridAxis {
            path: KeyPath::parse(name).unwrap(),
            values: (0..n).map(toml::Value::Integer).collect(),
        };
        let grid = [axis("a", 2), axis("b", 3)];
        let got: Vec<Vec<i64>> = (0..6)
            .map(|g| {
                grid_values(&grid, g)
                    .iter()
                    .map(|v| v.as_integer().unwrap())
                    .collect()
            })
            .collect();
        assert_eq!(got, [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [1, 2]]);
    }

    #[test]
    fn long_samples_are_not_capped() {
        // 3000 s / 1e-4 s = 3e7 steps per sample: the metrics take fixed memory, so the plan
        // has no cap on the steps of a sample (the old one was 2.5e7).
        let s = Scenario::from_toml("[simulation]\nduration = 3000.0\nstep = 1e-4\n[sweep.grid]\n\"control.gain\" = [0.1]\n", "<t>").unwrap();
        assert!(Plan::new(&s, None, None).is_ok());
    }
}
