//! The laws beyond the paper's (issue 15): super-twisting and LQR with integral action, through
//! the same trait, `simulate`, `sweep` and `design --json`.

use flexlink::control::{AnyLaw, ControlLaw};
use flexlink::pipeline::{build_law, design, run_scenario};
use flexlink::scenario::Scenario;
use flexlink::study::sweep::{Plan, Shard};
use nalgebra::DMatrix;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, "<test>").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Super-twisting on the nominal plant from off the surface (z(0) = 0, so s(0) != 0 for the
/// first-order reference): the first time |s| falls below `band` and max |s| after `settled`.
fn super_twisting_run(step: f64) -> (Vec<f64>, f64) {
    let s = scenario(&format!(
        "[simulation]\nstep = {step}\nduration = 3.0\n\
         [control]\nlaw = \"super-twisting\"\ninitial_integral = \"zero\"\n"
    ));
    let r = run_scenario(&s).unwrap();
    assert!(!r.run.diverged);
    (r.run.s.clone(), step)
}

/// Max |s| over the samples from `from` seconds on.
fn band_after(s: &[f64], step: f64, from: f64) -> f64 {
    let k0 = (from / step).round() as usize;
    s[k0..].iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// Finite-time reaching, then a band that shrinks as h^2: halving h divides it by 4, where a
/// first-order sliding mode's band would only halve (Levant 2007). Measured with the gains
/// derived from L = 10 V/s (k2 = 20.8 V/s): bands 1.76e-6, 4.38e-7, 1.09e-7 for h = 2e-4,
/// 1e-4, 5e-5 s, ratios 4.01 and 4.01; reached at 0.038 s.
#[test]
fn super_twisting_reaches_the_surface_and_stays_in_an_h_squared_band() {
    let runs: Vec<(Vec<f64>, f64)> = [2e-4, 1e-4, 5e-5]
        .into_iter()
        .map(super_twisting_run)
        .collect();
    let s0 = runs[0].0[0].abs();
    assert!(s0 > 1e-3, "the run must start off the surface: s(0) = {s0}");
    let bands: Vec<f64> = runs.iter().map(|(s, h)| band_after(s, *h, 1.5)).collect();
    for w in bands.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (1.8..2.2).contains(&order),
            "band order {order} (bands {bands:?}): not h^2"
        );
    }
    for ((s, h), band) in runs.iter().zip(&bands) {
        // The band is tiny next to s(0): the surface is reached, not approached.
        assert!(*band < 1e-3 * s0, "h {h}: band {band} against s(0) = {s0}");
        // Finite time: after a reaching phase, |s| never again leaves a band twice as wide as
        // the one measured after 1.5 s (an asymptotic approach would stay outside it for long).
        let last_out = s.iter().rposition(|v| v.abs() > 2.0 * band).unwrap();
        let t = (last_out + 1) as f64 * h;
        assert!(t < 0.5, "h {h}: inside the band for good only from {t} s");
    }
}

