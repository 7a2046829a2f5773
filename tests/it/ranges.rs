//! Every numeric key at extreme values (issue 17): a range keeps the model computable, so that a
//! refusal names the key the user wrote, and a derived quantity that overflows names the keys it
//! came from.
//!
//! The keys are those of the README's key table (read by [`readme_keys`], so a key added there is
//! tested here); which of them are numbers, and the lengths of the lists, come from the resolved
//! scenario a run writes to `summary.json`. Each key is set in turn, in each context that uses it
//! (a law, an estimator, the rig's loop), to 1e308, -1e308, 0, 5e-324, -0, -1, inf, -inf and nan
//! (integers: also the extremes of i64, -1 and 0). `design` and `simulate --summary-only` must
//! then either succeed (with a summary whose metrics are numbers or the documented `null`, and no
//! NaN in the report) or refuse with exit status 2 and a message whose key is the one set (or, for
//! an entry of a list, the list) and which shows the value. Never a panic, never another key,
//! never none.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value as Json;

use crate::simulate_cli::readme_keys;

/// The settings under which keys are used (added to a 0.01 s run): each law, the options that
/// are off by default, each estimator and the rig's loop. A key is tested in the paper's loop, in
/// the rig with a Kalman filter, and in every context that sets a key of its top-level table.
const CONTEXTS: &[(&str, &str)] = &[
    ("paper", ""),
    ("law 2", "[control]\nlaw = \"switching-gain\"\n"),
    (
        "law 2 with delta",
        "[control]\nlaw = \"switching-gain\"\ndelta = [0.0, 9.5e8, 7.6e7, 1.1e6, 3.5e4, 14.0]\n",
    ),
    (
        "options",
        "[control]\nboundary_layer = 0.01\n[actuator]\nvoltage_limit = 10.0\n\
         [design]\ndamping_floor = 0.1\n\
         [plant]\ncoefficient_change = [-0.4, 0.32, -0.2, 0.09, 0.4, 0.4]\n",
    ),
    ("super-twisting", "[control]\nlaw = \"super-twisting\"\n"),
    (
        "super-twisting with gains",
        "[control]\nlaw = \"super-twisting\"\n[control.super_twisting]\nk1 = 5.0\nk2 = 12.0\n",
    ),
    ("lqr", "[control]\nlaw = \"lqr\"\n"),
    (
        "explicit poles",
        "[design]\npoles = [[-6, 0], [-7.5, 0], [-33, 34], [-33, -34], [-36, 63], [-36, -63]]\n",
    ),
    (
        "quintic",
        "[reference]\nkind = \"quintic\"\nmove_time = 0.005\nstart_time = 0.001\n",
    ),
    ("ramp", "[reference]\nkind = \"ramp\"\nmove_time = 0.005\n"),
    (
        "rig: kalman",
        "[simulation]\ncontroller_period = 2e-4\ndelay = 1\n[actuator]\ndac_resolution = 1e-3\n\
         [plant.model]\nmodes = 3\n\
         [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\n\
         strain_bias = 1e-7\ntachometer = true\ntachometer_noise = 1e-3\ntip_sensor = true\n\
         tip_noise = 1e-5\nseed = 1\n\
         [estimator]\nkind = \"kalman\"\nmeasurement_noise = [1e-4, 1e-6, 1e-3, 1e-5]\n",
    ),
    (
        "rig: luenberger",
        "[sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\n[estimator]\n\
         kind = \"luenberger\"\n\
         poles = [[-60, 0], [-75, 0], [-330, 340], [-330, -340], [-360, 630], [-360, -630]]\n",
    ),
    (
        "rig: filtered derivative",
        "[sensors]\nencoder_counts = 4096\n[estimator]\nkind = \"filtered-derivative\"\n",
    ),
];

const FLOATS: &[f64] = &[
    1e308,
    -1e308,
    0.0,
    5e-324,
    -0.0,
    -1.0,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
];
const INTEGERS: &[i64] = &[i64::MAX, i64::MIN, -1, 0];

fn flexlink(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .output()
        .unwrap()
}

/// One step of a key path: a table's key or a list's index.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// A key path as messages write it: `plant.arm.length`, `design.poles[0][1]`.
fn dotted(path: &[Step]) -> String {
    let mut s = String::new();
    for step in path {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn get<'a>(v: &'a Json, path: &[Step]) -> Option<&'a Json> {
    path.iter().try_fold(v, |v, step| match step {
        Step::Key(k) => v.get(k),
        Step::Index(i) => v.get(i),
    })
}

