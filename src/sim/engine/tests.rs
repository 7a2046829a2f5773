//! The loop's entry points against each other, the metrics and an RK4 integration.

use super::kernel::diverges;
use super::recorded::{probe_memory, signal_memory_error};
use super::reference::prefetch;
use super::*;
use crate::control::{ControlOutput, RefPoint};
use crate::pipeline::{
    build_controller, build_law, design, metric_settings, sim_plant, sim_settings,
};
use crate::scenario::Scenario;
use crate::sim::metrics::compute;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, "<test>").unwrap()
}

fn streamed_and_recorded(s: &Scenario, table: bool) -> (StreamedRun, Run, Metrics) {
    let d = design(s).unwrap();
    let plant = sim_plant(s).unwrap();
    let make = || build_controller(s, &d).unwrap();
    let run = simulate(&plant, &mut make(), &sim_settings(s, true)).unwrap();
    let reference = compute(&run.signals(), &metric_settings(s)).unwrap();
    let samples = sample_count(s.simulation.step, s.simulation.duration).unwrap();
    let t = ReferenceTable::new(s.reference, s.simulation.step, samples);
    let mut scratch = MetricScratch::default();
    let streamed = simulate_with_metrics(
        &plant,
        &mut make(),
        &sim_settings(s, false),
        &metric_settings(s),
        table.then_some(&t),
        &mut scratch,
    )
    .unwrap();
    (streamed, run, reference)
}

const PAPER_CHANGE: &str = "[plant]\ncoefficient_change = [-0.40, 0.32, -0.20, 0.09, 0.40, 0.40]\n";

/// The streaming metrics equal `metrics::compute` on the recorded run, bit for bit, for
/// both laws, a diverging run, a run shorter than one Welch segment, a quintic reference and
/// a saturated actuator; with and without the reference table.
#[test]
fn streamed_metrics_equal_compute_on_the_recorded_run() {
    let cases = [
        "[simulation]\nduration = 1.0\n".to_string(),
        format!("[simulation]\nduration = 1.0\n[control]\nlaw = \"switching-gain\"\n{PAPER_CHANGE}"),
        format!("[simulation]\nduration = 5.0\n{PAPER_CHANGE}"),
        "[simulation]\nduration = 0.3\nstep = 1e-4\n[reference]\nkind = \"quintic\"\nmove_time = 0.2\n".to_string(),
        "[simulation]\nduration = 0.8\n[actuator]\nvoltage_limit = 0.3\n[control]\nboundary_layer = 0.01\n".to_string(),
        "[simulation]\nduration = 0.6\nstep = 2e-4\n[reference]\ntarget = -0.3\n[control]\ninitial_integral = \"zero\"\n".to_string(),
    ];
    let mut diverged = 0;
    for text in &cases {
        let s = scenario(text);
        for table in [false, true] {
            let (streamed, run, reference) = streamed_and_recorded(&s, table);
            assert_eq!(streamed.metrics, reference, "{text}");
            assert_eq!(streamed.samples, run.samples, "{text}");
            assert_eq!(
                (streamed.diverged, streamed.diverged_at),
                (run.diverged, run.diverged_at)
            );
            assert_eq!(streamed.x_end, run.x_end);
            assert_eq!(streamed.z_end.to_bits(), run.z_end.to_bits());
            diverged += usize::from(run.diverged);
        }
        // Every metric is defined on these runs, so the equality covers each of them.
        let (_, _, m) = streamed_and_recorded(&s, false);
        assert!(
            m.iae.is_some() && m.rms_u.is_some() && m.high_frequency_power_fraction.is_some(),
            "{text}: {m:?}"
        );
    }
    assert!(diverged > 0, "one case must diverge");
}

/// On two threads, the same run and metrics as on one, bit for bit (runs of many chunks, one
/// shorter than a chunk, a diverging one, a quintic reference), with one scratch for all.
#[test]
fn pipelined_runs_equal_streamed_ones_bit_for_bit() {
    let cases = [
        "[simulation]\nduration = 1.0\n".to_string(),
        format!("[simulation]\nduration = 1.0\n[control]\nlaw = \"switching-gain\"\n{PAPER_CHANGE}"),
        format!("[simulation]\nduration = 5.0\n{PAPER_CHANGE}"),
        "[simulation]\nduration = 0.03\n".to_string(),
        "[simulation]\nduration = 0.3\nstep = 1e-4\n[reference]\nkind = \"quintic\"\nmove_time = 0.2\n".to_string(),
    ];
    let mut scratch = MetricScratch::default();
    let mut diverged = 0;
    for text in &cases {
        let s = scenario(text);
        let d = design(&s).unwrap();
        let plant = sim_plant(&s).unwrap();
        let make = || build_controller(&s, &d).unwrap();
        let (st, ms) = (sim_settings(&s, false), metric_settings(&s));
        let one = simulate_with_metrics(&plant, &mut make(), &st, &ms, None, &mut scratch).unwrap();
        let two =
            simulate_with_metrics_pipelined(&plant, &mut make(), &st, &ms, &mut scratch).unwrap();
        assert_eq!(format!("{two:?}"), format!("{one:?}"), "{text}");
        assert!(two.metrics.iae.is_some(), "{text}");
        diverged += usize::from(two.diverged);
    }
    assert!(diverged > 0, "one case must diverge");
}

