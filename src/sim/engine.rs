//! The sampled-data closed loop.
//!
//! Semantics (the contract every implementation must meet, and that the RK4 cross-check tests):
//! the controller runs at `t_k = k h`, k = 0 .. N-1 with `N = round(duration / h)`. At `t_k` it
//! reads the state `x_k`, computes `s_k` and `u_k`, and `u_k` is held over `[t_k, t_k + h)`. The
//! plant is propagated exactly over each period, `x_(k+1) = Ad x_k + bd u_k`, with the
//! zero-order-hold matrices of the simulated plant computed once. The integral of eq. 23 is
//! accumulated as `z_(k+1) = z_k + h (theta_r(t_k) - theta_k)`. Sample k records
//! `(t_k, theta_k, theta_r(t_k), deflection_k, u_k, s_k)`.
//!
//! Divergence: if at some `t_k` the state or `u_k` is not finite, `|theta_k - theta_r(t_k)|`
//! exceeds `max_tracking_error`, or `|u_k|` exceeds `max_voltage`, the run stops there, keeps the
//! samples before k and reports `diverged = true` with the time. A diverging law is a result,
//! not an error.

use serde::{Deserialize, Serialize};

use super::controller::Controller;
use crate::control::ControlLaw;
use crate::error::{Error, Result};
use crate::linalg::Discrete;

/// How the integral state z starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum InitialIntegral {
    /// z_0 chosen so that s_0 = 0: the loop starts on the surface despite the reference's
    /// velocity jump (NOTES.md item 8). The default.
    #[default]
    OnSurface,
    /// z_0 = 0, as eq. 22 reads literally: the loop must first reach the surface, which takes
    /// |s_0| / M seconds (about 70 s for M = 0.001 with the default design).
    Zero,
}

/// Run-time settings of one simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Controller period h, s.
    pub step: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Keep every `record_every`-th full state (for the CSV); the scalar signals are kept at
    /// every sample for the metrics.
    pub record_every: usize,
    /// Initial integral state.
    pub initial_integral: InitialIntegral,
    /// Divergence bound on |theta - theta_r|, rad.
    pub max_tracking_error: f64,
    /// Divergence bound on |u|, V.
    pub max_voltage: f64,
    /// Whether to keep the scalar signals (false for sweeps that only need the summary).
    pub keep_signals: bool,
}

/// The recorded closed-loop run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Run {
    /// Controller period h, s.
    pub step: f64,
    /// Number of samples executed.
    pub samples: usize,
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
    /// Sample indices of the recorded full states.
    pub state_index: Vec<usize>,
    /// Recorded full states, flattened (n per record).
    pub states: Vec<f64>,
    /// Whether the run diverged.
    pub diverged: bool,
    /// Time at which divergence was detected.
    pub diverged_at: Option<f64>,
    /// Time at which the run ended (duration, or the divergence time).
    pub t_end: f64,
    /// Final integral state.
    pub z_end: f64,
    /// Final state.
    pub x_end: Vec<f64>,
}

/// The plant the loop acts on: its exact ZOH model and the tip shape for the deflection output.
#[derive(Debug, Clone)]
pub struct SimPlant {
    /// ZOH matrices of the simulated plant at the controller period.
    pub discrete: Discrete,
    /// phi_i(L) for i = 1..n_modes (deflection = sum phi_i(L) q_i).
    pub tip_shape: Vec<f64>,
}

/// Runs the closed loop from the arm at rest (x_0 = 0).
pub fn simulate<L: ControlLaw>(plant: &SimPlant, controller: &mut Controller<L>, settings: &SimSettings) -> Result<Run> {
    let n = plant.discrete.ad.nrows();
    if !(settings.step.is_finite() && settings.step > 0.0) {
        return Err(Error::invalid("simulation.step", settings.step, "must be finite and > 0"));
    }
    if (plant.discrete.step - settings.step).abs() > 1e-15 * settings.step {
        return Err(Error::invalid(
            "simulation.step",
            settings.step,
            format!("must equal the step the plant was discretised at ({})", plant.discrete.step),
        ));
    }
    macro_rules! fixed {
        ($($k:literal)*) => {
            match n {
                $($k => run::<$k, L>(plant, controller, settings),)*
                _ => Err(Error::invalid("model", n, "the simulator supports 2 to 24 states")),
            }
        };
    }
    fixed!(2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24)
}

/// The loop for a state of known size: the ZOH update is an N x N product on arrays that the
/// compiler unrolls, with no allocation per step.
fn run<const N: usize, L: ControlLaw>(plant: &SimPlant, ctl: &mut Controller<L>, st: &SimSettings) -> Result<Run> {
    let h = st.step;
    let samples = (st.duration / h).round();
    if !(samples.is_finite() && samples >= 1.0 && samples <= 1e10) {
        return Err(Error::invalid(
            "simulation.duration",
            st.duration,
            format!("must give between 1 and 1e10 steps of {h} s"),
        ));
    }
    let samples = samples as usize;
    let mut ad = [[0.0; N]; N];
    let mut bd = [0.0; N];
    for i in 0..N {
        for j in 0..N {
            ad[i][j] = plant.discrete.ad[(i, j)];
        }
        bd[i] = plant.discrete.bd[i];
    }
    let modes = plant.tip_shape.len();
    let every = st.record_every.max(1);
    let mut out = Run {
        step: h,
        ..Default::default()
    };
    if st.keep_signals {
        for v in [&mut out.theta, &mut out.theta_ref, &mut out.deflection, &mut out.u, &mut out.s] {
            v.reserve_exact(samples);
        }
        out.states.reserve_exact((samples / every + 1) * N);
    }
    let mut x = [0.0; N];
    let mut z = match st.initial_integral {
        InitialIntegral::OnSurface => ctl.on_surface_integral(&x),
        InitialIntegral::Zero => 0.0,
    };
    let mut k = 0;
    while k < samples {
        let t = k as f64 * h;
        let c = ctl.output(t, &x, z);
        let bad = !c.u.is_finite()
            || x.iter().any(|v| !v.is_finite())
            || (x[0] - c.theta_ref).abs() > st.max_tracking_error
            || c.u.abs() > st.max_voltage;
        if bad {
            out.diverged = true;
            out.diverged_at = Some(t);
            break;
        }
        if st.keep_signals {
            let mut d = 0.0;
            for i in 0..modes {
                d += plant.tip_shape[i] * x[1 + i];
            }
            out.theta.push(x[0]);
            out.theta_ref.push(c.theta_ref);
            out.deflection.push(d);
            out.u.push(c.u);
            out.s.push(c.s);
            if k % every == 0 {
                out.state_index.push(k);
                out.states.extend_from_slice(&x);
            }
        }
        z += h * (c.theta_ref - x[0]);
        let mut next = [0.0; N];
        for i in 0..N {
            let mut acc = bd[i] * c.u;
            for j in 0..N {
                acc += ad[i][j] * x[j];
            }
            next[i] = acc;
        }
        x = next;
        k += 1;
    }
    out.samples = k;
    out.t_end = k as f64 * h;
    out.z_end = z;
    out.x_end = x.to_vec();
    Ok(out)
}
