//! The spectral part of the metrics: the Welch estimate behind
//! [`Metrics::high_frequency_power_fraction`](super::Metrics::high_frequency_power_fraction),
//! fed one sample at a time.
//!
//! The last [`WELCH_SEGMENT_LEN`] samples stay in a ring buffer. Every `L/2` samples once `L`
//! are in, the segment that ends there is transformed (`realfft`) and its power above and
//! below the cutoff added; at the end, the segment ending at the last sample if the hop did
//! not land there, or the whole run as one segment if it is shorter than `L`. So every segment
//! of the definition is transformed once and nothing grows with the run.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

use super::sums::Neumaier;
use super::WELCH_SEGMENT_LEN;

const HOP: usize = WELCH_SEGMENT_LEN / 2;

/// The Welch estimate's state and buffers (about 130 kB, allocated once).
pub(super) struct Spectrum {
    step: f64,
    cutoff_hz: f64,
    /// The last `WELCH_SEGMENT_LEN` samples; sample k at `k % WELCH_SEGMENT_LEN`.
    ring: Box<[f64]>,
    count: usize,
    /// Summed power above and below the cutoff, in units of `scale²`.
    above: f64,
    below: f64,
    scale: f64,
    planner: RealFftPlanner<f64>,
    plan: Option<Arc<dyn RealToComplex<f64>>>,
    window: Vec<f64>,
    window_len: usize,
    /// The first bin strictly above the cutoff.
    first_above: usize,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for Spectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Spectrum")
            .field("step", &self.step)
            .field("cutoff_hz", &self.cutoff_hz)
            .field("count", &self.count)
            .finish_non_exhaustive()
    }
}