#[test]
fn stepper_and_controller_output_match_the_loop_bit_for_bit() {
    let s = scenario("[simulation]\nduration = 0.2\n[control]\nlaw = \"switching-gain\"\n");
    let d = design(&s).unwrap();
    let plant = sim_plant(&s).unwrap();
    let make = || build_controller(&s, &d).unwrap();
    let run = simulate(&plant, &mut make(), &sim_settings(&s, true)).unwrap();
    let mut ctl = make();
    let mut dynamic = make();
    let mut stepper = Stepper::<6, _>::new(&plant, &mut ctl, InitialIntegral::OnSurface).unwrap();
    for k in 0..run.samples {
        let x = *stepper.state();
        let z = stepper.integral();
        let c = stepper.step();
        assert_eq!(c.u.to_bits(), run.u[k].to_bits(), "sample {k}");
        assert_eq!(c.s.to_bits(), run.s[k].to_bits(), "sample {k}");
        let c2 = dynamic.output(k as f64 * s.simulation.step, &x, z);
        assert_eq!(c2, c, "sample {k}");
    }
    assert_eq!(&stepper.state()[..], &run.x_end[..]);
    let table = ReferenceTable::new(s.reference, s.simulation.step, run.samples);
    let tabled_run =
        simulate_with_reference(&plant, &mut make(), &sim_settings(&s, true), &table).unwrap();
    assert_eq!(tabled_run, run);
    let mut ctl = make();
    let mut tabled = Stepper::<6, _>::new(&plant, &mut ctl, InitialIntegral::OnSurface).unwrap();
    for (k, &r) in table.points().iter().enumerate() {
        assert_eq!(
            tabled.step_at(r).u.to_bits(),
            run.u[k].to_bits(),
            "sample {k}"
        );
    }
    let mut ctl = make();
    assert!(Stepper::<4, _>::new(&plant, &mut ctl, InitialIntegral::Zero).is_err());
}

/// The loop as the module documentation states it, written out from the ZOH matrices and
/// the surface with plain left-to-right sums: the engine must give the same bits.
#[test]
fn the_loop_is_the_documented_recurrence_bit_for_bit() {
    let s = scenario(&format!("[simulation]\nduration = 0.3\n{PAPER_CHANGE}"));
    let d = design(&s).unwrap();
    let plant = sim_plant(&s).unwrap();
    let law = || build_law(&s, &d).unwrap();
    let mut ctl = Controller::new(
        &d.surface,
        &d.plant.ss.a,
        d.plant.theta_dot_index(),
        s.reference,
        law(),
        None,
    );
    let run = simulate(&plant, &mut ctl, &sim_settings(&s, true)).unwrap();
    let n = 6;
    let (ad, bd, h) = (&plant.discrete.ad, &plant.discrete.bd, s.simulation.step);
    let sx = d.surface.sigma_x.as_slice();
    let lambda = d.surface.lambda;
    // The gain of u_eq, computed once as the controller does: A0^T sigma_x + lambda e_1.
    let mut g: Vec<f64> = (d.plant.ss.a.transpose() * &d.surface.sigma_x)
        .as_slice()
        .to_vec();
    g[0] += lambda;
    let td = d.plant.theta_dot_index();
    let mut law = law();
    let mut x = vec![0.0; n];
    let r0 = s.reference.eval(0.0);
    let mut z = -(sx[0] * r0.theta + sx[td] * r0.theta_dot - 0.0) / lambda;
    for k in 0..run.samples {
        let r = s.reference.eval(k as f64 * h);
        // Even and odd terms summed apart, then added (`controller::dot`).
        let sum = |a: &[f64]| {
            let even = (0..n).step_by(2).fold(-0.0, |acc, j| acc + a[j] * x[j]);
            let odd = (1..n).step_by(2).fold(-0.0, |acc, j| acc + a[j] * x[j]);
            even + odd
        };
        let sv = ((sx[0] * r.theta + sx[td] * r.theta_dot) + lambda * z) - sum(sx);
        let ueq = ((sx[0] * r.theta_dot + sx[td] * r.theta_ddot) + lambda * r.theta) - sum(&g);
        let u = law.control(&crate::control::LawInput {
            s: sv,
            u_eq: ueq,
            x: &x,
            r,
        });
        assert_eq!(
            (sv.to_bits(), u.to_bits()),
            (run.s[k].to_bits(), run.u[k].to_bits()),
            "sample {k}"
        );
        // The tip deflection over the modes alone, left to right from 0 (the loop's weights
        // run over a fixed number of states, zero past the modes).
        let d = plant
            .tip_shape
            .iter()
            .enumerate()
            .fold(0.0, |acc, (i, phi)| acc + phi * x[1 + i]);
        assert_eq!(
            d.to_bits(),
            run.deflection[k].to_bits(),
            "deflection, sample {k}"
        );
        z += h * (r.theta - x[0]);
        let mut next = vec![0.0; n];
        for (i, out) in next.iter_mut().enumerate() {
            let mut acc = ad[(i, 0)] * x[0];
            for j in 1..n {
                acc += ad[(i, j)] * x[j];
            }
            *out = acc + bd[i] * u;
        }
        x = next;
    }
    assert_eq!(x, run.x_end);
}

