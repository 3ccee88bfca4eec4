//! The `controller` FMU: the variable table of DESIGN §5 around
//! [`Controller`]. Outputs are those of the last sample and hold between
//! samples; a step from t to t + h takes the samples in [t, t + h).

use fmi2_export::{real, Context, DefaultExperiment, ModelInfo, Range, StaticModel, StepEnd, Variable};
use serde::{Deserialize, Serialize};

use crate::{Controller, ControllerParams, Mode, Reference};

/// Most samples one doStep may take.
pub const MAX_SAMPLES_PER_STEP: usize = 1 << 20;
/// Sample instants are counted exactly up to 2^53.
const MAX_SAMPLE_INDEX: f64 = 9.007_199_254_740_992e15;

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ControllerFmu {
    x: f64,
    v: f64,
    x_ref_in: f64,
    i_ext: f64,
    i_ret: f64,
    x_ref: f64,
    e: f64,
    /// As set; `omega_d` ≤ 0 stands for 3·omega_p ([`ControllerFmu::params`]).
    params: ControllerParams,
    controller: Option<Controller>,
    /// x_ref_in at initialization, to warn once when an internal
    /// reference leaves a changed x_ref_in unused.
    x_ref_in_at_start: f64,
    warned_unused_reference: bool,
}

const ALL_KNOWNS: &[&str] = &[
    "x",
    "v",
    "x_ref_in",
    "mode",
    "Kp",
    "Kd",
    "omega_p",
    "zeta_p",
    "omega_d",
    "zeta_d",
    "i_center",
    "i_max",
    "i_deadband",
    "ref_type",
    "ref_offset",
    "ref_amplitude",
    "ref_frequency",
];
const REF_KNOWNS: &[&str] = &["x_ref_in", "ref_type", "ref_offset", "ref_amplitude", "ref_frequency"];

type Var = Variable<ControllerFmu>;

static VARIABLES: [Variable<ControllerFmu>; 22] = {
    let d = ControllerParams::DEFAULT;
    [
        Var::input("x", real!(ControllerFmu, x), 0.05).unit("m").describe("Measured piston position"),
        Var::input("v", real!(ControllerFmu, v), 0.0).unit("m/s").describe("Measured piston velocity"),
        Var::input("x_ref_in", real!(ControllerFmu, x_ref_in), 0.05)
            .unit("m")
            .describe("External reference, used with ref_type = 0"),
        Var::output("i_ext", real!(ControllerFmu, i_ext))
            .unit("A")
            .discrete()
            .describe("Current of the extension valve")
            .depends_on(ALL_KNOWNS),
        Var::output("i_ret", real!(ControllerFmu, i_ret))
            .unit("A")
            .discrete()
            .describe("Current of the retraction valve")
            .depends_on(ALL_KNOWNS),
        Var::output("x_ref", real!(ControllerFmu, x_ref))
            .unit("m")
            .discrete()
            .describe("Reference at the last sample")
            .depends_on(REF_KNOWNS),
        Var::output("e", real!(ControllerFmu, e))
            .unit("m")
            .discrete()
            .describe("Tracking error x_ref - x at the last sample")
            .depends_on(&["x", "x_ref_in", "ref_type", "ref_offset", "ref_amplitude", "ref_frequency"]),
        Var::integer_parameter("mode", |m| m.params.mode as i32, |m, k| m.params.mode = Mode::from_index(k), 2, 0, 2)
            .describe("0: P, 1: PD, 2: pole/zero cancellation"),
        Var::parameter("Kp", real!(ControllerFmu, params.kp), d.kp)
            .unit("A/m")
            .range(Range::NonNegative)
            .describe("Proportional gain; also PZ's DC gain"),
        Var::parameter("Kd", real!(ControllerFmu, params.kd), d.kd)
            .unit("A.s/m")
            .range(Range::NonNegative)
            .describe("Derivative gain of PD, on (dr/dt - v)"),
        Var::parameter("omega_p", real!(ControllerFmu, params.omega_p), d.omega_p)
            .unit("rad/s")
            .range(Range::Positive)
            .describe("Plant pole frequency PZ cancels (fitted, 0.55 m tubes)"),
        Var::parameter("zeta_p", real!(ControllerFmu, params.zeta_p), d.zeta_p)
            .range(Range::NonNegative)
            .describe("Plant pole damping PZ cancels"),
        Var::parameter("omega_d", real!(ControllerFmu, params.omega_d), 0.0)
            .unit("rad/s")
            .describe("PZ's new pole frequency; <= 0 means 3*omega_p"),
        Var::parameter("zeta_d", real!(ControllerFmu, params.zeta_d), d.zeta_d)
            .range(Range::Positive)
            .describe("PZ's new pole damping"),
        Var::parameter("i_center", real!(ControllerFmu, params.i_center), d.i_center)
            .unit("A")
            .describe("Current that closes the valves"),
        Var::parameter("i_max", real!(ControllerFmu, params.i_max), d.i_max)
            .unit("A")
            .range(Range::Positive)
            .describe("Largest current"),
        Var::parameter("i_deadband", real!(ControllerFmu, params.i_deadband), d.i_deadband)
            .unit("A")
            .range(Range::NonNegative)
            .describe("Dead-band compensation added in the direction of u; 0 turns it off"),
        Var::parameter("sample_time", real!(ControllerFmu, params.sample_time), d.sample_time)
            .unit("s")
            .range(Range::Positive)
            .describe("Sampling period; samples at k*sample_time"),
        Var::integer_parameter(
            "ref_type",
            |m| m.params.reference as i32,
            |m, k| m.params.reference = Reference::from_index(k),
            1,
            0,
            2,
        )
        .describe("0: external x_ref_in, 1: sine, 2: step"),
        Var::parameter("ref_offset", real!(ControllerFmu, params.ref_offset), d.ref_offset)
            .unit("m")
            .describe("Reference offset"),
        Var::parameter("ref_amplitude", real!(ControllerFmu, params.ref_amplitude), d.ref_amplitude)
            .unit("m")
            .describe("Sine amplitude, or the step's height"),
        Var::parameter("ref_frequency", real!(ControllerFmu, params.ref_frequency), d.ref_frequency)
            .unit("Hz")
            .range(Range::NonNegative)
            .describe("Sine frequency"),
    ]
};

