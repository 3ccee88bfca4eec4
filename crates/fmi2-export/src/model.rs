//! What a model crate implements: its table, its checks and its physics.

use serde::{de::DeserializeOwned, Serialize};

use crate::logger::{Category, Logger};
use crate::variables::Variable;

/// Fixed facts about a model, written to the modelDescription.
pub struct ModelInfo {
    /// Also the modelIdentifier and the name of the shared library.
    pub identifier: &'static str,
    pub description: &'static str,
    pub version: &'static str,
    pub default_experiment: DefaultExperiment,
    /// The layout of the model's serialized state. Bump it when the
    /// model's fields change: a serialized FMU state of another layout is
    /// refused, though its GUID (the modelDescription's) is the same.
    pub state_layout: u32,
}

pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub step_size: f64,
}

/// How a communication step ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StepEnd {
    Continue,
    /// The model ends the simulation: fmi2DoStep returns fmi2Discard and
    /// fmi2GetBooleanStatus(fmi2Terminated) answers true.
    Terminate(String),
}

/// What the framework lends a model while it computes.
pub struct Context<'a> {
    pub(crate) logger: &'a mut Logger,
    /// The resources folder of the unpacked FMU, when the importer gave one.
    pub resources: Option<&'a std::path::Path>,
    /// The FMU's time: the start time during initialization.
    pub time: f64,
}

impl Context<'_> {
    /// A debug message in category `logEvents`, shown when debug logging is on.
    pub fn log_event(&mut self, message: &str) {
        self.logger.log(Category::Events, message);
    }

    /// A warning; the call still returns fmi2OK.
    pub fn warn(&mut self, message: &str) {
        self.logger.log(Category::Warning, message);
    }
}

/// A co-simulation model. `Default` gives the state before start values are
/// applied; the whole struct is the FMU state, so it must hold no pointers.
pub trait Model: Default + Clone + Serialize + DeserializeOwned + 'static {
    const INFO: ModelInfo;

    /// The variable table, `time` excluded.
    fn variables() -> &'static [Variable<Self>];

    /// Checks that involve more than one parameter, run at
    /// fmi2ExitInitializationMode after each variable's own range. The error
    /// names the offending variable.
    fn check_parameters(&self) -> Result<(), String> {
        Ok(())
    }

    /// Computes calculated parameters, the initial state and the initial
    /// outputs from parameters and inputs. Called in Initialization Mode
    /// whenever a value is read after a change, and at its exit.
    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String>;

    /// Advances from `t` to `t + h` with the inputs held.
    fn do_step(&mut self, t: f64, h: f64, ctx: &mut Context) -> Result<StepEnd, String>;
}
