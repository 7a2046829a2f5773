//! The running state of the metrics ([`Running`]), advanced a block of samples at a time.
//!
//! A block is consumed by tight loops over its arrays: one loop carries the compensated sums
//! that must see the samples in order (`|e|`, `e²`, `d²`, `u²` side by side in the four lanes
//! of one vector, the total variation beside them), and the order-free parts (maxima,
//! finiteness, counts, the settling band) are reductions over the block that the compiler
//! vectorises. Every sum still adds the same terms in the same order as one sample at a time
//! ([`Running::push_one`], kept for blocks the fast path does not cover and as the tests'
//! yardstick), and maxima, counts and flags do not depend on the order, so the result is the
//! same bits whatever the block boundaries.

use super::spectrum::Spectrum;
use super::step_response::StepResponse;
use super::sums::{Neumaier, SumOfSquares, BIG, SMALL};
use super::MetricSettings;
use wide::f64x4;

#[cfg(target_arch = "x86_64")]
use super::avx;

/// Samples per block of the accumulator's buffer (its arrays stay in the first-level cache).
pub(super) const BLOCK: usize = 512;

/// The running sums, maxima, counts and flags of a run.
#[derive(Debug)]
pub(super) struct Running {
    pub(super) step: f64,
    pub(super) settings: MetricSettings,
    /// The first sample with `t_k >= reference_settled_at` (the residual vibration's).
    pub(super) residual_from: usize,
    pub(super) n: usize,
    pub(super) last_error: f64,

    pub(super) errors_finite: bool,
    pub(super) max_abs_error: f64,
    pub(super) iae: Neumaier,
    pub(super) ise: Neumaier,

    pub(super) theta_finite: bool,
    pub(super) step_response: Option<StepResponse>,

    /// The deflection before `residual_from` and from it on.
    pub(super) deflection_finite: [bool; 2],
    pub(super) max_abs_deflection: [f64; 2],
    pub(super) deflection_squares: [SumOfSquares; 2],

    pub(super) u_finite: bool,
    pub(super) max_abs_u: f64,
    pub(super) u_squares: SumOfSquares,
    pub(super) variation: Neumaier,
    pub(super) first_u: f64,
    pub(super) u_constant: bool,
    pub(super) previous_u: f64,
    /// `None` where the Nyquist frequency is below the cutoff (the fraction is undefined).
    pub(super) spectrum: Option<Spectrum>,

    pub(super) s_finite: bool,
    pub(super) sign_changes: usize,
    pub(super) sliding: usize,
    pub(super) previous_s: f64,
}

impl Running {
    /// The state before the first sample of a run at step `h` (checked by the caller), reusing
    /// the buffers of `spectrum` if given.
    pub(super) fn new(step: f64, settings: &MetricSettings, spectrum: Option<Spectrum>) -> Self {
        let (h, s) = (step, *settings);
        Self {
            step,
            settings: s,
            residual_from: first_sample_at(h, s.reference_settled_at),
            n: 0,
            last_error: 0.0,
            errors_finite: true,
            max_abs_error: 0.0,
            iae: Neumaier::default(),
            ise: Neumaier::default(),
            theta_finite: true,
            step_response: (s.target != 0.0).then(|| StepResponse::new(s.target, s.settling_band)),
            deflection_finite: [true; 2],
            max_abs_deflection: [0.0; 2],
            deflection_squares: [SumOfSquares::default(); 2],
            u_finite: true,
            max_abs_u: 0.0,
            u_squares: SumOfSquares::default(),
            variation: Neumaier::default(),
            first_u: 0.0,
            u_constant: true,
            previous_u: 0.0,
            spectrum: (0.5 / h >= s.chattering_cutoff_hz).then(|| match spectrum {
                Some(mut sp) => {
                    sp.reset(h, s.chattering_cutoff_hz);
                    sp
                }
                None => Spectrum::new(h, s.chattering_cutoff_hz),
            }),
            s_finite: true,
            sign_changes: 0,
            sliding: 0,
            previous_s: 0.0,
        }
    }

