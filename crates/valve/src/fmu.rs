//! The `valve` FMU: the variable table of DESIGN §5 and a thin wrapper on
//! the physics. Each step moves the spool with the current held, then solves
//! the port against the incoming wave for the spool's new position.

use fmi2_export::{real, Context, DefaultExperiment, ModelInfo, Range, StaticModel, StepEnd, Variable};
use serde::{Deserialize, Serialize};

use crate::{AreaModel, Spool, Valve, ValveParams};

/// Zc of the default 4 mm tube at 293.15 K: the valve alone behaves as if
/// it fed an endless default tube.
pub const DEFAULT_ZC: f64 = 2.73139e7;

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ValveFmu {
    i: f64,
    c: f64,
    zc: f64,
    p: f64,
    mdot: f64,
    x_spool: f64,
    mdot_supply: f64,
    mdot_exhaust: f64,
    params: ValveParams,
    r_hole: f64,
    x_max: f64,
    k_force: f64,
    /// Built from `params` at initialization.
    valve: Option<Valve>,
    spool: Spool,
}

const PORT_KNOWNS: &[&str] =
    &["i", "c", "Zc", "p_supply", "p_exhaust", "T", "Cd", "A_max", "n_holes", "x_overlap", "k_spring", "i_max", "area_model"];
const SPOOL_KNOWNS: &[&str] = &["i", "A_max", "n_holes", "x_overlap", "k_spring", "i_max"];

type Var = Variable<ValveFmu>;

static VARIABLES: [Variable<ValveFmu>; 23] = {
    let d = ValveParams::DEFAULT;
    [
        Var::input("i", real!(ValveFmu, i), 0.5).unit("A").describe("Coil current; i_max/2 closes the valve"),
        Var::input("c", real!(ValveFmu, c), air::P_ATM).unit("Pa").describe("Incoming wave from the tube at port A"),
        Var::input("Zc", real!(ValveFmu, zc), DEFAULT_ZC)
            .unit("Pa.s/kg")
            .describe("Line impedance at port A; <= 0 leaves the port unconnected (closed)"),
        Var::output("p", real!(ValveFmu, p)).unit("Pa").describe("Pressure at port A").depends_on(PORT_KNOWNS),
        Var::output("mdot", real!(ValveFmu, mdot))
            .unit("kg/s")
            .describe("Mass flow out of port A into the tube")
            .depends_on(PORT_KNOWNS),
        Var::output("x_spool", real!(ValveFmu, x_spool)).unit("m").describe("Spool position").depends_on(SPOOL_KNOWNS),
        Var::output("mdot_supply", real!(ValveFmu, mdot_supply))
            .unit("kg/s")
            .describe("Signed mass flow from supply P to port A")
            .depends_on(PORT_KNOWNS),
        Var::output("mdot_exhaust", real!(ValveFmu, mdot_exhaust))
            .unit("kg/s")
            .describe("Signed mass flow from port A to exhaust R")
            .depends_on(PORT_KNOWNS),
        Var::parameter("p_supply", real!(ValveFmu, params.p_supply), d.p_supply)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Absolute supply pressure"),
        Var::parameter("p_exhaust", real!(ValveFmu, params.p_exhaust), d.p_exhaust)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Absolute exhaust pressure"),
        Var::parameter("T", real!(ValveFmu, params.temperature), d.temperature)
            .unit("K")
            .range(Range::Positive)
            .describe("Air temperature"),
        Var::parameter("Cd", real!(ValveFmu, params.cd), d.cd)
            .range(Range::Positive)
            .describe("Discharge coefficient, at most 1"),
        Var::parameter("A_max", real!(ValveFmu, params.a_max), d.a_max)
            .unit("m2")
            .range(Range::Positive)
            .describe("Maximum effective area of each path"),
        Var::integer_parameter(
            "n_holes",
            |m| m.params.n_holes as i32,
            |m, n| m.params.n_holes = n as u32,
            d.n_holes as i32,
            1,
            64,
        )
        .describe("Number of radial holes in the sleeve"),
        Var::parameter("x_overlap", real!(ValveFmu, params.x_overlap), d.x_overlap)
            .unit("m")
            .range(Range::NonNegative)
            .describe("Overlap on each side of the closed centre (dead band)"),
        Var::parameter("m_spool", real!(ValveFmu, params.m_spool), d.m_spool)
            .unit("kg")
            .range(Range::Positive)
            .describe("Spool and armature mass"),
        Var::parameter("k_spring", real!(ValveFmu, params.k_spring), d.k_spring)
            .unit("N/m")
            .range(Range::Positive)
            .describe("Spring stiffness"),
        Var::parameter("b_spool", real!(ValveFmu, params.b_spool), d.b_spool)
            .unit("N.s/m")
            .range(Range::NonNegative)
            .describe("Spool viscous damping"),
        Var::parameter("i_max", real!(ValveFmu, params.i_max), d.i_max)
            .unit("A")
            .range(Range::Positive)
            .describe("Current that drives the spool to x_max"),
        Var::integer_parameter(
            "area_model",
            |m| m.params.area_model as i32,
            |m, k| m.params.area_model = AreaModel::from_index(k),
            0,
            0,
            1,
        )
        .describe("0: circular segments (eq. 2.14), 1: linear (eqs. 2.15-2.16)"),
        Var::calculated_parameter("r_hole", real!(ValveFmu, r_hole))
            .unit("m")
            .describe("Hole radius sqrt(A_max/(n_holes*pi))")
            .depends_on(&["A_max", "n_holes"]),
        Var::calculated_parameter("x_max", real!(ValveFmu, x_max))
            .unit("m")
            .describe("Spool stroke 2*(x_overlap + 2*r_hole)")
            .depends_on(&["A_max", "n_holes", "x_overlap"]),
        Var::calculated_parameter("K_force", real!(ValveFmu, k_force))
            .describe("Coil force per ampere k_spring*x_max/i_max [N/A]")
            .depends_on(&["A_max", "n_holes", "x_overlap", "k_spring", "i_max"]),
    ]
};

