//! The `valve` FMU: the variable table of DESIGN §5 and a thin wrapper on
//! the physics. Each step moves the spool with the current held, then solves
//! the port against the incoming wave for the spool's new position.

use fmi2_export::{
    calculated_parameter, input, integer_parameter, output, parameter, Context, DefaultExperiment, Model, ModelInfo,
    Range, StepEnd, Variable,
};
use serde::{Deserialize, Serialize};

use crate::{AreaModel, Spool, Valve, ValveParams};

/// Zc of the default 4 mm tube at 293.15 K: the valve alone behaves as if
/// it fed an endless default tube.
pub const DEFAULT_ZC: f64 = 2.73139e7;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ValveFmu {
    i: f64,
    c: f64,
    zc: f64,
    p: f64,
    mdot: f64,
    x_spool: f64,
    mdot_supply: f64,
    mdot_exhaust: f64,
    p_supply: f64,
    p_exhaust: f64,
    temperature: f64,
    cd: f64,
    a_max: f64,
    n_holes: i32,
    x_overlap: f64,
    m_spool: f64,
    k_spring: f64,
    b_spool: f64,
    i_max: f64,
    area_model: i32,
    r_hole: f64,
    x_max: f64,
    k_force: f64,
    valve: Valve,
    spool: Spool,
}

impl Default for ValveFmu {
    fn default() -> Self {
        let valve = Valve::new(ValveParams::default());
        ValveFmu {
            i: 0.0,
            c: 0.0,
            zc: 0.0,
            p: 0.0,
            mdot: 0.0,
            x_spool: 0.0,
            mdot_supply: 0.0,
            mdot_exhaust: 0.0,
            p_supply: 0.0,
            p_exhaust: 0.0,
            temperature: 0.0,
            cd: 0.0,
            a_max: 0.0,
            n_holes: 0,
            x_overlap: 0.0,
            m_spool: 0.0,
            k_spring: 0.0,
            b_spool: 0.0,
            i_max: 0.0,
            area_model: 0,
            r_hole: 0.0,
            x_max: 0.0,
            k_force: 0.0,
            valve,
            spool: Spool::default(),
        }
    }
}

const PORT_KNOWNS: &[&str] = &[
    "i", "c", "Zc", "p_supply", "p_exhaust", "T", "Cd", "A_max", "n_holes", "x_overlap", "k_spring", "i_max", "area_model",
];
const SPOOL_KNOWNS: &[&str] = &["i", "A_max", "n_holes", "x_overlap", "k_spring", "i_max"];

