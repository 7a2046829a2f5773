//! A full run streamed (issue 16): its CSV written and its figure gathered block by block as
//! it proceeds, in memory that does not grow with its length; the bytes and the metrics are
//! those of the recorded run.

use std::path::Path;
use std::process::{Command, Output};

use flexlink::pipeline::{prepare, run_scenario, run_scenario_metrics, sim_settings};
use flexlink::presentation::timeseries::{write_timeseries, TimeseriesWriter};
use flexlink::sim::engine::{Block, BLOCK_SAMPLES};
use flexlink::study::run::RunPlot;
use flexlink::{Error, Scenario};

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, "<test>").unwrap()
}

/// A short paper run of each law family and a rig run (encoder, strain gauge, Kalman filter,
/// a plant of four modes, ten plant steps per controller period).
const CASES: [&str; 5] = [
    "[simulation]\nduration = 0.4\n[output]\nevery = 3\n",
    "[simulation]\nduration = 0.9\n[control]\nlaw = \"switching-gain\"\n[output]\nevery = 1\n",
    "[simulation]\nduration = 0.5\n[control]\nlaw = \"lqr\"\n",
    "[simulation]\nduration = 3.0\n[plant]\ncoefficient_change = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]\n",
    "[model]\nbasis = \"clamped-free\"\n[plant.model]\nmodes = 4\n\
     [simulation]\nduration = 0.6\nstep = 1e-4\ncontroller_period = 1e-3\n\
     [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\n\
     [estimator]\nkind = \"kalman\"\n[output]\nevery = 7\n",
];

/// The streamed run of `s`: its CSV's bytes, the blocks' lengths and starts, and its metrics.
fn streamed(
    s: &Scenario,
) -> (
    Vec<u8>,
    Vec<(usize, usize)>,
    flexlink::pipeline::ScenarioMetrics,
) {
    let p = prepare(s, flexlink::design(s).unwrap()).unwrap();
    let mut bytes = Vec::new();
    let mut w = TimeseriesWriter::new(
        &mut bytes,
        p.recorded_states(),
        p.is_rig(),
        p.tip_length(),
        s.simulation.step,
    )
    .unwrap();
    let mut blocks = Vec::new();
    let r = p
        .run_blocks(s, sim_settings(s, false), false, &mut |b: &Block| {
            blocks.push((b.start, b.len()));
            w.write_block(b)
        })
        .unwrap();
    w.finish().unwrap();
    (bytes, blocks, r)
}

/// The CSV written as the run proceeds is, byte for byte, the CSV of the recorded run (the
/// writer of the earlier releases, kept for recorded runs); its metrics are those of the
/// recorded run and of `--summary-only`, bit for bit; the blocks are consecutive, of
/// [`BLOCK_SAMPLES`] but the last, and cover the run.
#[test]
fn a_streamed_run_writes_the_recorded_runs_csv_and_metrics() {
    for text in CASES {
        let s = scenario(text);
        let (bytes, blocks, r) = streamed(&s);
        let recorded = run_scenario(&s).unwrap();
        let mut expected = Vec::new();
        write_timeseries(&mut expected, &recorded).unwrap();
        assert!(bytes == expected, "{text}: the CSVs differ");
        assert_eq!(
            format!("{:?}", r.run.metrics),
            format!("{:?}", recorded.metrics),
            "{text}"
        );
        let short = run_scenario_metrics(&s, false).unwrap();
        assert_eq!(
            format!("{:?}", r.run.metrics),
            format!("{:?}", short.run.metrics),
            "{text}"
        );
        assert_eq!(r.run.samples, recorded.run.samples, "{text}");
        assert_eq!(r.run.diverged_at, recorded.run.diverged_at, "{text}");
        assert_eq!(r.run.x_end, recorded.run.x_end, "{text}");
        assert_eq!(
            format!("{:?}", r.rig),
            format!("{:?}", recorded.rig.as_ref().map(|o| o.metrics)),
            "{text}"
        );
        let mut next = 0;
        for (i, &(start, len)) in blocks.iter().enumerate() {
            assert_eq!(start, next, "{text}");
            assert!(len == BLOCK_SAMPLES || i + 1 == blocks.len(), "{text}");
            next += len;
        }
        assert_eq!(next, recorded.run.samples, "{text}");
    }
}

