//! The `cylinder` FMU: the variable table of DESIGN §5 around [`Cylinder`].
//! The flows reported are those of the port equation at the step's end,
//! mdot = (p − c)/Zc with the c used, out of the chamber into the tube.

use fmi2_export::{real, Context, DefaultExperiment, ModelInfo, Range, StaticModel, StepEnd, Variable};
use serde::{Deserialize, Serialize};

use crate::{Cylinder, CylinderParams, Port, ThermalModel, MAX_SUBSTEP, STOP_YIELD};

/// Most internal steps one doStep may take (a doStep of about 52 s).
pub const MAX_SUBSTEPS_PER_STEP: usize = 1 << 20;

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct CylinderFmu {
    c_a: f64,
    zc_a: f64,
    c_b: f64,
    zc_b: f64,
    f_load: f64,
    p_a: f64,
    mdot_a: f64,
    p_b: f64,
    mdot_b: f64,
    x: f64,
    v: f64,
    f_pneumatic: f64,
    t_a: f64,
    t_b: f64,
    m_a: f64,
    m_b: f64,
    params: CylinderParams,
    cylinder: Option<Cylinder>,
}

const STATE_KNOWNS: &[&str] = &["bore", "rod", "stroke", "x0", "p_a0", "p_b0", "p_atm", "F_load"];
const PORT_KNOWNS: &[&str] = &["bore", "rod", "stroke", "x0", "p_a0", "p_b0", "p_atm", "F_load", "c_a", "Zc_a", "c_b", "Zc_b"];

type Var = Variable<CylinderFmu>;