impl ControllerFmu {
    /// The parameters as the controller runs them: PZ's omega_d resolved.
    fn params(&self) -> ControllerParams {
        let p = &self.params;
        let omega_d = if p.omega_d > 0.0 { p.omega_d } else { 3.0 * p.omega_p };
        ControllerParams { omega_d, ..self.params }
    }

    fn update_outputs(&mut self) {
        let Some(controller) = &self.controller else { return };
        let last = controller.last;
        self.i_ext = last.i_ext;
        self.i_ret = last.i_ret;
        self.x_ref = last.x_ref;
        self.e = last.e;
    }
}

impl StaticModel for ControllerFmu {
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "controller",
        "Sampled position controller of the pneumatic rig: P, PD or pole/zero cancellation, with valve dead-band compensation",
        env!("CARGO_PKG_VERSION"),
        DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 2e-4 },
        2,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn check_parameters(&self) -> Result<(), String> {
        let p = &self.params;
        if !(0.0..=p.i_max).contains(&p.i_center) {
            return Err(format!("parameter \"i_center\" = {} must lie in [0, i_max = {}]", p.i_center, p.i_max));
        }
        Ok(())
    }

    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String> {
        // Sample instants are k·sample_time with k counted exactly in an i64.
        let samples = ctx.time.abs() / self.params.sample_time;
        if samples > MAX_SAMPLE_INDEX {
            return Err(format!(
                "the start time {} s is {samples:e} sample times from 0; sample instants are counted exactly only up to {MAX_SAMPLE_INDEX:e}",
                ctx.time
            ));
        }
        let controller = Controller::new(self.params(), ctx.time, self.x, self.v, self.x_ref_in);
        self.x_ref_in_at_start = self.x_ref_in;
        self.controller = Some(controller);
        self.update_outputs();
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, ctx: &mut Context) -> Result<StepEnd, String> {
        if self.params.reference != Reference::External
            && self.x_ref_in != self.x_ref_in_at_start
            && !self.warned_unused_reference
        {
            self.warned_unused_reference = true;
            ctx.warn(&format!(
                "x_ref_in changed to {} at t = {t}, but ref_type = {} follows the internal reference; \
                 set ref_type = 0 to track x_ref_in",
                self.x_ref_in, self.params.reference as i32
            ));
        }
        let sample_time = self.params.sample_time;
        if h / sample_time > MAX_SAMPLES_PER_STEP as f64 || (t + h).abs() / sample_time > MAX_SAMPLE_INDEX {
            return Err(format!(
                "a step of {h:e} s from t = {t} s at a sample time of {sample_time:e} s would take more than \
                 {MAX_SAMPLES_PER_STEP} samples, or count past {MAX_SAMPLE_INDEX:e} sample instants"
            ));
        }
        let controller = self.controller.as_mut().ok_or("the controller was not initialized")?;
        controller.step(t, h, self.x, self.v, self.x_ref_in);
        self.update_outputs();
        Ok(StepEnd::Continue)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_reviewed_model_description_is_what_the_code_writes() {
        let reviewed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../xml/controller.xml");
        fmi2_export::model_description::check_reviewed::<super::ControllerFmu>(&reviewed).unwrap();
    }
}
