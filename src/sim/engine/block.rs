//! Runs that hand their signals on in blocks of fixed size
//! ([`simulate_blocks`](super::simulate_blocks), and the rig's
//! [`simulate_rig_blocks`](crate::sim::rig::simulate_rig_blocks)).
//!
//! Why blocks: a full run's signals (every sample's five scalars, and every `record_every`-th
//! state) grow with its length; written out as they come, only a block of
//! [`BLOCK_SAMPLES`] is ever held. The loop fills the block (no I/O, no allocation: its
//! buffers are sized once) and hands each full one to the caller's sink, which writes it,
//! draws from it, or fails; a failed sink stops the loop within
//! [`POLL_EVERY`](super::kernel::POLL_EVERY) steps.

use super::kernel::{closed_loop_on, Recorder};
use super::{sample_count, SimPlant, SimSettings, StreamedRun};
use crate::control::controller::{ControlOutput, Controller};
use crate::control::ControlLaw;
use crate::error::{Error, Result};
use crate::sim::metrics::{MetricAccumulator, MetricSettings};

/// Samples per [`Block`].
pub const BLOCK_SAMPLES: usize = 4096;

/// Consecutive samples of a run, `k = start .. start + len()`: the signals of
/// [`Run`](super::Run) for those samples, and the full states of those among them that are
/// recorded (every `record_every`-th).
///
/// Its buffers have a fixed capacity, set when it is made ([`Block::capacities`]); a run reuses
/// one block for all its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Index k of the first sample.
    pub start: usize,
    /// theta_k, rad.
    pub theta: Vec<f64>,
    /// theta_r(t_k), rad.
    pub theta_ref: Vec<f64>,
    /// Tip deflection relative to the rigid body, m.
    pub deflection: Vec<f64>,
    /// Applied voltage u_k, V.
    pub u: Vec<f64>,
    /// Sliding variable s_k.
    pub s: Vec<f64>,
    /// The rig's signals, one per sample (all four empty for the paper's loop): the
    /// encoder's angle, rad, the strain gauge's reading, the estimated hub angle, rad, and the
    /// estimated tip position, m (see [`RigTrace`](crate::sim::rig::RigTrace)).
    pub rig: [Vec<f64>; 4],
    /// Sample indices of the recorded full states.
    pub state_index: Vec<usize>,
    /// The recorded full states, flattened (`n_states` per record).
    pub states: Vec<f64>,
    /// Number of states per record.
    pub n_states: usize,
}

impl Block {
    /// An empty block for runs with `n_states` states recording every `every`-th state, with
    /// the rig's columns if `rig`.
    pub fn new(n_states: usize, every: usize, rig: bool) -> Self {
        let records = BLOCK_SAMPLES.div_ceil(every.max(1));
        let scalars = || Vec::with_capacity(BLOCK_SAMPLES);
        let rig_cap = if rig { BLOCK_SAMPLES } else { 0 };
        Self {
            start: 0,
            theta: scalars(),
            theta_ref: scalars(),
            deflection: scalars(),
            u: scalars(),
            s: scalars(),
            rig: std::array::from_fn(|_| Vec::with_capacity(rig_cap)),
            state_index: Vec::with_capacity(records),
            states: Vec::with_capacity(records * n_states),
            n_states,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.theta.len()
    }

    /// Whether it holds no sample.
    pub fn is_empty(&self) -> bool {
        self.theta.is_empty()
    }

    /// Recorded state number `r` of the block (`n_states` values); `None` past the last.
    pub fn state(&self, r: usize) -> Option<&[f64]> {
        let n = self.n_states;
        self.states
            .get(r.checked_mul(n)?..r.checked_add(1)?.checked_mul(n)?)
    }

    /// Checks that the block is one a run hands on: every signal of `len()` samples (the rig's
    /// four, or none), `n_states` values per recorded state, and the recorded indices inside
    /// the block, increasing.
    ///
    /// Errors: [`Error::InvalidParameter`] naming the first part that does not fit, with the
    /// sizes.
    pub fn check(&self) -> Result<()> {
        let n = self.len();
        let bad = |what: &str, found: String| Err(Error::invalid("block", what.to_string(), found));
        for (name, v) in [
            ("theta_ref", &self.theta_ref),
            ("deflection", &self.deflection),
            ("u", &self.u),
            ("s", &self.s),
        ] {
            if v.len() != n {
                return bad(name, format!("has {} samples but theta has {n}", v.len()));
            }
        }
        let rig = self.rig[0].len();
        if !(rig == 0 || rig == n) || self.rig.iter().any(|v| v.len() != rig) {
            let lens: Vec<usize> = self.rig.iter().map(Vec::len).collect();
            return bad(
                "rig",
                format!("has columns of {lens:?} samples, not all 0 or all {n}"),
            );
        }
        if Some(self.states.len()) != self.state_index.len().checked_mul(self.n_states) {
            return bad(
                "states",
                format!(
                    "has {} values for {} records of {} states",
                    self.states.len(),
                    self.state_index.len(),
                    self.n_states
                ),
            );
        }
        let end = self.start.saturating_add(n);
        let inside = self.state_index.iter().all(|&k| k >= self.start && k < end);
        let increasing = self.state_index.windows(2).all(|w| w[0] < w[1]);
        if !(inside && increasing) {
            return bad(
                "state_index",
                format!(
                    "must increase within the block's samples {}..{end}",
                    self.start
                ),
            );
        }
        Ok(())
    }

    /// The capacity of each buffer: fixed for the block's life (a test checks that a run of
    /// any length leaves them as they were made).
    pub fn capacities(&self) -> [usize; 11] {
        [
            self.theta.capacity(),
            self.theta_ref.capacity(),
            self.deflection.capacity(),
            self.u.capacity(),
            self.s.capacity(),
            self.rig[0].capacity(),
            self.rig[1].capacity(),
            self.rig[2].capacity(),
            self.rig[3].capacity(),
            self.state_index.capacity(),
            self.states.capacity(),
        ]
    }

    fn clear(&mut self, start: usize) {
        self.start = start;
        for v in [
            &mut self.theta,
            &mut self.theta_ref,
            &mut self.deflection,
            &mut self.u,
            &mut self.s,
        ] {
            v.clear();
        }
        for v in &mut self.rig {
            v.clear();
        }
        self.state_index.clear();
        self.states.clear();
    }
}

/// The caller's sink for full blocks.
pub type Sink<'s> = dyn FnMut(&Block) -> Result<()> + 's;

/// Fills a [`Block`] sample by sample, feeds each full one to the metrics and then to the
/// sink, and remembers the sink's first error (after which nothing more is handed on).
pub(crate) struct Blocks<'s, 'a> {
    block: Block,
    every: usize,
    acc: &'a mut MetricAccumulator,
    sink: &'a mut Sink<'s>,
    error: Option<Error>,
}

impl<'s, 'a> Blocks<'s, 'a> {
    /// A block writer for states of `n_states`, every `every`-th recorded.
    pub(crate) fn new(
        n_states: usize,
        every: usize,
        rig: bool,
        acc: &'a mut MetricAccumulator,
        sink: &'a mut Sink<'s>,
    ) -> Self {
        Self {
            block: Block::new(n_states, every, rig),
            every: every.max(1),
            acc,
            sink,
            error: None,
        }
    }

