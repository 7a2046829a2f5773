//! Running a sweep's samples: each sample's scenario from its draws, its closed-loop run, and
//! the samples of a shard on the rayon pool.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::ProgressBar;
use rayon::prelude::*;

use super::plan::{law_name, Plan};
use super::records::SampleRecord;
use super::shard::Shard;
use super::streams::{draw, stream};
use crate::error::{Error, Result};
use crate::interrupt::interrupted;
use crate::pipeline::{build_controller, design_for_run, metric_settings, sim_plant, sim_settings};
use crate::scenario::keypath::number;
use crate::scenario::sweep_spec::draw_value;
use crate::scenario::Scenario;
use crate::sim::engine::{simulate_with_metrics, MetricScratch};
use crate::sim::Metrics;

/// The samples one run of [`Plan::run`] completed.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The completed samples in index order.
    pub records: Vec<SampleRecord>,
    /// The shard run.
    pub shard: Shard,
    /// Samples of the shard.
    pub planned: usize,
    /// Whether every sample of the shard completed (false after an interrupt).
    pub complete: bool,
    /// Wall time.
    pub elapsed: Duration,
}

impl Plan {
    /// The scenario of sample `i` and its drawn values (as in `samples.csv`).
    pub fn sample_scenario(&self, i: usize) -> Result<(Scenario, Vec<f64>)> {
        let total = self.total_samples();
        if i >= total {
            return Err(Error::invalid(
                "sample",
                i,
                format!("must be below the sweep's {total} samples"),
            ));
        }
        let (scenario, values) = self.build(i);
        Ok((
            scenario.map_err(|e| {
                Error::invalid(format!("sample {i}"), "(drawn scenario)", e.to_string())
            })?,
            values,
        ))
    }

    /// Builds the scenario of sample `i` (below the total), with its noise seed
    /// ([`Plan::with_noise_seed`]); the drawn values are returned even when the scenario is
    /// invalid.
    fn build(&self, i: usize) -> (Result<Scenario>, Vec<f64>) {
        let (scenario, values) = self.build_drawn(i);
        let draw = i % self.spec.samples;
        (scenario.map(|s| self.with_noise_seed(s, draw)), values)
    }

    /// The scenario of sample `i` with its draws applied.
    fn build_drawn(&self, i: usize) -> (Result<Scenario>, Vec<f64>) {
        let s = self.spec.samples;
        let (g, j) = (i / s, i % s);
        let point = &self.points[g];
        if self.spec.parameters.is_empty() {
            return (Ok(point.scenario.clone()), Vec::new());
        }
        let mut draft = point.tree.draft();
        let mut values = Vec::with_capacity(self.meta.drawn_columns.len());
        let mut failure = None;
        for (k, p) in self.spec.parameters.iter().enumerate() {
            let mut rng = stream(self.spec.seed, j, p.path.as_str());
            let n = point.list_len[k].unwrap_or(1);
            let mut draws = Vec::with_capacity(n);
            for _ in 0..n {
                match draw(&p.distribution, &mut rng) {
                    Ok(x) => draws.push(x),
                    Err(e) => {
                        failure.get_or_insert(e.within(p.path.as_str()));
                        draws.push(f64::NAN);
                    }
                }
            }
            let value = draw_value(
                draws.first().copied().unwrap_or(f64::NAN),
                p.relative,
                point.bases[k].as_deref(),
                point.list_len[k],
                &mut draws.iter().skip(1).copied(),
            );
            match &value {
                toml::Value::Array(a) => values.extend(a.iter().filter_map(number)),
                v => values.extend(number(v)),
            }
            if failure.is_none() {
                if let Err(e) = draft.set(&p.path, value) {
                    failure = Some(e.within(p.path.as_str()));
                }
            }
        }
        if let Some(e) = failure {
            return (Err(e), values);
        }
        (
            draft
                .into_scenario()
                .map_err(|e| Error::InvalidDraw { inner: Box::new(e) }),
            values,
        )
    }

