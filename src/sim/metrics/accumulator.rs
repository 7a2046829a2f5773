//! [`MetricAccumulator`]: the metrics of a run, fed one sample at a time in fixed memory.

use super::running::{max, BlockRef, Running, BLOCK};
use super::spectrum::Spectrum;
use super::{finite, MetricSettings, Metrics};
use crate::error::{Error, Result};

/// The [`Metrics`] of one run, computed as the run proceeds: fed each sample once, in order
/// ([`push`](Self::push)), and read at the end ([`finish`](Self::finish)).
///
/// Its memory is fixed (running compensated sums, maxima, the crossings and the last exit
/// from the settling band found so far, a block of the last samples pushed, and the ring
/// buffer of the spectral estimate, about 150 kB allocated once), whatever the length of the
/// run; [`push`](Self::push) allocates
/// nothing and does no I/O. [`reset`](Self::reset) starts another run on the same buffers.
///
/// The metrics are those documented on [`Metrics`]; [`compute`](super::compute) feeds it the
/// samples of recorded signals.
#[derive(Debug)]
pub struct MetricAccumulator {
    run: Running,
    /// The samples pushed and not yet added to `run`.
    block: Box<Block>,
}

/// The samples of one block as they are pushed, signal by signal.
#[derive(Debug)]
struct Block {
    len: usize,
    theta: [f64; BLOCK],
    theta_ref: [f64; BLOCK],
    deflection: [f64; BLOCK],
    u: [f64; BLOCK],
    s: [f64; BLOCK],
}

impl MetricAccumulator {
    /// An accumulator for a run sampled at `step`.
    ///
    /// Errors: [`Error::InvalidParameter`] for a step that is not finite and > 0
    /// (`signals.step`) or an invalid setting ([`MetricSettings::validate`]).
    pub fn new(step: f64, settings: &MetricSettings) -> Result<Self> {
        check_step(step)?;
        settings.validate()?;
        Ok(Self {
            run: Running::new(step, settings, None),
            block: Box::new(Block {
                len: 0,
                theta: [0.0; BLOCK],
                theta_ref: [0.0; BLOCK],
                deflection: [0.0; BLOCK],
                u: [0.0; BLOCK],
                s: [0.0; BLOCK],
            }),
        })
    }

    /// Starts another run, at `step` with `settings`, on the same buffers (nothing is
    /// allocated when the spectral estimate's are already there). Errors: as [`new`](Self::new).
    pub fn reset(&mut self, step: f64, settings: &MetricSettings) -> Result<()> {
        check_step(step)?;
        settings.validate()?;
        let spectrum = self.run.spectrum.take();
        self.run = Running::new(step, settings, spectrum);
        self.block.len = 0;
        Ok(())
    }

    /// Number of samples pushed.
    pub fn samples(&self) -> usize {
        self.run.n + self.block.len
    }

    /// Adds the next sample `k` (0, 1, 2, ... in order): the hub angle `θ_k`, the reference
    /// `θ_ref,k`, the tip deflection `d_k`, the control `u_k` and the sliding variable `s_k`.
    ///
    /// The sample is stored in a block of a few hundred, added to the sums when the block is
    /// full (or at [`finish`](Self::finish)); the result is the same bits as adding each
    /// sample as it comes.
    #[inline(always)]
    pub fn push(&mut self, theta: f64, theta_ref: f64, deflection: f64, u: f64, s: f64) {
        let b = &mut *self.block;
        let i = b.len;
        if i < BLOCK {
            b.theta[i] = theta;
            b.theta_ref[i] = theta_ref;
            b.deflection[i] = deflection;
            b.u[i] = u;
            b.s[i] = s;
            b.len = i + 1;
        }
        if i + 1 >= BLOCK {
            self.flush();
        }
    }