impl ValveFmu {
    /// The port solved for the spool where it is now.
    fn update_port(&mut self) -> Result<(), String> {
        let valve = self.valve.as_ref().ok_or("the valve was not initialized")?;
        let port = valve.connect_near(self.spool.x, self.c, self.zc, self.p);
        self.x_spool = self.spool.x;
        self.p = port.p;
        self.mdot = port.mdot;
        self.mdot_supply = port.mdot_supply;
        self.mdot_exhaust = port.mdot_exhaust;
        Ok(())
    }
}

impl StaticModel for ValveFmu {
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "valve",
        "3-way proportional flow valve (SMC VEF 3121 type) with spool dynamics, choked/unchoked orifice flow and a transmission-line port",
        env!("CARGO_PKG_VERSION"),
        DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        2,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn check_parameters(&self) -> Result<(), String> {
        let p = &self.params;
        if p.cd > 1.0 {
            return Err(format!("parameter \"Cd\" = {} must not exceed 1", p.cd));
        }
        if p.p_exhaust >= p.p_supply {
            return Err(format!("parameter \"p_exhaust\" = {} must lie below \"p_supply\" = {}", p.p_exhaust, p.p_supply));
        }
        Ok(())
    }

    fn initialize(&mut self, _ctx: &mut Context) -> Result<(), String> {
        let params = &self.params;
        self.r_hole = params.r_hole();
        self.x_max = params.x_max();
        self.k_force = params.k_force();
        self.spool = Spool::at_rest(&params.spool(), self.i);
        self.valve = Some(Valve::new(params.clone()));
        self.update_port()
    }

    fn do_step(&mut self, _t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        let valve = self.valve.as_ref().ok_or("the valve was not initialized")?;
        self.spool.step(&valve.params.spool(), self.i, h);
        self.update_port()?;
        Ok(StepEnd::Continue)
    }

    fn check_state(&self) -> Result<(), String> {
        let x_max = self.valve.as_ref().map_or(f64::INFINITY, |v| v.params.x_max());
        if !((0.0..=x_max).contains(&self.spool.x) && self.spool.v.is_finite() && self.p > 0.0) {
            return Err(format!(
                "the valve's state is not physical: spool at {} m (stroke {x_max} m) moving at {} m/s, port pressure {} Pa",
                self.spool.x, self.spool.v, self.p
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_reviewed_model_description_is_what_the_code_writes() {
        let reviewed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../xml/valve.xml");
        fmi2_export::model_description::check_reviewed::<super::ValveFmu>(&reviewed).unwrap();
    }

    #[test]
    fn default_impedance_is_the_default_tubes() {
        let zc = air::line_impedance(air::TUBE_DIAMETER, air::T_DEFAULT);
        assert!((super::DEFAULT_ZC / zc - 1.0).abs() < 1e-5);
    }
}
