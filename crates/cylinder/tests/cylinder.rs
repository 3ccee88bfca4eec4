//! The cylinder against closed-form results: polytropic compression, the
//! energy balance with the gas work from p·V^α, end stops, rest at the
//! balanced start and the exact port exchange.

use cylinder::{Cylinder, CylinderParams, Port, ThermalModel, STOP_YIELD};

/// The polytropic model, which the first tests check against its closed forms.
const POLYTROPIC: CylinderParams = CylinderParams { thermal_model: ThermalModel::Polytropic, ..CylinderParams::DEFAULT };

const H: f64 = 2e-4;
const CLOSED_BY_IMPEDANCE: Port = Port { c: 1e5, zc: 1e14 };

fn run(cyl: &mut Cylinder, seconds: f64, a: Port, b: Port, load: impl Fn(f64) -> f64) {
    for k in 0..(seconds / H).round() as usize {
        cyl.step(H, a, b, load(k as f64 * H));
    }
}

#[test]
fn closed_chambers_compress_polytropically_and_settle_on_the_load() {
    let p = POLYTROPIC;
    let mut cyl = Cylinder::new(p, 0.0);
    let (pv_a, pv_b) = (cyl.p_a * p.volume_a(cyl.x).powf(p.alpha), cyl.p_b * p.volume_b(cyl.x).powf(p.alpha));
    let load = 100.0; // opposes extension: pushes the piston back into chamber A
    run(&mut cyl, 8.0, CLOSED_BY_IMPEDANCE, CLOSED_BY_IMPEDANCE, |_| load);
    let now_a = cyl.p_a * p.volume_a(cyl.x).powf(p.alpha);
    let now_b = cyl.p_b * p.volume_b(cyl.x).powf(p.alpha);
    println!("x {:.4} m, p_a {:.0} Pa, F_pneumatic {:.3} N", cyl.x, cyl.p_a, cyl.f_pneumatic());
    assert!(cyl.x < p.x0 - 1e-3, "the load moved the piston back");
    assert!((now_a / pv_a - 1.0).abs() < 0.01 && (now_b / pv_b - 1.0).abs() < 0.01);
    assert!((cyl.f_pneumatic() - load).abs() < 0.5, "F_pneumatic {} vs load {load}", cyl.f_pneumatic());
}

/// Work done by a closed chamber's gas from state 1 to 2 along p·V^α.
fn polytropic_work(p1: f64, v1: f64, p2: f64, v2: f64, alpha: f64) -> f64 {
    (p1 * v1 - p2 * v2) / (alpha - 1.0)
}

#[test]
fn pressure_work_equals_kinetic_energy_plus_losses() {
    let p = POLYTROPIC;
    let mut cyl = Cylinder::new(p, 0.0);
    let (x0, pa0, pb0) = (cyl.x, cyl.p_a, cyl.p_b);
    // A load that swings the piston into both end stops.
    run(&mut cyl, 2.0, CLOSED_BY_IMPEDANCE, CLOSED_BY_IMPEDANCE, |t| 1500.0 * (2.0 * std::f64::consts::PI * t).sin());
    let e = cyl.energy;
    let gas = polytropic_work(pa0, p.volume_a(x0), cyl.p_a, p.volume_a(cyl.x), p.alpha)
        + polytropic_work(pb0, p.volume_b(x0), cyl.p_b, p.volume_b(cyl.x), p.alpha)
        - p.p_atm * p.area_rod() * (cyl.x - x0);
    let stop_loss = -e.stop_work - p.stop_energy(cyl.x);
    let right = cyl.kinetic_energy() + e.friction_loss + stop_loss + p.stop_energy(cyl.x);
    let left = gas - e.load_work;
    let turnover = e.friction_loss.abs() + stop_loss.abs() + e.load_work.abs();
    println!(
        "gas work {gas:.4} J (by forces {:.4} J), load {:.4} J, kinetic {:.4} J, friction {:.4} J, stops {stop_loss:.4} J",
        e.pneumatic_work,
        e.load_work,
        cyl.kinetic_energy(),
        e.friction_loss
    );
    assert!(stop_loss > 0.0 && e.friction_loss > 0.0, "the run must hit the stops and slide");
    assert!((left - right).abs() < 0.01 * turnover, "{left} vs {right}");
    assert!((gas - e.pneumatic_work).abs() < 0.01 * e.pneumatic_work.abs().max(turnover));
}

