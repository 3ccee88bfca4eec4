//! A pneumatic tube as a transmission line (DESIGN §2, §3.2; thesis Table
//! 1.4 model 6). Plain physics, usable without FMI; [`fmu`] wraps it.
//!
//! Port convention: at each end the attached component gets the incoming
//! wave `c` and `Zc = c_sound/A`, and returns `p` and `mdot` (into the tube)
//! with `p = c + Zc·mdot`. The tube sends `W = p + Zc·mdot` down the line.
//! An end with `p ≤ 0` is unconnected and reflects as a closed end.
//!
//! **Lag compensation.** A master that exchanges values once per
//! communication step h (Jacobi) hands the tube a component's response to
//! the wave it sent one step earlier, which adds h to every traversal. With
//! `lag_compensation` on, the tube shortens its own delay by h for waves
//! that enter through a connected end, so the delay the system sees is L/c:
//! exact for an algebraic end such as the valve, about h/2 early for a
//! chamber that holds its input over the step. A master that passes current
//! values (Gauss-Seidel) must turn it off. Either way the tube needs
//! τ = L/c ≥ 2h; below that it compensates what it can and says so.

mod delay;
mod distributed;
pub mod fmu;
mod history;
mod lumped;
pub mod womersley;

use serde::{Deserialize, Serialize};

pub use delay::DelayLine;
pub use distributed::Distributed;
pub use history::{EndHistories, History};
pub use lumped::{Lumped, LumpedDesign};

/// Pressure floor used where a local density is needed [Pa].
pub const P_FLOOR: f64 = 1_000.0;

/// Most samples each end history may hold: about 1e6, 16 MB an end.
pub const MAX_HISTORY: usize = 1 << 20;
/// Most grid cells (stored waves) a line may hold: about 8e6, 64 MB.
pub const MAX_CELLS: usize = 1 << 23;
/// The longest step a line takes, in multiples of its delay L/c.
pub const MAX_STEP_PER_DELAY: f64 = 1e6;
/// Most grid steps one doStep may take.
pub const MAX_SUBSTEPS_PER_STEP: usize = 1 << 16;

/// What a doStep asks of a line: memory on its first step, time on every one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Work {
    pub history: usize,
    pub cells: usize,
    pub substeps: usize,
}

