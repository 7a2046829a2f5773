//! Benchmark of the rig's loop (issue 14): the paper's two-mode design (clamped-free basis) on a
//! 6-mode clamped-free plant (14 states), read by a 4096-count encoder and a noisy root strain
//! gauge, with the steady-state Kalman filter, 10^6 steps at 10 kHz, no signals kept; and, in the
//! same run for comparison, the paper's loop (`simulate`, 6 states, law 1) over 10^6 steps.
//! Each also runs on slices (`.../slices`), the build a processor without AVX2 runs and the rig's
//! loop runs for sizes it has no fixed-size build of: the same bits, at the cost measured here.
//!
//! Throughputs are in closed-loop steps per second (criterion's "elem/s"). Run with
//! `cargo bench -p flexlink-benches --bench rig_loop`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use flexlink::control::estimator::AnyEstimator;
use flexlink::pipeline::{build_controller, design, rig_plant, sim_plant, sim_settings};
use flexlink::scenario::Scenario;
use flexlink::sim::engine::force_baseline_loop;
use flexlink::sim::rig::{force_slice_loop, simulate_rig, DesignOutputs, RigSettings, Sensors};
use flexlink::sim::simulate;

const RIG: &str = "[model]\nbasis = \"clamped-free\"\n[plant.model]\nmodes = 6\n\
    [simulation]\nduration = 100.0\nstep = 1e-4\n\
    [sensors]\nencoder_counts = 4096\nstrain_gauge = true\nstrain_noise = 1e-6\nseed = 1\n\
    [estimator]\nkind = \"kalman\"\n";

fn rig(c: &mut Criterion) {
    let mut g = c.benchmark_group("rig_1e6");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(1_000_000));

    let s = Scenario::from_toml(RIG, "<bench>").expect("valid bench scenario");
    let d = design(&s).unwrap();
    let plant = rig_plant(&s, &d).unwrap();
    assert_eq!(plant.n_states(), 14);
    let spec = s.sensors.unwrap();
    let settings = RigSettings {
        sim: sim_settings(&s, false),
        substeps: 1,
        delay: false,
        dac_resolution: None,
        voltage_limit: None,
    };
    let outputs = DesignOutputs {
        length: d.plant.arm.length,
        tip_shape: d.plant.tip_shape.as_slice(),
    };
    for (name, slices) in [("6modes_14states", false), ("6modes_14states/slices", true)] {
        g.bench_with_input(BenchmarkId::new("kalman", name), &(), |b, _| {
            let before = force_slice_loop(slices);
            b.iter(|| {
                let mut sensors = Sensors::new(spec, &plant);
                let mut est = AnyEstimator::new(d.estimator.as_ref().unwrap()).unwrap();
                let mut ctl = build_controller(&s, &d).unwrap();
                let run = simulate_rig(
                    &plant,
                    &mut sensors,
                    &mut est,
                    &mut ctl,
                    outputs,
                    spec.channels().len(),
                    &settings,
                )
                .unwrap();
                assert!(!run.run.diverged);
                black_box(run.metrics.rms_theta_estimation_error)
            });
            force_slice_loop(before);
        });
    }

    // The paper's loop over as many steps, in the same run.
    let p =
        Scenario::from_toml("[simulation]\nduration = 100.0\nstep = 1e-4\n", "<bench>").unwrap();
    let dp = design(&p).unwrap();
    let pp = sim_plant(&p).unwrap();
    let sp = sim_settings(&p, false);
    for (name, slices) in [("2modes_6states", false), ("2modes_6states/slices", true)] {
        g.bench_with_input(BenchmarkId::new("paper_loop", name), &(), |b, _| {
            let before = force_baseline_loop(slices);
            b.iter(|| {
                let run = simulate(&pp, &mut build_controller(&p, &dp).unwrap(), &sp).unwrap();
                black_box(run.samples)
            });
            force_baseline_loop(before);
        });
    }
    g.finish();
}

criterion_group!(benches, rig);
criterion_main!(benches);
