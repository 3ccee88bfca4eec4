//! The tube against independent formulas: wave delay, the lossless
//! blocked-end gain, the quarter-wave resonance, Bergh–Tijdeman, Hagen–
//! Poiseuille and the mass balance. The tube is driven as a Jacobi master
//! would: each end's report at t_k was computed from the wave of t_(k−1).

use nalgebra::{Complex, Matrix3, Vector3};
use std::f64::consts::PI;
use tube::{End, Friction, Tube, TubeModel, TubeParams};

const P0: f64 = 4.0e5;
const H: f64 = 2e-4;

fn params(length: f64, model: TubeModel) -> TubeParams {
    TubeParams { length, model, ..TubeParams::DEFAULT }
}

/// An ideal pressure source seen through the port equation.
fn source(p: f64, c: f64, zc: f64) -> End {
    End { p, mdot: (p - c) / zc }
}

/// Runs `steps` steps with a pressure source p_a(t) at end a and, if given,
/// p_b(t) at end b (else b is closed). Calls `record(t, tube, a_end)` after
/// each step.
fn drive(
    tube: &mut Tube,
    steps: usize,
    p_a: impl Fn(f64) -> f64,
    p_b: Option<&dyn Fn(f64) -> f64>,
    mut record: impl FnMut(f64, &Tube, End, End),
) {
    let zc = tube.zc();
    // What each source saw during its last step: the waves of one step back.
    let mut seen = tube.waves();
    for k in 0..steps {
        let t = k as f64 * H;
        let a = source(p_a(t), seen[0], zc);
        let b = match p_b {
            Some(f) => source(f(t), seen[1], zc),
            None => End::UNCONNECTED,
        };
        seen = tube.waves();
        assert!(tube.step(t, H, a, b).is_none());
        record(t + H, tube, a, b);
    }
}

#[test]
fn a_pressure_step_reaches_the_blocked_end_after_l_over_c() {
    for (length, model) in [(0.55, TubeModel::Distributed), (3.0, TubeModel::Distributed), (3.0, TubeModel::DelayAttenuation)] {
        let p = params(length, model);
        let mut tube = Tube::new(p, P0);
        let dp = 1e4;
        let mut arrival = None;
        drive(
            &mut tube,
            (3.0 * p.delay() / H) as usize,
            |t| if t > 0.0 { P0 + dp } else { P0 },
            None,
            |t, tube, _, _| {
                // At a closed end the pressure is the arriving wave; it doubles the step.
                if arrival.is_none() && tube.waves()[1] > P0 + dp {
                    arrival = Some(t);
                }
            },
        );
        let arrival = arrival.expect("the step never arrived");
        println!("L = {length} m, {model:?}: arrival {arrival:.5} s, L/c = {:.5} s", p.delay());
        assert!((arrival - p.delay()).abs() <= H, "arrival {arrival} vs L/c {}", p.delay());
    }
}

/// Amplitude ratio |p_b|/|p_a| at a closed end b for a sinusoidal source at a,
/// by a least-squares fit over whole periods after the transient.
fn blocked_gain(length: f64, model: TubeModel, f: f64) -> f64 {
    end_gain(params(length, model), 0.0, f)
}

fn blocked_gain_with(p: TubeParams, f: f64) -> f64 {
    end_gain(p, 0.0, f)
}

/// |p_b|/|p_a| for a sinusoidal source at a, with end b closed
/// (`volume` = 0) or loaded by a closed volume [m³] of air.
fn end_gain(p: TubeParams, volume: f64, f: f64) -> f64 {
    let mut tube = Tube::new(p, P0);
    let zc = tube.zc();
    let compliance = volume / p.sound_speed().powi(2);
    let mut p_volume = P0;
    let amplitude = 1000.0;
    let w = 2.0 * PI * f;
    let settle = 2.5;
    let periods = (0.5 * f).ceil().max(4.0);
    let end = settle + periods / f;
    let ramp = |t: f64| if t < 0.2 { 0.5 * (1.0 - (PI * t / 0.2).cos()) } else { 1.0 };
    let mut normal = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    let mut seen = tube.waves();
    for k in 0..(end / H) as usize {
        let t = k as f64 * H;
        let a = source(P0 + amplitude * ramp(t) * (w * t).sin(), seen[0], zc);
        let b = if volume > 0.0 { source(p_volume, seen[1], zc) } else { End::UNCONNECTED };
        // The volume reports with the wave of its last step, then charges
        // through the port exactly over the next one with the current wave.
        let now = tube.waves();
        if volume > 0.0 {
            p_volume = now[1] + (p_volume - now[1]) * (-H / (zc * compliance)).exp();
        }
        seen = now;
        tube.step(t, H, a, b);
        let t = t + H;
        if t > settle {
            let basis = Vector3::new((w * t).cos(), (w * t).sin(), 1.0);
            normal += basis * basis.transpose();
            rhs += basis * tube.waves()[1];
        }
    }
    let x = normal.lu().solve(&rhs).unwrap();
    // The source's value at t_k enters at t_k − h once the lag is taken off,
    // so its phase is that of the sine; only the amplitude matters here.
    (x[0] * x[0] + x[1] * x[1]).sqrt() / amplitude
}

