//! What a model implements. [`Model`] is the framework's view of any model,
//! including one whose variable table is built at run time from its
//! resources (a packed system). Component crates implement the shorter
//! [`StaticModel`]: a `static` table, the physics, and nothing else; a
//! blanket impl turns it into a [`Model`] (start values from the table,
//! FMU state through serde).

use std::borrow::Cow;
use std::path::Path;

use serde::{de::DeserializeOwned, Serialize};

use crate::logger::{Category, Logger};
use crate::variables::{Field, Start, Variable};

/// Facts about a model, written to the modelDescription.
pub struct ModelInfo {
    /// Also the modelIdentifier and the name of the shared library.
    pub identifier: Cow<'static, str>,
    pub description: Cow<'static, str>,
    pub version: Cow<'static, str>,
    pub default_experiment: DefaultExperiment,
    /// The layout of the model's serialized state. Bump it when the
    /// model's fields change: a serialized FMU state of another layout is
    /// refused, though its GUID (the modelDescription's) is the same.
    pub state_layout: u32,
    pub can_handle_variable_step: bool,
    /// Whether FMU states can be taken, set and serialized.
    pub can_get_and_set_state: bool,
    /// canBeInstantiatedOnlyOncePerProcess: a packed system holding an FMU
    /// that says so says so too.
    pub once_per_process: bool,
}

impl ModelInfo {
    /// The facts of a static model: variable steps and FMU states supported.
    pub const fn new(
        identifier: &'static str,
        description: &'static str,
        version: &'static str,
        default_experiment: DefaultExperiment,
        state_layout: u32,
    ) -> Self {
        ModelInfo {
            identifier: Cow::Borrowed(identifier),
            description: Cow::Borrowed(description),
            version: Cow::Borrowed(version),
            default_experiment,
            state_layout,
            can_handle_variable_step: true,
            can_get_and_set_state: true,
            once_per_process: false,
        }
    }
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
    pub resources: Option<&'a Path>,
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

    /// A message in any category: for a model that relays the messages of
    /// the models inside it.
    pub fn log(&mut self, category: Category, message: &str) {
        self.logger.log(category, message);
    }
}

/// The value store of a model whose table is built at run time:
/// [`Field::Slot`]`(kind, k)` is entry k of the slice of that kind.
#[derive(Default)]
pub struct Slots<'a> {
    pub reals: &'a mut [f64],
    pub integers: &'a mut [i32],
    pub booleans: &'a mut [bool],
    pub strings: &'a mut [String],
}

/// Any model, as the framework drives it.
pub trait Model: Sized + 'static {
    /// Whether every instance of the type has the same description (a
    /// static table and info), so that its GUID can be computed once.
    const DESCRIPTION_IS_STATIC: bool = false;

    /// A new model with its start values, at fmi2Instantiate.
    fn instantiate(ctx: &mut Context) -> Result<Self, String>;

    fn info(&self) -> &ModelInfo;

    /// The variable table, `time` excluded. It must not change after
    /// instantiation.
    fn variables(&self) -> &[Variable<Self>];

    /// The store behind [`Field::Slot`] entries.
    fn slots(&mut self) -> Slots<'_> {
        Slots::default()
    }

    /// Checks that involve more than one parameter, run at
    /// fmi2ExitInitializationMode after each variable's own range. The error
    /// names the offending variable.
    fn check_parameters(&self) -> Result<(), String>;

    /// Computes calculated parameters, the initial state and the initial
    /// outputs from parameters and inputs. Called in Initialization Mode
    /// whenever a value is read after a change, and at its exit.
    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String>;

    /// Advances from `t` to `t + h` with the inputs held.
    fn do_step(&mut self, t: f64, h: f64, ctx: &mut Context) -> Result<StepEnd, String>;

    /// Back to the start values (fmi2Reset).
    fn reset(&mut self, ctx: &mut Context) -> Result<(), String>;

    /// fmi2Terminate.
    fn terminate(&mut self, _ctx: &mut Context) -> Result<(), String> {
        Ok(())
    }

    /// Appends the model's state, as bytes only it needs to read.
    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), String>;

    /// Takes a state that [`Model::save_state`] wrote, or refuses it and
    /// stays as it was. Never trusts the bytes: they may be corrupt.
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String>;
}

