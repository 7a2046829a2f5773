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

#[cfg(target_arch = "x86_64")]
use super::avx;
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
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2, checked just above.
            unsafe { self.segment_avx2(len) };
            return;
        }
        self.segment_body::<false>(len);
    }

    /// [`segment_body`](Self::segment_body) compiled for AVX2: the same IEEE operations in
    /// the same order on wider vectors, so the same bits (Rust never contracts `a * b + c`
    /// into a fused multiply-add).
    ///
    /// # Safety
    /// The processor must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn segment_avx2(&mut self, len: usize) {
        self.segment_body::<true>(len);
    }

    /// The work of [`segment`](Self::segment).
    #[inline(always)]
    fn segment_body<const AVX: bool>(&mut self, len: usize) {
        self.prepare(len);
        let input = &mut self.input;
        // The segment in order: the ring from `at` on, then its start.
        let at = (self.count - len) % WELCH_SEGMENT_LEN;
        let head = len.min(WELCH_SEGMENT_LEN - at);
        let parts = [&self.ring[at..at + head], &self.ring[..len - head]];
        // The power does not depend on the scale of u: the segment is brought to a largest
        // magnitude in [1, 2) first, so that no sum or power can overflow, and the segments'
        // powers are brought to a common scale as they are added. The scale is the power of
        // two at or below the peak, so that scaling is exact (a multiplication by its exact
        // reciprocal where that is a normal number, which costs a fraction of a division).
        let peak = peak(parts[0]).max(peak(parts[1]));
        if peak == 0.0 {
            return;
        }
        if !peak.is_finite() {
            self.above = f64::NAN;
            return;
        }
        let scale = power_of_two_at_or_below(peak);
        let (first, second) = input[..len].split_at_mut(head);
        for (to, from) in [(first, parts[0]), (second, parts[1])] {
            if scale >= f64::MIN_POSITIVE {
                let inverse = 1.0 / scale;
                for (y, &x) in to.iter_mut().zip(from) {
                    *y = x * inverse;
                }
            } else {
                for (y, &x) in to.iter_mut().zip(from) {
                    *y = x / scale;
                }
            }
        }
        input[len..].fill(0.0);
        let mean = lane_sum::<AVX>(&input[..len]) / len as f64;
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
        let split = self.first_above.min(self.output.len());
        let (low, high) = self.output.split_at(split);
        let below = power::<AVX>(low, 0, size);
        let above = power::<AVX>(high, split, size);
        self.add_power(scale, above, below);
    }

    /// Adds a segment's power, in units of `peak²` (its scale, a power of two), to the sums
    /// in units of `scale²` (so that the rescaling ratios are exact).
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
#[inline(always)]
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

/// `2^floor(log2 x)` for a finite `x > 0`: the same exponent, a significand of one.
fn power_of_two_at_or_below(x: f64) -> f64 {
    if x >= f64::MIN_POSITIVE {
        f64::from_bits(x.to_bits() & (0x7ff << 52))
    } else {
        // A subnormal: its highest set bit.
        f64::from_bits(1 << (63 - x.to_bits().leading_zeros()))
    }
}

/// `Σ x_j`, compensated (as [`Neumaier::add`]) in eight lanes, lane `l` taking `x_j` for
/// `j % 8 == l`, the lanes merged in order at the end and the last few added after them:
/// within a few ulps of the exact sum as one compensated sum is, with eight independent
/// chains instead of one. With `AVX`, the lanes are those of [`avx::compensated_lanes`]
/// (the same bits).
#[inline(always)]
fn lane_sum<const AVX: bool>(x: &[f64]) -> f64 {
    let mut lanes = [Neumaier::default(); 8];
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: `AVX` is set only in the AVX2 build of the segment.
        let (total, compensation, n) = unsafe { avx::compensated_lanes(x) };
        for (lane, (t, c)) in lanes.iter_mut().zip(total.into_iter().zip(compensation)) {
            *lane = Neumaier {
                total: t,
                compensation: c,
            };
        }
        done = n;
    }
    let chunks = x[done..].chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (lane, &v) in lanes.iter_mut().zip(c) {
            lane.add(v);
        }
    }
    let mut sum = Neumaier::default();
    for lane in lanes {
        sum = sum.merged(lane);
    }
    for &v in rest {
        sum.add(v);
    }
    sum.value()
}

/// The power of the bins `from, from + 1, ...` of an `size`-point transform of real data: bin
/// m (0 <= m <= size/2) stands for m and size - m, both at |f| = m / (size h), so it counts
/// twice but for m = 0 and m = size/2. Summed in four lanes (bins `j % 4 == l` in lane `l`),
/// the lanes added at the end: the terms are all positive, so the order only rounds.
#[inline(always)]
fn power<const AVX: bool>(bins: &[Complex<f64>], from: usize, size: usize) -> f64 {
    let mut lanes = [0.0_f64; 4];
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: `AVX` is set only in the AVX2 build of the segment.
        (lanes, done) = unsafe { avx::power_lanes(bins) };
    }
    let chunks = bins[done..].chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            lanes[l] += c[l].re * c[l].re + c[l].im * c[l].im;
        }
    }
    let mut sum = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
    for c in rest {
        sum += c.re * c.re + c.im * c.im;
    }
    // Every bin counted twice, then the two that stand for one frequency only taken back.
    let mut twice = 2.0 * sum;
    for m in [0, size / 2] {
        if (from..from + bins.len()).contains(&m) {
            let c = bins[m - from];
            twice -= c.re * c.re + c.im * c.im;
        }
    }
    twice
}

