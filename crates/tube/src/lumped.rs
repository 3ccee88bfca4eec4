//! Model 2: the thesis's second-order approximation, as a passive lumped
//! network between two short transmission-line links:
//!
//! ```text
//! end a ─ link (τ_l) ─ I/2, R/2 ─┬─ I/2, R/2 ─ link (τ_l) ─ end b
//!                                 C
//! ```
//!
//! The links are exact lossless pieces of the tube, one communication step
//! long at least, so that the ports stay transmission-line ports and
//! every read is causal. C holds the rest of the tube's compliance, so the
//! mass is right; I is solved so that the blocked-end first mode is
//! ω_n = π·c/(2L), and R so that its damping ratio is the line's modal
//! ζ = R_t·L/(π·ρ·c).
//!
//! The core is simulated as TLM stubs with a one-grid-step round trip: each
//! half inertance a shorted stub of impedance 2·(I/2)/δ, the compliance an
//! open stub of impedance δ/(2C). Every node is then an algebraic junction,
//! so the network is passive at any step, and the compliance takes exactly
//! δ·q of mass per step.

use nalgebra::{Complex, Matrix2};
use serde::{Deserialize, Serialize};

use crate::history::EndHistories;
use crate::{compensation, End, TubeParams};

type C64 = Complex<f64>;

/// The network of model 2 for a given communication step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LumpedDesign {
    /// Delay of each end link [s].
    pub tau_link: f64,
    /// Total series inertance I [Pa·s²/kg] and resistance R [Pa·s/kg].
    pub inertance: f64,
    pub resistance: f64,
    /// Central compliance [kg/Pa].
    pub compliance: f64,
    zc: f64,
    /// The blocked-end first mode it is tuned to [rad/s].
    wn: f64,
}

impl LumpedDesign {
    /// Designs the network at mean pressure `p` for links of delay `tau_link`.
    pub fn new(params: &TubeParams, p: f64, tau_link: f64) -> Self {
        let tau = params.delay();
        let core = (1.0 - 2.0 * tau_link / tau).max(0.05);
        let mut d = LumpedDesign {
            tau_link,
            inertance: 0.0,
            resistance: 0.0,
            compliance: params.compliance() * core,
            zc: params.zc(),
            wn: std::f64::consts::PI / (2.0 * tau),
        };
        let wn = d.wn;
        // M11 at ω_n falls through zero as I grows: bisect on it.
        let (mut lo, mut hi) = (1e-12, 4.0 * params.length / params.area());
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            d.inertance = mid;
            if d.chain(wn)[(0, 0)].re > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        d.inertance = 0.5 * (lo + hi);
        // Damping is nearly proportional to R when light: a few fixed-point passes.
        let rho = p / (air::R * params.temperature);
        let target = params.friction() * params.length / (std::f64::consts::PI * rho * params.sound_speed());
        d.resistance = 2.0 * target * d.inertance * wn;
        for _ in 0..4 {
            let zeta = d.blocked_mode().1;
            d.resistance *= target / zeta;
        }
        d
    }

    /// Transfer matrix from end b to end a of (p, ṁ toward b).
    fn chain(&self, w: f64) -> Matrix2<C64> {
        let i = C64::new(0.0, 1.0);
        let theta = w * self.tau_link;
        let line = Matrix2::new(
            C64::new(theta.cos(), 0.0),
            i * self.zc * theta.sin(),
            i * theta.sin() / self.zc,
            C64::new(theta.cos(), 0.0),
        );
        let z = i * w * self.inertance / 2.0 + self.resistance / 2.0;
        let series = Matrix2::new(C64::new(1.0, 0.0), z, C64::new(0.0, 0.0), C64::new(1.0, 0.0));
        let shunt = Matrix2::new(C64::new(1.0, 0.0), C64::new(0.0, 0.0), i * w * self.compliance, C64::new(1.0, 0.0));
        line * series * shunt * series * line
    }

    /// |p_b/p_a| with end b loaded by a compliance `load` (0: closed).
    pub fn gain(&self, w: f64, load: f64) -> f64 {
        let m = self.chain(w);
        let i = C64::new(0.0, 1.0);
        (m[(0, 0)] + m[(0, 1)] * i * w * load).inv().norm()
    }

    /// First mode (frequency [Hz], damping ratio from the half-power width)
    /// with end b loaded by `load` [kg/Pa].
    pub fn first_mode(&self, load: f64) -> (f64, f64) {
        let ws: Vec<f64> = (1..8000).map(|k| self.wn * k as f64 / 4000.0).collect();
        let gains: Vec<f64> = ws.iter().map(|&w| self.gain(w, load)).collect();
        let k = (1..gains.len() - 1).find(|&k| gains[k] > gains[k - 1] && gains[k] >= gains[k + 1]).unwrap_or(0);
        let peak = gains[k];
        let half = peak / std::f64::consts::SQRT_2;
        let lo = (0..k).rev().find(|&j| gains[j] < half).unwrap_or(0);
        let hi = (k..gains.len()).find(|&j| gains[j] < half).unwrap_or(gains.len() - 1);
        (ws[k] / (2.0 * std::f64::consts::PI), (ws[hi] - ws[lo]) / (2.0 * ws[k]))
    }