    /// Adds the next sample `k = n` (the definition, one sample at a time).
    #[inline]
    pub(super) fn push_one(&mut self, theta: f64, theta_ref: f64, deflection: f64, u: f64, s: f64) {
        let k = self.n;
        let e = theta_ref - theta;
        self.last_error = e;
        self.errors_finite &= e.is_finite();
        let abs = e.abs();
        self.max_abs_error = max(self.max_abs_error, abs);
        self.iae.add(abs);
        self.ise.add(abs * abs);

        self.theta_finite &= theta.is_finite();
        if let Some(sr) = &mut self.step_response {
            sr.push(k, theta);
        }

        let part = usize::from(k >= self.residual_from);
        self.deflection_finite[part] &= deflection.is_finite();
        self.max_abs_deflection[part] = max(self.max_abs_deflection[part], deflection.abs());
        self.deflection_squares[part].add(deflection);

        self.u_finite &= u.is_finite();
        self.max_abs_u = max(self.max_abs_u, u.abs());
        self.u_squares.add(u);
        self.s_finite &= s.is_finite();
        self.sliding += usize::from(s.abs() <= self.settings.sliding_band);
        if k == 0 {
            self.first_u = u;
        } else {
            self.variation.add((u - self.previous_u).abs());
            self.u_constant &= u == self.first_u;
            let s0 = self.previous_s;
            self.sign_changes += usize::from((s0 > 0.0 && s < 0.0) || (s0 < 0.0 && s > 0.0));
        }
        self.previous_u = u;
        self.previous_s = s;
        if let Some(sp) = &mut self.spectrum {
            sp.push(u);
        }
        self.n = k + 1;
    }

    /// Adds the samples `n, n + 1, ...` of the slices (all of the same length, at most
    /// [`BLOCK`]): the same bits as [`push_one`](Self::push_one) on each in turn.
    pub(super) fn push_block(&mut self, b: BlockRef<'_>) {
        let len = b.theta.len();
        // The deflection's sums switch at `residual_from`: the block is cut there.
        let split = self.residual_from.saturating_sub(self.n).min(len);
        if split == 0 || split == len {
            self.push_part(b);
        } else {
            self.push_part(b.range(0, split));
            self.push_part(b.range(split, len));
        }
    }

    /// As [`push_block`](Self::push_block), on the baseline instruction set only if not `wide`.
    #[cfg(test)]
    pub(super) fn push_block_on(&mut self, b: BlockRef<'_>, wide: bool) {
        let len = b.theta.len();
        let split = self.residual_from.saturating_sub(self.n).min(len);
        if split == 0 || split == len {
            self.push_part_on(b, wide);
        } else {
            self.push_part_on(b.range(0, split), wide);
            self.push_part_on(b.range(split, len), wide);
        }
    }

    /// A block on one side of `residual_from`.
    fn push_part(&mut self, b: BlockRef<'_>) {
        self.push_part_on(b, true);
    }

    /// A block on one side of `residual_from`, with the AVX2 build of the lanes if `wide` and
    /// the processor has AVX2.
    fn push_part_on(&mut self, b: BlockRef<'_>, wide: bool) {
        if b.theta.is_empty() {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        let done = if wide && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2, checked just above.
            unsafe { self.push_lanes_avx2(b) }
        } else {
            self.push_lanes::<false>(b)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = {
            let _ = wide;
            self.push_lanes::<false>(b)
        };
        if !done {
            for i in 0..b.theta.len() {
                self.push_one(b.theta[i], b.theta_ref[i], b.deflection[i], b.u[i], b.s[i]);
            }
        }
    }

    /// [`push_lanes`](Self::push_lanes) compiled for AVX2 (four-lane vectors instead of two;
    /// the same IEEE operations in the same order, so the same bits).
    ///
    /// # Safety
    /// The processor must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn push_lanes_avx2(&mut self, b: BlockRef<'_>) -> bool {
        self.push_lanes::<true>(b)
    }