#[test]
fn low_frequency_gain_matches_the_lossless_line() {
    for length in [0.55, 3.0] {
        let p = params(length, TubeModel::Distributed);
        let f1 = p.sound_speed() / (4.0 * length);
        for ratio in [0.1, 0.25, 0.4] {
            let f = ratio * f1;
            let gain = blocked_gain(length, TubeModel::Distributed, f);
            let lossless = 1.0 / (2.0 * PI * f * p.delay()).cos();
            println!("L = {length}: f = {f:.1} Hz gain {gain:.4}, 1/cos = {lossless:.4}");
            assert!((gain / lossless - 1.0).abs() < 0.05, "L = {length}, f = {f}: {gain} vs {lossless}");
        }
    }
}

#[test]
fn first_resonance_is_the_quarter_wave_mode() {
    // Model 6 as the thesis writes it: steady laminar friction.
    for length in [0.55, 3.0] {
        let p = TubeParams { friction: Friction::Steady, ..params(length, TubeModel::Distributed) };
        let mut tube = Tube::new(p, P0);
        // Ring the line with a step and time its zero crossings at the closed end.
        let mut samples = Vec::new();
        drive(
            &mut tube,
            (12.0 * 4.0 * p.delay() / H) as usize,
            |t| if t > 0.0 { P0 + 1e3 } else { P0 },
            None,
            |t, tube, _, _| {
                samples.push((t, tube.waves()[1] - (P0 + 1e3)));
            },
        );
        let crossings: Vec<f64> = samples
            .windows(2)
            .filter(|w| w[0].1 < 0.0 && w[1].1 >= 0.0)
            .map(|w| w[0].0 + (w[1].0 - w[0].0) * (-w[0].1) / (w[1].1 - w[0].1))
            .collect();
        let periods = crossings.len() - 1;
        let f = periods as f64 / (crossings[periods] - crossings[0]);
        let expected = p.sound_speed() / (4.0 * length);
        println!("L = {length}: first mode {f:.2} Hz, c/(4L) = {expected:.2} Hz");
        assert!((f / expected - 1.0).abs() < 0.03, "{f} vs {expected}");
    }
}

// ----- Bergh–Tijdeman ------------------------------------------------------

type C64 = Complex<f64>;

/// Bessel function J_n of a complex argument, by its power series (fine for
/// |z| below about 60 in double precision).
fn bessel_j(n: u32, z: C64) -> C64 {
    let half = z / 2.0;
    let mut term = half.powu(n) / (1..=n).map(|k| k as f64).product::<f64>();
    let mut sum = term;
    let q = -(half * half);
    for k in 1..400 {
        term *= q / ((k * (k + n)) as f64);
        sum += term;
        if term.norm() < 1e-17 * sum.norm() {
            break;
        }
    }
    sum
}

/// Bergh & Tijdeman (1965) for one tube with no end volume:
/// p_L/p_0 = 1/cosh(φL), φ = (ω/a)·sqrt(J0(α)/J2(α))·sqrt(γ/n),
/// α = i^(3/2)·R·sqrt(ρω/μ), n = [1 + (γ−1)/γ·J2(α√Pr)/J0(α√Pr)]^(−1).
fn bergh_tijdeman(p: &TubeParams, f: f64) -> f64 {
    let (gamma, prandtl): (f64, f64) = (air::KAPPA, 0.71);
    let w = 2.0 * PI * f;
    let rho = P0 / (air::R * p.temperature);
    let i32 = C64::new(0.0, 1.0).powf(1.5);
    let alpha = i32 * (p.diameter / 2.0) * (rho * w / p.mu).sqrt();
    let a_t = alpha * prandtl.sqrt();
    let n = (C64::new(1.0, 0.0) + (gamma - 1.0) / gamma * bessel_j(2, a_t) / bessel_j(0, a_t)).inv();
    let phi = (w / p.sound_speed()) * (bessel_j(0, alpha) / bessel_j(2, alpha)).sqrt() * (gamma / n).sqrt();
    (phi * p.length).cosh().inv().norm()
}

