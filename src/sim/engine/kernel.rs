//! The loop itself: one exact ZOH step per controller period, on arrays of the state's size or
//! on slices.
//!
//! # Two builds
//!
//! The loop on arrays is monomorphised over the state size (2 to 24), so that the state, `Ad`,
//! `bd` and the controller's gains are arrays the compiler unrolls and keeps in registers. On
//! x86-64 it is compiled for AVX2 only (vectors of four doubles for the column updates of
//! `Ad x`; law 2's explicit two-lane vectors are the same, with the AVX encoding) and chosen at
//! run time when the processor has it; a processor without AVX2, and a size outside 2 to 24,
//! run the loop on slices. On other targets the loop on arrays is compiled for the target's own
//! instruction set. Both perform the same IEEE operations in the same order ([`body`] is the
//! one step of both; Rust never contracts `a * b + c` into a fused multiply-add, and
//! vectorising the independent rows changes no rounding), so they give the same bits; a test
//! checks it.
//!
//! Why not the arrays for the baseline instruction set too: every instance of the loop on
//! arrays (23 sizes, times each recorder and reference source) was compiled twice, which was
//! the largest part of the crate's build time. A processor without AVX2 (before 2013, or a
//! virtual machine that hides it) gets the right bits more slowly instead.

use super::reference::RefSource;
use super::zoh::{propagate, Zoh};
use super::{InitialIntegral, SimPlant, SimSettings, StreamedRun};
use crate::control::controller::{ControlOutput, Controller, Kernel};
use crate::control::{ControlLaw, RefPoint};
use crate::error::{Error, Result};
use crate::interrupt::interrupted;
use crate::sim::Metrics;