static VARIABLES: [Variable<CylinderFmu>; 38] = {
    let d = CylinderParams::DEFAULT;
    [
        Var::input("c_a", real!(CylinderFmu, c_a), air::P_ATM).unit("Pa").describe("Wave arriving at port A"),
        Var::input("Zc_a", real!(CylinderFmu, zc_a), 0.0)
            .unit("Pa.s/kg")
            .describe("Line impedance at port A; <= 0 closes the port"),
        Var::input("c_b", real!(CylinderFmu, c_b), air::P_ATM).unit("Pa").describe("Wave arriving at port B"),
        Var::input("Zc_b", real!(CylinderFmu, zc_b), 0.0)
            .unit("Pa.s/kg")
            .describe("Line impedance at port B; <= 0 closes the port"),
        Var::input("F_load", real!(CylinderFmu, f_load), 0.0).unit("N").describe("External load; positive opposes extension"),
        Var::output("p_a", real!(CylinderFmu, p_a)).unit("Pa").describe("Pressure in chamber A").depends_on(STATE_KNOWNS),
        Var::output("mdot_a", real!(CylinderFmu, mdot_a))
            .unit("kg/s")
            .describe("Mass flow out of chamber A into its tube")
            .depends_on(PORT_KNOWNS),
        Var::output("p_b", real!(CylinderFmu, p_b)).unit("Pa").describe("Pressure in chamber B").depends_on(STATE_KNOWNS),
        Var::output("mdot_b", real!(CylinderFmu, mdot_b))
            .unit("kg/s")
            .describe("Mass flow out of chamber B into its tube")
            .depends_on(PORT_KNOWNS),
        Var::output("x", real!(CylinderFmu, x)).unit("m").describe("Piston position, 0 = retracted").depends_on(&["x0"]),
        Var::output("v", real!(CylinderFmu, v)).unit("m/s").describe("Piston velocity").depends_on(&[]),
        Var::output("F_pneumatic", real!(CylinderFmu, f_pneumatic))
            .unit("N")
            .describe("p_a*A_A - p_b*A_B - p_atm*A_rod")
            .depends_on(STATE_KNOWNS),
        Var::output("T_a", real!(CylinderFmu, t_a)).unit("K").describe("Air temperature in chamber A").depends_on(&["T"]),
        Var::output("T_b", real!(CylinderFmu, t_b)).unit("K").describe("Air temperature in chamber B").depends_on(&["T"]),
        Var::output("m_a", real!(CylinderFmu, m_a)).unit("kg").describe("Air mass in chamber A").depends_on(STATE_KNOWNS),
        Var::output("m_b", real!(CylinderFmu, m_b)).unit("kg").describe("Air mass in chamber B").depends_on(STATE_KNOWNS),
        Var::parameter("bore", real!(CylinderFmu, params.bore), d.bore).unit("m").range(Range::Positive).describe("Bore"),
        Var::parameter("rod", real!(CylinderFmu, params.rod), d.rod)
            .unit("m")
            .range(Range::NonNegative)
            .describe("Rod diameter, less than the bore"),
        Var::parameter("stroke", real!(CylinderFmu, params.stroke), d.stroke).unit("m").range(Range::Positive).describe("Stroke"),
        Var::parameter("V_dead_a", real!(CylinderFmu, params.v_dead_a), d.v_dead_a)
            .unit("m3")
            .range(Range::Positive)
            .describe("Dead volume of chamber A"),
        Var::parameter("V_dead_b", real!(CylinderFmu, params.v_dead_b), d.v_dead_b)
            .unit("m3")
            .range(Range::Positive)
            .describe("Dead volume of chamber B"),
        Var::parameter("mass", real!(CylinderFmu, params.mass), d.mass).unit("kg").range(Range::Positive).describe("Moving mass"),
        Var::parameter("b_viscous", real!(CylinderFmu, params.b_viscous), d.b_viscous)
            .unit("N.s/m")
            .range(Range::NonNegative)
            .describe("Viscous friction"),
        Var::parameter("F_coulomb", real!(CylinderFmu, params.f_coulomb), d.f_coulomb)
            .unit("N")
            .range(Range::NonNegative)
            .describe("Coulomb friction"),
        Var::parameter("v_stribeck", real!(CylinderFmu, params.v_stribeck), d.v_stribeck)
            .unit("m/s")
            .range(Range::Positive)
            .describe("Velocity scale of the tanh regularized Coulomb friction"),
        Var::parameter("k_stop", real!(CylinderFmu, params.k_stop), d.k_stop)
            .unit("N/m")
            .range(Range::Positive)
            .describe("End-stop stiffness"),
        Var::parameter("b_stop", real!(CylinderFmu, params.b_stop), d.b_stop)
            .unit("N.s/m")
            .range(Range::NonNegative)
            .describe("End-stop damping"),
        Var::parameter("alpha", real!(CylinderFmu, params.alpha), d.alpha)
            .range(Range::Between(1.0, 1.67))
            .describe("Polytropic exponent of compression"),
        Var::parameter("alpha_in", real!(CylinderFmu, params.alpha_in), d.alpha_in)
            .range(Range::Between(1.0, 1.67))
            .describe("Polytropic exponent of charging"),
        Var::parameter("alpha_out", real!(CylinderFmu, params.alpha_out), d.alpha_out)
            .range(Range::Between(1.0, 1.67))
            .describe("Polytropic exponent of discharging"),
        Var::parameter("T", real!(CylinderFmu, params.temperature), d.temperature)
            .unit("K")
            .range(Range::Positive)
            .describe("Air temperature"),
        Var::parameter("p_atm", real!(CylinderFmu, params.p_atm), d.p_atm)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Ambient pressure on the rod"),
        Var::parameter("x0", real!(CylinderFmu, params.x0), d.x0).unit("m").describe("Initial position, within the stroke"),
        Var::parameter("p_a0", real!(CylinderFmu, params.p_a0), d.p_a0)
            .unit("Pa")
            .describe("Initial pressure in A; <= 0 balances p_b0 and the start F_load"),
        Var::integer_parameter(
            "thermal_model",
            |m| m.params.thermal_model as i32,
            |m, k| m.params.thermal_model = ThermalModel::from_index(k),
            1,
            0,
            1,
        )
        .describe("0: polytropic at constant temperature (Richer & Hurmuzlu), 1: energy equation with wall heat"),
        Var::parameter("h_wall", real!(CylinderFmu, params.h_wall), d.h_wall)
            .unit("W/(m2.K)")
            .range(Range::NonNegative)
            .describe("Wall heat-transfer coefficient of the energy equation; 0 is adiabatic"),
        Var::parameter("T_wall", real!(CylinderFmu, params.t_wall), d.t_wall)
            .unit("K")
            .range(Range::Positive)
            .describe("Wall temperature of the energy equation"),
        Var::parameter("p_b0", real!(CylinderFmu, params.p_b0), d.p_b0)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Initial pressure in B"),
    ]
};