/// The first bin `m` of an `size`-point transform at step `h` with `m / (size h) > cutoff`
/// (`size / 2 + 1`, past the last bin, if none).
fn first_bin_above(size: usize, h: f64, cutoff_hz: f64) -> usize {
    (0..=size / 2)
        .find(|&m| m as f64 / (size as f64 * h) > cutoff_hz)
        .unwrap_or(size / 2 + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic values of many magnitudes and both signs (xorshift64*).
    fn values(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state ^= state >> 12;
                state ^= state << 25;
                state ^= state >> 27;
                let bits = state.wrapping_mul(0x2545_f491_4f6c_dd1d);
                let unit = (bits >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                unit * 2f64.powi((bits % 61) as i32 - 30)
            })
            .collect()
    }

    #[test]
    fn the_scale_is_the_power_of_two_at_or_below() {
        for x in [
            1.0,
            1.5,
            2.0,
            3.999,
            1e-300,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
            let p = power_of_two_at_or_below(x);
            assert!(p <= x && x < 2.0 * p, "{x}: {p}");
            assert_eq!(
                p.to_bits() & ((1 << 52) - 1),
                0,
                "{x}: a significand of one"
            );
        }
        // Subnormals: their highest bit.
        for x in [
            f64::from_bits(1),
            f64::from_bits(3),
            f64::from_bits(1 << 51) * 1.5,
        ] {
            let p = power_of_two_at_or_below(x);
            assert!(p <= x && x < 2.0 * p, "{x:e}: {p:e}");
            assert_eq!(p.to_bits().count_ones(), 1);
        }
        // Scaling by it is exact: back by the same power of two gives the value.
        for &v in &values(1000, 7) {
            let p = power_of_two_at_or_below(v.abs().max(f64::MIN_POSITIVE));
            assert_eq!((v * (1.0 / p)) * p, v);
        }
    }

    #[test]
    fn the_lane_sum_is_compensated() {
        // 1e16 + 1 rounds to 1e16 in one plain sum; the compensated sum keeps every 1.
        let mut x = Vec::new();
        for _ in 0..100 {
            x.extend_from_slice(&[1e16, 1.0, -1e16, 1.0, 3.0, -3.0, 0.5, 0.5, 1e-3]);
        }
        let exact = 100.0 * (2.0 + 1.0 + 1e-3);
        let sum = lane_sum::<false>(&x);
        assert!(
            (sum - exact).abs() <= 4.0 * f64::EPSILON * exact,
            "{sum} against {exact}"
        );
        // Against one compensated sum in another order (ascending magnitude): each is within
        // 2 eps |S| + n eps² sum |x| of the exact sum S (Neumaier's bound), so they differ by
        // less than 4 eps sum |x| for these 4096 terms.
        let v = values(4096, 3);
        let mut sorted = v.clone();
        sorted.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        let mut reference = Neumaier::default();
        for &s in &sorted {
            reference.add(s);
        }
        let scale: f64 = v.iter().map(|x| x.abs()).sum();
        let difference = (lane_sum::<false>(&v) - reference.value()).abs();
        assert!(difference <= 4.0 * f64::EPSILON * scale, "{difference:e}");
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx_lanes_give_the_portable_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        #[target_feature(enable = "avx2")]
        unsafe fn on_avx(x: &[f64], bins: &[Complex<f64>], from: usize) -> (f64, f64) {
            (
                lane_sum::<true>(x),
                power::<true>(bins, from, 2 * bins.len()),
            )
        }
        for n in [0, 1, 7, 8, 9, 31, 4096, 4099] {
            let x = values(n, n as u64 + 1);
            let bins: Vec<Complex<f64>> = x
                .chunks(2)
                .map(|c| Complex::new(c[0], *c.last().unwrap()))
                .collect();
            for from in [0, 1, 5] {
                // SAFETY: the processor supports AVX2, checked above.
                let (sum, p) = unsafe { on_avx(&x, &bins, from) };
                assert_eq!(
                    sum.to_bits(),
                    lane_sum::<false>(&x).to_bits(),
                    "sum, n = {n}"
                );
                let portable = power::<false>(&bins, from, 2 * bins.len());
                assert_eq!(
                    p.to_bits(),
                    portable.to_bits(),
                    "power, n = {n}, from {from}"
                );
            }
        }
    }

    #[test]
    fn the_power_counts_interior_bins_twice() {
        let bins: Vec<Complex<f64>> = (0..9).map(|m| Complex::new(m as f64, 1.0)).collect();
        // size 16: bins 0 and 8 stand for one frequency each.
        let direct: f64 = bins
            .iter()
            .enumerate()
            .map(|(m, c)| if m == 0 || m == 8 { 1.0 } else { 2.0 } * (c.re * c.re + c.im * c.im))
            .sum();
        assert_eq!(power::<false>(&bins, 0, 16), direct);
        let (low, high) = bins.split_at(3);
        assert_eq!(
            power::<false>(low, 0, 16) + power::<false>(high, 3, 16),
            direct
        );
    }
}
