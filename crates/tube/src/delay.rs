//! Model 1: one lossless delay τ with attenuation about a reference
//! pressure (Richer & Hurmuzlu 2000): c = p_ref + φ·(W − p_ref) with
//! φ = exp(−R_t·R·T·L/(2·p_ref·c)). The reference is the mean of the two
//! waves in transit, so the static pressure is kept at any level (a fixed
//! reference would drive a steady flow once the line left it); the steady
//! pressure drop is half of Hagen–Poiseuille's. The model does not conserve
//! mass in its waves, so its `m_air` is ρ0·V plus the integral of the end
//! flows.

use serde::{Deserialize, Serialize};

use crate::history::EndHistories;
use crate::{compensation, End, TubeParams};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DelayLine {
    zc: f64,
    tau: f64,
    p0: f64,
    /// φ·p_ref, so that φ = exp(−this/p_ref).
    attenuation_times_p: f64,
    lag_compensation: bool,
    /// Set at the first step.
    ends: Option<EndHistories>,
    waves: [f64; 2],
    delivered: f64,
}

impl DelayLine {
    pub fn new(params: &TubeParams, p0: f64) -> Self {
        DelayLine {
            zc: params.zc(),
            tau: params.delay(),
            p0,
            attenuation_times_p: params.friction() * air::R * params.temperature * params.length / (2.0 * params.sound_speed()),
            lag_compensation: params.lag_compensation,
            ends: None,
            waves: [p0; 2],
            delivered: 0.0,
        }
    }

    pub fn waves(&self) -> [f64; 2] {
        self.waves
    }

    pub fn mass_change(&self) -> f64 {
        self.delivered
    }

    /// What a doStep of h would take (see `Tube::check_step`).
    pub fn work(&self, h: f64) -> crate::Work {
        let history = if self.ends.is_some() { 0 } else { crate::history_samples(self.tau + h, h) };
        crate::Work { history, cells: 0, substeps: 1 }
    }

    pub fn step(&mut self, t: f64, h: f64, a: End, b: End) -> Option<String> {
        let mut warning = None;
        if self.ends.is_none() {
            let (comp, w) = compensation(self.tau, h, self.lag_compensation, h);
            warning = w;
            let lag = (self.tau - comp).max(h);
            self.ends = Some(EndHistories::new(t, h, self.p0, lag, lag + comp));
        }
        let ends = self.ends.as_mut().unwrap();
        self.delivered += ends.record(t, h, [a, b], self.waves, self.zc);
        let s = t + h;
        // The wave arriving at one end left the other end τ ago.
        let w = [ends.entering(0, s), ends.entering(1, s)];
        let p_ref = (0.5 * (w[0] + w[1])).max(crate::P_FLOOR);
        let phi = (-self.attenuation_times_p / p_ref).exp();
        for k in 0..2 {
            self.waves[k] = p_ref + phi * (w[1 - k] - p_ref);
        }
        warning
    }
}
