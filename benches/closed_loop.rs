//! Benchmarks of the simulation core and of sweeps (issue 5).
//!
//! - `step`: one closed-loop period of the paper's 2-mode model (6 states) with law 1, through
//!   [`Stepper`]: reference (an `exp`), controller, law, exact ZOH update; and the same with the
//!   reference read from a table (`step_at`), as sweeps do. (The table repeats after 2^16
//!   steps, which only matters for the values, not for the timing.)
//! - `simulate_1e6`: a 10 s run at h = 1e-5 s (10^6 steps), law 1 and law 2, through
//!   `simulate` (the reference evaluated at each step, no signals kept), through
//!   `simulate_with_reference` (the reference read from a table: the loop alone), and through
//!   `simulate_with_metrics` with the table (the sweep path, the metrics included), and through
//!   `simulate_with_metrics_pipelined` (the path of `simulate --summary-only`: the metrics on a
//!   second thread).
//! - `sweep_1000`: 1,000 samples of 1 s at h = 1e-4 s (10^7 steps) on the rayon pool (all
//!   cores unless `RAYON_NUM_THREADS` says otherwise), each on its own plant (J and E drawn).
//!
//! Throughputs are in closed-loop steps per second (criterion's "elem/s"). Run with
//! `cargo bench -p flexlink-benches --bench closed_loop`; a subset with e.g.
//! `cargo bench -p flexlink-benches --bench closed_loop -- step`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use flexlink::pipeline::{build_controller, design, metric_settings, sim_plant, sim_settings};
use flexlink::scenario::Scenario;
use flexlink::sim::engine::{
    sample_count, simulate_with_metrics, simulate_with_metrics_pipelined, simulate_with_reference,
    MetricScratch, ReferenceTable, Stepper,
};
use flexlink::sim::{simulate, InitialIntegral};
use flexlink::study::sweep::{Plan, Shard};

/// Steps per timed iteration of the `step` benchmarks.
const BATCH: usize = 1000;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, "<bench>").expect("valid bench scenario")
}

fn step(c: &mut Criterion) {
    let s = scenario("");
    let d = design(&s).unwrap();
    let plant = sim_plant(&s).unwrap();
    let mut ctl = build_controller(&s, &d).unwrap();
    let mut stepper = Stepper::<6, _>::new(&plant, &mut ctl, InitialIntegral::OnSurface).unwrap();
    // Steps are timed in batches of 1000 with one `black_box` per batch, so that the loop state
    // stays in registers as in a run (a `black_box` per step forces it through memory).
    let mut g = c.benchmark_group("step");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("law1_2modes", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for _ in 0..BATCH {
                sum += stepper.step().u;
            }
            black_box(sum)
        })
    });
    // The same step with the reference read from a table, as sweeps do (no `exp` per step).
    let table = ReferenceTable::new(s.reference, s.simulation.step, 1 << 16);
    let points = table.points();
    let mut ctl = build_controller(&s, &d).unwrap();
    let mut stepper = Stepper::<6, _>::new(&plant, &mut ctl, InitialIntegral::OnSurface).unwrap();
    g.bench_function("law1_2modes_table", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for _ in 0..BATCH {
                let k = stepper.samples() & (points.len() - 1);
                sum += stepper.step_at(points[k]).u;
            }
            black_box(sum)
        })
    });
    g.finish();
}

fn simulate_1e6(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate_1e6");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    g.throughput(Throughput::Elements(1_000_000));
    for law in ["sign", "switching-gain"] {
        let s = scenario(&format!(
            "[control]\nlaw = \"{law}\"\n[simulation]\nduration = 10.0\nstep = 1e-5\n"
        ));
        let d = design(&s).unwrap();
        let plant = sim_plant(&s).unwrap();
        let make = || build_controller(&s, &d).unwrap();
        let settings = sim_settings(&s, false);
        g.bench_with_input(BenchmarkId::new("simulate", law), &(), |b, _| {
            b.iter(|| {
                let run = simulate(&plant, &mut make(), &settings).unwrap();
                assert!(!run.diverged);
                black_box(run.samples)
            })
        });
        let table = ReferenceTable::new(
            s.reference,
            s.simulation.step,
            sample_count(s.simulation.step, s.simulation.duration).unwrap(),
        );
        g.bench_with_input(BenchmarkId::new("simulate_table", law), &(), |b, _| {
            b.iter(|| {
                let run = simulate_with_reference(&plant, &mut make(), &settings, &table).unwrap();
                black_box(run.samples)
            })
        });
        let mut scratch = MetricScratch::default();
        let ms = metric_settings(&s);
        g.bench_with_input(BenchmarkId::new("with_metrics_table", law), &(), |b, _| {
            b.iter(|| {
                let run = simulate_with_metrics(
                    &plant,
                    &mut make(),
                    &settings,
                    &ms,
                    Some(&table),
                    &mut scratch,
                )
                .unwrap();
                black_box(run.metrics.iae)
            })
        });
        // The path of `simulate --summary-only`: the reference evaluated, the metrics (and
        // every other reference chunk) on a second thread.
        g.bench_with_input(
            BenchmarkId::new("with_metrics_pipelined", law),
            &(),
            |b, _| {
                b.iter(|| {
                    let run = simulate_with_metrics_pipelined(
                        &plant,
                        &mut make(),
                        &settings,
                        &ms,
                        &mut scratch,
                    )
                    .unwrap();
                    black_box(run.metrics.iae)
                })
            },
        );
    }
    g.finish();
}

fn sweep_1000(c: &mut Criterion) {
    let s = scenario(
        "[simulation]\nduration = 1.0\nstep = 1e-4\n\
         [sweep]\nsamples = 1000\nseed = 1\n\
         [sweep.parameters]\n\
         \"plant.motor.inertia\" = { uniform = [-0.05, 0.05], relative = true }\n\
         \"plant.arm.youngs_modulus\" = { uniform = [-0.05, 0.05], relative = true }\n",
    );
    let plan = Plan::new(&s, None, None).unwrap();
    let mut g = c.benchmark_group("sweep_1000");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    g.throughput(Throughput::Elements(1000 * 10_000));
    g.bench_function(
        format!("1s_h1e-4_{}threads", rayon::current_num_threads()),
        |b| {
            b.iter(|| {
                let out = plan.run(Shard::ALL, None);
                assert!(out.records.iter().all(|r| r.diverged == Some(false)));
                black_box(out.records.len())
            })
        },
    );
    g.finish();
}

criterion_group!(benches, step, simulate_1e6, sweep_1000);
criterion_main!(benches);
