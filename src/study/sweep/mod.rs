//! Robustness sweeps over a scenario: Monte Carlo draws, grids, or both.
//!
//! A scenario's `[sweep]` section (read by [`SweepSpec`](crate::scenario::sweep_spec::SweepSpec),
//! documented [there](crate::scenario::sweep_spec)) says which keys vary and how;
//! `flexlink sweep` runs one closed-loop simulation per sample on all cores and writes one row
//! per sample, statistics and plots. Shards of the same sweep run on different machines and
//! merge into exactly the result of a single run.
//!
//! # Samples and their random numbers
//!
//! With `G` grid points and `S = samples`, the sweep has `G S` samples, numbered
//! `i = g S + j`: grid point `g` (the grid keys in alphabetical order, the first varying
//! slowest) and draw `j`. Every grid point sees the same `S` draws (common random numbers), so
//! differences between grid points are due to the grid, not to the luck of the draw.
//!
//! The value of random key `path` in draw `j` comes from its own generator,
//! Xoshiro256++ seeded (`seed_from_u64`, which expands the seed by SplitMix64) with
//! `mix(mix(mix(seed) ^ fnv1a(path)) ^ j)`, where `mix(x)` is the first output of SplitMix64
//! started at `x` and `fnv1a` the 64-bit FNV-1a hash of the key's text. A sample's values
//! therefore depend only on `(seed, j, key)`: not on the number of threads, on the shard, on
//! the order in which samples run, nor on which other keys are swept. Uniform draws are
//! `low + (high - low) u` with `u` the top 53 bits of one output over 2^53; normal draws use
//! `rand_distr::StandardNormal`; a list key draws its entries in order from its generator.
//!
//! # The rig's loop
//!
//! A sample whose scenario runs the rig's loop ([`Scenario::is_rig`](crate::scenario::Scenario::is_rig): `[plant.model]`,
//! `[sensors]`, `[estimator]`, `simulation.controller_period`, `simulation.delay` or
//! `actuator.dac_resolution`, set in the file or by a swept key such as
//! `"sensors.strain_noise"`, `"sensors.encoder_counts"`, `"simulation.controller_period"`,
//! `"simulation.delay"`, `"estimator.kind"` or `"actuator.dac_resolution"`) runs through it,
//! with the same metrics as `flexlink simulate` on the sample's scenario, bit for bit.
//!
//! Its sensors' noise is independent across draws: the sample's `sensors.seed` is the first
//! output of the generator of the key `"sensors.seed"` in draw `j` (the stream above,
//! `mix(mix(mix(seed) ^ fnv1a("sensors.seed")) ^ j)`), XOR the scenario's own `sensors.seed`.
//! Like a drawn value, it is common to the grid points of one draw, so a grid over the noise
//! level or the sample rate compares loops that saw the same noise sequence. With noisy sensors
//! `samples > 1` is allowed without `[sweep.parameters]`: the draws differ by their noise.
//!
//! The design, now with the estimator designed from `[sensors]` and `[estimator]` at the
//! controller period, is shared when no random key touches `[arm]`, `[motor]`, `[model]`,
//! `[design]`, `[sensors]`, `[estimator]` or `[simulation]`; the rig's plant, mapped to the
//! design's coordinates, when besides no random key touches `[plant]`. A rig sample streams its
//! signals to its metrics in blocks, as the paper's loop does: its memory does not grow with its
//! steps, and its length has no limit.
//!
//! # Running
//!
//! Samples run in parallel on the rayon thread pool (all cores; `RAYON_NUM_THREADS` limits it),
//! each worker taking the next sample number, with a progress bar and ETA on stderr when stderr
//! is a terminal. A sample that diverges is a result (`diverged = true`, with the time), not an
//! error. What the samples share is computed once: the design (pole placement and surface)
//! when no random key touches `[arm]`, `[motor]`, `[model]` or `[design]`; the simulated
//! plant's exact discretisation when no random key touches those or `[plant]` or
//! `[simulation]`; the reference at every sample time (a [`ReferenceTable`](crate::sim::engine::ReferenceTable)). The exact
//! Euler-Bernoulli frequencies, which only reports use, are not computed. A sample keeps its
//! five signals in per-thread buffers (40 bytes per step), so a run may have at most
//! 25 million steps (checked before the sweep starts). Each run's metrics come from
//! [`simulate_with_metrics`](crate::sim::engine::simulate_with_metrics), equal bit for bit to `flexlink simulate` on the same scenario.
//!
//! **Ctrl-C** stops taking new samples; those running finish. The completed samples (always the
//! first `m` of the shard, in its order) are written with their statistics and plots, marked
//! incomplete in `shard.json`, to `OUT/interrupted/` (replacing an earlier one as a whole), and
//! the command ends with an "interrupted" error saying how many were done and where they are.
//! The files directly in `OUT`, such as the results of an earlier complete run, are not
//! touched; a complete run removes a stale `OUT/interrupted/` once its own files are in place
//! (so does `flexlink merge`). With no sample completed nothing is written. `flexlink merge`
//! refuses incomplete shards.
//!
//! # Output
//!
//! All files are written together (never half-written, see
//! `Staging`):
//! - `samples.csv`: one row per sample in index order: `index`, `grid_point`, `draw`, the grid
//!   values, the drawn values (one column per list entry, `key[i]`), `law`, `diverged`,
//!   `diverged_at` (s), `error` (empty unless the sample could not be built), then every metric
//!   of [`Metrics`](crate::sim::Metrics) in its declaration order. An undefined value is an empty cell. Numbers are
//!   written in the shortest form that reads back to the same `f64`.
//! - `summary.json`: the resolved scenario, seed, samples and shard, and for all samples, per
//!   law and per grid point: counts, the stability rate (share of the samples that ran and did
//!   not diverge) with its Wilson score 95 % interval, and for each metric over the samples that
//!   did not diverge: count, min, p5, p50, p95, max, mean (percentiles interpolate linearly
//!   between order statistics, p = q (n - 1)); likewise the divergence times of the diverged.
//! - `shard.json`: what `merge` needs and checks (format, version, a hash of the resolved
//!   scenario, seed, sizes, the shard and whether it completed), and the SHA-256 of every
//!   other file of the directory, which `merge` verifies (`sha256sum` prints the same).
//! - plots, SVG and PNG: `histograms` of key metrics per law, `chattering` (total variation
//!   rate of u against IAE, per law), and for grids `grid` (stability rate and median IAE
//!   against a single numeric grid key) or `heatmap` (the same over two numeric grid keys).
//!
//! # Shards
//!
//! `--shard K/N` runs the samples `i` with `i mod N = K - 1` (interleaved, so every shard gets
//! its share of every grid point and of the slow samples). `flexlink merge DIR...` checks that
//! the directories hold the N complete shards of one sweep (same scenario, seed and version),
//! each once, and writes `samples.csv`, `summary.json` and the plots exactly as a single run
//! would.

mod meta;
mod plan;
mod plots;
mod records;
mod rig;
mod run;
mod shard;
mod stats;
mod streams;

pub use meta::{PointMeta, SweepMeta};
pub use plan::Plan;
pub use records::{write_samples, SampleRecord};
pub use run::Outcome;
#[doc(hidden)]
pub use shard::fuzzing;
pub use shard::{merge, Shard};
pub(crate) use stats::GroupSummary;

pub(crate) use plots::figures;
pub(crate) use shard::ShardManifest;
pub(crate) use stats::{summarize, SweepSummary};
