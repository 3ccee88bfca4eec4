//! The plant's pneumatic poles (ω_p, ζ_p), which PZ cancels (DESIGN §3.4).
//!
//! - [`lumped_poles`]: the air-spring formula at mid-stroke,
//!   ω_p² = (n/M)·(p_A·A_A²/V_A + p_B·A_B²/V_B), V including the tube, n = κ
//!   with the energy equation and α with the polytropic model, and
//!   ζ_p = b/(2·sqrt(k_air·M)) from viscous friction alone.
//! - [`fitted_poles`]: a second-order fit to the simulated linear response
//!   of the cylinder on its distributed tubes, valves closed. The piston is
//!   shaken by a small force and X/F measured around the lowest resonance.
//!   Coulomb friction is left out, since it has no linear response; the
//!   fit sees viscous friction, the tube's compliance, inertance and
//!   resistance. This is what the PZ design uses: for the 3.0 m tube the
//!   loaded tube mode sits close to ω_p and the lumped formula misplaces it.

use nalgebra::{Complex, Matrix2, Matrix3, Vector2, Vector3};
use std::f64::consts::PI;

use cylinder::{Cylinder, CylinderParams, Port, ThermalModel};
use tube::{End, Tube, TubeParams};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantPoles {
    /// Natural frequency [rad/s].
    pub omega: f64,
    pub zeta: f64,
}

/// Where the plant is linearized: piston position and chamber pressures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    pub x: f64,
    pub p_a: f64,
    pub p_b: f64,
}

impl OperatingPoint {
    /// Mid-stroke at the start pressures: p_b0, and p_a from the force balance.
    pub fn initial(cyl: &CylinderParams) -> Self {
        let p_b = cyl.p_b0;
        OperatingPoint { x: cyl.stroke / 2.0, p_a: (p_b * cyl.area_b() + cyl.p_atm * cyl.area_rod()) / cyl.area_a(), p_b }
    }
}

/// The lumped air-spring poles at mid-stroke, with `tube_volume` added to
/// each chamber.
pub fn lumped_poles(cyl: &CylinderParams, tube_volume: f64) -> PlantPoles {
    lumped_poles_at(cyl, tube_volume, OperatingPoint::initial(cyl))
}

/// The lumped air-spring poles at an operating point.
pub fn lumped_poles_at(cyl: &CylinderParams, tube_volume: f64, op: OperatingPoint) -> PlantPoles {
    let OperatingPoint { x, p_a, p_b } = op;
    let (v_a, v_b) = (cyl.volume_a(x) + tube_volume, cyl.volume_b(x) + tube_volume);
    // The pneumatic mode is far faster than the wall's thermal time constant:
    // adiabatic (κ) with the energy equation, α with the polytropic model.
    let n = match cyl.thermal_model {
        ThermalModel::Energy => air::KAPPA,
        ThermalModel::Polytropic => cyl.alpha,
    };
    let k_air = n * (p_a * cyl.area_a().powi(2) / v_a + p_b * cyl.area_b().powi(2) / v_b);
    PlantPoles { omega: (k_air / cyl.mass).sqrt(), zeta: cyl.b_viscous / (2.0 * (k_air * cyl.mass).sqrt()) }
}

/// Least-squares fit of H(iω) = g/(ω_p² − ω² + 2i·ζ·ω_p·ω) to samples of a
/// response, through 1/H, whose real part b − a·ω² and imaginary part c·ω
/// are linear in a = 1/g, b = ω_p²/g, c = 2ζω_p/g. Returns the poles and g.
pub fn fit_second_order(omegas: &[f64], response: &[Complex<f64>]) -> (PlantPoles, f64) {
    let mut normal = Matrix2::zeros();
    let mut rhs = Vector2::zeros();
    let (mut cc, mut cr) = (0.0, 0.0);
    for (&w, h) in omegas.iter().zip(response) {
        let inv = h.inv();
        let row = Vector2::new(-w * w, 1.0);
        normal += row * row.transpose();
        rhs += row * inv.re;
        cc += w * w;
        cr += w * inv.im;
    }
    let ab = normal.lu().solve(&rhs).expect("at least two frequencies");
    let (a, b, c) = (ab[0], ab[1], cr / cc);
    let omega = (b / a).sqrt();
    (PlantPoles { omega, zeta: c / (2.0 * a * omega) }, 1.0 / a)
}

