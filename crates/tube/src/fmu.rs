//! The `tube` FMU: the variable table of DESIGN §5 around [`Tube`].
//!
//! With `p_init ≤ 0` the tube starts uniform at the first valid end
//! pressure it sees, `p_b` (cylinder side) before `p_a`: in Initialization
//! Mode if the inputs are set there, else at the first step with a valid
//! input. Until then it outputs `c = p_atm` at both ends.

use fmi2_export::{
    boolean_parameter, input, integer_parameter, output, parameter, Context, DefaultExperiment, Model, ModelInfo, Range,
    StepEnd, Variable,
};
use serde::{Deserialize, Serialize};

use crate::{End, Friction, Tube, TubeModel, TubeParams};

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TubeFmu {
    p_a: f64,
    mdot_a: f64,
    p_b: f64,
    mdot_b: f64,
    c_a: f64,
    c_b: f64,
    zc: f64,
    m_air: f64,
    length: f64,
    diameter: f64,
    temperature: f64,
    mu: f64,
    model: i32,
    friction: i32,
    heat_transfer: bool,
    n_segments: i32,
    p_init: f64,
    lag_compensation: bool,
    tube: Option<Tube>,
    warned: bool,
}

static VARIABLES: [Variable<TubeFmu>; 18] = {
    let d = TubeParams::DEFAULT;
    [
        input("p_a", |m: &mut TubeFmu| &mut m.p_a, 0.0)
            .unit("Pa")
            .describe("Pressure reported at end a (valve side); <= 0: unconnected, a closed end"),
        input("mdot_a", |m: &mut TubeFmu| &mut m.mdot_a, 0.0).unit("kg/s").describe("Mass flow into the tube at end a"),
        input("p_b", |m: &mut TubeFmu| &mut m.p_b, 0.0)
            .unit("Pa")
            .describe("Pressure reported at end b (cylinder side); <= 0: unconnected, a closed end"),
        input("mdot_b", |m: &mut TubeFmu| &mut m.mdot_b, 0.0).unit("kg/s").describe("Mass flow into the tube at end b"),
        output("c_a", |m: &mut TubeFmu| &mut m.c_a)
            .unit("Pa")
            .describe("Wave arriving at end a")
            .depends_on(&["p_a", "p_b", "p_init"]),
        output("c_b", |m: &mut TubeFmu| &mut m.c_b)
            .unit("Pa")
            .describe("Wave arriving at end b")
            .depends_on(&["p_a", "p_b", "p_init"]),
        output("Zc", |m: &mut TubeFmu| &mut m.zc)
            .unit("Pa.s/kg")
            .describe("Characteristic impedance c/A for mass flow")
            .depends_on(&["diameter", "T"]),
        output("m_air", |m: &mut TubeFmu| &mut m.m_air)
            .unit("kg")
            .describe("Absolute air mass in the tube, including what is in transit in the coupling")
            .depends_on(&["p_a", "p_b", "p_init", "length", "diameter", "T"]),
        parameter("length", |m: &mut TubeFmu| &mut m.length, d.length).unit("m").range(Range::Positive).describe("Tube length"),
        parameter("diameter", |m: &mut TubeFmu| &mut m.diameter, d.diameter)
            .unit("m")
            .range(Range::Positive)
            .describe("Inner diameter"),
        parameter("T", |m: &mut TubeFmu| &mut m.temperature, d.temperature)
            .unit("K")
            .range(Range::Positive)
            .describe("Air temperature"),
        parameter("mu", |m: &mut TubeFmu| &mut m.mu, d.mu).unit("Pa.s").range(Range::Positive).describe("Dynamic viscosity"),
        integer_parameter("model", |m: &mut TubeFmu| &mut m.model, 0, 0, 2).describe(
            "0: distributed TLM segments with laminar resistance; 1: delay with attenuation (Richer & Hurmuzlu); \
             2: lumped second-order network",
        ),
        integer_parameter("friction", |m: &mut TubeFmu| &mut m.friction, 1, 0, 1)
            .describe("Wall friction of model 0: 0 steady laminar, 1 laminar with its frequency dependence (Womersley)"),
        boolean_parameter("heat_transfer", |m: &mut TubeFmu| &mut m.heat_transfer, false).describe(
            "Heat transfer to the wall in model 0 (isothermal at DC, isentropic at high frequency); off: isentropic",
        ),
        integer_parameter("n_segments", |m: &mut TubeFmu| &mut m.n_segments, d.n_segments as i32, 1, 1000)
            .describe("Number of segments of model 0"),
        parameter("p_init", |m: &mut TubeFmu| &mut m.p_init, 0.0)
            .unit("Pa")
            .describe("Initial uniform pressure; <= 0 adopts the first valid end pressure (p_b before p_a)"),
        boolean_parameter("lag_compensation", |m: &mut TubeFmu| &mut m.lag_compensation, d.lag_compensation)
            .describe("Take the Jacobi master's one-step lag off the tube's delay; off for a Gauss-Seidel master"),
    ]
};

impl TubeFmu {
    fn params(&self) -> TubeParams {
        TubeParams {
            length: self.length,
            diameter: self.diameter,
            temperature: self.temperature,
            mu: self.mu,
            model: match self.model {
                1 => TubeModel::DelayAttenuation,
                2 => TubeModel::Lumped,
                _ => TubeModel::Distributed,
            },
            friction: if self.friction == 0 { Friction::Steady } else { Friction::FrequencyDependent },
            heat_transfer: self.heat_transfer,
            n_segments: self.n_segments.max(1) as usize,
            lag_compensation: self.lag_compensation,
        }
    }

    /// The initial pressure: p_init, or the first valid end pressure.
    fn start_pressure(&self) -> Option<f64> {
        [self.p_init, self.p_b, self.p_a].into_iter().find(|p| *p > 0.0)
    }

    fn update_outputs(&mut self) {
        let params = self.params();
        self.zc = params.zc();
        match &self.tube {
            Some(tube) => {
                [self.c_a, self.c_b] = tube.waves();
                self.m_air = tube.mass();
            }
            None => {
                self.c_a = air::P_ATM;
                self.c_b = air::P_ATM;
                self.m_air = air::P_ATM / (air::R * params.temperature) * params.volume();
            }
        }
    }
}

impl Model for TubeFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "tube",
        description: "Pneumatic tube as a transmission line (TLM ports at both ends), with lag compensation for Jacobi masters",
        version: env!("CARGO_PKG_VERSION"),
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        // 2: the distributed line's grid changed (wave store by grid step).
        state_layout: 2,
    };

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String> {
        self.tube = self.start_pressure().map(|p0| Tube::new(self.params(), p0));
        if let Some(tube) = &self.tube {
            ctx.log_event(&format!("tube starts uniform at {} Pa", tube.initial_pressure()));
        }
        self.warned = false;
        self.update_outputs();
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, ctx: &mut Context) -> Result<StepEnd, String> {
        if self.tube.is_none() {
            if let Some(p0) = self.start_pressure() {
                ctx.log_event(&format!("tube adopts {p0} Pa at t = {t}"));
                self.tube = Some(Tube::new(self.params(), p0));
            }
        }
        if let Some(tube) = &mut self.tube {
            let a = End { p: self.p_a, mdot: self.mdot_a };
            let b = End { p: self.p_b, mdot: self.mdot_b };
            if let Some(warning) = tube.step(t, h, a, b) {
                if !self.warned {
                    ctx.warn(&warning);
                    self.warned = true;
                }
            }
        }
        self.update_outputs();
        Ok(StepEnd::Continue)
    }
}