    /// The fast path of [`push_part`](Self::push_part), for samples all on one side of
    /// `residual_from`: adds them and returns true, or returns false and leaves the state
    /// as it was if some `d` or `u` is not of middle size or zero.
    ///
    /// With `AVX` (only from [`push_lanes_avx2`](Self::push_lanes_avx2)), the in-order sums
    /// and the finiteness and maxima passes are those of [`avx`](super::avx), the same bits.
    #[inline(always)]
    fn push_lanes<const AVX: bool>(&mut self, b: BlockRef<'_>) -> bool {
        // The lanes add every square to the middle range of Blue's sums: exact when every
        // term is of middle size or zero (a zero adds nothing in any range); otherwise the
        // block goes one sample at a time.
        if !(middle_or_zero(b.deflection) && middle_or_zero(b.u)) {
            return false;
        }
        let len = b.theta.len();
        let k0 = self.n;
        let part = usize::from(k0 >= self.residual_from);
        // The errors e = θ_ref - θ are formed where they are used (a subtraction is cheaper
        // than a block of them kept in memory).
        let error = |i: usize| b.theta_ref[i] - b.theta[i];

        // The sums in sample order: (|e|, e², d², u²) in four lanes, the variation beside.
        let dsq = &mut self.deflection_squares[part].middle;
        let usq = &mut self.u_squares.middle;
        let mut lanes = Lanes {
            total: f64x4::new([self.iae.total, self.ise.total, dsq.total, usq.total]),
            compensation: f64x4::new([
                self.iae.compensation,
                self.ise.compensation,
                dsq.compensation,
                usq.compensation,
            ]),
        };
        let mut variation = self.variation;
        let mut previous = self.previous_u;
        let start = if k0 == 0 {
            self.first_u = b.u[0];
            lanes.add(terms(error(0), b.deflection[0], b.u[0]));
            previous = b.u[0];
            1
        } else {
            0
        };
        #[allow(unused_mut)]
        let mut from = start;
        #[cfg(target_arch = "x86_64")]
        if AVX {
            let (mut total, mut compensation) =
                (lanes.total.to_array(), lanes.compensation.to_array());
            let slices = [
                &b.theta_ref[start..],
                &b.theta[start..],
                &b.deflection[start..],
                &b.u[start..],
            ];
            // SAFETY: `AVX` is set only by `push_lanes_avx2`, which requires AVX2.
            let (done, last) = unsafe {
                avx::in_order_sums(
                    [&mut total, &mut compensation],
                    &mut variation,
                    previous,
                    slices,
                )
            };
            (from, previous) = (start + done, last);
            lanes = Lanes {
                total: f64x4::new(total),
                compensation: f64x4::new(compensation),
            };
        }
        for (((&r, &y), &d), &u) in b.theta_ref[from..]
            .iter()
            .zip(&b.theta[from..])
            .zip(&b.deflection[from..])
            .zip(&b.u[from..])
        {
            lanes.add(terms(r - y, d, u));
            variation.add((u - previous).abs());
            previous = u;
        }
        [self.iae.total, self.ise.total, dsq.total, usq.total] = lanes.total.to_array();
        [
            self.iae.compensation,
            self.ise.compensation,
            dsq.compensation,
            usq.compensation,
        ] = lanes.compensation.to_array();
        self.variation = variation;

        // Order-free: maxima, finiteness, counts.
        self.last_error = error(len - 1);
        let (finite, largest) = finite_max_abs_difference::<AVX>(b.theta_ref, b.theta);
        self.errors_finite &= finite;
        self.max_abs_error = max(self.max_abs_error, largest);
        self.theta_finite &= finite_max_abs::<AVX>(b.theta).0;
        if let Some(sr) = &mut self.step_response {
            sr.push_block(k0, b.theta);
        }
        let (finite, largest) = finite_max_abs::<AVX>(b.deflection);
        self.deflection_finite[part] &= finite;
        self.max_abs_deflection[part] = max(self.max_abs_deflection[part], largest);
        let (finite, largest) = finite_max_abs::<AVX>(b.u);
        self.u_finite &= finite;
        self.max_abs_u = max(self.max_abs_u, largest);
        let first_u = self.first_u;
        self.u_constant &= b.u[start..].iter().all(|&u| u == first_u);
        self.s_finite &= finite_max_abs::<AVX>(b.s).0;
        let band = self.settings.sliding_band;
        self.sliding += b.s.iter().filter(|s| s.abs() <= band).count();
        let opposite = |s0: f64, s: f64| (s0 > 0.0 && s < 0.0) || (s0 < 0.0 && s > 0.0);
        if k0 > 0 {
            self.sign_changes += usize::from(opposite(self.previous_s, b.s[0]));
        }
        self.sign_changes += b.s[..len - 1]
            .iter()
            .zip(&b.s[1..])
            .filter(|(&s0, &s)| opposite(s0, s))
            .count();
        self.previous_u = b.u[len - 1];
        self.previous_s = b.s[len - 1];
        if let Some(sp) = &mut self.spectrum {
            sp.push_block(b.u);
        }
        self.n = k0 + len;
        true
    }
}

/// Slices of one block of samples, all of the same length.
#[derive(Clone, Copy)]
pub(super) struct BlockRef<'a> {
    pub(super) theta: &'a [f64],
    pub(super) theta_ref: &'a [f64],
    pub(super) deflection: &'a [f64],
    pub(super) u: &'a [f64],
    pub(super) s: &'a [f64],
}

impl<'a> BlockRef<'a> {
    fn range(self, from: usize, to: usize) -> Self {
        Self {
            theta: &self.theta[from..to],
            theta_ref: &self.theta_ref[from..to],
            deflection: &self.deflection[from..to],
            u: &self.u[from..to],
            s: &self.s[from..to],
        }
    }
}