/// Simulation step of the identification runs [s].
const H: f64 = 2e-4;

/// X/F of the piston at `freq` [Hz] for a force pushing extension about the
/// operating point (held there by a constant load), with both valves
/// closed, the tubes' valve ends closed, no Coulomb friction and the parts
/// coupled as a Jacobi master with lag compensation would.
pub fn rig_response(cyl: &CylinderParams, tube: &TubeParams, op: OperatingPoint, freq: f64) -> Complex<f64> {
    let params = CylinderParams { f_coulomb: 0.0, x0: op.x, p_a0: op.p_a, p_b0: op.p_b, ..*cyl };
    let mut piston = Cylinder::new(params, 0.0);
    let hold = piston.f_pneumatic();
    let mut tubes = [Tube::new(*tube, piston.p_a), Tube::new(*tube, piston.p_b)];
    let zc = tube.zc();
    let w = 2.0 * PI * freq;
    let force = 1.0;
    let settle = 1.0;
    let periods = (0.5 * freq).ceil().max(3.0);
    let steps = ((settle + periods / freq) / H).round() as usize;
    let mut normal = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for k in 0..steps {
        let t = k as f64 * H;
        let waves = [tubes[0].waves()[1], tubes[1].waves()[1]];
        let flows = piston.port_flows();
        for (side, tube) in tubes.iter_mut().enumerate() {
            let p = if side == 0 { piston.p_a } else { piston.p_b };
            tube.step(t, H, End::UNCONNECTED, End { p, mdot: flows[side] });
        }
        piston.step(H, Port { c: waves[0], zc }, Port { c: waves[1], zc }, hold - force * (w * t).sin());
        let t_end = t + H;
        if t_end > settle {
            let basis = Vector3::new((w * t_end).sin(), (w * t_end).cos(), 1.0);
            normal += basis * basis.transpose();
            rhs += basis * piston.x;
        }
    }
    let x = normal.lu().solve(&rhs).expect("enough samples");
    // x = X·sin(ωt + φ): sine part X·cos φ, cosine part X·sin φ.
    Complex::new(x[0], x[1]) / force
}

/// (ω_p, ζ_p) fitted to the simulated response around its lowest
/// resonance, at the start's operating point.
pub fn fitted_poles(cyl: &CylinderParams, tube: &TubeParams) -> PlantPoles {
    fitted_poles_at(cyl, tube, OperatingPoint::initial(cyl))
}

/// (ω_p, ζ_p) fitted at an operating point.
pub fn fitted_poles_at(cyl: &CylinderParams, tube: &TubeParams, op: OperatingPoint) -> PlantPoles {
    let guess = lumped_poles_at(cyl, tube.volume(), op).omega / (2.0 * PI);
    let coarse: Vec<f64> = (0..16).map(|k| guess * (0.4 + 0.08 * k as f64)).collect();
    let peak = coarse
        .iter()
        .map(|&f| (f, rig_response(cyl, tube, op, f).norm()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(f, _)| f)
        .unwrap();
    let freqs: Vec<f64> = (0..9).map(|k| peak * (0.75 + 0.05 * k as f64)).collect();
    let response: Vec<_> = freqs.iter().map(|&f| rig_response(cyl, tube, op, f)).collect();
    let omegas: Vec<f64> = freqs.iter().map(|f| 2.0 * PI * f).collect();
    fit_second_order(&omegas, &response).0
}

/// Poles to four significant digits, which is what the fit can claim.
pub fn rounded(fit: PlantPoles) -> PlantPoles {
    let round = |x: f64| {
        let scale = 10f64.powi(3 - x.abs().log10().floor() as i32);
        (x * scale).round() / scale
    };
    PlantPoles { omega: round(fit.omega), zeta: round(fit.zeta) }
}
