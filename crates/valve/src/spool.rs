//! Spool dynamics, thesis eq. 2.5: m_s·ẍ + b_s·ẋ + k_s·x = K_f·i, held to
//! [0, x_max] by end stops. The current is held over a step, so the linear
//! motion is integrated exactly (zero-order hold, matrix exponential); an end
//! stop then clamps the position and stops the spool (an inelastic stop).

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpoolParams {
    pub mass: f64,
    pub stiffness: f64,
    pub damping: f64,
    /// Force per ampere K_f [N/A].
    pub force_gain: f64,
    pub x_max: f64,
}

/// Exact one-step map for a step h: [x, v]' = Φ·[x, v] + Γ·i.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
struct Transition {
    h: f64,
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Spool {
    pub x: f64,
    pub v: f64,
    transition: Transition,
}

impl SpoolParams {
    /// Where a current holds the spool at rest.
    pub fn equilibrium(&self, current: f64) -> f64 {
        (self.force_gain * current / self.stiffness).clamp(0.0, self.x_max)
    }

    pub fn natural_frequency(&self) -> f64 {
        (self.stiffness / self.mass).sqrt()
    }

    fn transition(&self, h: f64) -> Transition {
        let (m, k, b) = (self.mass, self.stiffness, self.damping);
        #[rustfmt::skip]
        let augmented = Matrix3::new(
            0.0,     1.0,    0.0,
            -k / m, -b / m,  self.force_gain / m,
            0.0,     0.0,    0.0,
        ) * h;
        let e = augmented.exp();
        Transition { h, phi: [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]], gamma: [e[(0, 2)], e[(1, 2)]] }
    }
}

impl Spool {
    pub fn at_rest(params: &SpoolParams, current: f64) -> Self {
        Spool { x: params.equilibrium(current), v: 0.0, transition: Transition::default() }
    }

    /// Advances by h with the current held.
    pub fn step(&mut self, params: &SpoolParams, current: f64, h: f64) {
        if self.transition.h != h {
            self.transition = params.transition(h);
        }
        let Transition { phi, gamma, .. } = self.transition;
        let x = phi[0][0] * self.x + phi[0][1] * self.v + gamma[0] * current;
        let v = phi[1][0] * self.x + phi[1][1] * self.v + gamma[1] * current;
        (self.x, self.v) = (x, v);
        if self.x <= 0.0 {
            self.x = 0.0;
            self.v = self.v.max(0.0);
        } else if self.x >= params.x_max {
            self.x = params.x_max;
            self.v = self.v.min(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn default_params() -> SpoolParams {
        let mass = 0.02;
        let stiffness = mass * (2.0 * PI * 60.0f64).powi(2);
        let damping = 2.0 * 0.7 * (stiffness * mass).sqrt();
        let x_max = 4.11e-3;
        SpoolParams { mass, stiffness, damping, force_gain: stiffness * x_max / 1.0, x_max }
    }

    #[test]
    fn settles_at_kf_i_over_ks_along_the_60_hz_step_response() {
        let p = default_params();
        let mut spool = Spool::at_rest(&p, 0.5);
        let x0 = spool.x;
        let x_final = p.force_gain * 0.6 / p.stiffness;
        let (zeta, wn) = (0.7, 2.0 * PI * 60.0);
        let wd = wn * (1.0f64 - zeta * zeta).sqrt();
        let h = 1e-4;
        for k in 1..=2000 {
            spool.step(&p, 0.6, h);
            let t = k as f64 * h;
            // Analytic step response of the underdamped second-order system.
            let decay = (-zeta * wn * t).exp();
            let x = x_final + (x0 - x_final) * decay * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
            assert!((spool.x - x).abs() < 1e-12, "t = {t}: {} vs {x}", spool.x);
        }
        assert!((spool.x - x_final).abs() < 1e-12);
    }

    #[test]
    fn end_stops_hold_the_spool() {
        let p = default_params();
        let mut spool = Spool::at_rest(&p, 0.5);
        for _ in 0..1000 {
            spool.step(&p, 5.0, 2e-4);
            assert!(spool.x <= p.x_max);
        }
        assert_eq!(spool.x, p.x_max);
        for _ in 0..1000 {
            spool.step(&p, -5.0, 2e-4);
            assert!(spool.x >= 0.0);
        }
        assert_eq!(spool.x, 0.0);
    }
}