    /// Adds the samples of five slices of one length, in order: the same bits as
    /// [`push`](Self::push) on each sample in turn.
    ///
    /// Errors: [`Error::DimensionMismatch`] if a slice's length differs from that of `theta`
    /// (nothing is added then).
    pub fn push_slices(
        &mut self,
        theta: &[f64],
        theta_ref: &[f64],
        deflection: &[f64],
        u: &[f64],
        s: &[f64],
    ) -> Result<()> {
        let n = theta.len();
        for (field, found) in [
            ("theta_ref", theta_ref.len()),
            ("deflection", deflection.len()),
            ("u", u.len()),
            ("s", s.len()),
        ] {
            if found != n {
                return Err(Error::DimensionMismatch {
                    field: field.to_string(),
                    expected: n,
                    found,
                    why: "every slice has one entry per sample, as many as `theta`".to_string(),
                });
            }
        }
        self.flush();
        let mut from = 0;
        while from < n {
            let to = n.min(from + BLOCK);
            self.run.push_block(BlockRef {
                theta: &theta[from..to],
                theta_ref: &theta_ref[from..to],
                deflection: &deflection[from..to],
                u: &u[from..to],
                s: &s[from..to],
            });
            from = to;
        }
        Ok(())
    }

    /// Adds the stored samples to the sums.
    #[inline(never)]
    fn flush(&mut self) {
        let b = &mut *self.block;
        let len = b.len.min(BLOCK);
        self.run.push_block(BlockRef {
            theta: &b.theta[..len],
            theta_ref: &b.theta_ref[..len],
            deflection: &b.deflection[..len],
            u: &b.u[..len],
            s: &b.s[..len],
        });
        b.len = 0;
    }

    /// The metrics of the samples pushed so far (all `None` for none). Call it once per run:
    /// the spectral estimate adds its last segment here.
    pub fn finish(&mut self) -> Metrics {
        self.flush();
        self.run.finish()
    }
}

impl Running {
    /// The metrics of the samples added so far (once per run, as
    /// [`MetricAccumulator::finish`]).
    pub(super) fn finish(&mut self) -> Metrics {
        let r = self;
        let n = r.n;
        if n == 0 {
            return Metrics::default();
        }
        let h = r.step;
        let duration = n as f64 * h;
        let mut m = Metrics {
            final_error: finite(r.last_error),
            ..Metrics::default()
        };
        if r.errors_finite {
            m.max_abs_error = Some(r.max_abs_error);
            m.iae = finite(h * r.iae.value());
            m.ise = finite(h * r.ise.value());
        }
        if let (Some(sr), true) = (&r.step_response, r.theta_finite) {
            (m.rise_time, m.settling_time, m.overshoot) = sr.finish(h);
        }
        let [before, after] = r.deflection_finite;
        if before && after {
            let [a, b] = r.max_abs_deflection;
            m.max_abs_deflection = Some(max(a, b));
            let [a, b] = r.deflection_squares;
            m.rms_deflection = finite(a.merged(b).rms(n));
        }
        if r.residual_from < n && after {
            m.residual_rms_deflection = finite(r.deflection_squares[1].rms(n - r.residual_from));
        }
        if r.u_finite {
            m.max_abs_u = Some(r.max_abs_u);
            m.rms_u = finite(r.u_squares.rms(n));
            m.control_energy = finite(r.u_squares.scaled_sum(h));
            m.total_variation_rate = finite(r.variation.value() / duration);
            if !r.u_constant {
                m.high_frequency_power_fraction = r.spectrum.as_mut().and_then(Spectrum::finish);
            }
        }
        if r.s_finite {
            m.sign_change_rate = finite(r.sign_changes as f64 / duration);
            m.sliding_fraction = Some(r.sliding as f64 / n as f64);
        }
        m.sanitized()
    }
}

fn check_step(step: f64) -> Result<()> {
    if step.is_finite() && step > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            "signals.step",
            step,
            "must be finite and > 0",
        ))
    }
}
