//! A streamed run on two threads
//! ([`simulate_with_metrics_pipelined`](super::simulate_with_metrics_pipelined)): the loop on
//! the calling thread, the metrics on a second one.
//!
//! The loop is a chain of dependent operations (each step waits for the state of the one
//! before), and the metrics (compensated sums, a Welch segment every 2048 steps) do not feed
//! it back. So the loop hands its samples over in chunks of [`CHUNK`] steps and the second
//! thread adds them; a few chunk buffers circulate between the threads, so neither allocates
//! after the start. The reference is evaluated a chunk ahead (a tight loop of `exp` calls
//! instead of one inside each step), every other chunk by each thread. The reference points are `spec.eval(k h)`,
//! the values the loop would compute, and the accumulator gets the samples in order
//! ([`MetricAccumulator::push_slices`]), so the result is the same bits as
//! [`run_streamed`](super::streamed::run_streamed).

use std::cell::{Cell, RefCell};
use std::sync::mpsc::{channel, Receiver, Sender};

use super::kernel::{closed_loop, Recorder};
use super::reference::RefSource;
use super::streamed::{accumulator, run_streamed};
use super::{sample_count, MetricScratch, SimPlant, SimSettings, StreamedRun};
use crate::control::controller::{ControlOutput, Controller};
use crate::control::{ControlLaw, RefPoint, ReferenceSpec};
use crate::error::Result;
use crate::sim::metrics::{MetricAccumulator, MetricSettings};

/// Steps per chunk handed between the threads.
const CHUNK: usize = 4096;
/// Chunk buffers in circulation: one being filled, the others being added or ready.
const IN_FLIGHT: usize = 3;

/// The samples of one chunk, as the loop records them.
struct Samples {
    len: usize,
    theta: [f64; CHUNK],
    theta_ref: [f64; CHUNK],
    deflection: [f64; CHUNK],
    u: [f64; CHUNK],
    s: [f64; CHUNK],
}

fn empty_samples() -> Box<Samples> {
    Box::new(Samples {
        len: 0,
        theta: [0.0; CHUNK],
        theta_ref: [0.0; CHUNK],
        deflection: [0.0; CHUNK],
        u: [0.0; CHUNK],
        s: [0.0; CHUNK],
    })
}

/// The reference evaluated a chunk at a time, ahead of the loop (a tight loop of `exp` calls
/// that do not wait for one another, instead of one call inside each step): the even chunks
/// here, the odd ones by the second thread, which sends them ready. One it does not deliver
/// (it stopped) is evaluated here too, with the same bits.
struct ChunkedReference<'a> {
    spec: ReferenceSpec,
    step: f64,
    current: RefCell<Box<[RefPoint]>>,
    /// The step of `current[0]`, and one past its last.
    start: Cell<usize>,
    end: Cell<usize>,
    jobs: &'a Sender<Job>,
    ready: &'a Receiver<Box<[RefPoint]>>,
}

impl ChunkedReference<'_> {
    /// Moves on to the chunk that starts at `self.end` (the loop asks for the steps in order).
    #[cold]
    #[inline(never)]
    fn next_chunk(&self) {
        let start = self.end.get();
        let delivered = if (start / CHUNK) % 2 == 1 {
            self.ready.recv().ok()
        } else {
            None
        };
        match delivered {
            Some(next) => {
                let used = self.current.replace(next);
                // A closed channel means the second thread is done: the buffer is dropped.
                let _ = self.jobs.send(Job::Reference(used));
            }
            None => fill(&mut self.current.borrow_mut(), &self.spec, self.step, start),
        }
        self.start.set(start);
        self.end.set(start + CHUNK);
    }
}

impl RefSource for ChunkedReference<'_> {
    #[inline(always)]
    fn at(&self, k: usize, _t: f64) -> RefPoint {
        if k >= self.end.get() {
            self.next_chunk();
        }
        self.current.borrow()[k - self.start.get()]
    }
}

/// Work for the second thread.
enum Job {
    /// Samples to add to the metrics (the buffer comes back empty).
    Samples(Box<Samples>),
    /// A used reference buffer, to fill with the next odd chunk.
    Reference(Box<[RefPoint]>),
}

/// `points[i] = spec.eval((start + i) h)`, as [`ReferenceTable`](super::ReferenceTable) does.
fn fill(points: &mut [RefPoint], spec: &ReferenceSpec, h: f64, start: usize) {
    for (i, p) in points.iter_mut().enumerate() {
        *p = spec.eval((start + i) as f64 * h);
    }
}

/// Records each sample into the current chunk and hands full chunks to the second thread.
struct HandOver<'a> {
    chunk: Box<Samples>,
    jobs: &'a Sender<Job>,
    empty: &'a Receiver<Box<Samples>>,
}

