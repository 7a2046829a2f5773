//! The block-wise accumulator against its definition, one sample at a time
//! ([`Running::push_one`]): the same bits, whatever the block boundaries, on both builds of the
//! lanes, on the fast path and on the blocks that fall back to one sample at a time.

use super::running::{BlockRef, Running, BLOCK};
use super::*;

/// Small deterministic generator (xorshift64*), uniform in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        2.0 * (bits as f64 / (1u64 << 53) as f64) - 1.0
    }

    fn below(&mut self, n: usize) -> usize {
        ((self.next() + 1.0) * 0.5 * n as f64) as usize % n
    }
}

#[derive(Clone)]
struct Samples {
    theta: Vec<f64>,
    theta_ref: Vec<f64>,
    deflection: Vec<f64>,
    u: Vec<f64>,
    s: Vec<f64>,
}

const H: f64 = 1e-4;

/// A run like the closed loop's: a first-order approach to 0.5 rad with a decaying
/// oscillation, a vibrating tip, a chattering control and a sliding variable around zero.
fn closed_loop_like(n: usize, rng: &mut Rng) -> Samples {
    let mut x = Samples {
        theta: vec![0.0; n],
        theta_ref: vec![0.0; n],
        deflection: vec![0.0; n],
        u: vec![0.0; n],
        s: vec![0.0; n],
    };
    for k in 0..n {
        let t = k as f64 * H;
        let w = 2.0 * std::f64::consts::PI * t;
        x.theta[k] = 0.5 * (1.0 - (-t / 0.05).exp())
            + 0.02 * (7.0 * w).sin() * (-t / 0.1).exp()
            + 1e-4 * rng.next();
        x.theta_ref[k] = 0.5 * (1.0 - (-t / 0.06).exp());
        x.deflection[k] = 1e-3 * (46.0 * w).sin() * (-t).exp() + 1e-6 * rng.next();
        x.u[k] = 0.3 * (-t / 0.2).exp() + 0.001 * rng.next().signum() + 1e-5 * rng.next();
        x.s[k] = 2e-3 * rng.next();
    }
    x
}

/// `x` with values of every range of Blue's sums (zeros of both signs, subnormal, tiny and
/// huge) at random places in `d` and `u`, and, if `non_finite`, NaN and infinities in every
/// signal.
fn with_edges(mut x: Samples, rng: &mut Rng, non_finite: bool) -> Samples {
    let n = x.theta.len();
    let finite = [0.0, -0.0, 5e-324, 1e-300, -1e-200, 1e300, -1e250, 1e-154];
    for _ in 0..(n / 700).max(2) {
        let v = finite[rng.below(finite.len())];
        x.deflection[rng.below(n)] = v;
        x.u[rng.below(n)] = -v;
    }
    if non_finite {
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        for signal in [
            &mut x.theta,
            &mut x.theta_ref,
            &mut x.deflection,
            &mut x.u,
            &mut x.s,
        ] {
            signal[rng.below(n)] = bad[rng.below(bad.len())];
        }
    }
    x
}

fn settings(n: usize) -> MetricSettings {
    MetricSettings {
        target: 0.5,
        // Inside a block, so that one block is cut in two.
        reference_settled_at: (0.6 * n as f64 + 0.3).floor() * H + 0.3 * H,
        ..MetricSettings::default()
    }
}

/// The definition: one sample at a time. Returns the state before `finish` and the metrics.
fn one_at_a_time(x: &Samples, ms: &MetricSettings) -> (String, String) {
    let mut r = Running::new(H, ms, None);
    for k in 0..x.theta.len() {
        r.push_one(x.theta[k], x.theta_ref[k], x.deflection[k], x.u[k], x.s[k]);
    }
    let state = format!("{r:?}");
    (state, format!("{:?}", r.finish()))
}

/// In blocks of random lengths (at most [`BLOCK`]), on the AVX2 build if `wide`.
fn in_blocks(x: &Samples, ms: &MetricSettings, wide: bool, rng: &mut Rng) -> (String, String) {
    let mut r = Running::new(H, ms, None);
    let n = x.theta.len();
    let mut from = 0;
    while from < n {
        let to = n.min(from + 1 + rng.below(BLOCK));
        r.push_block_on(
            BlockRef {
                theta: &x.theta[from..to],
                theta_ref: &x.theta_ref[from..to],
                deflection: &x.deflection[from..to],
                u: &x.u[from..to],
                s: &x.s[from..to],
            },
            wide,
        );
        from = to;
    }
    let state = format!("{r:?}");
    (state, format!("{:?}", r.finish()))
}

fn through_push(x: &Samples, ms: &MetricSettings) -> String {
    let mut acc = MetricAccumulator::new(H, ms).unwrap();
    for k in 0..x.theta.len() {
        acc.push(x.theta[k], x.theta_ref[k], x.deflection[k], x.u[k], x.s[k]);
    }
    assert_eq!(acc.samples(), x.theta.len());
    format!("{:?}", acc.finish())
}