/// A run of 2e6 steps (500 blocks) keeps its memory: every block has the capacities it was
/// made with, the figure's buffers too, and the CSV goes to its writer. Peak memory is then
/// independent of the run's length by construction (the buffers are all there is).
#[test]
fn a_long_streamed_run_keeps_fixed_buffers() {
    for text in [
        "[simulation]\nduration = 20.0\nstep = 1e-5\n",
        "[model]\nbasis = \"clamped-free\"\n[plant.model]\nmodes = 3\n\
         [simulation]\nduration = 20.0\nstep = 1e-5\ncontroller_period = 1e-4\n\
         [sensors]\nencoder_counts = 4096\n[estimator]\nkind = \"kalman\"\n",
    ] {
        let s = scenario(text);
        let p = prepare(&s, flexlink::design(&s).unwrap()).unwrap();
        let h = s.simulation.step;
        let rig = p.is_rig().then(|| p.tip_length());
        let mut plot = RunPlot::new(h, 2_000_000, rig);
        let plot_capacities = plot.capacities();
        let mut w = TimeseriesWriter::new(
            std::io::sink(),
            p.recorded_states(),
            p.is_rig(),
            p.tip_length(),
            h,
        )
        .unwrap();
        let mut first: Option<[usize; 11]> = None;
        let mut count = 0;
        let r = p
            .run_blocks(&s, sim_settings(&s, false), false, &mut |b: &Block| {
                let c = b.capacities();
                assert_eq!(*first.get_or_insert(c), c, "a block's buffer grew");
                assert!(b.len() <= BLOCK_SAMPLES);
                count += 1;
                plot.push_block(b)?;
                w.write_block(b)
            })
            .unwrap();
        w.finish().unwrap();
        assert_eq!(r.run.samples, 2_000_000, "{text}");
        assert!(!r.run.diverged, "{text}");
        assert_eq!(count, 2_000_000usize.div_ceil(BLOCK_SAMPLES), "{text}");
        assert_eq!(plot.len(), 2_000_000);
        assert_eq!(
            plot.capacities(),
            plot_capacities,
            "the figure's buffers grew"
        );
        let first = first.unwrap();
        assert!(first.iter().all(|&c| c <= BLOCK_SAMPLES * 24), "{first:?}");
    }
}

/// An output that fails (a full disk) stops the run with the output's error, and no block is
/// handed on after the failure.
#[test]
fn a_failing_output_stops_the_run_with_its_error() {
    struct Full(usize);
    impl std::io::Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.0 < buf.len() {
                return Err(std::io::Error::from_raw_os_error(28));
            }
            self.0 -= buf.len();
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    for text in [CASES[1], CASES[4]] {
        let s = scenario(text);
        let p = prepare(&s, flexlink::design(&s).unwrap()).unwrap();
        let mut w = TimeseriesWriter::new(
            Full(200_000),
            p.recorded_states(),
            p.is_rig(),
            p.tip_length(),
            s.simulation.step,
        )
        .unwrap();
        let (mut calls, mut failed_at) = (0, None);
        let e = p
            .run_blocks(&s, sim_settings(&s, false), false, &mut |b: &Block| {
                assert!(failed_at.is_none(), "a block after the failure");
                calls += 1;
                let r = w.write_block(b);
                if r.is_err() {
                    failed_at = Some(calls);
                }
                r
            })
            .unwrap_err();
        assert!(
            matches!(&e, Error::Output { what, .. } if what == "timeseries.csv"),
            "{e}"
        );
        assert!(e.to_string().contains("No space left on device"), "{e}");
        assert!(failed_at.is_some() && calls >= 1, "{text}");
    }
}