impl HandOver<'_> {
    #[cold]
    #[inline(never)]
    fn hand_over(&mut self) {
        let next = self.empty.recv().unwrap_or_else(|_| empty_samples());
        let full = std::mem::replace(&mut self.chunk, next);
        // The second thread stops only by a panic, which the scope passes on.
        let _ = self.jobs.send(Job::Samples(full));
    }
}

impl Recorder for HandOver<'_> {
    #[inline(always)]
    fn record(&mut self, _k: usize, x: &[f64], c: &ControlOutput, deflection: f64) {
        let b = &mut *self.chunk;
        let i = b.len;
        if i < CHUNK {
            b.theta[i] = x[0];
            b.theta_ref[i] = c.theta_ref;
            b.deflection[i] = deflection;
            b.u[i] = c.u;
            b.s[i] = c.s;
            b.len = i + 1;
        }
        if i + 1 >= CHUNK {
            self.hand_over();
        }
    }
}

/// The second thread: adds the samples of each chunk and sends the buffer back, and fills
/// the odd reference chunks ahead of the loop.
fn worker(
    acc: &mut MetricAccumulator,
    reference: (ReferenceSpec, f64, usize),
    jobs: Receiver<Job>,
    ready: Sender<Box<[RefPoint]>>,
    empty: Sender<Box<Samples>>,
) {
    let (spec, h, samples) = reference;
    // The start of the next odd chunk to fill.
    let mut next = CHUNK;
    let mut refill = |mut points: Box<[RefPoint]>| {
        if next < samples {
            fill(&mut points, &spec, h, next);
            next += 2 * CHUNK;
            let _ = ready.send(points);
        }
    };
    for _ in 1..IN_FLIGHT {
        refill(vec![RefPoint::default(); CHUNK].into_boxed_slice());
    }
    while let Ok(job) = jobs.recv() {
        match job {
            Job::Samples(mut b) => {
                let n = b.len.min(CHUNK);
                // Equal lengths by construction: this cannot fail.
                let _ = acc.push_slices(
                    &b.theta[..n],
                    &b.theta_ref[..n],
                    &b.deflection[..n],
                    &b.u[..n],
                    &b.s[..n],
                );
                b.len = 0;
                let _ = empty.send(b);
            }
            Job::Reference(points) => refill(points),
        }
    }
}

pub(super) fn run_pipelined<L: ControlLaw>(
    plant: &SimPlant,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    ms: &MetricSettings,
    scratch: &mut MetricScratch,
) -> Result<StreamedRun> {
    if std::thread::available_parallelism().map_or(true, |n| n.get() < 2) {
        return run_streamed(plant, ctl, st, ms, None, scratch);
    }
    let h = st.step;
    let samples = sample_count(h, st.duration)?;
    let spec = *ctl.reference();
    let acc = accumulator(scratch, h, ms)?;
    let (job_tx, job_rx) = channel();
    let (ready_tx, ready_rx) = channel();
    let (empty_tx, empty_rx) = channel();
    for _ in 1..IN_FLIGHT {
        let _ = empty_tx.send(empty_samples());
    }
    let outcome = std::thread::scope(|scope| {
        let spawned = std::thread::Builder::new()
            .name("metrics".into())
            .spawn_scoped(scope, move || {
                worker(acc, (spec, h, samples), job_rx, ready_tx, empty_tx)
            });
        if spawned.is_err() {
            return None;
        }
        let refs = ChunkedReference {
            spec,
            step: h,
            current: RefCell::new(vec![RefPoint::default(); CHUNK].into_boxed_slice()),
            start: Cell::new(0),
            end: Cell::new(0),
            jobs: &job_tx,
            ready: &ready_rx,
        };
        let mut rec = HandOver {
            chunk: empty_samples(),
            jobs: &job_tx,
            empty: &empty_rx,
        };
        let end = closed_loop(plant, ctl, st, samples, &refs, &mut rec, st.interruptible);
        let HandOver { chunk, .. } = rec;
        if chunk.len > 0 {
            let _ = job_tx.send(Job::Samples(chunk));
        }
        // The second thread ends when the jobs are done; the scope waits for it.
        drop(refs);
        drop(job_tx);
        Some(end)
    });
    // No second thread: the run on this one.
    let Some(end) = outcome else {
        return run_streamed(plant, ctl, st, ms, None, scratch);
    };
    let end = end?;
    let metrics = scratch
        .acc
        .as_mut()
        .map(MetricAccumulator::finish)
        .unwrap_or_default();
    Ok(end.summary(h, metrics))
}
