//! The rig's loop for sizes known at compile time: the plant's `NP` states and the design
//! model's `ND`, dispatched once from the run's sizes.
//!
//! It performs the operations of the loop on slices ([`run`](super::run)) in the same order, so
//! it gives the same bits (a test checks it); with the sizes as type parameters the ZOH
//! matrices, the projection `T`, the controller's gains and the observer's matrices are arrays
//! the compiler keeps in registers and vectorises, and no loop has an unknown length or copies
//! through memory. On x86-64 it is compiled for AVX2 only and chosen at run time where the
//! processor has it, as the paper's loop is (vectors of four doubles; Rust never contracts
//! `a * b + c` into a fused multiply-add, so the bits are the same).
//!
//! Sizes: the design models of one and two modes, with or without the current (4 to 7 states),
//! on every plant of 1 to 6 modes with or without the current (4 to 15 states) with at least the
//! design's states. Other sizes (plants of 7 to 10 modes), more than [`MAX_CHANNELS`]
//! measurement channels, and on x86-64 a processor without AVX2, run the loop on slices, about
//! 1.7 times slower (`cargo bench -p flexlink-benches --bench rig_loop`,
//! `kalman/6modes_14states` against its `/slices`). Every pair of sizes compiled is a copy of
//! the loop for each recorder: plants up to 10 modes took a third of the crate's build time.

use super::run::{interrupted_error, Job, LoopEnd, MetricSums, Period, RigRecorder, POLL_EVERY};
use crate::control::estimator::{Estimator, Measurement, ObserverKernel, MAX_CHANNELS};
use crate::control::ControlLaw;
use crate::error::{Error, Result};
use crate::interrupt::interrupted;
use crate::sim::engine::{diverges, Zoh};

/// Runs `job` with fixed sizes if they are among those compiled, else `None`.
pub(super) fn try_run<L: ControlLaw, E: Estimator, K: RigRecorder>(
    job: &mut Job<L, E, K>,
) -> Option<Result<LoopEnd>> {
    if job.channels > MAX_CHANNELS {
        return None;
    }
    let np = job.plant.n_states();
    let nd = job.plant.projection.nrows();
    macro_rules! sizes {
        ($nd:literal: $($np:literal)*) => {
            if nd == $nd {
                return match np {
                    $($np => dispatch::<$np, $nd, L, E, K>(job),)*
                    _ => None,
                };
            }
        };
    }
    sizes!(4: 4 5 6 7 8 9 10 11 12 13 14 15);
    sizes!(5: 5 6 7 8 9 10 11 12 13 14 15);
    sizes!(6: 6 7 8 9 10 11 12 13 14 15);
    sizes!(7: 7 8 9 10 11 12 13 14 15);
    None
}

/// The loop for these sizes: on x86-64 only where the processor has AVX2 (else `None`, and the
/// loop on slices runs, as the paper's loop does), elsewhere for the target's own instruction
/// set.
fn dispatch<const NP: usize, const ND: usize, L: ControlLaw, E: Estimator, K: RigRecorder>(
    job: &mut Job<L, E, K>,
) -> Option<Result<LoopEnd>> {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::sim::engine::wide_vectors() {
            // SAFETY: `wide_vectors` checked at run time that the processor supports AVX2,
            // the only requirement of `body_avx2`.
            return Some(unsafe { body_avx2::<NP, ND, L, E, K>(job) });
        }
        None
    }
    #[cfg(not(target_arch = "x86_64"))]
    Some(body::<NP, ND, L, E, K>(job))
}

/// [`body`] compiled for AVX2.
///
/// # Safety
/// The processor must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn body_avx2<
    const NP: usize,
    const ND: usize,
    L: ControlLaw,
    E: Estimator,
    K: RigRecorder,
>(
    job: &mut Job<L, E, K>,
) -> Result<LoopEnd> {
    body::<NP, ND, L, E, K>(job)
}

/// `T x`, each row summed left to right from 0, as on slices (formed column by column, which
/// changes no rounding: every row sees its terms in the same order).
#[inline(always)]
fn project<const NP: usize, const ND: usize>(t: &[[f64; ND]; NP], x: &[f64; NP]) -> [f64; ND] {
    let mut out = [0.0; ND];
    for (column, xj) in t.iter().zip(x) {
        for (o, a) in out.iter_mut().zip(column) {
            *o += a * xj;
        }
    }
    out
}

#[inline(always)]
fn body<const NP: usize, const ND: usize, L: ControlLaw, E: Estimator, K: RigRecorder>(
    job: &mut Job<L, E, K>,
) -> Result<LoopEnd> {
    let Job {
        plant,
        sensors,
        estimator,
        controller,
        design,
        channels,
        settings,
        samples,
        unmodelled,
        z0,
        rec,
    } = job;
    let (plant, samples, channels) = (*plant, *samples, *channels);
    let st = &settings.sim;
    let h = st.step;
    let m = settings.substeps;
    let periods = samples.div_ceil(m);
    let zoh = Zoh::<NP>::new(&plant.discrete);
    let mut t = [[0.0; ND]; NP];
    for (j, column) in t.iter_mut().enumerate() {
        for (r, a) in column.iter_mut().enumerate() {
            *a = plant.projection[(r, j)];
        }
    }
    let reads_state = estimator.reads_state();
    let mut observer: Option<ObserverKernel<ND>> =
        estimator.observer().and_then(|o| o.kernel::<ND>());
    let reference = *controller.reference();
    let n_states = controller.n_states();
    let (kernel, law) = controller.kernel::<ND>().ok_or_else(|| {
        Error::invalid(
            "controller",
            n_states,
            format!("must be designed for the {ND} states of the design model"),
        )
    })?;
    let big_h = m as f64 * h;
    let period = Period {
        plant,
        design,
        unmodelled,
        settings,
        reference: &reference,
        samples,
    };
    let mut x = [0.0; NP];
    let mut xd = [0.0; ND];
    let mut xh = [0.0; ND];
    let mut y = [0.0; MAX_CHANNELS];
    let y = &mut y[..channels];
    let mut z = *z0;
    let mut u_prev = 0.0;
    let mut sums = MetricSums::default();
    let mut done = 0;
    let mut diverged_at = None;
    for k in 0..periods {
        if k > 0 && k.is_multiple_of(POLL_EVERY) {
            if st.interruptible && interrupted() {
                return Err(interrupted_error(done, samples, h));
            }
            if rec.stop() {
                break;
            }
        }
        let i0 = k * m;
        let tk = i0 as f64 * h;
        let reading = sensors.read(&x);
        sensors.measurement(&reading, y);
        match &mut observer {
            Some(o) => xh = o.update(y),
            None => {
                if reads_state {
                    xd = project(&t, &x);
                }
                estimator.update(&Measurement { y, state: &xd }, &mut xh);
            }
        }
        let r = reference.eval(tk);
        let c = kernel.output(law, r, &xh, z);
        if diverges(&x, &c, st) {
            diverged_at = Some(tk);
            break;
        }
        let (applied, steps_done) = period.finish(
            i0,
            &c,
            reading,
            &xh,
            &mut x,
            &mut u_prev,
            &mut sums,
            &mut **rec,
            |x, u| *x = zoh.next(x, u),
        );
        done = steps_done;
        z += big_h * (c.theta_ref - xh[0]);
        match &mut observer {
            Some(o) => o.predict(applied),
            None => estimator.predict(applied),
        }
    }
    if let (Some(k), Some(o)) = (&observer, estimator.observer()) {
        o.restore(k);
    }
    Ok(LoopEnd {
        done,
        diverged_at,
        z,
        x: x.to_vec(),
        sums,
    })
}