/// The numeric leaves under `path` of a resolved scenario: (path, is an integer).
fn leaves(v: &Json, path: Vec<Step>, out: &mut Vec<(Vec<Step>, bool)>) {
    match v {
        Json::Number(n) => out.push((path, !n.is_f64())),
        Json::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                let mut p = path.clone();
                p.push(Step::Index(i));
                leaves(e, p, out);
            }
        }
        Json::Object(o) => {
            for (k, e) in o {
                let mut p = path.clone();
                p.push(Step::Key(k.clone()));
                leaves(e, p, out);
            }
        }
        _ => {}
    }
}

fn to_toml(v: &Json) -> toml::Value {
    match v {
        Json::Number(n) if n.is_f64() => toml::Value::Float(n.as_f64().unwrap()),
        Json::Number(n) => toml::Value::Integer(n.as_i64().unwrap()),
        Json::Bool(b) => toml::Value::Boolean(*b),
        Json::String(s) => toml::Value::String(s.clone()),
        Json::Array(a) => toml::Value::Array(a.iter().map(to_toml).collect()),
        Json::Object(o) => {
            toml::Value::Table(o.iter().map(|(k, v)| (k.clone(), to_toml(v))).collect())
        }
        Json::Null => unreachable!("a resolved leaf's list holds no null"),
    }
}

/// The context's tree with `value` at `path`. A list the context does not set is set whole, from
/// its resolved value, with the one entry changed.
fn with_value(
    context: &toml::Table,
    resolved: &Json,
    path: &[Step],
    value: toml::Value,
) -> toml::Table {
    let mut tree = context.clone();
    let list_at = path.iter().position(|s| matches!(s, Step::Index(_)));
    let keys = &path[..list_at.unwrap_or(path.len())];
    let mut table = &mut tree;
    for step in &keys[..keys.len() - 1] {
        let Step::Key(k) = step else { unreachable!() };
        table = table
            .entry(k.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("a table");
    }
    let Step::Key(last) = &keys[keys.len() - 1] else {
        unreachable!()
    };
    match list_at {
        None => {
            table.insert(last.clone(), value);
        }
        Some(at) => {
            let list = table
                .entry(last.clone())
                .or_insert_with(|| to_toml(get(resolved, keys).expect("the resolved list")));
            let mut slot = list;
            for step in &path[at..] {
                let Step::Index(i) = step else { unreachable!() };
                slot = &mut slot.as_array_mut().expect("a list")[*i];
            }
            *slot = value;
        }
    }
    tree
}

/// The forms in which a message may show `value`: as written in the file, in exponent form, or
/// plain when that is short.
fn shown(value: &toml::Value) -> Vec<String> {
    match value {
        toml::Value::Float(v) => {
            let mut forms = vec![toml::Value::Float(*v).to_string(), format!("{v:e}")];
            if v.to_string().len() <= 12 {
                forms.push(v.to_string());
            }
            forms
        }
        other => vec![other.to_string()],
    }
}

/// What is wrong with one run's outcome, if anything.
fn judge(
    key: &str,
    value: &toml::Value,
    cmd: &str,
    out: &Output,
    summary: Option<&Path>,
) -> Option<String> {
    let err = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    if err.contains("panicked") || err.contains("internal error") {
        return Some(format!("panicked: {err}"));
    }
    match out.status.code() {
        Some(0) => {
            if stdout.contains("NaN") {
                return Some(format!("succeeded with NaN in the report: {stdout}"));
            }
            if let Some(path) = summary {
                let text = std::fs::read_to_string(path).ok()?;
                let json: Json = match serde_json::from_str(&text) {
                    Ok(j) => j,
                    Err(e) => return Some(format!("summary.json does not parse ({e})")),
                };
                let Some(metrics) = json["metrics"].as_object() else {
                    return Some("summary.json has no metrics".into());
                };
                for (name, m) in metrics {
                    if !(m.is_null() || m.as_f64().is_some_and(f64::is_finite)) {
                        return Some(format!("metric {name} is {m}"));
                    }
                }
            }
            None
        }
        Some(2) => {
            // The key of the message: the first one in backquotes, or for a derived quantity
            // all those it lists ("invalid values for `a` = 1, `b` = 2: ...").
            let names = |head: &str| -> Vec<String> {
                head.split('`')
                    .skip(1)
                    .step_by(2)
                    .map(str::to_string)
                    .collect()
            };
            let named = match err.split_once("invalid values for ") {
                Some((_, rest)) => names(rest.split_once(": ").map_or(rest, |(h, _)| h)),
                None => names(&err).into_iter().take(1).collect(),
            };
            let is_key = |n: &String| {
                n == key || (key.starts_with(n.as_str()) && key[n.len()..].starts_with('['))
            };
            if !named.iter().any(is_key) {
                return Some(format!("the message names {named:?}, not `{key}`: {err}"));
            }
            if !shown(value).iter().any(|f| err.contains(f.as_str())) {
                return Some(format!(
                    "the message does not show the value {value}: {err}"
                ));
            }
            if err.contains("not in the file") {
                return Some(format!("the key is said not to be in the file: {err}"));
            }
            None
        }
        _ => Some(format!("{cmd}: status {:?}: {err}", out.status)),
    }
}

/// The bounds a range refusal states ("must be from 0.0001 m to 1000 m", "at most 1e300 V/s").
fn stated_bounds(err: &str) -> Vec<f64> {
    let number = |s: &str| {
        s.split_whitespace()
            .next()
            .and_then(|t| t.trim_end_matches([':', ',', ';', ')']).parse::<f64>().ok())
    };
    let mut out = Vec::new();
    if let Some((_, rest)) = err.split_once("must be from ") {
        out.extend(number(rest));
        if let Some((_, hi)) = rest.split_once(" to ") {
            out.extend(number(hi));
        }
    }
    if let Some((_, rest)) = err.split_once("must be at most ") {
        out.extend(number(rest));
    }
    out
}

/// A design refused with the figure that shows why (a condition number, a controllability
/// rank, the placement's error against what rounding allows): a computed result. At a bound of
/// a key's range the model is computable, and its design may still be refused so.
fn design_refusal(err: &str) -> bool {
    [
        "is too ill-conditioned: condition number",
        "is not controllable: controllability rank",
        "pole placement missed the requested poles",
    ]
    .iter()
    .any(|f| err.contains(f))
}

/// A value, short, for a failure's line.
fn short(value: &toml::Value) -> String {
    match value {
        toml::Value::Float(v) => format!("{v:e}"),
        other => other.to_string(),
    }
}

/// A key's top-level table.
fn top(path: &[Step]) -> &str {
    match &path[0] {
        Step::Key(k) => k,
        Step::Index(_) => unreachable!(),
    }
}

/// One key's numeric leaf in one context: the unit of work.
struct Item<'a> {
    context: &'a str,
    tree: &'a toml::Table,
    resolved: &'a Json,
    leaf: Vec<Step>,
    integer: bool,
}