impl Spectrum {
    pub(super) fn new(step: f64, cutoff_hz: f64) -> Self {
        Self {
            step,
            cutoff_hz,
            ring: vec![0.0; WELCH_SEGMENT_LEN].into_boxed_slice(),
            count: 0,
            above: 0.0,
            below: 0.0,
            scale: 0.0,
            planner: RealFftPlanner::new(),
            plan: None,
            window: Vec::new(),
            window_len: 0,
            first_above: 0,
            input: Vec::new(),
            output: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Starts a new run, keeping the buffers and plans.
    pub(super) fn reset(&mut self, step: f64, cutoff_hz: f64) {
        self.step = step;
        self.cutoff_hz = cutoff_hz;
        self.count = 0;
        self.above = 0.0;
        self.below = 0.0;
        self.scale = 0.0;
        if let Some(plan) = &self.plan {
            self.first_above = first_bin_above(plan.len(), step, cutoff_hz);
        }
    }

    /// Adds `u_k`; every `L/2` samples from the `L`-th on, the segment ending here.
    #[inline(always)]
    pub(super) fn push(&mut self, u: f64) {
        self.ring[self.count % WELCH_SEGMENT_LEN] = u;
        self.count += 1;
        if self.count.is_multiple_of(HOP) && self.count >= WELCH_SEGMENT_LEN {
            self.segment(WELCH_SEGMENT_LEN);
        }
    }

    /// Adds the samples of `u` in order: the same as [`push`](Self::push) on each.
    pub(super) fn push_block(&mut self, u: &[f64]) {
        let mut rest = u;
        while !rest.is_empty() {
            // Up to the end of the current hop, which is inside the ring (HOP divides its
            // length).
            let at = self.count % WELCH_SEGMENT_LEN;
            let m = (HOP - self.count % HOP).min(rest.len());
            self.ring[at..at + m].copy_from_slice(&rest[..m]);
            self.count += m;
            rest = &rest[m..];
            if self.count.is_multiple_of(HOP) && self.count >= WELCH_SEGMENT_LEN {
                self.segment(WELCH_SEGMENT_LEN);
            }
        }
    }

    /// The fraction of the power above the cutoff over every segment of the run (`None` for
    /// zero or non-finite power). Leaves the state as it was but for the final segment's sums,
    /// so it is called once per run.
    pub(super) fn finish(&mut self) -> Option<f64> {
        let n = self.count;
        if n < WELCH_SEGMENT_LEN {
            if n < 2 {
                return None;
            }
            self.segment(n);
        } else if !n.is_multiple_of(HOP) {
            self.segment(WELCH_SEGMENT_LEN);
        }
        let total = self.above + self.below;
        (total > 0.0 && total.is_finite())
            .then(|| self.above / total)
            .filter(|f| f.is_finite())
    }

    /// Plans the transform and the window of segments of `len` samples.
    fn prepare(&mut self, len: usize) {
        if self.window_len == len && self.plan.is_some() {
            return;
        }
        let size = len.next_power_of_two();
        let plan = self.planner.plan_fft_forward(size);
        self.input = plan.make_input_vec();
        self.output = plan.make_output_vec();
        self.scratch = plan.make_scratch_vec();
        self.plan = Some(plan);
        self.window.clear();
        self.window.extend(
            (0..len)
                .map(|j| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * j as f64 / len as f64).cos()),
        );
        self.window_len = len;
        self.first_above = first_bin_above(size, self.step, self.cutoff_hz);
    }

    /// Transforms the segment of the last `len` samples and adds its power.
    fn segment(&mut self, len: usize) {
        self.prepare(len);
        let input = &mut self.input;
        // The segment in order, from the ring.
        let at = (self.count - len) % WELCH_SEGMENT_LEN;
        let head = len.min(WELCH_SEGMENT_LEN - at);
        input[..head].copy_from_slice(&self.ring[at..at + head]);
        input[head..len].copy_from_slice(&self.ring[..len - head]);
        input[len..].fill(0.0);
        // The power does not depend on the scale of u: the segment is divided by its largest
        // magnitude first, so that no sum or power can overflow, and the segments' powers are
        // brought to a common scale as they are added.
        let peak = peak(&input[..len]);
        if peak == 0.0 {
            return;
        }
        if !peak.is_finite() {
            self.above = f64::NAN;
            return;
        }
        // The divisions first, in a loop of their own (vectorised), then the sum in order.
        for x in &mut input[..len] {
            *x /= peak;
        }
        let mut sum = Neumaier::default();
        for &x in &input[..len] {
            sum.add(x);
        }
        let mean = sum.value() / len as f64;
        for (x, &w) in input.iter_mut().zip(&self.window) {
            *x = w * (*x - mean);
        }
        let Some(plan) = self.plan.as_ref() else {
            return;
        };
        if plan
            .process_with_scratch(input, &mut self.output, &mut self.scratch)
            .is_err()
        {
            // Only wrong buffer lengths fail, and these come from the plan itself.
            self.above = f64::NAN;
            return;
        }
        let size = plan.len();
        // Bin m (0 <= m <= M/2) stands for m and M - m, both at |f| = m / (M h): counted twice
        // but for m = 0 and m = M/2.
        let weighted = |(m, c): (usize, &Complex<f64>)| {
            let weight = if m == 0 || 2 * m == size { 1.0 } else { 2.0 };
            weight * (c.re * c.re + c.im * c.im)
        };
        let split = self.first_above.min(self.output.len());
        let (low, high) = self.output.split_at(split);
        // Each sum in bin order, as one loop over the bins with a branch would add them.
        let below = low.iter().enumerate().map(weighted).fold(0.0, |a, p| a + p);
        let above = high
            .iter()
            .enumerate()
            .map(|(m, c)| weighted((m + split, c)))
            .fold(0.0, |a, p| a + p);
        self.add_power(peak, above, below);
    }

    /// Adds a segment's power, in units of `peak²`, to the sums in units of `scale²`.
    fn add_power(&mut self, peak: f64, above: f64, below: f64) {
        if peak > self.scale {
            let ratio = self.scale / peak;
            self.above *= ratio * ratio;
            self.below *= ratio * ratio;
            self.scale = peak;
            self.above += above;
            self.below += below;
        } else {
            let ratio = peak / self.scale;
            self.above += above * ratio * ratio;
            self.below += below * ratio * ratio;
        }
    }
}

/// The largest magnitude of `x` (0 for none; NaN samples are passed over), in four lanes: the
/// maximum of a set does not depend on the order.
fn peak(x: &[f64]) -> f64 {
    let max = |m: f64, v: f64| if v > m { v } else { m };
    let mut lanes = [0.0_f64; 4];
    let chunks = x.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for j in 0..4 {
            lanes[j] = max(lanes[j], c[j].abs());
        }
    }
    let mut out = max(max(lanes[0], lanes[1]), max(lanes[2], lanes[3]));
    for v in rest {
        out = max(out, v.abs());
    }
    out
}

/// The first bin `m` of an `size`-point transform at step `h` with `m / (size h) > cutoff`
/// (`size / 2 + 1`, past the last bin, if none).
fn first_bin_above(size: usize, h: f64, cutoff_hz: f64) -> usize {
    (0..=size / 2)
        .find(|&m| m as f64 / (size as f64 * h) > cutoff_hz)
        .unwrap_or(size / 2 + 1)
}