static VARIABLES: [Variable<ValveFmu>; 23] = {
    let d = ValveParams::DEFAULT;
    [
        input("i", |m: &mut ValveFmu| &mut m.i, 0.5).unit("A").describe("Coil current; i_max/2 closes the valve"),
        input("c", |m: &mut ValveFmu| &mut m.c, air::P_ATM).unit("Pa").describe("Incoming wave from the tube at port A"),
        input("Zc", |m: &mut ValveFmu| &mut m.zc, DEFAULT_ZC)
            .unit("Pa.s/kg")
            .describe("Line impedance at port A; <= 0 leaves the port unconnected (closed)"),
        output("p", |m: &mut ValveFmu| &mut m.p).unit("Pa").describe("Pressure at port A").depends_on(PORT_KNOWNS),
        output("mdot", |m: &mut ValveFmu| &mut m.mdot)
            .unit("kg/s")
            .describe("Mass flow out of port A into the tube")
            .depends_on(PORT_KNOWNS),
        output("x_spool", |m: &mut ValveFmu| &mut m.x_spool).unit("m").describe("Spool position").depends_on(SPOOL_KNOWNS),
        output("mdot_supply", |m: &mut ValveFmu| &mut m.mdot_supply)
            .unit("kg/s")
            .describe("Signed mass flow from supply P to port A")
            .depends_on(PORT_KNOWNS),
        output("mdot_exhaust", |m: &mut ValveFmu| &mut m.mdot_exhaust)
            .unit("kg/s")
            .describe("Signed mass flow from port A to exhaust R")
            .depends_on(PORT_KNOWNS),
        parameter("p_supply", |m: &mut ValveFmu| &mut m.p_supply, d.p_supply)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Absolute supply pressure"),
        parameter("p_exhaust", |m: &mut ValveFmu| &mut m.p_exhaust, d.p_exhaust)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Absolute exhaust pressure"),
        parameter("T", |m: &mut ValveFmu| &mut m.temperature, d.temperature)
            .unit("K")
            .range(Range::Positive)
            .describe("Air temperature"),
        parameter("Cd", |m: &mut ValveFmu| &mut m.cd, d.cd).range(Range::Positive).describe("Discharge coefficient, at most 1"),
        parameter("A_max", |m: &mut ValveFmu| &mut m.a_max, d.a_max)
            .unit("m2")
            .range(Range::Positive)
            .describe("Maximum effective area of each path"),
        integer_parameter("n_holes", |m: &mut ValveFmu| &mut m.n_holes, d.n_holes as i32, 1, 64)
            .describe("Number of radial holes in the sleeve"),
        parameter("x_overlap", |m: &mut ValveFmu| &mut m.x_overlap, d.x_overlap)
            .unit("m")
            .range(Range::NonNegative)
            .describe("Overlap on each side of the closed centre (dead band)"),
        parameter("m_spool", |m: &mut ValveFmu| &mut m.m_spool, d.m_spool)
            .unit("kg")
            .range(Range::Positive)
            .describe("Spool and armature mass"),
        parameter("k_spring", |m: &mut ValveFmu| &mut m.k_spring, d.k_spring)
            .unit("N/m")
            .range(Range::Positive)
            .describe("Spring stiffness"),
        parameter("b_spool", |m: &mut ValveFmu| &mut m.b_spool, d.b_spool)
            .unit("N.s/m")
            .range(Range::NonNegative)
            .describe("Spool viscous damping"),
        parameter("i_max", |m: &mut ValveFmu| &mut m.i_max, d.i_max)
            .unit("A")
            .range(Range::Positive)
            .describe("Current that drives the spool to x_max"),
        integer_parameter("area_model", |m: &mut ValveFmu| &mut m.area_model, 0, 0, 1)
            .describe("0: circular segments (eq. 2.14), 1: linear (eqs. 2.15-2.16)"),
        calculated_parameter("r_hole", |m: &mut ValveFmu| &mut m.r_hole)
            .unit("m")
            .describe("Hole radius sqrt(A_max/(n_holes*pi))")
            .depends_on(&["A_max", "n_holes"]),
        calculated_parameter("x_max", |m: &mut ValveFmu| &mut m.x_max)
            .unit("m")
            .describe("Spool stroke 2*(x_overlap + 2*r_hole)")
            .depends_on(&["A_max", "n_holes", "x_overlap"]),
        calculated_parameter("K_force", |m: &mut ValveFmu| &mut m.k_force)
            .describe("Coil force per ampere k_spring*x_max/i_max [N/A]")
            .depends_on(&["A_max", "n_holes", "x_overlap", "k_spring", "i_max"]),
    ]
};

impl ValveFmu {
    fn params(&self) -> ValveParams {
        ValveParams {
            p_supply: self.p_supply,
            p_exhaust: self.p_exhaust,
            temperature: self.temperature,
            cd: self.cd,
            a_max: self.a_max,
            n_holes: self.n_holes as u32,
            x_overlap: self.x_overlap,
            m_spool: self.m_spool,
            k_spring: self.k_spring,
            b_spool: self.b_spool,
            i_max: self.i_max,
            area_model: if self.area_model == 1 { AreaModel::Linear } else { AreaModel::CircularSegment },
        }
    }

    fn update_port(&mut self) {
        let port = self.valve.connect(self.spool.x, self.c, self.zc);
        self.x_spool = self.spool.x;
        self.p = port.p;
        self.mdot = port.mdot;
        self.mdot_supply = port.mdot_supply;
        self.mdot_exhaust = port.mdot_exhaust;
    }
}

impl Model for ValveFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "valve",
        description: "3-way proportional flow valve (SMC VEF 3121 type) with spool dynamics, choked/unchoked orifice flow and a transmission-line port",
        version: env!("CARGO_PKG_VERSION"),
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        state_layout: 1,
    };

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn check_parameters(&self) -> Result<(), String> {
        if self.cd > 1.0 {
            return Err(format!("parameter \"Cd\" = {} must not exceed 1", self.cd));
        }
        if self.p_exhaust >= self.p_supply {
            return Err(format!(
                "parameter \"p_exhaust\" = {} must lie below \"p_supply\" = {}",
                self.p_exhaust, self.p_supply
            ));
        }
        Ok(())
    }

    fn initialize(&mut self, _ctx: &mut Context) -> Result<(), String> {
        let params = self.params();
        self.r_hole = params.r_hole();
        self.x_max = params.x_max();
        self.k_force = params.k_force();
        self.spool = Spool::at_rest(&params.spool(), self.i);
        self.valve = Valve::new(params);
        self.update_port();
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        let spool = self.valve.params.spool();
        self.spool.step(&spool, self.i, h);
        self.update_port();
        Ok(StepEnd::Continue)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn default_impedance_is_the_default_tubes() {
        let zc = air::line_impedance(air::TUBE_DIAMETER, air::T_DEFAULT);
        assert!((super::DEFAULT_ZC / zc - 1.0).abs() < 1e-5);
    }
}
