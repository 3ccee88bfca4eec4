//! The plant-pole functions against a hand calculation and a known
//! second-order system, and the controller's defaults against the fit.

use controller::ControllerParams;
use nalgebra::Complex;
use rig::plant::{fit_second_order, fitted_poles, lumped_poles};
use std::f64::consts::PI;

#[test]
fn lumped_poles_match_a_hand_calculation() {
    let c = cylinder::CylinderParams { thermal_model: cylinder::ThermalModel::Polytropic, ..cylinder::CylinderParams::DEFAULT };
    let tube_volume = std::f64::consts::PI * 0.002f64.powi(2) * 0.55;
    // By hand: A_A = π·0.0125² = 4.9087e-4 m², A_B = A_A − π·0.005² = 4.1233e-4 m²;
    // mid-stroke V_A = 5e-6 + A_A·0.05 + V_t, V_B = 5e-6 + A_B·0.05 + V_t;
    // p_B = 401325 Pa, p_A = (p_B·A_B + p_atm·A_rod)/A_A.
    let (aa, ab, ar) = (4.908739e-4, 4.123340e-4, 7.853982e-5);
    let (va, vb) = (5e-6 + aa * 0.05 + tube_volume, 5e-6 + ab * 0.05 + tube_volume);
    let pb = 401325.0;
    let pa = (pb * ab + 101325.0 * ar) / aa;
    let k = 1.2 * (pa * aa * aa / va + pb * ab * ab / vb);
    let poles = lumped_poles(&c, tube_volume);
    assert!((poles.omega / (k / 0.5f64).sqrt() - 1.0).abs() < 1e-5, "{}", poles.omega);
    assert!((poles.zeta / (20.0 / (2.0 * (k * 0.5).sqrt())) - 1.0).abs() < 1e-5);
    // DESIGN §4: about 16 Hz with 0.55 m tubes, 12 Hz with 3.0 m.
    assert!((poles.omega / (2.0 * PI) - 16.4).abs() < 0.5);
    let long = lumped_poles(&c, tube_volume * 3.0 / 0.55);
    assert!((long.omega / (2.0 * PI) - 12.0).abs() < 0.5);
    // With the energy equation the mode is adiabatic: κ instead of α.
    let adiabatic = lumped_poles(&cylinder::CylinderParams::DEFAULT, tube_volume);
    assert!((adiabatic.omega / poles.omega - (1.4f64 / 1.2).sqrt()).abs() < 1e-9);
}

#[test]
fn the_fit_recovers_a_known_second_order_system() {
    let (wn, zeta, g) = (87.0, 0.23, 3.1e-4);
    let omegas: Vec<f64> = (0..12).map(|k| wn * (0.6 + 0.07 * k as f64)).collect();
    let response: Vec<_> =
        omegas.iter().map(|&w| Complex::new(g, 0.0) / Complex::new(wn * wn - w * w, 2.0 * zeta * wn * w)).collect();
    let (poles, gain) = fit_second_order(&omegas, &response);
    assert!((poles.omega / wn - 1.0).abs() < 1e-9 && (poles.zeta / zeta - 1.0).abs() < 1e-9 && (gain / g - 1.0).abs() < 1e-9);
}

#[test]
fn the_controller_defaults_are_the_short_rigs_tuned_poles() {
    let tuned = rig::variants::Variant::Short.poles();
    assert_eq!((tuned.omega, tuned.zeta), (ControllerParams::DEFAULT.omega_p, ControllerParams::DEFAULT.zeta_p));
}

#[test]
fn a_cylinder_on_very_short_tubes_fits_as_the_lumped_air_spring() {
    let tube = tube::TubeParams::DEFAULT;
    // A cylinder on very short tubes is the lumped air spring.
    let stub = tube::TubeParams { length: 0.02, n_segments: 2, ..tube };
    let (fit, lumped) = (
        fitted_poles(&cylinder::CylinderParams::DEFAULT, &stub),
        lumped_poles(&cylinder::CylinderParams::DEFAULT, stub.volume()),
    );
    println!("stub tube: fitted {:.2} rad/s ζ {:.3}, lumped {:.2} rad/s ζ {:.3}", fit.omega, fit.zeta, lumped.omega, lumped.zeta);
    assert!((fit.omega / lumped.omega - 1.0).abs() < 0.03);
}