#[test]
fn end_stops_hold_against_a_large_load() {
    let p = POLYTROPIC;
    for load in [-3000.0, 3000.0] {
        let mut cyl = Cylinder::new(p, 0.0);
        let open = Port { c: p.p_atm, zc: 2.7e7 };
        for k in 0..(1.0 / H) as usize {
            cyl.step(H, open, open, load);
            assert!(cyl.x <= p.stroke + STOP_YIELD + 1e-12 && cyl.x >= -STOP_YIELD - 1e-12, "x = {} at step {k}", cyl.x);
        }
        let limit = if load < 0.0 { p.stroke } else { 0.0 };
        assert!((cyl.x - limit).abs() <= STOP_YIELD + 1e-12, "load {load}: x = {}", cyl.x);
        assert!(cyl.v.abs() < 1e-6);
    }
}

#[test]
fn the_balanced_start_is_at_rest() {
    let variants = [
        (POLYTROPIC, 0.0),
        (CylinderParams { bore: 0.032, rod: 0.012, ..POLYTROPIC }, 0.0),
        (POLYTROPIC, 40.0),
        (CylinderParams { bore: 0.04, rod: 0.016, x0: 0.02, p_b0: 3e5, ..POLYTROPIC }, -25.0),
    ];
    for (p, load) in variants {
        let mut cyl = Cylinder::new(p, load);
        // Ports at the chamber pressures: nothing flows.
        let (a, b) = (Port { c: cyl.p_a, zc: 2.7e7 }, Port { c: cyl.p_b, zc: 2.7e7 });
        run(&mut cyl, 1.0, a, b, |_| load);
        assert!((cyl.x - p.x0).abs() < 1e-9 && cyl.v.abs() < 1e-9, "moved to {} at {}", cyl.x, cyl.v);
        assert!(cyl.f_pneumatic() - load < 1e-6);
    }
}

#[test]
fn a_near_ideal_source_sets_the_chamber_within_one_step_without_overshoot() {
    let p = POLYTROPIC;
    let mut cyl = Cylinder::new(p, 0.0);
    let c = 5.5e5;
    let start = cyl.p_a;
    let source = Port { c, zc: 1.0 };
    cyl.step(H, source, CLOSED_BY_IMPEDANCE, 0.0);
    assert!((cyl.p_a - c).abs() < 1e-6 * c, "{}", cyl.p_a);
    for _ in 0..200 {
        cyl.step(H, source, CLOSED_BY_IMPEDANCE, 0.0);
        // The piston moves and compresses, but the source holds the chamber.
        assert!(cyl.p_a >= start && cyl.p_a <= c * (1.0 + 1e-6), "{}", cyl.p_a);
    }
    // A draining source the other way, at Zc = 1 too.
    cyl.step(H, Port { c: 2e5, zc: 1.0 }, CLOSED_BY_IMPEDANCE, 0.0);
    assert!((cyl.p_a - 2e5).abs() < 1e-6 * 2e5);
}

// ----- the energy equation ---------------------------------------------------

const ENERGY: CylinderParams = CylinderParams::DEFAULT;
const CV: f64 = air::R / (air::KAPPA - 1.0);

#[test]
fn the_energy_model_balances_mass_and_energy_to_round_off() {
    let mut cyl = Cylinder::new(ENERGY, 0.0);
    let (m0, u0) = ([cyl.m_a, cyl.m_b], cyl.internal_energy());
    // Filling and venting through finite impedances while a load drives the piston.
    for k in 0..20000 {
        let t = k as f64 * H;
        let a = Port { c: 4e5 + 3e5 * (7.0 * t).sin(), zc: 2.7e7 };
        let b = Port { c: 4e5 - 2e5 * (5.0 * t).cos(), zc: 2.7e7 };
        cyl.step(H, a, b, 200.0 * (3.0 * t).sin());
    }
    let b = cyl.balance;
    let (m, u) = ([cyl.m_a, cyl.m_b], cyl.internal_energy());
    for k in 0..2 {
        assert_eq!(b.floor[k], 0.0);
        let mass_error = (m[k] - m0[k] - b.mass_in[k]).abs() / b.mass_in[k].abs().max(m0[k]);
        let turnover = b.enthalpy_in[k].abs() + b.work[k].abs() + b.heat[k].abs();
        let energy_error = (u[k] - u0[k] - (b.enthalpy_in[k] - b.work[k] + b.heat[k])).abs() / turnover;
        println!(
            "chamber {k}: mass {mass_error:.1e}, energy {energy_error:.1e} relative; heat {:.3} J, work {:.3} J",
            b.heat[k], b.work[k]
        );
        assert!(mass_error < 1e-9 && energy_error < 1e-9, "chamber {k}: {mass_error} {energy_error}");
        let p = if k == 0 { cyl.p_a } else { cyl.p_b };
        let v = if k == 0 { ENERGY.volume_a(cyl.x) } else { ENERGY.volume_b(cyl.x) };
        let t = if k == 0 { cyl.t_a } else { cyl.t_b };
        assert!((p * v / (m[k] * air::R * t) - 1.0).abs() < 1e-12, "p·V = m·R·T");
    }
    assert!(b.heat[0].abs() > 1e-3 && b.work[0].abs() > 1e-3, "the run exchanged heat and work");
}

