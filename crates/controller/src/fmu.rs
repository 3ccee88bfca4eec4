//! The `controller` FMU: the variable table of DESIGN §5 around
//! [`Controller`]. Outputs are those of the last sample and hold between
//! samples; a step from t to t + h takes the samples in [t, t + h).

use fmi2_export::{
    input, integer_parameter, output, parameter, Context, DefaultExperiment, Model, ModelInfo, Range, StepEnd, Variable,
};
use serde::{Deserialize, Serialize};

use crate::{Controller, ControllerParams, Mode, Reference};

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ControllerFmu {
    x: f64,
    v: f64,
    x_ref_in: f64,
    i_ext: f64,
    i_ret: f64,
    x_ref: f64,
    e: f64,
    mode: i32,
    kp: f64,
    kd: f64,
    omega_p: f64,
    zeta_p: f64,
    omega_d: f64,
    zeta_d: f64,
    i_center: f64,
    i_max: f64,
    i_deadband: f64,
    sample_time: f64,
    ref_type: i32,
    ref_offset: f64,
    ref_amplitude: f64,
    ref_frequency: f64,
    controller: Option<Controller>,
}

const ALL_KNOWNS: &[&str] = &[
    "x", "v", "x_ref_in", "mode", "Kp", "Kd", "omega_p", "zeta_p", "omega_d", "zeta_d", "i_center", "i_max",
    "i_deadband", "ref_type", "ref_offset", "ref_amplitude", "ref_frequency",
];
const REF_KNOWNS: &[&str] = &["x_ref_in", "ref_type", "ref_offset", "ref_amplitude", "ref_frequency"];

static VARIABLES: [Variable<ControllerFmu>; 22] = {
    let d = ControllerParams::DEFAULT;
    [
        input("x", |m: &mut ControllerFmu| &mut m.x, 0.05).unit("m").describe("Measured piston position"),
        input("v", |m: &mut ControllerFmu| &mut m.v, 0.0).unit("m/s").describe("Measured piston velocity"),
        input("x_ref_in", |m: &mut ControllerFmu| &mut m.x_ref_in, 0.05)
            .unit("m")
            .describe("External reference, used with ref_type = 0"),
        output("i_ext", |m: &mut ControllerFmu| &mut m.i_ext)
            .unit("A")
            .discrete()
            .describe("Current of the extension valve")
            .depends_on(ALL_KNOWNS),
        output("i_ret", |m: &mut ControllerFmu| &mut m.i_ret)
            .unit("A")
            .discrete()
            .describe("Current of the retraction valve")
            .depends_on(ALL_KNOWNS),
        output("x_ref", |m: &mut ControllerFmu| &mut m.x_ref)
            .unit("m")
            .discrete()
            .describe("Reference at the last sample")
            .depends_on(REF_KNOWNS),
        output("e", |m: &mut ControllerFmu| &mut m.e)
            .unit("m")
            .discrete()
            .describe("Tracking error x_ref - x at the last sample")
            .depends_on(&["x", "x_ref_in", "ref_type", "ref_offset", "ref_amplitude", "ref_frequency"]),
        integer_parameter("mode", |m: &mut ControllerFmu| &mut m.mode, 2, 0, 2)
            .describe("0: P, 1: PD, 2: pole/zero cancellation"),
        parameter("Kp", |m: &mut ControllerFmu| &mut m.kp, d.kp)
            .unit("A/m")
            .range(Range::NonNegative)
            .describe("Proportional gain; also PZ's DC gain"),
        parameter("Kd", |m: &mut ControllerFmu| &mut m.kd, d.kd)
            .unit("A.s/m")
            .range(Range::NonNegative)
            .describe("Derivative gain of PD, on (dr/dt - v)"),
        parameter("omega_p", |m: &mut ControllerFmu| &mut m.omega_p, d.omega_p)
            .unit("rad/s")
            .range(Range::Positive)
            .describe("Plant pole frequency PZ cancels (fitted, 0.55 m tubes)"),
        parameter("zeta_p", |m: &mut ControllerFmu| &mut m.zeta_p, d.zeta_p)
            .range(Range::NonNegative)
            .describe("Plant pole damping PZ cancels"),
        parameter("omega_d", |m: &mut ControllerFmu| &mut m.omega_d, 0.0)
            .unit("rad/s")
            .describe("PZ's new pole frequency; <= 0 means 3*omega_p"),
        parameter("zeta_d", |m: &mut ControllerFmu| &mut m.zeta_d, d.zeta_d).range(Range::Positive).describe("PZ's new pole damping"),
        parameter("i_center", |m: &mut ControllerFmu| &mut m.i_center, d.i_center).unit("A").describe("Current that closes the valves"),
        parameter("i_max", |m: &mut ControllerFmu| &mut m.i_max, d.i_max).unit("A").range(Range::Positive).describe("Largest current"),
        parameter("i_deadband", |m: &mut ControllerFmu| &mut m.i_deadband, d.i_deadband)
            .unit("A")
            .range(Range::NonNegative)
            .describe("Dead-band compensation added in the direction of u; 0 turns it off"),
        parameter("sample_time", |m: &mut ControllerFmu| &mut m.sample_time, d.sample_time)
            .unit("s")
            .range(Range::Positive)
            .describe("Sampling period; samples at k*sample_time"),
        integer_parameter("ref_type", |m: &mut ControllerFmu| &mut m.ref_type, 1, 0, 2)
            .describe("0: external x_ref_in, 1: sine, 2: step"),
        parameter("ref_offset", |m: &mut ControllerFmu| &mut m.ref_offset, d.ref_offset).unit("m").describe("Reference offset"),
        parameter("ref_amplitude", |m: &mut ControllerFmu| &mut m.ref_amplitude, d.ref_amplitude)
            .unit("m")
            .describe("Sine amplitude, or the step's height"),
        parameter("ref_frequency", |m: &mut ControllerFmu| &mut m.ref_frequency, d.ref_frequency)
            .unit("Hz")
            .range(Range::NonNegative)
            .describe("Sine frequency"),
    ]
};