/// The frequency of the largest value of `gain` in [lo, hi], by a grid and
/// a parabola through the best three points.
fn peak(lo: f64, hi: f64, points: usize, gain: impl Fn(f64) -> f64) -> (f64, f64) {
    let fs: Vec<f64> = (0..points).map(|k| lo + (hi - lo) * k as f64 / (points - 1) as f64).collect();
    let gs: Vec<f64> = fs.iter().map(|&f| gain(f)).collect();
    let k = (1..points - 1).max_by(|&a, &b| gs[a].total_cmp(&gs[b])).unwrap();
    let (g0, g1, g2) = (gs[k - 1], gs[k], gs[k + 1]);
    let shift = 0.5 * (g0 - g2) / (g0 - 2.0 * g1 + g2);
    (fs[k] + shift * (fs[1] - fs[0]), g1)
}

/// The exact blocked-end response of the line p_L/p_0 = 1/cosh(ΓL), with
/// Γ² = (iω/c)²·Z/(iωρ) and Z the friction impedance per unit length and
/// mean velocity: 8μ/R² + iωρ for steady friction, Womersley's exact one
/// for frequency-dependent friction.
fn exact_line(p: &TubeParams, f: f64) -> f64 {
    let w = 2.0 * PI * f;
    let rho = P0 / (air::R * p.temperature);
    let iw = C64::new(0.0, w);
    let radius2 = (p.diameter / 2.0).powi(2);
    let unit = p.mu / radius2;
    let z = match p.friction {
        Friction::Steady => iw * rho + 8.0 * unit,
        Friction::FrequencyDependent => {
            let omega_hat = w * radius2 * rho / p.mu;
            (C64::new(8.0, omega_hat) + tube::womersley::unsteady_impedance(omega_hat)) * unit
        }
    };
    let gamma = (iw / p.sound_speed()) * (z / (iw * rho)).sqrt();
    (gamma * p.length).cosh().inv().norm()
}

#[test]
fn blocked_end_response_matches_the_exact_line_for_either_friction() {
    for friction in [Friction::Steady, Friction::FrequencyDependent] {
        for length in [0.55, 3.0] {
            let p = TubeParams { friction, ..params(length, TubeModel::Distributed) };
            let f1 = p.sound_speed() / (4.0 * length);
            for mode in [1.0, 3.0] {
                let (f_exact, g_exact) = peak(0.85 * mode * f1, 1.05 * mode * f1, 800, |f| exact_line(&p, f));
                let (f_sim, g_sim) = peak(f_exact * 0.985, f_exact * 1.015, 13, |f| blocked_gain_with(p, f));
                println!("{friction:?}, L = {length} m, mode {mode}: model 0 {f_sim:.2} Hz gain {g_sim:.1}; exact line {f_exact:.2} Hz gain {g_exact:.1}");
                assert!((f_sim / f_exact - 1.0).abs() < 0.01, "resonance {f_sim} vs {f_exact}");
                // The peak heights of modes this lightly damped (Q up to 160)
                // also carry the small numerical damping of interpolating the
                // coupling history at the communication rate.
                assert!((g_sim / g_exact - 1.0).abs() < 0.3, "peak gain {g_sim} vs {g_exact}");
            }
            for ratio in [0.2, 0.5, 0.7, 1.3, 1.6, 2.0, 2.3, 3.7] {
                let f = ratio * f1;
                let (sim, exact) = (blocked_gain_with(p, f), exact_line(&p, f));
                assert!((sim / exact - 1.0).abs() < 0.02, "{friction:?}, L = {length}, f = {f}: {sim} vs {exact}");
            }
        }
    }
}

