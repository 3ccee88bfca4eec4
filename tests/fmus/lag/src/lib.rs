//! A test FMU: the first-order lag τ·y' = u − y, integrated exactly over
//! each step with u held. Not part of the rig: packing tests use it.

use fmi2_export::{real, Context, DefaultExperiment, ModelInfo, Range, StaticModel, StepEnd, Variable};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Lag {
    u: f64,
    y: f64,
    tau: f64,
    y0: f64,
}

type Var = Variable<Lag>;

static VARIABLES: [Variable<Lag>; 4] = [
    Var::input("u", real!(Lag, u), 0.0).describe("Input"),
    Var::output("y", real!(Lag, y)).describe("Output, lagging u").depends_on(&["y0"]),
    Var::parameter("tau", real!(Lag, tau), 0.1).unit("s").range(Range::Positive).describe("Time constant"),
    Var::parameter("y0", real!(Lag, y0), 0.0).describe("Initial output"),
];

impl StaticModel for Lag {
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "lag",
        "Test FMU: first-order lag tau*dy/dt = u - y",
        "1",
        DefaultExperiment { start_time: 0.0, stop_time: 2.0, step_size: 0.01 },
        1,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn initialize(&mut self, _ctx: &mut Context) -> Result<(), String> {
        self.y = self.y0;
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        self.y = self.u + (self.y - self.u) * (-h / self.tau).exp();
        Ok(StepEnd::Continue)
    }
}

fmi2_export::export_fmu!(Lag);
