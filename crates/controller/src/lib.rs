//! The rig's position controller (DESIGN §3.4): P, PD or pole/zero
//! cancellation (PZ), sampled at `sample_time`, driving the extension and
//! retraction valves around `i_center` with dead-band compensation. Plain
//! Rust, usable without FMI; [`fmu`] wraps it. The PZ design for the rig is
//! the rig crate's.

pub mod fmu;

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    P,
    PD,
    /// Pole/zero cancellation: Kp·[(s² + 2ζ_p·ω_p·s + ω_p²)/ω_p²]·[ω_d²/(s² + 2ζ_d·ω_d·s + ω_d²)].
    PZ,
}

impl Mode {
    /// The FMU's `mode`: 0 P, 1 PD, 2 PZ.
    pub fn from_index(k: i32) -> Mode {
        match k {
            0 => Mode::P,
            1 => Mode::PD,
            _ => Mode::PZ,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reference {
    /// The input x_ref_in.
    External,
    /// ref_offset + ref_amplitude·sin(2π·ref_frequency·t).
    Sine,
    /// ref_offset + ref_amplitude from t = 0 on.
    Step,
}

impl Reference {
    /// The FMU's `ref_type`: 0 external, 1 sine, 2 step.
    pub fn from_index(k: i32) -> Reference {
        match k {
            0 => Reference::External,
            1 => Reference::Sine,
            _ => Reference::Step,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerParams {
    pub mode: Mode,
    pub kp: f64,
    pub kd: f64,
    pub omega_p: f64,
    pub zeta_p: f64,
    pub omega_d: f64,
    pub zeta_d: f64,
    pub i_center: f64,
    pub i_max: f64,
    pub i_deadband: f64,
    pub sample_time: f64,
    pub reference: Reference,
    pub ref_offset: f64,
    pub ref_amplitude: f64,
    pub ref_frequency: f64,
}

/// One biquad section, direct form II transposed.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    /// The Tustin (bilinear) image of (n2·s² + n1·s + n0)/(d2·s² + d1·s + d0)
    /// at sample time T. It keeps the DC gain exactly.
    pub fn tustin(num: [f64; 3], den: [f64; 3], t: f64) -> Self {
        let k = 2.0 / t;
        let map = |[c2, c1, c0]: [f64; 3]| [c2 * k * k + c1 * k + c0, 2.0 * (c0 - c2 * k * k), c2 * k * k - c1 * k + c0];
        let (n, d) = (map(num), map(den));
        Biquad { b: [n[0] / d[0], n[1] / d[0], n[2] / d[0]], a: [d[1] / d[0], d[2] / d[0]], z: [0.0; 2] }
    }

    /// The gain at DC, (b0 + b1 + b2)/(1 + a1 + a2).
    pub fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1])
    }

    /// Sets the state to the steady state for a constant input x.
    pub fn settle(&mut self, x: f64) {
        let y = self.dc_gain() * x;
        self.z[1] = self.b[2] * x - self.a[1] * y;
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
    }

    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// Output without advancing the state.
    pub fn peek(&self, x: f64) -> f64 {
        self.b[0] * x + self.z[0]
    }
}

/// The values of the last sample, held until the next one.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sample {
    pub x_ref: f64,
    pub e: f64,
    pub u: f64,
    pub i_ext: f64,
    pub i_ret: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    pub params: ControllerParams,
    filter: Biquad,
    /// Index k of the next sample instant k·sample_time.
    next: i64,
    /// The previous sample's reference, for ṙ of an external reference.
    previous_ref: Option<f64>,
    pub last: Sample,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ControllerParams {
    /// The controller FMU's defaults: PZ on the default rig with 0.55 m tubes,
    /// tracking DESIGN's 1 Hz sine.
    pub const DEFAULT: ControllerParams = ControllerParams {
        mode: Mode::PZ,
        // The documented equal gain [A/m]: the largest scanned gain at which P
        // holds on both tubes under the energy equation (P limit-cycles at 7
        // A/m on the 3.0 m rig; `rig study thesis` scans, a test keeps this).
        kp: 6.0,
        // PD's derivative gain [A·s/m]: keeps PD stable wherever P is, across
        // the thesis matrix at the equal gain, with margin (scan in docs/components.md).
        kd: 0.05,
        // Poles tuned at the default rig's operating point with 0.55 m tubes
        // (`rig tune`; a test keeps these in step with the tuning).
        omega_p: 135.7,
        zeta_p: 0.1472,
        omega_d: 3.0 * 135.7,
        zeta_d: 0.7,
        i_center: 0.5,
        i_max: 1.0,
        // Dead-band compensation x_ov·i_max/x_max of the default valve [A].
        i_deadband: 0.024335,
        sample_time: 2e-4,
        reference: Reference::Sine,
        ref_offset: 0.05,
        ref_amplitude: 0.02,
        ref_frequency: 1.0,
    };

    /// The PZ filter, Kp times its shape, as a continuous transfer function.
    pub fn pz_transfer(&self) -> ([f64; 3], [f64; 3]) {
        let (wp, wd) = (self.omega_p, self.omega_d);
        let g = self.kp * wd * wd / (wp * wp);
        ([g, g * 2.0 * self.zeta_p * wp, g * wp * wp], [1.0, 2.0 * self.zeta_d * wd, wd * wd])
    }

    /// The reference and its time derivative at t (external: NaN).
    pub fn reference_at(&self, t: f64) -> (f64, f64) {
        match self.reference {
            Reference::External => (f64::NAN, f64::NAN),
            Reference::Sine => {
                let w = 2.0 * std::f64::consts::PI * self.ref_frequency;
                (self.ref_offset + self.ref_amplitude * (w * t).sin(), self.ref_amplitude * w * (w * t).cos())
            }
            Reference::Step => (self.ref_offset + if t >= 0.0 { self.ref_amplitude } else { 0.0 }, 0.0),
        }
    }

    /// Valve currents for a command u, with dead-band compensation and clamping.
    pub fn currents(&self, u: f64) -> (f64, f64) {
        let shift = if u > 0.0 {
            u + self.i_deadband
        } else if u < 0.0 {
            u - self.i_deadband
        } else {
            0.0
        };
        ((self.i_center + shift).clamp(0.0, self.i_max), (self.i_center - shift).clamp(0.0, self.i_max))
    }
}

impl Controller {
    /// A controller at rest at time `t0` with the piston at `x`, moving at `v`.
    pub fn new(params: ControllerParams, t0: f64, x: f64, v: f64, x_ref_in: f64) -> Self {
        let (num, den) = params.pz_transfer();
        let mut filter = Biquad::tustin(num, den, params.sample_time);
        let next = (t0 / params.sample_time - 1e-9).ceil() as i64;
        let mut c = Controller { params, filter, next, previous_ref: None, last: Sample::default() };
        let (r, r_dot) = c.reference(t0, x_ref_in);
        filter.settle(r - x);
        c.filter = filter;
        c.last = c.evaluate(r, r_dot, x, v, false);
        c
    }

    fn reference(&self, t: f64, x_ref_in: f64) -> (f64, f64) {
        match self.params.reference {
            Reference::External => {
                let r_dot = self.previous_ref.map_or(0.0, |prev| (x_ref_in - prev) / self.params.sample_time);
                (x_ref_in, r_dot)
            }
            _ => self.params.reference_at(t),
        }
    }

    /// The control law for one sample; `advance` moves the PZ filter on.
    fn evaluate(&mut self, r: f64, r_dot: f64, x: f64, v: f64, advance: bool) -> Sample {
        let p = self.params;
        let e = r - x;
        let u = match p.mode {
            Mode::P => p.kp * e,
            Mode::PD => p.kp * e + p.kd * (r_dot - v),
            Mode::PZ => {
                if advance {
                    self.filter.step(e)
                } else {
                    self.filter.peek(e)
                }
            }
        };
        let (i_ext, i_ret) = p.currents(u);
        Sample { x_ref: r, e, u, i_ext, i_ret }
    }

    /// Takes the samples k·sample_time in [t, t + h) with the inputs held.
    pub fn step(&mut self, t: f64, h: f64, x: f64, v: f64, x_ref_in: f64) {
        let ts = self.params.sample_time;
        loop {
            let tk = self.next as f64 * ts;
            if tk >= t + h - 1e-9 * ts {
                break;
            }
            let (r, r_dot) = self.reference(tk, x_ref_in);
            self.last = self.evaluate(r, r_dot, x, v, true);
            self.previous_ref = Some(r);
            self.next += 1;
        }
    }
}