/// End-history samples for a lag at step h (as `EndHistories::new` sizes them).
fn history_samples(lag: f64, h: f64) -> usize {
    let samples = (lag / h).ceil();
    if samples.is_finite() && samples < MAX_HISTORY as f64 {
        samples as usize + 4
    } else {
        usize::MAX
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TubeModel {
    /// N lossless TLM segments joined by lumped laminar resistances.
    Distributed,
    /// One lossless delay with attenuation about a reference pressure
    /// (Richer & Hurmuzlu 2000).
    DelayAttenuation,
    /// The first mode as a lumped inertance–resistance–compliance network.
    Lumped,
}

impl TubeModel {
    /// The FMU's `model`: 0 distributed, 1 delay and attenuation, 2 lumped.
    pub fn from_index(k: i32) -> TubeModel {
        match k {
            1 => TubeModel::DelayAttenuation,
            2 => TubeModel::Lumped,
            _ => TubeModel::Distributed,
        }
    }
}

/// Wall friction of model 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Friction {
    /// Steady laminar (Hagen–Poiseuille) resistance: thesis model 6.
    Steady,
    /// Laminar friction with its exact frequency dependence (Womersley),
    /// as fitted exponential terms: the same steady drop, more damping and
    /// a slightly slower wave at the tube's modes.
    FrequencyDependent,
}

impl Friction {
    /// The FMU's `friction`: 0 steady, 1 frequency dependent.
    pub fn from_index(k: i32) -> Friction {
        if k == 0 {
            Friction::Steady
        } else {
            Friction::FrequencyDependent
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TubeParams {
    pub length: f64,
    pub diameter: f64,
    pub temperature: f64,
    pub mu: f64,
    pub model: TubeModel,
    pub friction: Friction,
    /// Heat transfer to the wall in model 0 (Bergh–Tijdeman's polytropic
    /// factor): isothermal at DC, isentropic at high frequency. Off, the
    /// line is isentropic as DESIGN §3.2 has it.
    pub heat_transfer: bool,
    /// Segments of model 0; 0 picks them from the length ([`TubeParams::segments`]).
    pub n_segments: usize,
    pub lag_compensation: bool,
}

/// The bandwidth an automatic line resolves [Hz]: segments of at most a
/// quarter wavelength at this frequency.
pub const AUTO_BANDWIDTH: f64 = 1000.0;
/// Most segments an automatic line takes (DESIGN §4's N).
pub const AUTO_MAX_SEGMENTS: usize = 20;

impl Default for TubeParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl TubeParams {
    /// DESIGN §4: 4 mm bore, 0.55 m ("short"); segments picked from the
    /// length (DESIGN §4 allows a bandwidth rule in place of N = 20).
    pub const DEFAULT: TubeParams = TubeParams {
        length: 0.55,
        diameter: air::TUBE_DIAMETER,
        temperature: air::T_DEFAULT,
        mu: air::MU,
        model: TubeModel::Distributed,
        friction: Friction::FrequencyDependent,
        heat_transfer: false,
        n_segments: 0,
        lag_compensation: true,
    };

    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.diameter * self.diameter / 4.0
    }

    pub fn volume(&self) -> f64 {
        self.area() * self.length
    }

    pub fn sound_speed(&self) -> f64 {
        air::sound_speed(self.temperature)
    }

    /// Characteristic impedance for mass flow, c/A [Pa·s/kg].
    pub fn zc(&self) -> f64 {
        self.sound_speed() / self.area()
    }

    /// Wave delay L/c [s].
    pub fn delay(&self) -> f64 {
        self.length / self.sound_speed()
    }

    /// Laminar friction factor R_t = 32·μ/D² [Pa·s/m²].
    pub fn friction(&self) -> f64 {
        32.0 * self.mu / (self.diameter * self.diameter)
    }

    /// Hagen–Poiseuille resistance of the whole tube at mean pressure p,
    /// Δp/ṁ = R_t·L·R·T/(p·A) [Pa·s/kg].
    pub fn resistance(&self, p: f64) -> f64 {
        self.friction() * self.length * air::R * self.temperature / (p * self.area())
    }

    /// Segments of model 0: `n_segments`, or when it is 0, segments of at
    /// most a quarter wavelength at [`AUTO_BANDWIDTH`], N = ⌈4·L·f/c⌉,
    /// from 2 to [`AUTO_MAX_SEGMENTS`].
    pub fn segments(&self) -> usize {
        if self.n_segments > 0 {
            return self.n_segments;
        }
        let wanted = (4.0 * self.length * AUTO_BANDWIDTH / self.sound_speed()).ceil();
        if wanted.is_finite() {
            (wanted as usize).clamp(2, AUTO_MAX_SEGMENTS)
        } else {
            AUTO_MAX_SEGMENTS
        }
    }

    /// Mass per unit pressure of the line's compliance, A·L/c² [kg/Pa].
    pub fn compliance(&self) -> f64 {
        self.volume() / (self.sound_speed() * self.sound_speed())
    }
}

/// What a component reports at one end: its pressure and the mass flow
/// into the tube. `p ≤ 0` means nothing is connected.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct End {
    pub p: f64,
    pub mdot: f64,
}

impl End {
    pub const UNCONNECTED: End = End { p: 0.0, mdot: 0.0 };

    pub fn is_connected(&self) -> bool {
        self.p > 0.0
    }
}

// One line per tube, built once and never moved while stepping: boxing the
// large variant would only add an indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Serialize, Deserialize)]
enum Line {
    Distributed(Distributed),
    Delay(DelayLine),
    Lumped(Lumped),
}

/// A tube that started uniform at `p0`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Tube {
    params: TubeParams,
    p0: f64,
    line: Line,
}

impl Tube {
    pub fn new(params: TubeParams, p0: f64) -> Self {
        let line = match params.model {
            TubeModel::Distributed => Line::Distributed(Distributed::new(&params, p0)),
            TubeModel::DelayAttenuation => Line::Delay(DelayLine::new(&params, p0)),
            TubeModel::Lumped => Line::Lumped(Lumped::new(&params, p0)),
        };
        Tube { params, p0, line }
    }

    pub fn params(&self) -> &TubeParams {
        &self.params
    }

    pub fn initial_pressure(&self) -> f64 {
        self.p0
    }

    /// Refuses a step whose memory or time would be out of bounds:
    /// [`MAX_HISTORY`], [`MAX_CELLS`], [`MAX_SUBSTEPS_PER_STEP`]. The
    /// message says which limit and what would fit.
    pub fn check_step(&self, h: f64) -> Result<(), String> {
        let work = match &self.line {
            Line::Distributed(line) => line.work(h),
            Line::Delay(line) => line.work(h),
            Line::Lumped(line) => line.work(h),
        };
        let tau = self.params.delay();
        if h > MAX_STEP_PER_DELAY * tau {
            return Err(format!(
                "a step of {h:e} s is more than {MAX_STEP_PER_DELAY:e} times the tube's delay of {tau:e} s: \
                 the line cannot carry a wave over it (its stored mass would be rounding times the step); take shorter steps"
            ));
        }
        if work.history > MAX_HISTORY {
            return Err(format!(
                "a step of {h:e} s on a delay of {tau:e} s needs more than {MAX_HISTORY} samples of end history; \
                 make the step longer than {:e} s or the tube shorter",
                tau / MAX_HISTORY as f64
            ));
        }
        if work.cells > MAX_CELLS {
            return Err(format!(
                "the line's grid for a step of {h:e} s would hold more than {MAX_CELLS} waves \
                 (length {} m, {} segments); make the step longer or the tube shorter",
                self.params.length,
                self.params.segments()
            ));
        }
        if work.substeps > MAX_SUBSTEPS_PER_STEP {
            return Err(format!(
                "a step of {h:e} s would take more than {MAX_SUBSTEPS_PER_STEP} grid steps of the line; take shorter steps"
            ));
        }
        Ok(())
    }

    /// Advances from t to t + h with the ends' reports of time t. Returns a
    /// warning when the tube is too short to compensate the master's lag.
    pub fn step(&mut self, t: f64, h: f64, a: End, b: End) -> Option<String> {
        match &mut self.line {
            Line::Distributed(line) => line.step(t, h, a, b),
            Line::Delay(line) => line.step(t, h, a, b),
            Line::Lumped(line) => line.step(t, h, a, b),
        }
    }

    /// Incoming waves at ends a and b [Pa].
    pub fn waves(&self) -> [f64; 2] {
        match &self.line {
            Line::Distributed(line) => line.waves(),
            Line::Delay(line) => line.waves(),
            Line::Lumped(line) => line.waves(),
        }
    }

    pub fn zc(&self) -> f64 {
        self.params.zc()
    }

    /// Model 2's network, once the first step has fixed it.
    pub fn lumped_design(&self) -> Option<&LumpedDesign> {
        match &self.line {
            Line::Lumped(line) => line.design(),
            _ => None,
        }
    }

    /// Absolute air mass in the tube [kg]: ρ0·V plus what the ends delivered.
    pub fn mass(&self) -> f64 {
        let base = self.p0 / (air::R * self.params.temperature) * self.params.volume();
        base + match &self.line {
            Line::Distributed(line) => line.mass_change(),
            Line::Delay(line) => line.mass_change(),
            Line::Lumped(line) => line.mass_change(),
        }
    }
}

/// How the master's lag is taken off a line of delay `tau` at step `h`:
/// returns (compensated lag, warning). At most `tau − 2h` can go, because a
/// wave must stay at least one step in the tube's input history.
fn compensation(tau: f64, h: f64, wanted: bool, budget: f64) -> (f64, Option<String>) {
    if !wanted {
        return (0.0, None);
    }
    let room = (tau - budget).max(0.0);
    if room >= h {
        (h, None)
    } else {
        (
            room,
            Some(format!(
                "the tube's delay {tau:.3e} s is too short to take off the master's lag of {h:.3e} s; \
                 {room:.3e} s compensated"
            )),
        )
    }
}