/// A model with a `static` table: what a component crate implements.
/// `Default` gives the state before start values are applied; the whole
/// struct is the FMU state, so it must hold no pointers.
pub trait StaticModel: Default + Clone + Serialize + DeserializeOwned + 'static {
    const INFO: &'static ModelInfo;

    /// The variable table, `time` excluded.
    fn variables() -> &'static [Variable<Self>];

    /// Checks that involve more than one parameter (see [`Model::check_parameters`]).
    fn check_parameters(&self) -> Result<(), String> {
        Ok(())
    }

    /// Whether a restored FMU state is physically possible (positive
    /// pressures and masses, say), after its Real variables were found finite.
    fn check_state(&self) -> Result<(), String> {
        Ok(())
    }

    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String>;

    fn do_step(&mut self, t: f64, h: f64, ctx: &mut Context) -> Result<StepEnd, String>;

    /// The model with every start value of its table applied.
    fn with_start_values() -> Self {
        let mut model = Self::default();
        for var in Self::variables() {
            match (var.field, &var.start) {
                (Field::Real(f), Some(Start::Real(v))) => *f.get(&mut model) = *v,
                (Field::Integer { set, .. }, Some(Start::Integer(v))) => set(&mut model, *v),
                (Field::Boolean(f), Some(Start::Boolean(v))) => *f(&mut model) = *v,
                (Field::String(f), Some(Start::String(v))) => *f(&mut model) = v.to_string(),
                (_, None) => {}
                (field, Some(start)) => panic!("start {start:?} of \"{}\" does not fit a {}", var.name, field.kind().as_str()),
            }
        }
        model
    }
}

/// The encoding of a static model's state: fixed-width integers, and no
/// length prefix may claim more than the buffer holds.
fn state_encoding(limit: usize) -> impl bincode::Options {
    use bincode::Options;
    bincode::DefaultOptions::new().with_fixint_encoding().with_limit(limit as u64).reject_trailing_bytes()
}

impl<T: StaticModel> Model for T {
    const DESCRIPTION_IS_STATIC: bool = true;

    fn instantiate(_ctx: &mut Context) -> Result<Self, String> {
        Ok(T::with_start_values())
    }

    fn info(&self) -> &ModelInfo {
        T::INFO
    }

    fn variables(&self) -> &[Variable<Self>] {
        T::variables()
    }

    fn check_parameters(&self) -> Result<(), String> {
        StaticModel::check_parameters(self)
    }

    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String> {
        StaticModel::initialize(self, ctx)
    }

    fn do_step(&mut self, t: f64, h: f64, ctx: &mut Context) -> Result<StepEnd, String> {
        StaticModel::do_step(self, t, h, ctx)
    }

    fn reset(&mut self, _ctx: &mut Context) -> Result<(), String> {
        *self = T::with_start_values();
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), String> {
        use bincode::Options;
        state_encoding(usize::MAX).serialize_into(out, self).map_err(|e| format!("cannot serialize the model: {e}"))
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        use bincode::Options;
        let mut candidate: T =
            state_encoding(bytes.len()).deserialize(bytes).map_err(|e| format!("the model's state is corrupt: {e}"))?;
        for var in T::variables() {
            if let Field::Real(f) = var.field {
                let value = *f.get(&mut candidate);
                if !value.is_finite() {
                    return Err(format!("the state holds {value} for \"{}\"", var.name));
                }
            }
        }
        candidate.check_state()?;
        *self = candidate;
        Ok(())
    }
}
