//! The loop itself: one exact ZOH step per controller period, monomorphised over the state size.

use super::reference::RefSource;
use super::{InitialIntegral, SimPlant, SimSettings, StreamedRun};
use crate::control::controller::{ControlOutput, Controller};
use crate::control::ControlLaw;
use crate::error::{Error, Result};
use crate::interrupt::interrupted;
use crate::sim::Metrics;

/// What the loop does with each accepted sample.
pub(super) trait Recorder<const N: usize> {
    fn record(&mut self, k: usize, x: &[f64; N], c: &ControlOutput);

    /// Whether the recorder may ask the loop to stop early ([`stop`](Self::stop)); the loop
    /// then runs in chunks of [`POLL_EVERY`] steps, as an interruptible one does.
    const CAN_STOP: bool = false;

    /// Whether the loop must stop (a sink the recorder hands the signals to has failed);
    /// looked at every [`POLL_EVERY`] steps when [`CAN_STOP`](Self::CAN_STOP).
    fn stop(&self) -> bool {
        false
    }
}

/// How a loop ended.
pub(super) struct LoopEnd<const N: usize> {
    pub(super) samples: usize,
    pub(super) diverged_at: Option<f64>,
    pub(super) z: f64,
    pub(super) x: [f64; N],
}

impl<const N: usize> LoopEnd<N> {
    /// The run that ended here, stepped at `h`, summarised by its `metrics`.
    pub(super) fn summary(&self, h: f64, metrics: Metrics) -> StreamedRun {
        StreamedRun {
            samples: self.samples,
            diverged: self.diverged_at.is_some(),
            diverged_at: self.diverged_at,
            t_end: self.samples as f64 * h,
            z_end: self.z,
            x_end: self.x.to_vec(),
            metrics,
        }
    }
}

/// The plant's ZOH matrices as arrays, `Ad` by columns.
#[derive(Clone, Copy)]
pub(super) struct Zoh<const N: usize> {
    /// Column j of `Ad`.
    columns: [[f64; N]; N],
    pub(super) bd: [f64; N],
}

impl<const N: usize> Zoh<N> {
    pub(super) fn new(plant: &SimPlant) -> Self {
        let mut columns = [[0.0; N]; N];
        let mut bd = [0.0; N];
        for (j, column) in columns.iter_mut().enumerate() {
            for (i, a) in column.iter_mut().enumerate() {
                *a = plant.discrete.ad[(i, j)];
            }
        }
        for (i, b) in bd.iter_mut().enumerate() {
            *b = plant.discrete.bd[i];
        }
        Self { columns, bd }
    }

    /// `Ad x + bd u`, each row as `((Ad_i0 x_0 + Ad_i1 x_1) + ...) + bd_i u`.
    ///
    /// u comes last because it is the last input ready: `Ad x` is formed while the controller
    /// computes u, and only one multiply-add per row waits for it. Column by column, the rows
    /// advance together (a vector operation per column).
    #[inline(always)]
    pub(super) fn next(&self, x: &[f64; N], u: f64) -> [f64; N] {
        let mut next = self.columns[0].map(|a| a * x[0]);
        for (column, xj) in self.columns.iter().zip(x).skip(1) {
            for (out, a) in next.iter_mut().zip(column) {
                *out += a * xj;
            }
        }
        for (out, b) in next.iter_mut().zip(&self.bd) {
            *out += b * u;
        }
        next
    }
}

/// The divergence test of the module documentation.
///
/// Finiteness is tested on one probe, `0 u + sum 0 x_i`, which is NaN exactly when u or some
/// `x_i` is not finite (`0 inf` and `0 NaN` are NaN, NaN propagates, and a sum of zeros is
/// zero): a few arithmetic operations instead of a comparison and a branch per state.
#[inline(always)]
pub(super) fn diverges<const N: usize>(x: &[f64; N], c: &ControlOutput, st: &SimSettings) -> bool {
    let mut probe = 0.0 * c.u;
    for v in x {
        probe += 0.0 * v;
    }
    probe.is_nan()
        || (x[0] - c.theta_ref).abs() > st.max_tracking_error
        || c.u.abs() > st.max_voltage
}

pub(super) fn initial_integral<L: ControlLaw, const N: usize>(
    ctl: &Controller<L>,
    how: InitialIntegral,
    x: &[f64; N],
) -> f64 {
    match how {
        InitialIntegral::OnSurface => ctl.on_surface_integral(x),
        InitialIntegral::Zero => 0.0,
    }
}

pub(super) fn wrong_size(n: usize) -> Error {
    Error::invalid(
        "controller",
        n,
        "must be designed for as many states as the simulated plant",
    )
}

/// Steps between two looks at the interrupt flag in interruptible runs (about a millisecond).
pub(super) const POLL_EVERY: usize = 1 << 16;

/// The closed loop, compiled twice: for the baseline x86-64 instruction set and, chosen at
/// run time when the processor has it, for AVX2 (vectors of four doubles instead of two for
/// the column updates of `Ad x`; law 2's explicit two-lane vectors are the same in both, with
/// the AVX encoding). Both perform the same IEEE operations in the same order (Rust never
/// contracts `a * b + c` into a fused multiply-add, and vectorising the independent rows
/// changes no rounding), so they give the same bits; a test checks it.
#[inline(always)]
pub(super) fn closed_loop<const N: usize, L: ControlLaw, R: RefSource + ?Sized, K: Recorder<N>>(
    zoh: &Zoh<N>,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    samples: usize,
    refs: &R,
    rec: &mut K,
    interruptible: bool,
) -> Result<LoopEnd<N>> {
    #[cfg(target_arch = "x86_64")]
    if wide_vectors() {
        // SAFETY: `wide_vectors` checked at run time that the processor supports AVX2, the
        // only requirement of `closed_loop_avx2`.
        return unsafe { closed_loop_avx2(zoh, ctl, st, samples, refs, rec, interruptible) };
    }
    closed_loop_body(zoh, ctl, st, samples, refs, rec, interruptible)
}