impl CylinderFmu {
    fn ports(&self) -> (Port, Port) {
        (Port { c: self.c_a, zc: self.zc_a }, Port { c: self.c_b, zc: self.zc_b })
    }

    fn update_outputs(&mut self) {
        let Some(cyl) = &self.cylinder else { return };
        self.p_a = cyl.p_a;
        self.p_b = cyl.p_b;
        [self.mdot_a, self.mdot_b] = cyl.port_flows();
        self.x = cyl.x;
        self.v = cyl.v;
        self.f_pneumatic = cyl.f_pneumatic();
        self.t_a = cyl.t_a;
        self.t_b = cyl.t_b;
        self.m_a = cyl.m_a;
        self.m_b = cyl.m_b;
    }
}

impl StaticModel for CylinderFmu {
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "cylinder",
        "Double-acting pneumatic cylinder: chambers with an energy equation (or polytropic) on transmission-line ports, viscous and Coulomb friction, end stops",
        env!("CARGO_PKG_VERSION"),
        DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        3,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn check_parameters(&self) -> Result<(), String> {
        let p = &self.params;
        if p.rod >= p.bore {
            return Err(format!("parameter \"rod\" = {} must be smaller than \"bore\" = {}", p.rod, p.bore));
        }
        if !(0.0..=p.stroke).contains(&p.x0) {
            return Err(format!("parameter \"x0\" = {} must lie in [0, stroke = {}]", p.x0, p.stroke));
        }
        let p_a0 = p.initial_p_a(self.f_load);
        if p_a0 <= 0.0 {
            return Err(format!(
                "the force balance gives p_a0 = {p_a0} Pa for \"F_load\" = {}; set \"p_a0\" or a smaller load",
                self.f_load
            ));
        }
        Ok(())
    }

    fn initialize(&mut self, _ctx: &mut Context) -> Result<(), String> {
        let mut cyl = Cylinder::new(self.params, self.f_load);
        let (a, b) = self.ports();
        cyl.connect(a, b);
        self.cylinder = Some(cyl);
        self.update_outputs();
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        if h / MAX_SUBSTEP > MAX_SUBSTEPS_PER_STEP as f64 {
            return Err(format!(
                "a step of {h:e} s would take more than {MAX_SUBSTEPS_PER_STEP} internal steps of {MAX_SUBSTEP:e} s; take shorter steps"
            ));
        }
        let (a, b) = self.ports();
        let cyl = self.cylinder.as_mut().ok_or("the cylinder was not initialized")?;
        cyl.step(h, a, b, self.f_load);
        self.update_outputs();
        Ok(StepEnd::Continue)
    }

    fn check_state(&self) -> Result<(), String> {
        if let Some(c) = &self.cylinder {
            let travel = -STOP_YIELD..=c.params.stroke + STOP_YIELD;
            let positive = [c.p_a, c.p_b, c.m_a, c.m_b, c.t_a, c.t_b].iter().all(|&q| q > 0.0);
            if !(positive && travel.contains(&c.x) && c.v.is_finite()) {
                return Err(format!(
                    "the cylinder's state is not physical: p = {}, {} Pa, m = {:e}, {:e} kg, T = {}, {} K, x = {} m, v = {} m/s",
                    c.p_a, c.p_b, c.m_a, c.m_b, c.t_a, c.t_b, c.x, c.v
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
        let reviewed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../xml/cylinder.xml");
        fmi2_export::model_description::check_reviewed::<super::CylinderFmu>(&reviewed).unwrap();
    }
}