/// What the loop does with each accepted sample.
pub(super) trait Recorder {
    /// Sample `k`: the state `x_k`, the controller's output and the tip deflection.
    fn record(&mut self, k: usize, x: &[f64], c: &ControlOutput, deflection: f64);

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
pub(super) struct LoopEnd {
    pub(super) samples: usize,
    pub(super) diverged_at: Option<f64>,
    pub(super) z: f64,
    pub(super) x: Vec<f64>,
}

impl LoopEnd {
    /// The run that ended here, stepped at `h`, summarised by its `metrics`.
    pub(super) fn summary(self, h: f64, metrics: Metrics) -> StreamedRun {
        StreamedRun {
            samples: self.samples,
            diverged: self.diverged_at.is_some(),
            diverged_at: self.diverged_at,
            t_end: self.samples as f64 * h,
            z_end: self.z,
            x_end: self.x,
            metrics,
        }
    }
}

/// The divergence test of the module documentation.
///
/// Finiteness is tested on one probe, `0 u + sum 0 x_i`, which is NaN exactly when u or some
/// `x_i` is not finite (`0 inf` and `0 NaN` are NaN, NaN propagates, and a sum of zeros is
/// zero): a few arithmetic operations instead of a comparison and a branch per state. `x` must
/// hold at least the hub angle.
#[inline(always)]
pub(crate) fn diverges(x: &[f64], c: &ControlOutput, st: &SimSettings) -> bool {
    let mut probe = 0.0 * c.u;
    for v in x {
        probe += 0.0 * v;
    }
    probe.is_nan()
        || (x[0] - c.theta_ref).abs() > st.max_tracking_error
        || c.u.abs() > st.max_voltage
}

pub(super) fn initial_integral<L: ControlLaw>(
    ctl: &Controller<L>,
    how: InitialIntegral,
    x: &[f64],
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

/// Runs the closed loop from rest on `plant` for `samples` steps (see the [module
/// documentation](self) for the two builds).
///
/// With `interruptible`, it looks at [`interrupted`] every [`POLL_EVERY`] steps and returns
/// [`Error::Interrupted`] when it is set.
///
/// Errors: a plant of fewer than 2 states, a controller not for the plant's states, a tip
/// shape with more modes than the state holds, and the interrupt.
pub(super) fn closed_loop<L: ControlLaw, R: RefSource + ?Sized, K: Recorder>(
    plant: &SimPlant,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    samples: usize,
    refs: &R,
    rec: &mut K,
    interruptible: bool,
) -> Result<LoopEnd> {
    let n = plant.discrete.ad.nrows();
    if n < 2 || plant.discrete.bd.len() != n {
        return Err(Error::invalid(
            "model",
            n,
            "the simulator needs at least the hub angle and its rate (2 states)",
        ));
    }
    if ctl.n_states() != n {
        return Err(wrong_size(ctl.n_states()));
    }
    check_tip_shape(plant.tip_shape.len(), n)?;
    let x = vec![0.0; n];
    let z = initial_integral(ctl, st.initial_integral, &x);
    let run = Run {
        plant,
        st,
        samples,
        interruptible,
        z,
    };
    macro_rules! arrays {
        ($f:ident: $($k:literal)*) => {
            match n {
                $($k => return $f::<$k, L, R, K>(&run, ctl, refs, rec),)*
                _ => {}
            }
        };
    }
    #[cfg(target_arch = "x86_64")]
    if wide_vectors() {
        // SAFETY: `wide_vectors` checked at run time that the processor supports AVX2, the
        // only requirement of `arrays_avx2`.
        unsafe {
            arrays!(arrays_avx2: 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    arrays!(arrays_native: 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24);
    slices(&run, x, ctl, refs, rec)
}

/// [`closed_loop`] on the reference `table` when there is one (a sweep's samples share it),
/// else on the controller's own reference evaluated at each step.
pub(super) fn closed_loop_on<L: ControlLaw, K: Recorder>(
    plant: &SimPlant,
    ctl: &mut Controller<L>,
    st: &SimSettings,
    samples: usize,
    table: Option<&super::ReferenceTable>,
    rec: &mut K,
) -> Result<LoopEnd> {
    match table {
        Some(t) => closed_loop(plant, ctl, st, samples, t.points(), rec, st.interruptible),
        None => {
            let reference = *ctl.reference();
            closed_loop(plant, ctl, st, samples, &reference, rec, st.interruptible)
        }
    }
}

/// What every build of the loop is given besides the controller, the reference and the
/// recorder.
struct Run<'a> {
    plant: &'a SimPlant,
    st: &'a SimSettings,
    samples: usize,
    interruptible: bool,
    /// z_0.
    z: f64,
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

/// Runs every later loop on slices, the build a processor without AVX2 runs, even where AVX2 is
/// available (for the test that both builds agree bit for bit, and for benchmarks); returns the
/// previous setting. Off x86-64 the loop on arrays is the only build of the sizes it is
/// compiled for, and this does nothing.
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

/// The loop on arrays of `N` states, compiled for AVX2.
///
/// # Safety
/// The processor must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn arrays_avx2<const N: usize, L: ControlLaw, R: RefSource + ?Sized, K: Recorder>(
    run: &Run,
    ctl: &mut Controller<L>,
    refs: &R,
    rec: &mut K,
) -> Result<LoopEnd> {
    arrays::<N, L, R, K>(run, ctl, refs, rec)
}

/// The loop on arrays of `N` states, for the target's own instruction set.
#[cfg(not(target_arch = "x86_64"))]
fn arrays_native<const N: usize, L: ControlLaw, R: RefSource + ?Sized, K: Recorder>(
    run: &Run,
    ctl: &mut Controller<L>,
    refs: &R,
    rec: &mut K,
) -> Result<LoopEnd> {
    arrays::<N, L, R, K>(run, ctl, refs, rec)
}

#[inline(always)]
fn arrays<const N: usize, L: ControlLaw, R: RefSource + ?Sized, K: Recorder>(
    run: &Run,
    ctl: &mut Controller<L>,
    refs: &R,
    rec: &mut K,
) -> Result<LoopEnd> {
    let n_states = ctl.n_states();
    let (kernel, law) = ctl.kernel::<N>().ok_or_else(|| wrong_size(n_states))?;
    let shape = Arrays {
        zoh: Zoh::<N>::new(&run.plant.discrete),
        kernel,
        tip: TipShape::new(&run.plant.tip_shape)?,
    };
    let (samples, diverged_at, z, x) = body(shape, [0.0; N], law, run, refs, rec)?;
    Ok(LoopEnd {
        samples,
        diverged_at,
        z,
        x: x.to_vec(),
    })
}

/// The loop on slices, for any size.
fn slices<L: ControlLaw, R: RefSource + ?Sized, K: Recorder>(
    run: &Run,
    x: Vec<f64>,
    ctl: &mut Controller<L>,
    refs: &R,
    rec: &mut K,
) -> Result<LoopEnd> {
    let d = &run.plant.discrete;
    let (kernel, law) = ctl.kernel_slices();
    let shape = Slices {
        ad: d.ad.as_slice(),
        bd: d.bd.as_slice(),
        kernel,
        tip: &run.plant.tip_shape,
        next: vec![0.0; x.len()],
    };
    let (samples, diverged_at, z, x) = body(shape, x, law, run, refs, rec)?;
    Ok(LoopEnd {
        samples,
        diverged_at,
        z,
        x,
    })
}

/// The arithmetic of a step that depends on how the state is held.
trait Shape {
    /// The state x_k.
    type State: AsRef<[f64]>;
    /// The controller's output at x_k.
    fn output<L: ControlLaw>(
        &self,
        law: &mut L,
        r: RefPoint,
        x: &Self::State,
        z: f64,
    ) -> ControlOutput;
    /// The tip deflection `sum phi_i(L) q_i`, summed left to right from `+0`.
    fn deflection(&self, x: &Self::State) -> f64;
    /// `x <- Ad x + bd u` ([`zoh`](super::zoh)).
    fn advance(&mut self, x: &mut Self::State, u: f64);
}

/// A state of `N` entries, and the plant's and controller's arrays of that size.
struct Arrays<const N: usize> {
    zoh: Zoh<N>,
    kernel: Kernel<[f64; N]>,
    tip: TipShape<N>,
}

impl<const N: usize> Shape for Arrays<N> {
    type State = [f64; N];

    #[inline(always)]
    fn output<L: ControlLaw>(
        &self,
        law: &mut L,
        r: RefPoint,
        x: &[f64; N],
        z: f64,
    ) -> ControlOutput {
        self.kernel.output(law, r, x, z)
    }

    #[inline(always)]
    fn deflection(&self, x: &[f64; N]) -> f64 {
        self.tip.deflection(x)
    }

    #[inline(always)]
    fn advance(&mut self, x: &mut [f64; N], u: f64) {
        *x = self.zoh.next(x, u);
    }
}

/// A state in a vector, the plant's and controller's slices, and the next state's buffer.
struct Slices<'a> {
    /// `Ad` by columns.
    ad: &'a [f64],
    bd: &'a [f64],
    kernel: Kernel<&'a [f64]>,
    /// `phi_i(L)`, one per mode.
    tip: &'a [f64],
    next: Vec<f64>,
}

impl Shape for Slices<'_> {
    type State = Vec<f64>;

    #[inline(always)]
    fn output<L: ControlLaw>(
        &self,
        law: &mut L,
        r: RefPoint,
        x: &Vec<f64>,
        z: f64,
    ) -> ControlOutput {
        self.kernel.output_slices(law, r, x, z)
    }

    /// The sum over the modes alone, which has the bits of [`TipShape::deflection`].
    #[inline(always)]
    fn deflection(&self, x: &Vec<f64>) -> f64 {
        let mut d = 0.0;
        for (w, q) in self.tip.iter().zip(x.iter().skip(1)) {
            d += w * q;
        }
        d
    }

    #[inline(always)]
    fn advance(&mut self, x: &mut Vec<f64>, u: f64) {
        propagate(self.ad, self.bd, x, u, &mut self.next);
        std::mem::swap(x, &mut self.next);
    }
}

/// The closed loop itself, for either shape of the state: the one step of both builds.
///
/// The loop runs in chunks of [`POLL_EVERY`] steps between looks at the interrupt flag (or at
/// the recorder's [`stop`](Recorder::stop)), so the inner loop is the same either way.
/// Returns the samples done, the divergence time, z and x at the end.
#[inline(always)]
fn body<S: Shape, L: ControlLaw, R: RefSource + ?Sized, K: Recorder>(
    mut shape: S,
    mut x: S::State,
    law: &mut L,
    run: &Run,
    refs: &R,
    rec: &mut K,
) -> Result<(usize, Option<f64>, f64, S::State)> {
    let (st, samples, interruptible) = (run.st, run.samples, run.interruptible);
    let h = st.step;
    let mut z = run.z;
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
            let c = shape.output(law, refs.at(k, t), &x, z);
            if diverges(x.as_ref(), &c, st) {
                diverged_at = Some(t);
                break 'run;
            }
            rec.record(k, x.as_ref(), &c, shape.deflection(&x));
            z += h * (c.theta_ref - x.as_ref()[0]);
            shape.advance(&mut x, c.u);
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
    Ok((k, diverged_at, z, x))
}

/// Refuses a tip shape of `modes` modes for a state of `n` entries that cannot hold them with
/// their rates (`2 modes + 1 > n`).
fn check_tip_shape(modes: usize, n: usize) -> Result<()> {
    if 2 * modes + 1 > n {
        return Err(Error::DimensionMismatch {
            field: "tip_shape".to_string(),
            expected: n.saturating_sub(1) / 2,
            found: modes,
            why: format!(
                "a state of {n} entries holds the hub angle and at most {} modes with their rates",
                n.saturating_sub(1) / 2
            ),
        });
    }
    Ok(())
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
        check_tip_shape(modes, N)?;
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
        // Indices, not iterator adaptors: the loop must not depend on the inliner seeing
        // through them (in a build of several codegen units it once did not).
        #[allow(clippy::needless_range_loop)]
        for i in 1..=(N - 1) / 2 {
            d += self.weights[i] * x[i];
        }
        d
    }
}