/// The LQR gain of the arm's design against the Riccati difference equation iterated to its
/// fixed point, an independent solution of the same discrete Riccati equation (the flexlink
/// solver is the doubling algorithm). The slowest closed-loop pole is the lightly damped second
/// mode, |p| = 1 - 7e-5 at h = 1e-4 s, so the iteration contracts by |p|^2 a step and needs some
/// 2e5 steps, and its own rounding floor is about eps / (1 - |p|^2) = 2e-12 relative.
#[test]
fn lqr_gain_of_the_arm_agrees_with_the_riccati_difference_equation() {
    let s = scenario("[control]\nlaw = \"lqr\"\n");
    let d = design(&s).unwrap();
    let AnyLaw::Lqr(law) = build_law(&s, &d).unwrap() else {
        panic!("not the LQR law")
    };
    let m = |rows: &Vec<Vec<f64>>| DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j]);
    let (ad, bd, q) = (m(&law.design.ad), m(&law.design.bd), m(&law.design.q));
    let r = law.design.r[0][0];
    let gain_of = |p: &DMatrix<f64>| {
        let btp = bd.transpose() * p;
        (&btp * &ad) / (r + (&btp * &bd)[(0, 0)])
    };
    let mut p = q.clone();
    let mut k = gain_of(&p);
    // In blocks of 10^4 steps (a contraction by (1 - 1.4e-4)^(10^4) = 0.25 at least): stop when
    // a block changes K by less than 1e-11 relative, which leaves at most a third of that.
    let mut blocks = 0;
    loop {
        let before = k.clone();
        for _ in 0..10_000 {
            p = ad.transpose() * &p * &ad - ad.transpose() * &p * &bd * &k + &q;
            k = gain_of(&p);
        }
        blocks += 1;
        if (&k - &before).amax() <= 1e-11 * k.amax() {
            break;
        }
        assert!(blocks < 100, "the difference equation did not converge");
    }
    let gain = &law.design.gain[0];
    for (j, g) in gain.iter().enumerate() {
        assert!(
            (g - k[(0, j)]).abs() <= 1e-9 * k.amax(),
            "entry {j}: {g} against {} ({blocks} blocks)",
            k[(0, j)]
        );
    }
}

/// Max |theta - theta_r| over `[from, to)` seconds.
fn error_over(r: &flexlink::sim::Run, from: f64, to: f64) -> f64 {
    let (a, b) = ((from / r.step) as usize, (to / r.step) as usize);
    (a..b.min(r.samples))
        .map(|k| (r.theta[k] - r.theta_ref[k]).abs())
        .fold(0.0, f64::max)
}

/// The nominal LQR run tracks the step without steady-state error: the error decays towards
/// zero (measured 4.7e-9 rad at 10 s), it does not settle on an offset; the same with a heavier
/// hub (motor inertia +30 %, 2.6e-7 rad at 10 s), which changes the loop the gains were designed
/// for.
#[test]
fn lqr_tracks_a_step_without_steady_state_error() {
    for extra in ["", "[plant.motor]\ninertia = 2.704e-3\n"] {
        let s = scenario(&format!(
            "[simulation]\nduration = 10.0\n[control]\nlaw = \"lqr\"\n{extra}"
        ));
        let r = run_scenario(&s).unwrap();
        assert_eq!(r.law, "lqr");
        assert!(!r.run.diverged, "{extra}");
        let end = r.metrics.final_error.unwrap().abs();
        assert!(end < 1e-6, "{extra}: final error {end}");
        let (early, late) = (error_over(&r.run, 4.0, 6.0), error_over(&r.run, 8.0, 10.0));
        assert!(late < 0.1 * early, "{extra}: {early} then {late}");
    }
}

/// Every law through `simulate` (the same code as `flexlink simulate`) and through a sweep whose
/// grid runs over `control.law`; the sweep's samples are the single runs bit for bit.
#[test]
fn every_law_runs_through_simulate_and_sweep() {
    let laws = ["sign", "switching-gain", "super-twisting", "lqr"];
    for law in laws {
        let r = run_scenario(&scenario(&format!(
            "[simulation]\nduration = 1.0\n[control]\nlaw = \"{law}\"\n"
        )))
        .unwrap();
        assert_eq!(r.law, law);
        assert!(!r.run.diverged, "{law}");
        assert!(r.metrics.iae.unwrap() < 0.1, "{law}: {:?}", r.metrics);
    }
    let s = scenario(
        "[simulation]\nduration = 0.5\n\
         [sweep]\nsamples = 2\nseed = 3\n\
         [sweep.parameters]\n\"plant.arm.payload_mass\" = { uniform = [0.0, 0.004] }\n\
         [sweep.grid]\n\"control.law\" = [\"sign\", \"switching-gain\", \"super-twisting\", \"lqr\"]\n",
    );
    let plan = Plan::new(&s, None, None).unwrap();
    let out = plan.run(Shard::ALL, None);
    assert!(out.complete);
    assert_eq!(out.records.len(), 8);
    let mut seen: Vec<&str> = out.records.iter().map(|r| r.law.as_str()).collect();
    seen.dedup();
    assert_eq!(seen, laws);
    for r in &out.records {
        let (single, _) = plan.sample_scenario(r.index).unwrap();
        let run = run_scenario(&single).unwrap();
        assert_eq!(run.metrics, r.metrics, "sample {} ({})", r.index, r.law);
        assert_eq!(Some(run.run.diverged), r.diverged, "{}", r.law);
    }
}