    /// Sample `k` (the next one) with its state `x`: `theta, theta_ref, deflection, u, s`.
    #[inline(always)]
    pub(crate) fn push(&mut self, k: usize, x: &[f64], v: [f64; 5]) {
        let b = &mut self.block;
        b.theta.push(v[0]);
        b.theta_ref.push(v[1]);
        b.deflection.push(v[2]);
        b.u.push(v[3]);
        b.s.push(v[4]);
        self.end_sample(k, x);
    }

    /// As [`push`](Self::push) with the rig's four signals.
    #[inline(always)]
    pub(crate) fn push_rig(&mut self, k: usize, x: &[f64], v: [f64; 5], rig: [f64; 4]) {
        for (col, r) in self.block.rig.iter_mut().zip(rig) {
            col.push(r);
        }
        self.push(k, x, v);
    }

    #[inline(always)]
    fn end_sample(&mut self, k: usize, x: &[f64]) {
        let b = &mut self.block;
        if k.is_multiple_of(self.every) {
            b.state_index.push(k);
            b.states.extend_from_slice(x);
        }
        if b.theta.len() == BLOCK_SAMPLES {
            self.flush(k + 1);
        }
    }

    /// Hands the block on (metrics, then sink) and starts the next at sample `next`.
    #[cold]
    #[inline(never)]
    fn flush(&mut self, next: usize) {
        let b = &self.block;
        for i in 0..b.len() {
            self.acc
                .push(b.theta[i], b.theta_ref[i], b.deflection[i], b.u[i], b.s[i]);
        }
        if self.error.is_none() && !b.is_empty() {
            if let Err(e) = (self.sink)(b) {
                self.error = Some(e);
            }
        }
        self.block.clear(next);
    }

    /// Whether the sink has failed.
    #[inline(always)]
    pub(crate) fn failed(&self) -> bool {
        self.error.is_some()
    }

    /// Hands on the last, partial block; the sink's error if it failed.
    pub(crate) fn finish(mut self) -> Result<()> {
        let next = self.block.start + self.block.len();
        self.flush(next);
        match self.error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// The paper loop's recorder into [`Blocks`].
struct BlockRecorder<'b, 's, 'a> {
    blocks: &'b mut Blocks<'s, 'a>,
}

impl Recorder for BlockRecorder<'_, '_, '_> {
    #[inline(always)]
    fn record(&mut self, k: usize, x: &[f64], c: &ControlOutput, deflection: f64) {
        self.blocks
            .push(k, x, [x[0], c.theta_ref, deflection, c.u, c.s]);
    }

    const CAN_STOP: bool = true;

    #[inline(always)]
    fn stop(&self) -> bool {
        self.blocks.failed()
    }
}

pub(super) fn run_blocks<L: ControlLaw>(
    plant: &SimPlant,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    ms: &MetricSettings,
    sink: &mut Sink<'_>,
) -> Result<StreamedRun> {
    let h = st.step;
    let samples = sample_count(h, st.duration)?;
    let n = plant.discrete.ad.nrows();
    let mut acc = MetricAccumulator::new(h, ms)?;
    let mut blocks = Blocks::new(n, st.record_every, false, &mut acc, sink);
    let mut rec = BlockRecorder {
        blocks: &mut blocks,
    };
    let end = closed_loop_on(plant, ctl, st, samples, None, &mut rec)?;
    blocks.finish()?;
    let metrics = acc.finish();
    Ok(end.summary(h, metrics))
}