/// Some pushes, then the rest as slices.
fn through_slices(x: &Samples, ms: &MetricSettings, head: usize) -> String {
    let mut acc = MetricAccumulator::new(H, ms).unwrap();
    let head = head.min(x.theta.len());
    for k in 0..head {
        acc.push(x.theta[k], x.theta_ref[k], x.deflection[k], x.u[k], x.s[k]);
    }
    acc.push_slices(
        &x.theta[head..],
        &x.theta_ref[head..],
        &x.deflection[head..],
        &x.u[head..],
        &x.s[head..],
    )
    .unwrap();
    format!("{:?}", acc.finish())
}

const LENGTHS: [usize; 11] = [1, 2, 7, 511, 512, 513, 4095, 4096, 4097, 10_000, 20_481];

#[test]
fn blocks_give_the_bits_of_one_sample_at_a_time() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for n in LENGTHS {
        for family in 0..3 {
            let x = closed_loop_like(n, &mut rng);
            let x = match family {
                0 => x,
                1 => with_edges(x, &mut rng, false),
                _ => with_edges(x, &mut rng, true),
            };
            let ms = settings(n);
            let (state, metrics) = one_at_a_time(&x, &ms);
            for wide in [true, false] {
                let (s, m) = in_blocks(&x, &ms, wide, &mut rng);
                assert_eq!(s, state, "state, n = {n}, family {family}, wide {wide}");
                assert_eq!(m, metrics, "metrics, n = {n}, family {family}, wide {wide}");
            }
            assert_eq!(through_push(&x, &ms), metrics, "push, n = {n}, {family}");
            let head = rng.below(n + 1);
            assert_eq!(
                through_slices(&x, &ms, head),
                metrics,
                "slices after {head}, n = {n}, family {family}"
            );
            // Not vacuous: the finite families define every metric of a long enough run.
            if family == 0 && n >= 4097 {
                let m = compute(
                    &Signals {
                        step: H,
                        theta: &x.theta,
                        theta_ref: &x.theta_ref,
                        deflection: &x.deflection,
                        u: &x.u,
                        s: &x.s,
                    },
                    &ms,
                )
                .unwrap();
                assert_eq!(format!("{m:?}"), metrics);
                for (name, v) in [
                    ("rise_time", m.rise_time),
                    ("settling_time", m.settling_time),
                    ("rms_deflection", m.rms_deflection),
                    ("residual_rms_deflection", m.residual_rms_deflection),
                    ("control_energy", m.control_energy),
                    (
                        "high_frequency_power_fraction",
                        m.high_frequency_power_fraction,
                    ),
                    ("sign_change_rate", m.sign_change_rate),
                    ("sliding_fraction", m.sliding_fraction),
                ] {
                    assert!(v.is_some(), "{name} undefined, n = {n}, family {family}");
                }
            }
        }
    }
}

/// Crossings and the last exit from the band on block boundaries: the sample before a
/// crossing and the one after the exit come from the neighbouring block.
#[test]
fn step_response_across_block_boundaries() {
    let target = 0.5;
    let n = 5 * BLOCK;
    let mut x = closed_loop_like(n, &mut Rng(7));
    for k in 0..n {
        x.theta[k] = if k < BLOCK {
            0.05 * target
        } else if k < 2 * BLOCK - 1 {
            0.5 * target
        } else if k < 3 * BLOCK {
            1.03 * target
        } else {
            target
        };
    }
    let ms = MetricSettings {
        target,
        ..MetricSettings::default()
    };
    let (_, metrics) = one_at_a_time(&x, &ms);
    assert_eq!(through_push(&x, &ms), metrics);
    let m = compute(
        &Signals {
            step: H,
            theta: &x.theta,
            theta_ref: &x.theta_ref,
            deflection: &x.deflection,
            u: &x.u,
            s: &x.s,
        },
        &ms,
    )
    .unwrap();
    // By hand: 10 % is crossed between samples BLOCK - 1 and BLOCK, a fraction
    // (0.1 - 0.05) / (0.5 - 0.05) = 1/9 of the step; 90 % between 2 BLOCK - 2 and 2 BLOCK - 1,
    // (0.9 - 0.5) / (1.03 - 0.5) of it. The last sample outside the 2 % band is 3 BLOCK - 1,
    // left at (1.02 - 1.03) / (1 - 1.03) = 1/3 of the step after it.
    let low = (BLOCK - 1) as f64 + 1.0 / 9.0;
    let high = (2 * BLOCK - 2) as f64 + 0.4 / 0.53;
    approx::assert_relative_eq!(m.rise_time.unwrap(), (high - low) * H, max_relative = 1e-9);
    approx::assert_relative_eq!(
        m.settling_time.unwrap(),
        ((3 * BLOCK - 1) as f64 + 1.0 / 3.0) * H,
        max_relative = 1e-9
    );
    approx::assert_relative_eq!(m.overshoot.unwrap(), 3.0, max_relative = 1e-9);
}