/// Whether to run the AVX2 build of the loop: the processor has AVX2 and the baseline has not
/// been forced ([`force_baseline_loop`]).
#[cfg(target_arch = "x86_64")]
pub(crate) fn wide_vectors() -> bool {
    !BASELINE_ONLY.load(std::sync::atomic::Ordering::Relaxed)
        && std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(target_arch = "x86_64")]
static BASELINE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Runs every later loop on the baseline instruction set even where AVX2 is available (for the
/// test that both builds agree bit for bit, and for benchmarks); returns the previous setting.
pub fn force_baseline_loop(baseline: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        BASELINE_ONLY.swap(baseline, std::sync::atomic::Ordering::Relaxed)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = baseline;
        true
    }
}

/// [`closed_loop_body`] compiled for AVX2.
///
/// # Safety
/// The processor must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn closed_loop_avx2<const N: usize, L: ControlLaw, R: RefSource + ?Sized, K: Recorder<N>>(
    zoh: &Zoh<N>,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    samples: usize,
    refs: &R,
    rec: &mut K,
    interruptible: bool,
) -> Result<LoopEnd<N>> {
    closed_loop_body(zoh, ctl, st, samples, refs, rec, interruptible)
}

/// The closed loop itself.
///
/// With `interruptible`, it looks at [`interrupted`] every [`POLL_EVERY`] steps and returns
/// [`Error::Interrupted`] when it is set; the loop runs in chunks between those looks, so the
/// inner loop is the same.
#[inline(always)]
pub(super) fn closed_loop_body<
    const N: usize,
    L: ControlLaw,
    R: RefSource + ?Sized,
    K: Recorder<N>,
>(
    zoh: &Zoh<N>,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    samples: usize,
    refs: &R,
    rec: &mut K,
    interruptible: bool,
) -> Result<LoopEnd<N>> {
    let h = st.step;
    let mut x = [0.0; N];
    let mut z = initial_integral(ctl, st.initial_integral, &x);
    let n_states = ctl.n_states();
    let (kernel, law) = ctl.kernel::<N>().ok_or_else(|| wrong_size(n_states))?;
    let mut k = 0;
    let mut diverged_at = None;
    'run: while k < samples {
        let chunk_end = if interruptible || K::CAN_STOP {
            samples.min(k + POLL_EVERY)
        } else {
            samples
        };
        while k < chunk_end {
            let t = k as f64 * h;
            let c = kernel.output(law, refs.at(k, t), &x, z);
            if diverges(&x, &c, st) {
                diverged_at = Some(t);
                break 'run;
            }
            rec.record(k, &x, &c);
            z += h * (c.theta_ref - x[0]);
            x = zoh.next(&x, c.u);
            k += 1;
        }
        if K::CAN_STOP && rec.stop() {
            break 'run;
        }
        if interruptible && k < samples && interrupted() {
            return Err(Error::Interrupted {
                // Times to 6 significant digits: k h carries rounding noise in its last digits.
                completed: format!(
                    "the simulation stopped at t = {} s of {} s ({k} of {samples} steps)",
                    crate::format::six_digits(k as f64 * h),
                    crate::format::six_digits(samples as f64 * h)
                ),
            });
        }
    }
    Ok(LoopEnd {
        samples: k,
        diverged_at,
        z,
        x,
    })
}

/// The tip deflection's weights `phi_i(L)` as an array of the state's size, so that the
/// loop need not index its state in memory (with a slice of run-time length it did, and the
/// next step then waited on a store and a load).
#[derive(Clone, Copy)]
pub(super) struct TipShape<const N: usize> {
    /// `phi_i(L)` at index `1 + i` (the position of `q_i` in the state), zero elsewhere.
    weights: [f64; N],
}

impl<const N: usize> TipShape<N> {
    /// The weights of `tip_shape` (one per mode, the modes being `x_1 ... x_m`).
    ///
    /// Errors: [`Error::DimensionMismatch`] if the modes and their rates do not fit in `N`
    /// states (`2 m + 1 > N`).
    pub(super) fn new(tip_shape: &[f64]) -> Result<Self> {
        let modes = tip_shape.len();
        if 2 * modes + 1 > N {
            return Err(Error::DimensionMismatch {
                field: "tip_shape".to_string(),
                expected: (N - 1) / 2,
                found: modes,
                why: format!(
                    "a state of {N} entries holds the hub angle and at most {} modes with their rates",
                    (N - 1) / 2
                ),
            });
        }
        let mut weights = [0.0; N];
        weights[1..=modes].copy_from_slice(tip_shape);
        Ok(Self { weights })
    }

    /// Deflection `sum phi_i(L) q_i`, summed left to right from 0.
    ///
    /// The sum runs over the first `(N - 1) / 2` entries after the hub angle, the weights
    /// past the modes being zero: a term `0 x_j` is a zero for the finite states the loop
    /// records, and adding a zero leaves a sum that starts at `+0` unchanged (it is never
    /// `-0`), so the bits are those of the sum over the modes alone.
    #[inline(always)]
    pub(super) fn deflection(&self, x: &[f64; N]) -> f64 {
        let mut d = 0.0;
        for (w, x) in self.weights.iter().zip(x).take(1 + (N - 1) / 2).skip(1) {
            d += w * x;
        }
        d
    }
}

impl<const N: usize> std::fmt::Debug for Zoh<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Zoh")
            .field("bd", &self.bd)
            .finish_non_exhaustive()
    }
}
