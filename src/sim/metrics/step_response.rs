//! Rise time, settling time and overshoot of `θ` towards the target, one sample at a time
//! (definitions at [`Metrics::rise_time`](super::Metrics::rise_time) and the fields after it).

use super::finite;

/// The first time the piecewise-linear interpolant of `θ` reaches `level` in the direction of
/// `sign` (`sign · θ >= sign · level`): found at the first sample that does, from it and the
/// sample before.
#[derive(Debug, Clone, Copy)]
struct Crossing {
    level: f64,
    sign: f64,
    /// `(k - 1 + fraction)` in steps, once found.
    at: Option<f64>,
}

impl Crossing {
    fn new(level: f64, sign: f64) -> Self {
        Self {
            level,
            sign,
            at: None,
        }
    }

    #[inline(always)]
    fn push(&mut self, k: usize, previous: f64, y: f64) {
        if self.at.is_none() && self.sign * y >= self.sign * self.level {
            self.at = Some(if k == 0 {
                0.0
            } else {
                let fraction = ((self.level - previous) / (y - previous)).clamp(0.0, 1.0);
                (k - 1) as f64 + fraction
            });
        }
    }
}

/// The step-response characteristics of `θ` towards a nonzero target: constant memory (the
/// two crossings found so far, the last sample outside the settling band and the one after
/// it, the extreme values).
#[derive(Debug, Clone, Copy)]
pub(super) struct StepResponse {
    target: f64,
    half_width: f64,
    rise_low: Crossing,
    rise_high: Crossing,
    /// The last sample outside the band, `(k, θ_k)`.
    last_outside: Option<(usize, f64)>,
    /// `θ_{k+1}` after the last sample outside the band, once seen.
    after_outside: Option<f64>,
    max: f64,
    min: f64,
    previous: f64,
}

impl StepResponse {
    /// For the target `θ_c != 0` and the relative settling band.
    pub(super) fn new(target: f64, band: f64) -> Self {
        let sign = target.signum();
        Self {
            target,
            half_width: band * target.abs(),
            rise_low: Crossing::new(0.1 * target, sign),
            rise_high: Crossing::new(0.9 * target, sign),
            last_outside: None,
            after_outside: None,
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
            previous: 0.0,
        }
    }

    /// Sample `k` (0, 1, 2, ... in order), `θ_k`.
    #[inline(always)]
    pub(super) fn push(&mut self, k: usize, y: f64) {
        self.rise_low.push(k, self.previous, y);
        self.rise_high.push(k, self.previous, y);
        if (y - self.target).abs() > self.half_width {
            self.last_outside = Some((k, y));
            self.after_outside = None;
        } else if self.after_outside.is_none() {
            self.after_outside = Some(y);
        }
        self.max = if y > self.max { y } else { self.max };
        self.min = if y < self.min { y } else { self.min };
        self.previous = y;
    }

    /// Samples `k0, k0 + 1, ...`: the same state as [`push`](Self::push) on each in turn.
    #[inline(always)]
    pub(super) fn push_block(&mut self, k0: usize, y: &[f64]) {
        let Some(&last) = y.last() else {
            return;
        };
        let previous = self.previous;
        for c in [&mut self.rise_low, &mut self.rise_high] {
            if c.at.is_none() {
                let (sign, level) = (c.sign, c.level);
                if let Some(i) = y.iter().position(|&v| sign * v >= sign * level) {
                    c.push(k0 + i, if i == 0 { previous } else { y[i - 1] }, y[i]);
                }
            }
        }
        let (target, half_width) = (self.target, self.half_width);
        let outside = |v: f64| (v - target).abs() > half_width;
        // Counted first (a vectorised pass): once settled, no block has a sample outside.
        let last_outside = if y.iter().filter(|&&v| outside(v)).count() > 0 {
            y.iter().rposition(|&v| outside(v))
        } else {
            None
        };
        match last_outside {
            Some(j) => {
                self.last_outside = Some((k0 + j, y[j]));
                self.after_outside = y.get(j + 1).copied();
            }
            None => {
                if self.after_outside.is_none() {
                    self.after_outside = Some(y[0]);
                }
            }
        }
        // The extremes of a set do not depend on the order: four lanes.
        let (mut hi, mut lo) = ([self.max; 4], [self.min; 4]);
        let chunks = y.chunks_exact(4);
        let rest = chunks.remainder();
        for c in chunks {
            for j in 0..4 {
                hi[j] = if c[j] > hi[j] { c[j] } else { hi[j] };
                lo[j] = if c[j] < lo[j] { c[j] } else { lo[j] };
            }
        }
        for v in hi.into_iter().chain(rest.iter().copied()) {
            self.max = if v > self.max { v } else { self.max };
        }
        for v in lo.into_iter().chain(rest.iter().copied()) {
            self.min = if v < self.min { v } else { self.min };
        }
        self.previous = last;
    }

    /// `(rise time, settling time, overshoot)` of the samples pushed, with step `h`; every
    /// sample pushed must have been finite.
    pub(super) fn finish(&self, h: f64) -> (Option<f64>, Option<f64>, Option<f64>) {
        let rise = match (self.rise_low.at, self.rise_high.at) {
            (Some(low), Some(high)) => finite(high * h - low * h),
            _ => None,
        };
        let settling = match (self.last_outside, self.after_outside) {
            (None, _) => Some(0.0),
            // The last sample is outside: the run never settles.
            (Some(_), None) => None,
            (Some((j, y0)), Some(y1)) => {
                let edge = self.target + self.half_width * (y0 - self.target).signum();
                let fraction = ((edge - y0) / (y1 - y0)).clamp(0.0, 1.0);
                finite((j as f64 + fraction) * h)
            }
        };
        // max_k θ_k / θ_c is max(θ) / θ_c for a positive target and min(θ) / θ_c for a
        // negative one, exactly: rounded division is monotone.
        let extreme = if self.target > 0.0 {
            self.max
        } else {
            self.min
        };
        let overshoot = finite(100.0 * (extreme / self.target - 1.0).max(0.0));
        (rise, settling, overshoot)
    }
}