/// A law's internal state starts from zero in every run, so a controller reused for a second run
/// gives the first run's bits.
#[test]
fn a_reused_controller_repeats_its_run() {
    for law in ["super-twisting", "lqr"] {
        let s = scenario(&format!(
            "[simulation]\nduration = 0.3\n[control]\nlaw = \"{law}\"\n"
        ));
        let d = design(&s).unwrap();
        let plant = flexlink::pipeline::sim_plant(&s).unwrap();
        let mut ctl = flexlink::pipeline::build_controller(&s, &d).unwrap();
        let settings = flexlink::pipeline::sim_settings(&s, true);
        let first = flexlink::sim::simulate(&plant, &mut ctl, &settings).unwrap();
        let second = flexlink::sim::simulate(&plant, &mut ctl, &settings).unwrap();
        assert_eq!(first.u, second.u, "{law}");
        assert_eq!(ctl.law().name(), law);
    }
}

fn design_json(text: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    std::fs::write(&path, text).unwrap();
    let printed = flexlink::commands::design(Some(&path), true).unwrap();
    serde_json::from_str(&printed.stdout).unwrap()
}

#[test]
fn design_json_reports_the_gains_and_the_lqr_design() {
    let j = design_json(
        "[control]\nlaw = \"super-twisting\"\n[control.super_twisting]\nrate_bound = 4.0\n",
    );
    let st = &j["super_twisting"];
    assert_eq!(st["k1"], 3.0);
    // k1 = 1.5 sqrt(L) = 3; k2 = 1.1 (L + 2 L^2 / k1^2), 10 % above the sufficient bound.
    let bound = 4.0 + 2.0 * 4.0 * (4.0 / 9.0);
    assert_eq!(st["sufficient_k2"].as_f64().unwrap(), bound);
    assert_eq!(st["k2"].as_f64().unwrap(), 1.1 * bound);
    assert_eq!(st["source"], "sufficient-condition");
    assert_eq!(st["satisfies_sufficient_condition"], true);
    assert_eq!(st["k2_exceeds_rate_bound"], true);
    assert!(j.get("lqr").is_none());
    let j = design_json(
        "[control]\nlaw = \"super-twisting\"\n[control.super_twisting]\nk1 = 2.0\nk2 = 0.5\nrate_bound = 1.0\n",
    );
    assert_eq!(j["super_twisting"]["source"], "given");
    assert_eq!(j["super_twisting"]["k2_exceeds_rate_bound"], false);
    assert_eq!(j["super_twisting"]["satisfies_sufficient_condition"], false);
    let j = design_json("[control]\nlaw = \"lqr\"\n");
    let l = &j["lqr"];
    let n = j["n_states"].as_u64().unwrap() as usize;
    for key in ["q", "ad"] {
        let m = l[key].as_array().unwrap();
        assert_eq!(m.len(), n + 1, "{key}");
        assert!(
            m.iter().all(|row| row.as_array().unwrap().len() == n + 1),
            "{key}"
        );
    }
    assert_eq!(l["bd"].as_array().unwrap().len(), n + 1);
    assert_eq!(l["r"][0][0], 1.0);
    assert_eq!(l["gain"][0].as_array().unwrap().len(), n + 1);
    let poles = l["closed_loop_poles"].as_array().unwrap();
    assert_eq!(poles.len(), n + 1);
    for p in poles {
        let (re, im) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        assert!(re.hypot(im) < 1.0, "{p}");
    }
    // The integral row of Ad_a: z_(k+1) = z_k - h e_1.
    assert_eq!(l["ad"][n][0].as_f64().unwrap(), -1e-4);
    assert_eq!(l["ad"][n][n], 1.0);
    assert!(design_json("").get("super_twisting").is_none());
}

