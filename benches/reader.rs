//! Benchmarks of the scenario reader on hostile input (issue 17), with the time bounds the
//! README states checked once before criterion measures:
//!
//! - `large_file`: a type error on the last line of a file of 100,000 keys, located (line and
//!   key); bound: 1 s.
//! - `deep_nesting`: 90,000 levels of nested arrays and of nested inline tables, refused with
//!   an error (no stack overflow); bound: 1 s each.
//!
//! Run with `cargo bench -p flexlink-benches --bench reader`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};

use flexlink::scenario::diagnostics::large_file;
use flexlink::scenario::Scenario;

const BOUND: Duration = Duration::from_secs(1);

fn deep(open: &str, close: &str) -> String {
    let depth = 90_000;
    format!("x = {}1{}\n", open.repeat(depth), close.repeat(depth))
}

/// Reads `text` once, checks it is refused with `expect` in the message within [`BOUND`].
fn check_bound(what: &str, text: &str, expect: &str) {
    let start = Instant::now();
    let e = Scenario::from_toml(text, "bench.toml")
        .unwrap_err()
        .to_string();
    let took = start.elapsed();
    assert!(e.contains(expect), "{what}: {e}");
    assert!(took < BOUND, "{what}: {took:?}, more than {BOUND:?}");
}

fn reader(c: &mut Criterion) {
    let large = large_file(100_000);
    let arrays = deep("[", "]");
    let tables = deep("{ a = ", " }");
    check_bound("large_file", &large, "line 100003");
    check_bound("deep arrays", &arrays, "bench.toml");
    check_bound("deep inline tables", &tables, "bench.toml");

    let mut g = c.benchmark_group("reader");
    g.sample_size(10);
    g.bench_function("large_file", |b| {
        b.iter(|| Scenario::from_toml(black_box(&large), "bench.toml").is_err())
    });
    g.bench_function("deep_nesting_arrays", |b| {
        b.iter(|| Scenario::from_toml(black_box(&arrays), "bench.toml").is_err())
    });
    g.bench_function("deep_nesting_tables", |b| {
        b.iter(|| Scenario::from_toml(black_box(&tables), "bench.toml").is_err())
    });
    g.finish();
}

criterion_group!(benches, reader);
criterion_main!(benches);
