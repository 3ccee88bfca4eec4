//! The control laws, the PZ filter, the reference and the current mapping
//! against their formulas.

use controller::{Biquad, Controller, ControllerParams, Mode, Reference};
use nalgebra::Complex;
use std::f64::consts::PI;

const TS: f64 = 2e-4;

fn params(mode: Mode) -> ControllerParams {
    ControllerParams {
        mode,
        kp: 5.0,
        kd: 0.02,
        omega_p: 105.7,
        zeta_p: 0.19,
        omega_d: 3.0 * 105.7,
        zeta_d: 0.7,
        i_center: 0.5,
        i_max: 1.0,
        i_deadband: 0.0243,
        sample_time: TS,
        reference: Reference::External,
        ref_offset: 0.05,
        ref_amplitude: 0.02,
        ref_frequency: 1.0,
    }
}

/// One sample at t = 0 with reference r, position x and velocity v.
fn one_sample(p: ControllerParams, r: f64, x: f64, v: f64) -> controller::Sample {
    let mut c = Controller::new(p, 0.0, x, v, r);
    c.step(0.0, TS, x, v, r);
    c.last
}

#[test]
fn p_and_pd_laws_with_and_without_dead_band_compensation() {
    for deadband in [0.0, 0.0243] {
        let p = ControllerParams { i_deadband: deadband, ..params(Mode::P) };
        let s = one_sample(p, 0.06, 0.05, 0.0);
        let u = 5.0 * (0.06 - 0.05);
        assert_eq!(s.u, u);
        assert!((s.i_ext - (0.5 + u + deadband)).abs() < 1e-15 && (s.i_ret - (0.5 - u - deadband)).abs() < 1e-15);
        // Negative command: compensation in the other direction.
        let s = one_sample(p, 0.04, 0.05, 0.0);
        let u = 5.0 * (0.04 - 0.05);
        assert!((s.i_ext - (0.5 + u - deadband)).abs() < 1e-15 && (s.i_ret - (0.5 - u + deadband)).abs() < 1e-15);
        // No error, no compensation.
        let s = one_sample(p, 0.05, 0.05, 0.0);
        assert_eq!((s.i_ext, s.i_ret), (0.5, 0.5));

        let pd = ControllerParams { i_deadband: deadband, reference: Reference::Sine, ..params(Mode::PD) };
        let (x, v) = (0.045, 0.03);
        let s = one_sample(pd, 0.0, x, v);
        // At t = 0 the sine reference is ref_offset with slope 2π·f·A.
        let u = 5.0 * (0.05 - x) + 0.02 * (2.0 * PI * 1.0 * 0.02 - v);
        assert!((s.u - u).abs() < 1e-15, "{} vs {u}", s.u);
        assert!((s.i_ext - (0.5 + u + deadband)).abs() < 1e-15);
    }
}

#[test]
fn currents_are_clamped_to_the_valve_range() {
    let s = one_sample(params(Mode::P), 1.0, 0.0, 0.0);
    assert_eq!((s.i_ext, s.i_ret), (1.0, 0.0));
    let s = one_sample(params(Mode::P), -1.0, 0.0, 0.0);
    assert_eq!((s.i_ext, s.i_ret), (0.0, 1.0));
}

#[test]
fn pz_dc_gain_is_kp() {
    let p = params(Mode::PZ);
    let (num, den) = p.pz_transfer();
    let filter = Biquad::tustin(num, den, TS);
    assert!((filter.dc_gain() / p.kp - 1.0).abs() < 1e-12);
    // A constant error settles to Kp·e.
    let mut c = Controller::new(p, 0.0, 0.05, 0.0, 0.05);
    let mut t = 0.0;
    for _ in 0..20_000 {
        c.step(t, TS, 0.05, 0.0, 0.051);
        t += TS;
    }
    assert!((c.last.u - p.kp * 0.001).abs() < 1e-9, "{}", c.last.u);
}

#[test]
fn discrete_pz_filter_matches_the_continuous_one_below_a_tenth_of_the_sample_rate() {
    let p = params(Mode::PZ);
    let (n, d) = p.pz_transfer();
    let f = Biquad::tustin(n, d, TS);
    let mut worst: f64 = 0.0;
    for k in 1..=500 {
        let w = 2.0 * PI * (0.1 / TS) * k as f64 / 500.0;
        let s = Complex::new(0.0, w);
        let continuous = (s * s * n[0] + s * n[1] + n[2]) / (s * s * d[0] + s * d[1] + d[2]);
        let z = Complex::new(0.0, w * TS).exp();
        let zi = z.inv();
        let discrete = (zi * zi * f.b[2] + zi * f.b[1] + f.b[0]) / (zi * zi * f.a[1] + zi * f.a[0] + 1.0);
        worst = worst.max((discrete - continuous).norm() / continuous.norm());
    }
    println!("largest relative difference up to fs/10: {worst:.2e}");
    assert!(worst < 0.01);
}

#[test]
fn references_are_exact_at_sample_instants_and_held_between() {
    for reference in [Reference::Sine, Reference::Step] {
        let p = ControllerParams { reference, ref_frequency: 2.5, ..params(Mode::P) };
        let mut c = Controller::new(p, 0.0, 0.05, 0.0, 0.0);
        // Steps of 3.5 samples: 3 or 4 samples each, the last one is held.
        let h = 3.5 * TS;
        let mut t = 0.0;
        for step in 0..400 {
            c.step(t, h, 0.05, 0.0, 0.0);
            let last_k = ((t + h) / TS - 1e-9).ceil() as i64 - 1;
            let tk = last_k as f64 * TS;
            let expected = p.reference_at(tk).0;
            assert_eq!(c.last.x_ref, expected, "step {step}, sample {last_k}");
            t += h;
        }
    }
    // The sine itself.
    let p = ControllerParams { reference: Reference::Sine, ..params(Mode::P) };
    let (r, r_dot) = p.reference_at(0.3);
    assert!((r - (0.05 + 0.02 * (2.0 * PI * 0.3).sin())).abs() < 1e-16);
    assert!((r_dot - 0.02 * 2.0 * PI * (2.0 * PI * 0.3).cos()).abs() < 1e-15);
    let p = ControllerParams { reference: Reference::Step, ..params(Mode::P) };
    assert_eq!(p.reference_at(0.0).0, 0.07);
}

#[test]
fn a_step_shorter_than_the_sample_time_holds_the_outputs() {
    let p = ControllerParams { reference: Reference::Sine, ..params(Mode::P) };
    let mut c = Controller::new(p, 0.0, 0.05, 0.0, 0.0);
    c.step(0.0, 0.5 * TS, 0.05, 0.0, 0.0); // takes the sample at 0
    let held = c.last;
    c.step(0.5 * TS, 0.5 * TS, 0.04, 0.0, 0.0); // no sample in [Ts/2, Ts)
    assert_eq!(c.last, held);
    c.step(TS, 0.5 * TS, 0.04, 0.0, 0.0); // the sample at Ts, with x = 0.04
    assert_eq!(c.last.e, p.reference_at(TS).0 - 0.04);
}
