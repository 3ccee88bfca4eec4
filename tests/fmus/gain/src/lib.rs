//! A test FMU: y = k·(r − u), the error amplifier of a feedback loop. Not
//! part of the rig: packing tests use it.

use fmi2_export::{real, Context, DefaultExperiment, ModelInfo, StaticModel, StepEnd, Variable};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Gain {
    r: f64,
    u: f64,
    y: f64,
    k: f64,
}

type Var = Variable<Gain>;

static VARIABLES: [Variable<Gain>; 4] = [
    Var::input("r", real!(Gain, r), 1.0).describe("Reference"),
    Var::input("u", real!(Gain, u), 0.0).describe("Feedback"),
    Var::output("y", real!(Gain, y)).describe("k*(r - u) of the last step's inputs").depends_on(&["r", "u", "k"]),
    Var::parameter("k", real!(Gain, k), 2.0).describe("Gain"),
];

impl StaticModel for Gain {
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "gain",
        "Test FMU: y = k*(r - u)",
        "1",
        DefaultExperiment { start_time: 0.0, stop_time: 2.0, step_size: 0.01 },
        1,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn initialize(&mut self, _ctx: &mut Context) -> Result<(), String> {
        self.y = self.k * (self.r - self.u);
        Ok(())
    }

    fn do_step(&mut self, _t: f64, _h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        self.y = self.k * (self.r - self.u);
        Ok(StepEnd::Continue)
    }
}

fmi2_export::export_fmu!(Gain);
