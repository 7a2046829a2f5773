//! CSV output of a closed-loop run: streamed as the run proceeds ([`TimeseriesWriter`]) or
//! from a recorded run ([`write_timeseries`]).

use std::io::Write;

use crate::error::{Error, Result};
use crate::pipeline::ScenarioRun;
use crate::sim::engine::Block;

/// `t_k = k h` rounded to 15 significant digits: the product carries float noise in its last
/// digit (`4.9990000000000006` for k = 49990, h = 1e-4) that no user wrote; 15 digits keep
/// every time a decimal step gives, and `k = round(t / h)` recovers the sample.
pub fn sample_time(k: usize, h: f64) -> f64 {
    let t = k as f64 * h;
    format!("{t:.14e}").parse().unwrap_or(t)
}

/// The columns of `timeseries.csv`: `t, theta, theta_ref, tip, tip_rigid, deflection, u, s`,
/// the rig's `theta_measured, strain, theta_hat, tip_hat` when `rig`, then `x0..x(n-1)`.
fn header(n_states: usize, rig: bool) -> Vec<String> {
    let mut header: Vec<String> = [
        "t",
        "theta",
        "theta_ref",
        "tip",
        "tip_rigid",
        "deflection",
        "u",
        "s",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if rig {
        header.extend(
            ["theta_measured", "strain", "theta_hat", "tip_hat"]
                .iter()
                .map(|s| s.to_string()),
        );
    }
    header.extend((0..n_states).map(|i| format!("x{i}")));
    header
}

fn csv_error(e: impl std::fmt::Display) -> Error {
    Error::Output {
        what: "timeseries.csv".into(),
        detail: e.to_string(),
    }
}

/// Writes `timeseries.csv` row by row as a run proceeds, from the [`Block`]s of
/// [`simulate_blocks`](crate::sim::engine::simulate_blocks): one row per recorded sample (every
/// `[output] every`-th), each number in its shortest form that reads back as the same `f64`.
///
/// Per row nothing is allocated (one cell buffer is reused), so its memory is the writer's
/// buffer whatever the run's length. The columns are those of [`write_timeseries`].
pub struct TimeseriesWriter<W: Write> {
    w: csv::Writer<std::io::BufWriter<W>>,
    step: f64,
    length: f64,
    n_states: usize,
    rig: bool,
    cell: String,
}

impl<W: Write> TimeseriesWriter<W> {
    /// Writes the header into `out`: the run has `n_states` (simulated) states, the controller
    /// period or plant step `step`, s, and the arm length `length`, m, for the tip columns
    /// (`tip = length theta + deflection`); `rig` adds the rig's columns.
    pub fn new(out: W, n_states: usize, rig: bool, length: f64, step: f64) -> Result<Self> {
        let mut w = csv::Writer::from_writer(std::io::BufWriter::new(out));
        w.write_record(header(n_states, rig)).map_err(csv_error)?;
        Ok(Self {
            w,
            step,
            length,
            n_states,
            rig,
            cell: String::with_capacity(32),
        })
    }

    fn field(&mut self, v: f64) -> Result<()> {
        use std::fmt::Write as _;
        self.cell.clear();
        // Writing into a String cannot fail.
        let _ = write!(self.cell, "{v:e}");
        self.w.write_field(&self.cell).map_err(csv_error)
    }

    /// One row: sample `k`'s scalars `theta, theta_ref, deflection, u, s`, the rig's four
    /// signals, and its state.
    fn row(&mut self, k: usize, v: [f64; 5], rig: Option<[f64; 4]>, state: &[f64]) -> Result<()> {
        let [theta, theta_ref, d, u, s] = v;
        let l = self.length;
        for v in [
            sample_time(k, self.step),
            theta,
            theta_ref,
            l * theta + d,
            l * theta,
            d,
            u,
            s,
        ] {
            self.field(v)?;
        }
        for v in rig.into_iter().flatten() {
            self.field(v)?;
        }
        for &v in state {
            self.field(v)?;
        }
        self.w.write_record(None::<&[u8]>).map_err(csv_error)
    }

    /// Writes the block's recorded samples.
    ///
    /// Errors: a block that does not pass [`Block::check`], of another number of states or
    /// without the rig's columns the writer was made with, and the output's.
    pub fn write_block(&mut self, b: &Block) -> Result<()> {
        b.check()?;
        if b.n_states != self.n_states || (self.rig && b.rig[0].len() != b.len()) {
            return Err(Error::invalid(
                "timeseries block",
                format!(
                    "{} states, rig columns {}",
                    b.n_states,
                    !b.rig[0].is_empty()
                ),
                format!(
                    "must have the writer's {} states{}",
                    self.n_states,
                    if self.rig {
                        " and the rig's columns"
                    } else {
                        ""
                    }
                ),
            ));
        }
        for (r, &k) in b.state_index.iter().enumerate() {
            let i = k - b.start;
            let v = [b.theta[i], b.theta_ref[i], b.deflection[i], b.u[i], b.s[i]];
            let rig = self
                .rig
                .then(|| [b.rig[0][i], b.rig[1][i], b.rig[2][i], b.rig[3][i]]);
            // Checked above: every record has its state.
            let state = b.state(r).unwrap_or_default();
            self.row(k, v, rig, state)?;
        }
        Ok(())
    }

    /// Flushes everything written to the output.
    pub fn finish(self) -> Result<()> {
        let mut inner = self.w.into_inner().map_err(csv_error)?;
        inner.flush().map_err(csv_error)
    }
}

/// Writes `timeseries.csv` of a recorded run: `t, theta, theta_ref, tip, tip_rigid,
/// deflection, u, s`, then the states `x0..x(n-1)`, one row per recorded sample (every
/// `[output] every`-th sample).
///
/// A run of the rig's loop adds, after `s`, the measured and estimated signals
/// `theta_measured, strain, theta_hat, tip_hat` (held between controller samples), and its
/// states are the simulated plant's. The true signals (`theta`, `tip`, ...) are the plant's.
/// The bytes are those [`TimeseriesWriter`] writes for the same run.
pub fn write_timeseries<W: Write>(out: W, r: &ScenarioRun) -> Result<()> {
    let n = r
        .rig
        .as_ref()
        .map_or(r.designed.plant.n_states(), |o| o.plant_states);
    let l = r.designed.plant.arm.length;
    let l = r.rig.as_ref().map_or(l, |o| o.plant_length);
    let run = &r.run;
    let mut w = TimeseriesWriter::new(out, n, r.rig.is_some(), l, run.step)?;
    for (rec, &k) in run.state_index.iter().enumerate() {
        let v = [
            run.theta[k],
            run.theta_ref[k],
            run.deflection[k],
            run.u[k],
            run.s[k],
        ];
        let rig = r.rig.as_ref().map(|o| {
            let t = &o.trace;
            [
                t.theta_measured[k],
                t.strain[k],
                t.theta_hat[k],
                t.tip_hat[k],
            ]
        });
        w.row(k, v, rig, &run.states[rec * n..(rec + 1) * n])?;
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::sample_time;

    #[test]
    fn sample_times_carry_no_float_noise_and_give_back_their_index() {
        assert_eq!(49990.0 * 1e-4, 4.9990000000000006);
        assert_eq!(sample_time(49990, 1e-4), 4.999);
        assert_eq!(format!("{:e}", sample_time(49990, 1e-4)), "4.999e0");
        for (k, h) in [(0, 1e-4), (7, 0.1), (123_456_789, 1e-5), (3, 1.0 / 3.0)] {
            assert_eq!((sample_time(k, h) / h).round() as usize, k);
        }
    }
}