impl ControllerFmu {
    fn params(&self) -> ControllerParams {
        ControllerParams {
            mode: match self.mode {
                0 => Mode::P,
                1 => Mode::PD,
                _ => Mode::PZ,
            },
            kp: self.kp,
            kd: self.kd,
            omega_p: self.omega_p,
            zeta_p: self.zeta_p,
            omega_d: if self.omega_d > 0.0 { self.omega_d } else { 3.0 * self.omega_p },
            zeta_d: self.zeta_d,
            i_center: self.i_center,
            i_max: self.i_max,
            i_deadband: self.i_deadband,
            sample_time: self.sample_time,
            reference: match self.ref_type {
                0 => Reference::External,
                1 => Reference::Sine,
                _ => Reference::Step,
            },
            ref_offset: self.ref_offset,
            ref_amplitude: self.ref_amplitude,
            ref_frequency: self.ref_frequency,
        }
    }

    fn update_outputs(&mut self) {
        let last = self.controller.as_ref().expect("initialized").last;
        self.i_ext = last.i_ext;
        self.i_ret = last.i_ret;
        self.x_ref = last.x_ref;
        self.e = last.e;
    }
}

impl Model for ControllerFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "controller",
        description: "Sampled position controller of the pneumatic rig: P, PD or pole/zero cancellation, with valve dead-band compensation",
        version: env!("CARGO_PKG_VERSION"),
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        state_layout: 1,
    };

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn check_parameters(&self) -> Result<(), String> {
        if !(0.0..=self.i_max).contains(&self.i_center) {
            return Err(format!("parameter \"i_center\" = {} must lie in [0, i_max = {}]", self.i_center, self.i_max));
        }
        Ok(())
    }

    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String> {
        self.controller = Some(Controller::new(self.params(), ctx.time, self.x, self.v, self.x_ref_in));
        self.update_outputs();
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        let (x, v, r) = (self.x, self.v, self.x_ref_in);
        self.controller.as_mut().expect("initialized").step(t, h, x, v, r);
        self.update_outputs();
        Ok(StepEnd::Continue)
    }
}