/// In the rig's loop the discrete laws are designed at the controller's period, not at the
/// plant's step: the integral row of the augmented Ad is z_(k+1) = z_k - h e_1 with h the
/// controller period.
#[test]
fn lqr_is_designed_at_the_controller_period() {
    let j = design_json(
        "[simulation]\nstep = 1e-4\ncontroller_period = 1e-3\n[control]\nlaw = \"lqr\"\n",
    );
    let l = &j["lqr"];
    let n = j["n_states"].as_u64().unwrap() as usize;
    assert_eq!(l["ad"][n][0].as_f64().unwrap(), -1e-3);
    let plain = design_json("[simulation]\nstep = 1e-3\n[control]\nlaw = \"lqr\"\n");
    assert_eq!(l["gain"], plain["lqr"]["gain"]);
}

#[test]
fn new_keys_are_validated_with_their_names() {
    let cases = [
        (
            "[control.super_twisting]\nrate_bound = 0.0\n",
            "control.super_twisting.rate_bound",
        ),
        (
            "[control.super_twisting]\nk1 = -1.0\nk2 = 1.0\n",
            "control.super_twisting.k1",
        ),
        (
            "[control.super_twisting]\nk1 = 1.0\n",
            "without control.super_twisting.k2",
        ),
        (
            "[control.super_twisting]\nk2 = 1.0\n",
            "without control.super_twisting.k1",
        ),
        ("[control.super_twisting]\nk3 = 1.0\n", "k3"),
        (
            "[control.lqr]\nintegral_weight = 0.0\n",
            "control.lqr.integral_weight",
        ),
        (
            "[control.lqr]\ninput_weight = -2.0\n",
            "control.lqr.input_weight",
        ),
        (
            "[control.lqr]\nstate_weights = [1.0, 2.0]\n",
            "control.lqr.state_weights",
        ),
        (
            "[control.lqr]\nstate_weights = [1.0, 0, 0, -1, 0, 0]\n",
            "control.lqr.state_weights[3]",
        ),
        (
            "[control]\nlaw = \"lqr\"\nboundary_layer = 0.1\n",
            "control.boundary_layer",
        ),
        ("[control]\nlaw = \"super-twist\"\n", "super-twisting"),
    ];
    for (text, expected) in cases {
        let e = Scenario::from_toml(text, "f.toml").unwrap_err().to_string();
        assert!(e.contains(expected) && e.contains("f.toml"), "{text}: {e}");
    }
    // The resolved scenario carries the new sections with their defaults.
    let s = scenario("");
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["control"]["super_twisting"]["rate_bound"], 10.0);
    assert_eq!(json["control"]["lqr"]["integral_weight"], 4000.0);
    assert_eq!(json["control"]["lqr"]["input_weight"], 1.0);
}

/// The shipped scenario files of the new laws run, and super-twisting holds the paper's
/// perturbation (where law 1 with M = 0.001 diverges, Fig. 4) with a u far smoother than law 2's
/// on the same plant (Fig. 6): measured TV(u) 10.9 V/s against 244 V/s.
#[test]
fn the_new_laws_scenario_files_run() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let load = |f: &str| Scenario::load(&dir.join(f)).unwrap();
    let st = run_scenario(&load("super_twisting_perturbed.toml")).unwrap();
    let law2 = run_scenario(&load("fig6.toml")).unwrap();
    assert!(!st.run.diverged && !law2.run.diverged);
    let (tv_st, tv_2) = (
        st.metrics.total_variation_rate.unwrap(),
        law2.metrics.total_variation_rate.unwrap(),
    );
    assert!(tv_st < 0.1 * tv_2, "TV(u): {tv_st} against law 2's {tv_2}");
    let lqr = run_scenario(&load("lqr.toml")).unwrap();
    assert_eq!(lqr.law, "lqr");
    assert!(lqr.metrics.final_error.unwrap().abs() < 1e-6);
}
