//! The `cylinder` FMU: the variable table of DESIGN §5 around [`Cylinder`].
//! The flows reported are those of the port equation at the step's end,
//! mdot = (p − c)/Zc with the c used, out of the chamber into the tube.

use fmi2_export::{input, output, parameter, Context, DefaultExperiment, Model, ModelInfo, Range, StepEnd, Variable};
use serde::{Deserialize, Serialize};

use crate::{Cylinder, CylinderParams, Port};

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
    params: ParamFields,
    cylinder: Option<Cylinder>,
}

/// The parameters as the table sees them.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct ParamFields {
    bore: f64,
    rod: f64,
    stroke: f64,
    v_dead_a: f64,
    v_dead_b: f64,
    mass: f64,
    b_viscous: f64,
    f_coulomb: f64,
    v_stribeck: f64,
    k_stop: f64,
    b_stop: f64,
    alpha: f64,
    alpha_in: f64,
    alpha_out: f64,
    temperature: f64,
    p_atm: f64,
    x0: f64,
    p_a0: f64,
    p_b0: f64,
}

const STATE_KNOWNS: &[&str] = &["bore", "rod", "stroke", "x0", "p_a0", "p_b0", "p_atm", "F_load"];
const PORT_KNOWNS: &[&str] = &["bore", "rod", "stroke", "x0", "p_a0", "p_b0", "p_atm", "F_load", "c_a", "Zc_a", "c_b", "Zc_b"];

static VARIABLES: [Variable<CylinderFmu>; 31] = {
    let d = CylinderParams::DEFAULT;
    [
        input("c_a", |m: &mut CylinderFmu| &mut m.c_a, air::P_ATM).unit("Pa").describe("Wave arriving at port A"),
        input("Zc_a", |m: &mut CylinderFmu| &mut m.zc_a, 0.0)
            .unit("Pa.s/kg")
            .describe("Line impedance at port A; <= 0 closes the port"),
        input("c_b", |m: &mut CylinderFmu| &mut m.c_b, air::P_ATM).unit("Pa").describe("Wave arriving at port B"),
        input("Zc_b", |m: &mut CylinderFmu| &mut m.zc_b, 0.0)
            .unit("Pa.s/kg")
            .describe("Line impedance at port B; <= 0 closes the port"),
        input("F_load", |m: &mut CylinderFmu| &mut m.f_load, 0.0)
            .unit("N")
            .describe("External load; positive opposes extension"),
        output("p_a", |m: &mut CylinderFmu| &mut m.p_a).unit("Pa").describe("Pressure in chamber A").depends_on(STATE_KNOWNS),
        output("mdot_a", |m: &mut CylinderFmu| &mut m.mdot_a)
            .unit("kg/s")
            .describe("Mass flow out of chamber A into its tube")
            .depends_on(PORT_KNOWNS),
        output("p_b", |m: &mut CylinderFmu| &mut m.p_b).unit("Pa").describe("Pressure in chamber B").depends_on(STATE_KNOWNS),
        output("mdot_b", |m: &mut CylinderFmu| &mut m.mdot_b)
            .unit("kg/s")
            .describe("Mass flow out of chamber B into its tube")
            .depends_on(PORT_KNOWNS),
        output("x", |m: &mut CylinderFmu| &mut m.x).unit("m").describe("Piston position, 0 = retracted").depends_on(&["x0"]),
        output("v", |m: &mut CylinderFmu| &mut m.v).unit("m/s").describe("Piston velocity").depends_on(&[]),
        output("F_pneumatic", |m: &mut CylinderFmu| &mut m.f_pneumatic)
            .unit("N")
            .describe("p_a*A_A - p_b*A_B - p_atm*A_rod")
            .depends_on(STATE_KNOWNS),
        parameter("bore", |m: &mut CylinderFmu| &mut m.params.bore, d.bore).unit("m").range(Range::Positive).describe("Bore"),
        parameter("rod", |m: &mut CylinderFmu| &mut m.params.rod, d.rod)
            .unit("m")
            .range(Range::NonNegative)
            .describe("Rod diameter, less than the bore"),
        parameter("stroke", |m: &mut CylinderFmu| &mut m.params.stroke, d.stroke).unit("m").range(Range::Positive).describe("Stroke"),
        parameter("V_dead_a", |m: &mut CylinderFmu| &mut m.params.v_dead_a, d.v_dead_a)
            .unit("m3")
            .range(Range::Positive)
            .describe("Dead volume of chamber A"),
        parameter("V_dead_b", |m: &mut CylinderFmu| &mut m.params.v_dead_b, d.v_dead_b)
            .unit("m3")
            .range(Range::Positive)
            .describe("Dead volume of chamber B"),
        parameter("mass", |m: &mut CylinderFmu| &mut m.params.mass, d.mass).unit("kg").range(Range::Positive).describe("Moving mass"),
        parameter("b_viscous", |m: &mut CylinderFmu| &mut m.params.b_viscous, d.b_viscous)
            .unit("N.s/m")
            .range(Range::NonNegative)
            .describe("Viscous friction"),
        parameter("F_coulomb", |m: &mut CylinderFmu| &mut m.params.f_coulomb, d.f_coulomb)
            .unit("N")
            .range(Range::NonNegative)
            .describe("Coulomb friction"),
        parameter("v_stribeck", |m: &mut CylinderFmu| &mut m.params.v_stribeck, d.v_stribeck)
            .unit("m/s")
            .range(Range::Positive)
            .describe("Velocity scale of the tanh regularized Coulomb friction"),
        parameter("k_stop", |m: &mut CylinderFmu| &mut m.params.k_stop, d.k_stop)
            .unit("N/m")
            .range(Range::Positive)
            .describe("End-stop stiffness"),
        parameter("b_stop", |m: &mut CylinderFmu| &mut m.params.b_stop, d.b_stop)
            .unit("N.s/m")
            .range(Range::NonNegative)
            .describe("End-stop damping"),
        parameter("alpha", |m: &mut CylinderFmu| &mut m.params.alpha, d.alpha)
            .range(Range::Between(1.0, 1.67))
            .describe("Polytropic exponent of compression"),
        parameter("alpha_in", |m: &mut CylinderFmu| &mut m.params.alpha_in, d.alpha_in)
            .range(Range::Between(1.0, 1.67))
            .describe("Polytropic exponent of charging"),
        parameter("alpha_out", |m: &mut CylinderFmu| &mut m.params.alpha_out, d.alpha_out)
            .range(Range::Between(1.0, 1.67))
            .describe("Polytropic exponent of discharging"),
        parameter("T", |m: &mut CylinderFmu| &mut m.params.temperature, d.temperature)
            .unit("K")
            .range(Range::Positive)
            .describe("Air temperature"),
        parameter("p_atm", |m: &mut CylinderFmu| &mut m.params.p_atm, d.p_atm)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Ambient pressure on the rod"),
        parameter("x0", |m: &mut CylinderFmu| &mut m.params.x0, d.x0).unit("m").describe("Initial position, within the stroke"),
        parameter("p_a0", |m: &mut CylinderFmu| &mut m.params.p_a0, d.p_a0)
            .unit("Pa")
            .describe("Initial pressure in A; <= 0 balances p_b0 and the start F_load"),
        parameter("p_b0", |m: &mut CylinderFmu| &mut m.params.p_b0, d.p_b0)
            .unit("Pa")
            .range(Range::Positive)
            .describe("Initial pressure in B"),
    ]
};