/// The loop on arrays (the AVX2 build on x86-64) and the loop on slices (what a processor
/// without AVX2 runs) give the same bits, for both laws, a chattering run (where any rounding
/// difference would grow), a diverging run and a saturated actuator; with the recorded and the
/// streamed paths.
#[test]
fn both_builds_of_the_loop_agree_bit_for_bit() {
    let cases = [
        format!(
            "[simulation]\nduration = 0.5\n[control]\nlaw = \"switching-gain\"\n{PAPER_CHANGE}"
        ),
        "[simulation]\nduration = 0.5\n[control]\ngain = 1.0\n".to_string(),
        format!("[simulation]\nduration = 2.0\n{PAPER_CHANGE}"),
        "[simulation]\nduration = 0.4\n[actuator]\nvoltage_limit = 0.3\n".to_string(),
    ];
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for text in &cases {
        let s = scenario(text);
        let d = design(&s).unwrap();
        let plant = sim_plant(&s).unwrap();
        let make = || build_controller(&s, &d).unwrap();
        let mut runs = Vec::new();
        for baseline in [true, false] {
            let before = force_baseline_loop(baseline);
            let run = simulate(&plant, &mut make(), &sim_settings(&s, true)).unwrap();
            let streamed = simulate_with_metrics(
                &plant,
                &mut make(),
                &sim_settings(&s, false),
                &metric_settings(&s),
                None,
                &mut MetricScratch::default(),
            )
            .unwrap();
            force_baseline_loop(before);
            runs.push((run, streamed));
        }
        let ((a, sa), (b, sb)) = (&runs[0], &runs[1]);
        assert_eq!(a.samples, b.samples, "{text}");
        for (x, y) in [
            (&a.u, &b.u),
            (&a.s, &b.s),
            (&a.theta, &b.theta),
            (&a.states, &b.states),
        ] {
            assert_eq!(bits(x), bits(y), "{text}");
        }
        assert_eq!(bits(&a.x_end), bits(&b.x_end), "{text}");
        assert_eq!(sa, sb, "{text}");
    }
}

#[test]
fn the_divergence_test_sees_every_non_finite_value_and_both_bounds() {
    let st = SimSettings {
        step: 1e-4,
        duration: 1.0,
        record_every: 1,
        initial_integral: InitialIntegral::OnSurface,
        max_tracking_error: 1.0,
        max_voltage: 10.0,
        keep_signals: false,
        interruptible: false,
    };
    let c = |u: f64, theta_ref: f64| ControlOutput {
        u,
        theta_ref,
        ..ControlOutput::default()
    };
    let x = [0.1, -2e300, 3.0, 0.0];
    assert!(
        !diverges(&x, &c(1.0, 0.0), &st),
        "large but finite states are no divergence"
    );
    // The largest and the smallest finite magnitudes of either sign are finite too (the test
    // reads the exponent's bits).
    let edges = [
        0.1,
        f64::MAX,
        -f64::MAX,
        f64::from_bits(1),
        -0.0,
        -f64::MIN_POSITIVE,
    ];
    assert!(!diverges(&edges, &c(-f64::MAX.min(9.0), 0.0), &st));
    assert!(!diverges(&edges, &c(-0.0, 0.0), &st));
    for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN] {
        for i in 0..4 {
            let mut y = x;
            y[i] = bad;
            assert!(diverges(&y, &c(1.0, 0.0), &st), "x[{i}] = {bad}");
        }
        assert!(diverges(&x, &c(bad, 0.0), &st), "u = {bad}");
    }
    assert!(diverges(&x, &c(10.5, 0.0), &st) && diverges(&x, &c(-10.5, 0.0), &st));
    assert!(diverges(&x, &c(1.0, 1.2), &st) && !diverges(&x, &c(1.0, 1.05), &st));
}