/// What the runs of one item found.
#[derive(Default)]
struct Tally {
    failures: Vec<String>,
    runs: usize,
    bounds_tested: usize,
}

/// Runs `design` and `simulate --summary-only` on `file` (written here), writing to `out_dir`.
struct Runner {
    file: std::path::PathBuf,
    out_dir: std::path::PathBuf,
}

impl Runner {
    fn new(dir: &Path, name: &str) -> Runner {
        Runner {
            file: dir.join(format!("{name}.toml")),
            out_dir: dir.join(name),
        }
    }

    fn summary(&self) -> std::path::PathBuf {
        self.out_dir.join("summary.json")
    }

    fn simulate(&self) -> Output {
        let _ = std::fs::remove_dir_all(&self.out_dir);
        flexlink(&[
            "simulate".as_ref(),
            self.file.as_os_str(),
            "-o".as_ref(),
            self.out_dir.as_os_str(),
            "--summary-only".as_ref(),
        ])
    }

    fn design(&self) -> Output {
        flexlink(&["design".as_ref(), self.file.as_os_str()])
    }

    /// The item's values, then the bounds of each range a refusal states: at its bounds the
    /// model must compute, or be refused for another reason naming the key.
    fn run(&self, item: &Item, tally: &mut Tally) {
        let leaf_name = dotted(&item.leaf);
        let summary = self.summary();
        let mut tested: Vec<toml::Value> = Vec::new();
        let mut values: Vec<toml::Value> = FLOATS.iter().map(|&v| toml::Value::Float(v)).collect();
        if item.integer {
            values.extend(INTEGERS.iter().map(|&v| toml::Value::Integer(v)));
        }
        let mut queue: std::collections::VecDeque<(toml::Value, bool)> =
            values.into_iter().map(|v| (v, false)).collect();
        while let Some((value, at_bound)) = queue.pop_front() {
            let tree = with_value(item.tree, item.resolved, &item.leaf, value.clone());
            std::fs::write(&self.file, toml::to_string(&tree).unwrap()).unwrap();
            for cmd in ["design", "simulate"] {
                let o = if cmd == "design" {
                    self.design()
                } else {
                    self.simulate()
                };
                tally.runs += 1;
                let s = (cmd == "simulate").then_some(summary.as_path());
                let err = String::from_utf8_lossy(&o.stderr).to_string();
                let stated = stated_bounds(&err);
                let why = if at_bound && design_refusal(&err) {
                    None
                } else {
                    judge(&leaf_name, &value, cmd, &o, s)
                }
                .or_else(|| {
                    (at_bound && !stated.is_empty())
                        .then(|| format!("refused at a bound of its range: {err}"))
                });
                if let Some(why) = why {
                    let (v, context) = (short(&value), item.context);
                    tally
                        .failures
                        .push(format!("{leaf_name} = {v} ({context}, {cmd}): {why}"));
                    continue;
                }
                for b in stated.into_iter().filter(|_| !at_bound) {
                    let b = if item.integer {
                        toml::Value::Integer(b as i64)
                    } else {
                        toml::Value::Float(b)
                    };
                    if !queue.iter().any(|(v, _)| *v == b) && !tested.contains(&b) {
                        queue.push_back((b, true));
                        tally.bounds_tested += 1;
                    }
                }
            }
            tested.push(value);
        }
    }
}