fn flexlink(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(args)
        .output()
        .unwrap()
}

fn simulate(scenario: &Path, out: &Path) -> Output {
    flexlink(&[
        "simulate".as_ref(),
        scenario.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ])
}

/// With every sample in the CSV, `flexlink plot` draws a long run (whose envelopes merged
/// their buckets several times) and a diverged one (zoomed on its last periods) again byte
/// for byte: the CSV's numbers read back as the run's and go through the same envelopes.
#[test]
fn plot_draws_long_and_diverged_runs_again_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for (i, text) in [
        "[simulation]\nduration = 2.0\n[output]\nevery = 1\n",
        "[simulation]\nduration = 3.0\n[output]\nevery = 1\n\
         [plant]\ncoefficient_change = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]\n",
        "[model]\nbasis = \"clamped-free\"\n[plant.model]\nmodes = 4\n\
         [simulation]\nduration = 1.0\nstep = 1e-4\ncontroller_period = 1e-3\n\
         [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\n\
         [estimator]\nkind = \"kalman\"\n[output]\nevery = 1\n",
    ]
    .iter()
    .enumerate()
    {
        let f = dir.path().join(format!("s{i}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = dir.path().join(format!("out{i}"));
        let o = simulate(&f, &out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let svg = std::fs::read(out.join("run.svg")).unwrap();
        let png = std::fs::read(out.join("run.png")).unwrap();
        let page = std::fs::read(out.join("run.html")).unwrap();
        for n in ["run.svg", "run.png", "run.html"] {
            std::fs::remove_file(out.join(n)).unwrap();
        }
        let o = flexlink(&["plot".as_ref(), out.as_os_str()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::read(out.join("run.svg")).unwrap() == svg, "{text}");
        assert!(std::fs::read(out.join("run.png")).unwrap() == png, "{text}");
        assert!(
            std::fs::read(out.join("run.html")).unwrap() == page,
            "{text}"
        );
    }
}

/// A block built by hand that no run would hand on is refused with what does not fit, by the
/// writer and by the figure, instead of a panic on an index.
#[test]
fn a_malformed_block_is_refused_with_its_sizes() {
    let good = || {
        let mut b = Block::new(2, 1, false);
        b.start = 10;
        for v in [
            &mut b.theta,
            &mut b.theta_ref,
            &mut b.deflection,
            &mut b.u,
            &mut b.s,
        ] {
            v.extend([0.1, 0.2, 0.3]);
        }
        b.state_index.extend([10, 11, 12]);
        b.states.extend([0.0; 6]);
        b
    };
    let mut w = TimeseriesWriter::new(Vec::new(), 2, false, 0.5, 1e-3).unwrap();
    w.write_block(&good()).unwrap();
    let mut short_u = good();
    short_u.u.pop();
    let mut before_start = good();
    before_start.state_index[0] = 3;
    let mut few_states = good();
    few_states.states.pop();
    let mut one_rig_column = good();
    one_rig_column.rig[1].extend([1.0, 2.0, 3.0]);
    for (b, words) in [
        (short_u, ["u", "2", "3"]),
        (before_start, ["state_index", "10", "13"]),
        (few_states, ["states", "5", "3"]),
        (one_rig_column, ["rig", "3", "0"]),
    ] {
        let e = w.write_block(&b).unwrap_err().to_string();
        assert!(words.iter().all(|w| e.contains(w)), "{e}");
        let mut plot = RunPlot::new(1e-3, 100, None);
        let e = plot.push_block(&b).unwrap_err().to_string();
        assert!(words.iter().all(|w| e.contains(w)), "{e}");
        assert!(plot.is_empty());
    }
    // A block of other states than the writer's.
    let e = w
        .write_block(&Block::new(3, 1, false))
        .unwrap_err()
        .to_string();
    assert!(e.contains('3') && e.contains('2'), "{e}");
}
