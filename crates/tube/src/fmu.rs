//! The `tube` FMU: the variable table of DESIGN §5 around [`Tube`].
//!
//! With `p_init ≤ 0` the tube starts uniform at the first valid end
//! pressure it sees, `p_b` (cylinder side) before `p_a`: in Initialization
//! Mode if the inputs are set there, else at the first step with a valid
//! input. Until then it outputs `c = p_atm` at both ends.

use fmi2_export::{real, Context, DefaultExperiment, ModelInfo, Range, StaticModel, StepEnd, Variable};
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
    params: TubeParams,
    p_init: f64,
    tube: Option<Tube>,
    warned: bool,
    /// The last step size `check_step` passed; 0 before the first step.
    /// Not state: a restored or reset model checks again.
    #[serde(skip)]
    checked_step: f64,
}

type Var = Variable<TubeFmu>;

static VARIABLES: [Variable<TubeFmu>; 18] = {
    let d = TubeParams::DEFAULT;
    [
        Var::input("p_a", real!(TubeFmu, p_a), 0.0)
            .unit("Pa")
            .describe("Pressure reported at end a (valve side); <= 0: unconnected, a closed end"),
        Var::input("mdot_a", real!(TubeFmu, mdot_a), 0.0).unit("kg/s").describe("Mass flow into the tube at end a"),
        Var::input("p_b", real!(TubeFmu, p_b), 0.0)
            .unit("Pa")
            .describe("Pressure reported at end b (cylinder side); <= 0: unconnected, a closed end"),
        Var::input("mdot_b", real!(TubeFmu, mdot_b), 0.0).unit("kg/s").describe("Mass flow into the tube at end b"),
        Var::output("c_a", real!(TubeFmu, c_a))
            .unit("Pa")
            .describe("Wave arriving at end a")
            .depends_on(&["p_a", "p_b", "p_init"]),
        Var::output("c_b", real!(TubeFmu, c_b))
            .unit("Pa")
            .describe("Wave arriving at end b")
            .depends_on(&["p_a", "p_b", "p_init"]),
        Var::output("Zc", real!(TubeFmu, zc))
            .unit("Pa.s/kg")
            .describe("Characteristic impedance c/A for mass flow")
            .depends_on(&["diameter", "T"]),
        Var::output("m_air", real!(TubeFmu, m_air))
            .unit("kg")
            .describe("Absolute air mass in the tube, including what is in transit in the coupling")
            .depends_on(&["p_a", "p_b", "p_init", "length", "diameter", "T"]),
        Var::parameter("length", real!(TubeFmu, params.length), d.length)
            .unit("m")
            .range(Range::Positive)
            .describe("Tube length"),
        Var::parameter("diameter", real!(TubeFmu, params.diameter), d.diameter)
            .unit("m")
            .range(Range::Positive)
            .describe("Inner diameter"),
        Var::parameter("T", real!(TubeFmu, params.temperature), d.temperature)
            .unit("K")
            .range(Range::Positive)
            .describe("Air temperature"),
        Var::parameter("mu", real!(TubeFmu, params.mu), d.mu).unit("Pa.s").range(Range::Positive).describe("Dynamic viscosity"),
        Var::integer_parameter("model", |m| m.params.model as i32, |m, k| m.params.model = TubeModel::from_index(k), 0, 0, 2)
            .describe(
                "0: distributed TLM segments with laminar resistance; 1: delay with attenuation (Richer & Hurmuzlu); \
             2: lumped second-order network",
            ),
        Var::integer_parameter(
            "friction",
            |m| m.params.friction as i32,
            |m, k| m.params.friction = Friction::from_index(k),
            1,
            0,
            1,
        )
        .describe("Wall friction of model 0: 0 steady laminar, 1 laminar with its frequency dependence (Womersley)"),
        Var::boolean_parameter("heat_transfer", |m| &mut m.params.heat_transfer, false)
            .describe("Heat transfer to the wall in model 0 (isothermal at DC, isentropic at high frequency); off: isentropic"),
        Var::integer_parameter(
            "n_segments",
            |m| m.params.n_segments as i32,
            |m, n| m.params.n_segments = n as usize,
            d.n_segments as i32,
            0,
            1000,
        )
        .describe("Number of segments of model 0; 0: automatic, segments of at most a quarter wavelength at 1 kHz (2 to 20)"),
        Var::parameter("p_init", real!(TubeFmu, p_init), 0.0)
            .unit("Pa")
            .describe("Initial uniform pressure; <= 0 adopts the first valid end pressure (p_b before p_a)"),
        Var::boolean_parameter("lag_compensation", |m| &mut m.params.lag_compensation, d.lag_compensation)
            .describe("Take the Jacobi master's one-step lag off the tube's delay; off for a Gauss-Seidel master"),
    ]
};

impl TubeFmu {
    /// The initial pressure: p_init, or the first valid end pressure.
    fn start_pressure(&self) -> Option<f64> {
        [self.p_init, self.p_b, self.p_a].into_iter().find(|p| *p > 0.0)
    }

    fn update_outputs(&mut self) {
        let params = self.params;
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

impl StaticModel for TubeFmu {
    // Layout 3: the parameters are kept as TubeParams.
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "tube",
        "Pneumatic tube as a transmission line (TLM ports at both ends), with lag compensation for Jacobi masters",
        env!("CARGO_PKG_VERSION"),
        DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        3,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String> {
        self.tube = self.start_pressure().map(|p0| Tube::new(self.params, p0));
        self.checked_step = 0.0;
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
                self.tube = Some(Tube::new(self.params, p0));
            }
        }
        // The limits depend on h and the parameters only. A tube that idles
        // (no pressure yet) is checked as the line it would build, so that
        // a step it could never take is refused at once.
        if h != self.checked_step {
            match &self.tube {
                Some(tube) => tube.check_step(h)?,
                None => Tube::new(self.params, air::P_ATM).check_step(h)?,
            }
            self.checked_step = h;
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
        if self.m_air <= 0.0 {
            return Err(format!(
                "the air in the tube went to {:e} kg: the flows at its ends (mdot_a = {}, mdot_b = {} kg/s) \
                 took out more than it holds",
                self.m_air, self.mdot_a, self.mdot_b
            ));
        }
        Ok(StepEnd::Continue)
    }

    fn check_state(&self) -> Result<(), String> {
        if let Some(tube) = &self.tube {
            let waves = tube.waves();
            if !(waves.iter().all(|w| w.is_finite()) && tube.mass() > 0.0 && tube.initial_pressure() > 0.0) {
                return Err(format!(
                    "the tube's state is not physical: waves {waves:?} Pa, air mass {:e} kg, initial pressure {} Pa",
                    tube.mass(),
                    tube.initial_pressure()
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_reviewed_model_description_is_what_the_code_writes() {
        let reviewed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../xml/tube.xml");
        fmi2_export::model_description::check_reviewed::<super::TubeFmu>(&reviewed).unwrap();
    }
}