#[test]
fn a_table_for_another_reference_is_refused() {
    let s = scenario("[simulation]\nduration = 0.1\n");
    let d = design(&s).unwrap();
    let plant = sim_plant(&s).unwrap();
    let mut ctl = build_controller(&s, &d).unwrap();
    let other = ReferenceSpec {
        target: 1.0,
        ..s.reference
    };
    let short = ReferenceTable::new(s.reference, s.simulation.step, 10);
    for table in [ReferenceTable::new(other, s.simulation.step, 1000), short] {
        let e = simulate_with_metrics(
            &plant,
            &mut ctl,
            &sim_settings(&s, false),
            &metric_settings(&s),
            Some(&table),
            &mut MetricScratch::default(),
        );
        assert!(e.unwrap_err().to_string().contains("reference table"));
    }
}

/// The table's read-ahead asks for lines past the table's end (the last steps of every
/// run); an address that is null or outside any allocation must not fault, which a load in
/// place of the prefetch would.
#[test]
fn prefetch_is_harmless_at_any_address() {
    prefetch(std::ptr::null::<RefPoint>());
    prefetch(std::ptr::without_provenance::<u8>(usize::MAX));
    let points = [RefPoint::default(); 2];
    prefetch(points.as_ptr().wrapping_add(1 << 40));
}

/// The memory check refuses what no machine has, grants what every machine has, and its
/// error says how much and what to change.
#[test]
fn memory_beyond_any_machine_is_refused_with_what_it_needs() {
    assert!(probe_memory(usize::MAX).is_err());
    assert!(probe_memory(1 << 20).is_ok());
    let e = signal_memory_error(48_000_000_000, 1_000_000_000, 1e-6).to_string();
    assert!(
        e.contains("1000000000 steps of 1e-6 s needs 48000000000 bytes (48.0 GB)")
            && e.contains("`simulation.duration`"),
        "{e}"
    );
}

/// Both builds of the loop refuse a plant whose tip shape has more modes than its state holds,
/// with the sizes, before a step is taken.
#[test]
fn both_builds_refuse_a_tip_shape_longer_than_the_state() {
    let s = scenario("[simulation]\nduration = 0.01\n");
    let d = design(&s).unwrap();
    let mut plant = sim_plant(&s).unwrap();
    assert_eq!(plant.discrete.ad.nrows(), 6);
    plant.tip_shape.push(0.1);
    for slices in [false, true] {
        let before = force_baseline_loop(slices);
        let mut ctl = build_controller(&s, &d).unwrap();
        let got = simulate(&plant, &mut ctl, &sim_settings(&s, true));
        force_baseline_loop(before);
        match got {
            Err(Error::DimensionMismatch {
                field,
                expected,
                found,
                ..
            }) => assert_eq!((field.as_str(), expected, found), ("tip_shape", 2, 3)),
            other => panic!("slices {slices}: {other:?}"),
        }
    }
}

#[test]
fn a_tip_shape_with_more_modes_than_the_state_holds_is_an_error_with_the_sizes() {
    use super::kernel::TipShape;
    // Six states hold the hub angle and two modes with their rates.
    assert!(TipShape::<6>::new(&[1.0, 2.0]).is_ok());
    match TipShape::<6>::new(&[1.0, 2.0, 3.0]) {
        Err(Error::DimensionMismatch {
            field,
            expected,
            found,
            ..
        }) => assert_eq!((field.as_str(), expected, found), ("tip_shape", 2, 3)),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("three modes in six states accepted"),
    }
    // Seven states hold at most three modes with their rates.
    assert!(TipShape::<7>::new(&[1.0, 2.0, 3.0]).is_ok());
    assert!(TipShape::<7>::new(&[1.0, 2.0, 3.0, 4.0]).is_err());
    let tip = TipShape::<7>::new(&[0.5, -0.25]).unwrap();
    let x = [9.0, 2.0, 4.0, 7.0, 7.0, 7.0, 7.0];
    assert_eq!(tip.deflection(&x), 0.5 * 2.0 - 0.25 * 4.0);
}
