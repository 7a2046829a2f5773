//! Benchmark of the metrics' accumulator alone (issue 16): the cost of one
//! [`MetricAccumulator::push`] per step, the spectral estimate's segments included (one
//! 4096-point real FFT every 2048 steps), on the signals of a recorded run of the default
//! scenario (1e6 steps at h = 1e-5 s, law 1, 2 modes), and of [`compute`] on them (the same
//! accumulator fed from memory).
//!
//! Throughputs are in samples per second (criterion's "elem/s"; ns per step is its inverse).
//! Run with `cargo bench -p flexlink-benches --bench metrics`. The loop with the metrics is
//! `simulate_1e6` of `cargo bench -p flexlink-benches --bench closed_loop` (`with_metrics`).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use flexlink::pipeline::{build_controller, design, metric_settings, sim_plant, sim_settings};
use flexlink::scenario::Scenario;
use flexlink::sim::metrics::{compute, MetricAccumulator};
use flexlink::sim::simulate;

fn accumulator(c: &mut Criterion) {
    let s = Scenario::from_toml("[simulation]\nduration = 10.0\nstep = 1e-5\n", "<bench>")
        .expect("valid bench scenario");
    let d = design(&s).unwrap();
    let plant = sim_plant(&s).unwrap();
    let mut ctl = build_controller(&s, &d).unwrap();
    let run = simulate(&plant, &mut ctl, &sim_settings(&s, true)).unwrap();
    let ms = metric_settings(&s);
    let n = run.samples;
    let mut g = c.benchmark_group("metrics_1e6");
    g.throughput(Throughput::Elements(n as u64));
    g.measurement_time(Duration::from_secs(10));
    g.sample_size(20);
    let mut acc = MetricAccumulator::new(run.step, &ms).unwrap();
    g.bench_function("accumulator_push", |b| {
        b.iter(|| {
            acc.reset(run.step, &ms).unwrap();
            for k in 0..n {
                acc.push(
                    run.theta[k],
                    run.theta_ref[k],
                    run.deflection[k],
                    run.u[k],
                    run.s[k],
                );
            }
            black_box(acc.finish())
        })
    });
    g.bench_function("compute", |b| {
        b.iter(|| black_box(compute(&run.signals(), &ms).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, accumulator);
criterion_main!(benches);