    /// Runs sample `i` (see the [sweep's documentation](super)).
    fn run_sample(&self, i: usize, scratch: &mut MetricScratch) -> SampleRecord {
        let g = i / self.spec.samples;
        let point = &self.points[g];
        let (scenario, values) = self.build(i);
        let mut record = SampleRecord {
            index: i,
            grid_point: g,
            draw: i % self.spec.samples,
            values,
            law: self.meta.points[g].law.clone(),
            diverged: None,
            diverged_at: None,
            error: None,
            metrics: Metrics::default(),
        };
        // An error shared by the grid point's samples is an `Arc`; a sample's own is moved in.
        let result = (|| -> std::result::Result<(bool, Option<f64>, Metrics), Arc<Error>> {
            let s = scenario?;
            record.law = law_name(s.control.law).to_string();
            let design = match &point.design {
                Some(d) => d.clone()?,
                None => Arc::new(design_for_run(&s)?),
            };
            if s.is_rig() {
                let r = self.run_rig_sample(&s, &design, &point.rig_plant)?;
                return Ok((r.diverged, r.diverged_at, r.metrics));
            }
            let plant = match &point.plant {
                Some(p) => p.clone()?,
                None => Arc::new(sim_plant(&s)?),
            };
            let mut ctl = build_controller(&s, &design)?;
            let run = simulate_with_metrics(
                &plant,
                &mut ctl,
                &sim_settings(&s, false),
                &metric_settings(&s),
                point.table.as_deref(),
                scratch,
            )?;
            Ok((run.diverged, run.diverged_at, run.metrics))
        })();
        match result {
            Ok((diverged, at, metrics)) => {
                record.diverged = Some(diverged);
                record.diverged_at = at;
                record.metrics = metrics;
            }
            Err(e) => record.error = Some(e.to_string()),
        }
        record
    }

    /// Runs the samples of `shard` on the current rayon pool and returns them in index order.
    ///
    /// Stops taking new samples when [`interrupted`] becomes true; the samples returned are then
    /// the shard's first ones, in its order ([`Outcome::complete`] is false).
    pub fn run(&self, shard: Shard, progress: Option<&ProgressBar>) -> Outcome {
        let total = self.total_samples();
        let len = shard.len(total);
        let next = AtomicUsize::new(0);
        let start = Instant::now();
        let workers = rayon::current_num_threads().max(1).min(len.max(1));
        let chunks: Vec<Vec<SampleRecord>> = (0..workers)
            .into_par_iter()
            .map(|_| {
                let mut scratch = MetricScratch::default();
                let mut done = Vec::new();
                loop {
                    if interrupted() {
                        break;
                    }
                    let local = next.fetch_add(1, Ordering::SeqCst);
                    if local >= len {
                        break;
                    }
                    done.push(self.run_sample(shard.sample(local), &mut scratch));
                    if let Some(p) = progress {
                        p.inc(1);
                    }
                }
                done
            })
            .collect();
        let mut records: Vec<SampleRecord> = chunks.into_iter().flatten().collect();
        records.sort_by_key(|r| r.index);
        Outcome {
            complete: records.len() == len,
            planned: len,
            records,
            shard,
            elapsed: start.elapsed(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_of_an_uncontrollable_model_says_so() {
        // The stiffness matrix as printed in eq. 9 is singular: the model is not controllable
        // (docs/paper-notes.md, note 1). A sweep's sample records the message the design path
        // gives everywhere else, not a symptom of it.
        let s = Scenario::from_toml(
            "[simulation]\nduration = 0.1\n[sweep.grid]\n\"model.stiffness\" = [\"as-printed\"]\n",
            "<t>",
        )
        .unwrap();
        let plan = Plan::new(&s, None, None).unwrap();
        let out = plan.run(Shard::ALL, None);
        let error = out.records[0].error.as_deref().unwrap_or("(none)");
        let (scenario, _) = plan.sample_scenario(0).unwrap();
        let expected = crate::pipeline::design(&scenario).unwrap_err().to_string();
        assert!(
            error.starts_with("the model is not controllable"),
            "{error}"
        );
        assert_eq!(error, expected);
        assert!(plan.sample_scenario(1).is_err());
    }

    #[test]
    fn a_draw_that_breaks_the_scenario_is_the_samples_error() {
        // An untruncated normal on the payload, mean 0: about half the draws are negative and
        // the scenario's validation refuses them; the cell carries its message.
        let s = Scenario::from_toml(
            "[simulation]\nduration = 0.01\n[sweep]\nsamples = 8\nseed = 1\n\
             [sweep.parameters]\n\"arm.payload_mass\" = { normal = [0.0, 0.001] }\n",
            "<t>",
        )
        .unwrap();
        let plan = Plan::new(&s, None, None).unwrap();
        let out = plan.run(Shard::ALL, None);
        let negative: Vec<&SampleRecord> =
            out.records.iter().filter(|r| r.values[0] < 0.0).collect();
        assert!(!negative.is_empty(), "no negative draw among 8");
        for r in &out.records {
            assert_eq!(r.error.is_some(), r.values[0] < 0.0, "{r:?}");
        }
        let e = negative[0].error.as_deref().unwrap();
        assert!(
            e.starts_with("the drawn scenario is invalid: invalid value for `arm.payload_mass`"),
            "{e}"
        );
    }
}