impl CylinderFmu {
    fn params(&self) -> CylinderParams {
        let f = &self.params;
        CylinderParams {
            bore: f.bore,
            rod: f.rod,
            stroke: f.stroke,
            v_dead_a: f.v_dead_a,
            v_dead_b: f.v_dead_b,
            mass: f.mass,
            b_viscous: f.b_viscous,
            f_coulomb: f.f_coulomb,
            v_stribeck: f.v_stribeck,
            k_stop: f.k_stop,
            b_stop: f.b_stop,
            alpha: f.alpha,
            alpha_in: f.alpha_in,
            alpha_out: f.alpha_out,
            temperature: f.temperature,
            p_atm: f.p_atm,
            x0: f.x0,
            p_a0: f.p_a0,
            p_b0: f.p_b0,
        }
    }

    fn ports(&self) -> (Port, Port) {
        (Port { c: self.c_a, zc: self.zc_a }, Port { c: self.c_b, zc: self.zc_b })
    }

    fn update_outputs(&mut self) {
        let cyl = self.cylinder.as_ref().expect("initialized");
        self.p_a = cyl.p_a;
        self.p_b = cyl.p_b;
        [self.mdot_a, self.mdot_b] = cyl.port_flows();
        self.x = cyl.x;
        self.v = cyl.v;
        self.f_pneumatic = cyl.f_pneumatic();
    }
}

impl Model for CylinderFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "cylinder",
        description: "Double-acting pneumatic cylinder: polytropic chambers on transmission-line ports, viscous and Coulomb friction, end stops",
        version: env!("CARGO_PKG_VERSION"),
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        state_layout: 1,
    };

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn check_parameters(&self) -> Result<(), String> {
        let p = self.params();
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
        let mut cyl = Cylinder::new(self.params(), self.f_load);
        let (a, b) = self.ports();
        cyl.connect(a, b);
        self.cylinder = Some(cyl);
        self.update_outputs();
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        let (a, b) = self.ports();
        let load = self.f_load;
        self.cylinder.as_mut().expect("initialized").step(h, a, b, load);
        self.update_outputs();
        Ok(StepEnd::Continue)
    }
}