/// The runs are independent processes, each item on its own files, so the items run on as
/// many threads as the machine has cores (they are most of the integration tests' time).
#[test]
fn every_numeric_key_at_extreme_values_computes_or_is_refused_naming_it() {
    let keys = readme_keys();
    assert!(keys.len() > 60, "the table was read: {} keys", keys.len());
    let dir = tempfile::tempdir().unwrap();

    // Each context, and its resolved scenario.
    let first = Runner::new(dir.path(), "context");
    let mut contexts = Vec::new();
    for (name, text) in CONTEXTS {
        let mut tree: toml::Table = toml::from_str(text).unwrap();
        let sim = tree
            .entry("simulation")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        sim.as_table_mut()
            .unwrap()
            .insert("duration".into(), toml::Value::Float(0.01));
        std::fs::write(&first.file, toml::to_string(&tree).unwrap()).unwrap();
        let o = first.simulate();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let json: Json =
            serde_json::from_str(&std::fs::read_to_string(first.summary()).unwrap()).unwrap();
        contexts.push((*name, tree, json["scenario"].clone()));
    }

    // The key's numeric leaves, in every context that resolves it.
    let mut items = Vec::new();
    let mut numeric_keys = 0;
    for (section, key, ..) in &keys {
        let path: Vec<Step> = section
            .split('.')
            .chain([key.as_str()])
            .map(|k| Step::Key(k.to_string()))
            .collect();
        let mut resolved_anywhere = false;
        let mut numeric = false;
        for (context, tree, resolved) in &contexts {
            let Some(v) = get(resolved, &path).filter(|v| !v.is_null()) else {
                continue;
            };
            resolved_anywhere = true;
            let relevant =
                *context == "paper" || *context == "rig: kalman" || tree.contains_key(top(&path));
            let mut found = Vec::new();
            leaves(v, path.clone(), &mut found);
            numeric |= !found.is_empty();
            if !relevant {
                continue;
            }
            for (leaf, integer) in found {
                items.push(Item {
                    context,
                    tree,
                    resolved,
                    leaf,
                    integer,
                });
            }
        }
        assert!(
            resolved_anywhere,
            "no context sets `{}`: add one to CONTEXTS",
            dotted(&path)
        );
        numeric_keys += usize::from(numeric);
    }
    assert!(numeric_keys > 50, "{numeric_keys} numeric keys");

    let next = std::sync::atomic::AtomicUsize::new(0);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut tallies: Vec<(usize, Tally)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|t| {
                let (items, next, dir) = (&items, &next, dir.path());
                scope.spawn(move || {
                    let runner = Runner::new(dir, &format!("worker{t}"));
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(item) = items.get(i) else {
                            return done;
                        };
                        let mut tally = Tally::default();
                        runner.run(item, &mut tally);
                        done.push((i, tally));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    // In the order of the keys, whichever thread ran them.
    tallies.sort_by_key(|(i, _)| *i);
    let runs: usize = tallies.iter().map(|(_, t)| t.runs).sum();
    let bounds_tested: usize = tallies.iter().map(|(_, t)| t.bounds_tested).sum();
    let failures: Vec<String> = tallies.into_iter().flat_map(|(_, t)| t.failures).collect();
    // The values, and the bounds of the ranges stated.
    assert!(bounds_tested > 0, "no range was stated");
    assert!(
        failures.is_empty(),
        "{} of {runs} runs failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