/// Four compensated sums side by side, each as [`Neumaier::add`] (one vector operation for
/// the four).
struct Lanes {
    total: f64x4,
    compensation: f64x4,
}

impl Lanes {
    #[inline(always)]
    fn add(&mut self, v: f64x4) {
        let t = self.total + v;
        let virtual_v = t - self.total;
        self.compensation += (self.total - (t - virtual_v)) + (v - virtual_v);
        self.total = t;
    }
}

/// The terms one sample adds to the lanes: `|e|`, `|e| |e|`, `|d| |d|`, `|u| |u|`, as
/// [`Running::push_one`] forms them.
#[inline(always)]
fn terms(e: f64, d: f64, u: f64) -> f64x4 {
    let a = f64x4::new([e, e, d, u]).abs();
    FIRST_LANE.select(a, a * a)
}

/// Selects lane 0 of the first operand of `select`, lanes 1 to 3 of the second.
const FIRST_LANE: f64x4 = f64x4::new([f64::from_bits(u64::MAX), 0.0, 0.0, 0.0]);

/// Whether [`SumOfSquares::add`] would put every `x²` in its middle range (NaN included) or
/// add a zero.
#[inline(always)]
fn middle_or_zero(x: &[f64]) -> bool {
    x.iter()
        .filter(|v| {
            let a = v.abs();
            a > BIG || (a < SMALL && a != 0.0)
        })
        .count()
        == 0
}

/// Whether every `x_k` is finite, and `max_k |x_k|` by [`max`] (0 for none): on AVX2
/// ([`avx::finite_max_abs`]) with `AVX`, else in four portable lanes. Neither result depends
/// on the order (a NaN is passed over by the maximum and caught by the finiteness).
#[inline(always)]
fn finite_max_abs<const AVX: bool>(x: &[f64]) -> (bool, f64) {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: `AVX` is set only in the AVX2 build of the block pass.
        return unsafe { avx::finite_max_abs(x) };
    }
    finite_max_abs_of(x.len(), |i| x[i])
}

/// As [`finite_max_abs`] on the differences `a_k - b_k` (slices of one length).
#[inline(always)]
fn finite_max_abs_difference<const AVX: bool>(a: &[f64], b: &[f64]) -> (bool, f64) {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: as in `finite_max_abs`.
        return unsafe { avx::finite_max_abs_difference(a, b) };
    }
    finite_max_abs_of(a.len().min(b.len()), |i| a[i] - b[i])
}

/// The portable pass behind both, over `x(0), ..., x(n - 1)`: the finiteness by one probe
/// per lane (`0 x` is NaN exactly for a non-finite `x`, and NaN propagates through the sum of
/// zeros), the maximum in four lanes.
#[inline(always)]
fn finite_max_abs_of(n: usize, x: impl Fn(usize) -> f64) -> (bool, f64) {
    let mut probe = [0.0; 4];
    let mut lanes = [0.0; 4];
    let whole = n / 4 * 4;
    for i in (0..whole).step_by(4) {
        for j in 0..4 {
            let v = x(i + j);
            probe[j] += 0.0 * v;
            lanes[j] = max(lanes[j], v.abs());
        }
    }
    let mut p = (probe[0] + probe[1]) + (probe[2] + probe[3]);
    let mut out = max(max(lanes[0], lanes[1]), max(lanes[2], lanes[3]));
    for i in whole..n {
        let v = x(i);
        p += 0.0 * v;
        out = max(out, v.abs());
    }
    (!p.is_nan(), out)
}

/// `max(m, x)` by one comparison (a NaN `x` leaves `m`: the metrics reading it are discarded
/// by their finiteness flag).
#[inline(always)]
pub(super) fn max(m: f64, x: f64) -> f64 {
    if x > m {
        x
    } else {
        m
    }
}

/// The first `k` with `k h >= at` (0 for `at <= 0`), by the product `k h` itself so that it is
/// the sample a scan would find.
pub(super) fn first_sample_at(h: f64, at: f64) -> usize {
    let guess = (at / h).ceil();
    let mut k = if guess.is_nan() || guess <= 0.0 {
        0
    } else if guess >= usize::MAX as f64 {
        usize::MAX
    } else {
        guess as usize
    };
    while k > 0 && (k - 1) as f64 * h >= at {
        k -= 1;
    }
    while k < usize::MAX && (k as f64 * h) < at {
        k += 1;
    }
    k
}