#[test]
fn blocked_end_response_against_bergh_tijdeman() {
    for length in [0.55, 3.0] {
        // Bergh–Tijdeman includes heat transfer to the wall.
        let p = TubeParams { heat_transfer: true, ..params(length, TubeModel::Distributed) };
        let f1 = p.sound_speed() / (4.0 * length);
        let mut modes = Vec::new();
        for mode in [1.0, 3.0] {
            let (f_bt, g_bt) = peak(0.8 * mode * f1, 1.1 * mode * f1, 600, |f| bergh_tijdeman(&p, f));
            let (f_sim, g_sim) = peak(f_bt * 0.97, f_bt * 1.06, 19, |f| blocked_gain_with(p, f));
            println!(
                "L = {length} m, mode {mode}: model 0 {f_sim:.2} Hz gain {g_sim:.2}; Bergh–Tijdeman {f_bt:.2} Hz gain {g_bt:.2} \
                 (frequency {:+.1} %, peak ratio {:.2})",
                100.0 * (f_sim / f_bt - 1.0),
                g_sim / g_bt
            );
            assert!((f_sim / f_bt - 1.0).abs() < 0.05, "resonance {f_sim} vs {f_bt}");
            modes.push(f_bt);
        }
        for k in 1..=26 {
            let f = 0.15 * k as f64 * f1;
            if modes.iter().any(|m| (f / m - 1.0).abs() < 0.2) {
                continue;
            }
            let (sim, bt) = (blocked_gain_with(p, f), bergh_tijdeman(&p, f));
            println!(
                "L = {length} m, {f:.1} Hz ({:.2}·c/4L): model 0 {sim:.3}, Bergh–Tijdeman {bt:.3}, ratio {:.3}",
                0.15 * k as f64,
                sim / bt
            );
            assert!((sim / bt - 1.0).abs() < 0.10, "L = {length}, f = {f}: {sim} vs {bt}");
        }
    }
}

#[test]
fn bergh_tijdeman_reduces_to_the_lossless_line_for_a_wide_tube() {
    // Shear wave number about 40: boundary layers are thin, so the response
    // is that of the lossless line within a percent.
    let p = TubeParams { diameter: 0.01, ..params(0.55, TubeModel::Distributed) };
    let f = 40.0;
    let lossless = 1.0 / (2.0 * PI * f * p.delay()).cos();
    let bt = bergh_tijdeman(&p, f);
    assert!((bt / lossless - 1.0).abs() < 0.01, "{bt} vs {lossless}");
}

// ----- steady flow and mass -------------------------------------------------

fn steady_flow(model: TubeModel, dp: f64) -> (f64, TubeParams) {
    steady_flow_with(params(0.55, model), dp)
}

fn steady_flow_with(p: TubeParams, dp: f64) -> (f64, TubeParams) {
    let mut tube = Tube::new(p, P0);
    let (hi, lo) = (P0 + dp / 2.0, P0 - dp / 2.0);
    let steps = (4.0 / H) as usize;
    let mut flow = 0.0;
    let mut n = 0;
    drive(
        &mut tube,
        steps,
        |_| hi,
        Some(&|_| lo),
        |t, _, a, _| {
            if t > 3.9 {
                flow += a.mdot;
                n += 1;
            }
        },
    );
    (flow / n as f64, p)
}

#[test]
fn steady_laminar_flow_matches_hagen_poiseuille() {
    let dp = 2000.0;
    for friction in [Friction::Steady, Friction::FrequencyDependent] {
        let (flow, p) = steady_flow_with(TubeParams { friction, ..params(0.55, TubeModel::Distributed) }, dp);
        let expected = dp / p.resistance(P0);
        println!("model 0, {friction:?}: {flow:.4e} kg/s, Hagen–Poiseuille {expected:.4e} kg/s");
        assert!((flow / expected - 1.0).abs() < 0.03);
    }
}

#[test]
fn delay_model_drops_half_of_hagen_poiseuille() {
    let dp = 2000.0;
    let (flow, p) = steady_flow(TubeModel::DelayAttenuation, dp);
    // Half the drop for the same flow: twice the flow for the same drop.
    let expected = 2.0 * dp / p.resistance(P0);
    println!("model 1: {flow:.4e} kg/s, 2 × Hagen–Poiseuille {expected:.4e} kg/s");
    assert!((flow / expected - 1.0).abs() < 0.03);
}

#[test]
fn mass_inventory_is_absolute_and_balances_the_end_flows() {
    for model in [TubeModel::Distributed, TubeModel::DelayAttenuation, TubeModel::Lumped] {
        for length in [0.55, 3.0] {
            let p = params(length, model);
            let mut tube = Tube::new(p, P0);
            let m0 = tube.mass();
            assert!((m0 / (P0 * p.volume() / (air::R * p.temperature)) - 1.0).abs() < 1e-12);
            let mut inflow = 0.0;
            let charge = |t: f64| P0 + 2e5 * (t / 0.3).min(1.0) + 2e4 * (40.0 * t).sin();
            let other = |t: f64| P0 + 1e5 * (t / 0.5).min(1.0);
            drive(&mut tube, (0.6 / H) as usize, charge, Some(&other), |_, _, a, b| {
                inflow += (a.mdot + b.mdot) * H;
            });
            let change = tube.mass() - m0;
            println!("{model:?}, L = {length}: Δm = {change:.6e} kg, ∫inflow = {inflow:.6e} kg");
            assert!(inflow > 1e-6, "the test must charge the tube: {inflow}");
            assert!((change - inflow).abs() <= 1e-6 * inflow, "{change} vs {inflow}");
        }
    }
}