    pub fn blocked_mode(&self) -> (f64, f64) {
        self.first_mode(0.0)
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Lumped {
    params: TubeParams,
    p0: f64,
    zc: f64,
    tau: f64,
    lag_compensation: bool,
    core: Option<Core>,
    arrivals: [f64; 2],
    ends: EndHistories,
    coupling_mass: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Core {
    design: LumpedDesign,
    delta: f64,
    /// Outgoing waves in each link, toward end a and end b.
    rings: [Vec<f64>; 2],
    counter: usize,
    /// Waves returning from the two inertance stubs and the compliance stub.
    inertance_waves: [f64; 2],
    compliance_wave: f64,
}

impl Lumped {
    pub fn new(params: &TubeParams, p0: f64) -> Self {
        Lumped {
            params: *params,
            p0,
            zc: params.zc(),
            tau: params.delay(),
            lag_compensation: params.lag_compensation,
            core: None,
            arrivals: [p0; 2],
            ends: EndHistories::default(),
            coupling_mass: 0.0,
        }
    }

    pub fn waves(&self) -> [f64; 2] {
        self.arrivals
    }

    pub fn design(&self) -> Option<&LumpedDesign> {
        self.core.as_ref().map(|c| &c.design)
    }

    /// Mass above ρ0·V: links, core, and what is in transit in the coupling.
    pub fn mass_change(&self) -> f64 {
        let Some(core) = &self.core else { return self.coupling_mass };
        let links: f64 = core.rings.iter().flatten().map(|w| w - self.p0).sum::<f64>() * core.delta / (2.0 * self.zc);
        let central = core.design.compliance * (core.compliance_wave - self.p0);
        links + central + self.coupling_mass
    }

    /// What a doStep of h would take (see `Tube::check_step`).
    pub fn work(&self, h: f64) -> crate::Work {
        match &self.core {
            Some(core) => crate::Work { history: 0, cells: 0, substeps: (h / core.delta).round() as usize },
            None => {
                let (comp, _) = compensation(self.tau, h, self.lag_compensation, 2.0 * h);
                let tau_link = if 2.0 * (h + comp) > 0.8 * self.tau { 0.4 * self.tau } else { h + comp };
                let n_sub = ((h / (tau_link / 4.0)).ceil() as usize).clamp(8, 64);
                let ring = ((tau_link / (h / n_sub as f64)).floor() as usize).max(1);
                crate::Work { history: crate::history_samples(2.0 * tau_link, h), cells: ring.saturating_mul(2), substeps: n_sub }
            }
        }
    }

    fn build(&mut self, t: f64, h: f64) -> Option<String> {
        let (comp, mut warning) = compensation(self.tau, h, self.lag_compensation, 2.0 * h);
        // Each link is at least one step long once the lag is taken off.
        let mut tau_link = h + comp;
        if 2.0 * tau_link > 0.8 * self.tau {
            tau_link = 0.4 * self.tau;
            warning.get_or_insert_with(|| {
                format!("the tube's delay {:.3e} s is short for a step of {h:.3e} s; model 2's links act longer", self.tau)
            });
        }
        // The stubs model I and C well while ω·δ ≪ 1: at least 8 grid steps.
        let n_sub = ((h / (tau_link / 4.0)).ceil() as usize).clamp(8, 64);
        let delta = h / n_sub as f64;
        let ring = ((tau_link / delta).floor() as usize).max(1);
        // Inward: the link less the compensated lag, plus what the ring's
        // rounding took off the outward way, so a→b is exact.
        let lag = tau_link - comp + (tau_link - ring as f64 * delta);
        let design = LumpedDesign::new(&self.params, self.p0, tau_link);
        self.ends = EndHistories::new(t, h, self.p0, lag, lag + comp);
        self.core = Some(Core {
            design,
            delta,
            rings: [vec![self.p0; ring], vec![self.p0; ring]],
            counter: 0,
            inertance_waves: [0.0; 2],
            compliance_wave: self.p0,
        });
        warning
    }

    pub fn step(&mut self, t: f64, h: f64, a: End, b: End) -> Option<String> {
        let warning = if self.core.is_none() { self.build(t, h) } else { None };
        let zc = self.zc;
        self.coupling_mass += self.ends.record(t, h, [a, b], self.arrivals, zc);
        let core = self.core.as_mut().unwrap();
        let n_sub = ((h / core.delta).round() as usize).max(1);
        let delta = h / n_sub as f64;
        let d = core.design;
        let z_inertance = d.inertance / delta; // 2·(I/2)/δ
        let z_compliance = delta / (2.0 * d.compliance);
        let series = zc + d.resistance / 2.0 + z_inertance;
        let det = series * (series + 2.0 * z_compliance);
        for i in 1..=n_sub {
            let s = t + i as f64 * delta;
            let c_new = [self.ends.entering(0, s), self.ends.entering(1, s)];
            let slot = core.counter % core.rings[0].len();
            let arrivals = [core.rings[0][slot], core.rings[1][slot]];
            // Branch k: c_k − (Zc + R/2)·q_k − (w_k + Z_I·q_k) = p_C = w_C + Z_C·(q_a + q_b).
            let r = [
                c_new[0] - core.inertance_waves[0] - core.compliance_wave,
                c_new[1] - core.inertance_waves[1] - core.compliance_wave,
            ];
            let q = [
                ((series + z_compliance) * r[0] - z_compliance * r[1]) / det,
                ((series + z_compliance) * r[1] - z_compliance * r[0]) / det,
            ];
            for k in 0..2 {
                // The wave sent back out through link k, and the shorted
                // inertance stub's inverted return.
                core.rings[k][slot] = c_new[k] - 2.0 * zc * q[k];
                core.inertance_waves[k] = -(core.inertance_waves[k] + 2.0 * z_inertance * q[k]);
            }
            // The open compliance stub returns what it was sent.
            core.compliance_wave += 2.0 * z_compliance * (q[0] + q[1]);
            let absorbed = delta / (2.0 * zc) * ((c_new[0] - arrivals[0]) + (c_new[1] - arrivals[1]));
            self.coupling_mass -= absorbed;
            core.counter += 1;
            self.arrivals = arrivals;
        }
        warning
    }
}