#[test]
fn an_adiabatic_closed_chamber_follows_t_v_to_kappa_minus_one() {
    let params = CylinderParams { h_wall: 0.0, ..ENERGY };
    let mut cyl = Cylinder::new(params, 0.0);
    let invariant =
        |c: &Cylinder| (c.t_a * params.volume_a(c.x).powf(air::KAPPA - 1.0), c.t_b * params.volume_b(c.x).powf(air::KAPPA - 1.0));
    let before = invariant(&cyl);
    run(&mut cyl, 0.5, Port::CLOSED, Port::CLOSED, |t| 300.0 * (6.0 * t).sin());
    let after = invariant(&cyl);
    assert!((cyl.x - params.x0).abs() > 1e-3, "the piston moved");
    assert!((after.0 / before.0 - 1.0).abs() < 1e-12 && (after.1 / before.1 - 1.0).abs() < 1e-12, "{before:?} {after:?}");
}

#[test]
fn a_heated_closed_chamber_relaxes_to_the_wall_with_its_time_constant() {
    // Held still (end stop, large load), chamber A closed, hotter than the wall.
    let params = CylinderParams { t_wall: 330.0, x0: 0.0, ..ENERGY };
    let mut cyl = Cylinder::new(params, 0.0);
    let tau = cyl.m_a * CV / (params.h_wall * params.wall_area_a(0.0));
    let mut worst: f64 = 0.0;
    let mut t = 0.0;
    while t < 2.0 * tau {
        cyl.step(H, Port::CLOSED, Port::CLOSED, 5000.0);
        t += H;
        let expected = 330.0 + (air::T_DEFAULT - 330.0) * (-t / tau).exp();
        worst = worst.max((cyl.t_a - expected).abs());
    }
    println!("time constant {tau:.3} s, worst deviation {worst:.2e} K");
    assert!(cyl.x <= 0.0 && cyl.x >= -STOP_YIELD, "held at the stop, so the volume stays");
    assert!(worst < 0.05, "{worst} K off the exponential");
    assert!(tau > 0.1 && tau < 2.0, "the wall's time constant is of the order DESIGN gives (about 0.6 s): {tau}");
}

#[test]
fn the_wall_exchange_exponential_matches_exp_to_rounding() {
    for k in -1000..=1000 {
        let x = k as f64 * 0.999e-6;
        let (fast, exact) = (cylinder::exp_small(x), x.exp());
        assert!((fast - exact).abs() <= f64::EPSILON * exact, "e^{x}: {fast} against {exact}");
    }
    for x in [-0.5, 1e-3, -2.0] {
        assert_eq!(cylinder::exp_small(x), x.exp());
    }
}

#[test]
fn the_volume_ratio_power_matches_powf_to_rounding() {
    for n in [1.0, 1.2, 1.4, 1.67] {
        for k in -1000..=1000 {
            let r = 1.0 + k as f64 * 0.999e-6;
            let (fast, exact) = (cylinder::ratio_power(r, n), r.powf(n));
            assert!((fast - exact).abs() <= 2.0 * f64::EPSILON * exact, "{r}^{n}: {fast} against {exact}");
        }
        assert_eq!(cylinder::ratio_power(1.5, n), 1.5f64.powf(n));
    }
}

#[test]
fn the_port_exchange_exponential_matches_expm1_to_rounding() {
    let mut worst: f64 = 0.0;
    for k in -100_000..=100_000 {
        let x = k as f64 * 0.4999e-6;
        let (fast, exact) = (cylinder::exp_m1_small(x), x.exp_m1());
        if x != 0.0 {
            worst = worst.max(((fast - exact) / exact).abs());
        }
        assert!((fast - exact).abs() <= 2.0 * f64::EPSILON * exact.abs(), "e^{x} − 1: {fast} against {exact}");
    }
    println!("worst relative difference {worst:e}");
    for x in [-0.5, 0.05, -0.05, -2.0, 0.0] {
        assert_eq!(cylinder::exp_m1_small(x), x.exp_m1());
    }
}