#[test]
fn heat_transfer_makes_slow_charging_isothermal() {
    for length in [0.55, 3.0] {
        let p = TubeParams { heat_transfer: true, ..params(length, TubeModel::Distributed) };
        let mut tube = Tube::new(p, P0);
        let m0 = tube.mass();
        let dp = 1e5;
        let mut inflow = 0.0;
        let ramp = |t: f64| P0 + dp * (t / 0.05).min(1.0);
        drive(&mut tube, (4.0 / H) as usize, ramp, Some(&ramp), |_, _, a, b| inflow += (a.mdot + b.mdot) * H);
        let isothermal = p.volume() * dp / (air::R * p.temperature);
        println!("heat transfer, L = {length}: delivered {inflow:.4e} kg, V·Δp/(R·T) = {isothermal:.4e} kg");
        assert!((inflow / isothermal - 1.0).abs() < 0.02, "{inflow} vs {isothermal}");
        assert!((tube.mass() - m0 - inflow).abs() <= 1e-9 * inflow, "the inventory still balances");
    }
}

#[test]
fn charging_both_ends_stores_the_lines_compliance() {
    for model in [TubeModel::Distributed, TubeModel::DelayAttenuation, TubeModel::Lumped] {
        for length in [0.55, 3.0] {
            let p = params(length, model);
            let mut tube = Tube::new(p, P0);
            let dp = 1e5;
            let mut inflow = 0.0;
            let ramp = |t: f64| P0 + dp * (t / 0.05).min(1.0);
            drive(&mut tube, (3.0 / H) as usize, ramp, Some(&ramp), |_, _, a, b| inflow += (a.mdot + b.mdot) * H);
            let expected = p.compliance() * dp;
            println!("{model:?}, L = {length}: delivered {inflow:.4e} kg, A·L/c²·Δp = {expected:.4e} kg");
            assert!((inflow / expected - 1.0).abs() < 0.02, "{inflow} vs {expected}");
        }
    }
}

#[test]
fn lumped_model_has_its_designed_blocked_and_loaded_modes() {
    // Chamber A at mid-stroke: 5 cm³ dead volume plus A_A·50 mm.
    let chamber = 5e-6 + PI * 0.0125f64.powi(2) * 0.05;
    for (length, design_loaded) in [(0.55, 46.0), (3.0, 17.0)] {
        let p = params(length, TubeModel::Lumped);
        let mut tube = Tube::new(p, P0);
        tube.step(0.0, H, End::UNCONNECTED, End::UNCONNECTED);
        let design = *tube.lumped_design().unwrap();
        let (f_blocked, zeta) = design.blocked_mode();
        let (f_loaded, _) = design.first_mode(chamber / p.sound_speed().powi(2));
        let blocked = peak(0.97 * f_blocked, 1.03 * f_blocked, 13, |f| end_gain(p, 0.0, f)).0;
        let loaded = peak(0.85 * f_loaded, 1.15 * f_loaded, 13, |f| end_gain(p, chamber, f)).0;
        println!(
            "L = {length} m, model 2: blocked {blocked:.2} Hz (design {f_blocked:.2} Hz, c/4L = {:.2} Hz, ζ {zeta:.4}); \
             loaded by {:.1} cm³ {loaded:.2} Hz (design {f_loaded:.2} Hz; DESIGN §3.2 says about {design_loaded} Hz)",
            p.sound_speed() / (4.0 * length),
            chamber * 1e6
        );
        assert!((f_blocked / (p.sound_speed() / (4.0 * length)) - 1.0).abs() < 0.01, "the network is tuned to c/4L");
        assert!((blocked / f_blocked - 1.0).abs() < 0.01, "{blocked} vs {f_blocked}");
        assert!((loaded / f_loaded - 1.0).abs() < 0.03, "{loaded} vs {f_loaded}");
        let rho = P0 / (air::R * p.temperature);
        assert!((zeta / (p.friction() * length / (PI * rho * p.sound_speed())) - 1.0).abs() < 0.03, "ζ {zeta}");
    }
}
