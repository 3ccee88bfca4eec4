//! One FMU instance: the FMI 2.0 Co-Simulation state machine, value access
//! through the variable table, and FMU state snapshots. Safe Rust; the C
//! ABI in `ffi` only converts pointers and catches panics.

use std::collections::HashSet;
use std::ffi::CString;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::ffi::Status;
use crate::logger::{Category, Logger};
use crate::model::{Context, Model, StepEnd};
use crate::variables::{Causality, Field, Start, Variable};

/// The states of FMI 2.0 §4.2.4 that this framework can be in. It never
/// runs asynchronously, so StepInProgress and StepCanceled do not occur.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

impl Phase {
    const fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// Sets of phases in which a function may be called (the masks of the
/// standard's state table).
pub mod allowed {
    use super::Phase::*;
    pub const ANY_BUT_START: u8 =
        Instantiated.bit() | InitializationMode.bit() | StepComplete.bit() | StepFailed.bit() | Terminated.bit() | Error.bit();
    pub const INSTANTIATED: u8 = Instantiated.bit();
    pub const INITIALIZATION: u8 = InitializationMode.bit();
    pub const GET: u8 = InitializationMode.bit() | StepComplete.bit() | StepFailed.bit() | Terminated.bit() | Error.bit();
    pub const SET: u8 = Instantiated.bit() | InitializationMode.bit() | StepComplete.bit();
    pub const TERMINATE: u8 = StepComplete.bit() | StepFailed.bit();
    pub const DO_STEP: u8 = StepComplete.bit();
    pub const STATUS: u8 = StepComplete.bit() | StepFailed.bit() | Terminated.bit();
}

/// Marks a live instance, so that a stray pointer is refused, not used.
const MAGIC: u64 = 0x464D_4932_5253_4653; // "FMI2RSFS"

/// Serialized FMU states start with this tag and a format version (2: the
/// header holds the model's state layout).
const STATE_TAG: [u8; 8] = *b"FMI2STAT";
const STATE_FORMAT: u32 = 2;

/// Relative tolerance on currentCommunicationPoint: importers accumulate
/// `time += h`, which drifts by a few ulps a step.
const TIME_TOLERANCE: f64 = 1e-9;

#[derive(Clone, Serialize, Deserialize)]
pub struct Snapshot<M> {
    model: M,
    phase: Phase,
    time: f64,
    stop_time: Option<f64>,
    terminated: bool,
    dirty: bool,
}

impl<M: Model> Snapshot<M> {
    /// The state right after fmi2Instantiate, which fmi2Reset returns to.
    fn start() -> Self {
        Snapshot {
            model: start_values::<M>(),
            phase: Phase::Instantiated,
            time: 0.0,
            stop_time: None,
            terminated: false,
            dirty: true,
        }
    }
}

pub struct Instance<M: Model> {
    magic: u64,
    current: Snapshot<M>,
    pub logger: Logger,
    guid: String,
    resources: Option<PathBuf>,
    /// FMU states handed out and not yet freed, by address.
    states: HashSet<usize>,
    /// Keeps the strings returned by fmi2GetString alive until the next call.
    strings: Vec<CString>,
    /// The Real outputs and calculated parameters, checked after every step.
    results: Vec<&'static Variable<M>>,
}

/// A function body's result: its status, or the message of an fmi2Error.
type Outcome = Result<Status, String>;

impl<M: Model> Instance<M> {
    pub fn new(logger: Logger, guid: String, resources: Option<PathBuf>) -> Self {
        let results = M::variables()
            .iter()
            .filter(|v| matches!(v.field, Field::Real(_)) && matches!(v.causality, Causality::Output | Causality::CalculatedParameter))
            .collect();
        Instance {
            magic: MAGIC,
            current: Snapshot::start(),
            logger,
            guid,
            resources,
            states: HashSet::new(),
            strings: Vec::new(),
            results,
        }
    }

    pub fn is_valid(&self) -> bool {
        self.magic == MAGIC
    }

    pub fn phase(&self) -> Phase {
        self.current.phase
    }

    pub fn model(&self) -> &M {
        &self.current.model
    }

    pub fn time(&self) -> f64 {
        self.current.time
    }

    /// Runs one fmi2 function body: checks the state, logs the call, and
    /// turns an error into fmi2Error with a message naming the function.
    pub fn call(&mut self, function: &str, mask: u8, body: impl FnOnce(&mut Self) -> Outcome) -> Status {
        if self.logger.is_enabled(Category::Calls) {
            self.logger.log(Category::Calls, &format!("{function} (state {:?})", self.current.phase));
        }
        if mask & self.current.phase.bit() == 0 {
            self.logger.log(
                Category::Error,
                &format!("{function}: illegal call sequence: not allowed in state {:?}", self.current.phase),
            );
            return Status::Error;
        }
        match body(self) {
            Ok(status) => status,
            Err(message) => self.fail(function, &message),
        }
    }

    /// Logs an error and enters the Error state, as FMI 2.0 §2.1.3 requires
    /// after fmi2Error.
    pub fn fail(&mut self, function: &str, message: &str) -> Status {
        self.logger.log(Category::Error, &format!("{function}: {message}"));
        self.current.phase = Phase::Error;
        Status::Error
    }

    /// Logs that a function is not provided; the modelDescription does not
    /// advertise it.
    pub fn unsupported(&mut self, function: &str, reason: &str) -> Status {
        self.logger.log(Category::Error, &format!("{function} is not supported by this FMU: {reason}"));
        Status::Error
    }

    fn context(&mut self) -> (&mut M, Context<'_>) {
        let ctx = Context { logger: &mut self.logger, resources: self.resources.as_deref(), time: self.current.time };
        (&mut self.current.model, ctx)
    }

    // ----- set-up and initialization -------------------------------------

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Outcome {
        if !start_time.is_finite() {
            return Err(format!("startTime {start_time} is not finite"));
        }
        if let Some(stop) = stop_time {
            if !(stop >= start_time) {
                return Err(format!("stopTime {stop} lies before startTime {start_time}"));
            }
        }
        self.current.time = start_time;
        self.current.stop_time = stop_time;
        Ok(Status::Ok)
    }

    pub fn enter_initialization(&mut self) -> Outcome {
        self.current.phase = Phase::InitializationMode;
        self.current.dirty = true;
        Ok(Status::Ok)
    }

    pub fn exit_initialization(&mut self) -> Outcome {
        self.initialize_now()?;
        self.current.phase = Phase::StepComplete;
        Ok(Status::Ok)
    }

    /// Checks every parameter, then lets the model compute its initial state.
    fn initialize_now(&mut self) -> Result<(), String> {
        check_parameters(&mut self.current.model)?;
        let (model, mut ctx) = self.context();
        model.initialize(&mut ctx)?;
        check_results(&self.results, &mut self.current.model)?;
        self.current.dirty = false;
        Ok(())
    }

    pub fn terminate(&mut self) -> Outcome {
        self.current.phase = Phase::Terminated;
        Ok(Status::Ok)
    }

    pub fn reset(&mut self) -> Outcome {
        self.current = Snapshot::start();
        Ok(Status::Ok)
    }

    // ----- values --------------------------------------------------------

    fn variable(vr: u32) -> Result<&'static Variable<M>, String> {
        let table = M::variables();
        if vr == 0 {
            return Err("value reference 0 is the independent variable \"time\", which cannot be set".into());
        }
        table.get(vr as usize - 1).ok_or_else(|| {
            format!("unknown value reference {vr}; this FMU's value references are 0..={}", table.len())
        })
    }

    /// In Initialization Mode, values read after a change are recomputed.
    fn refresh(&mut self) -> Result<(), String> {
        if self.current.phase == Phase::InitializationMode && self.current.dirty {
            self.initialize_now()?;
        }
        Ok(())
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Outcome {
        self.refresh()?;
        for (vr, out) in vrs.iter().zip(values.iter_mut()) {
            if *vr == 0 {
                *out = self.current.time;
                continue;
            }
            let var = Self::variable(*vr)?;
            match var.field {
                Field::Real(f) => *out = *f(&mut self.current.model),
                _ => return Err(wrong_type(var, *vr, "Real")),
            }
        }
        Ok(Status::Ok)
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Outcome {
        self.refresh()?;
        for (vr, out) in vrs.iter().zip(values.iter_mut()) {
            let var = Self::readable(*vr)?;
            match var.field {
                Field::Integer(f) => *out = *f(&mut self.current.model),
                _ => return Err(wrong_type(var, *vr, "Integer")),
            }
        }
        Ok(Status::Ok)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Outcome {
        self.refresh()?;
        for (vr, out) in vrs.iter().zip(values.iter_mut()) {
            let var = Self::readable(*vr)?;
            match var.field {
                Field::Boolean(f) => *out = *f(&mut self.current.model),
                _ => return Err(wrong_type(var, *vr, "Boolean")),
            }
        }
        Ok(Status::Ok)
    }

    /// The returned strings stay valid until the next fmi2GetString call.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<&[CString], String> {
        self.refresh()?;
        self.strings.clear();
        for vr in vrs {
            let var = Self::readable(*vr)?;
            match var.field {
                Field::String(f) => {
                    let text = f(&mut self.current.model).replace('\0', " ");
                    self.strings.push(CString::new(text).unwrap_or_default());
                }
                _ => return Err(wrong_type(var, *vr, "String")),
            }
        }
        Ok(&self.strings)
    }

    fn readable(vr: u32) -> Result<&'static Variable<M>, String> {
        if vr == 0 {
            return Err("value reference 0 is the Real variable \"time\"".into());
        }
        Self::variable(vr)
    }

    /// Checks that `var` may be written now.
    fn writable(&self, vr: u32) -> Result<&'static Variable<M>, String> {
        let var = Self::variable(vr)?;
        let initializing = matches!(self.current.phase, Phase::Instantiated | Phase::InitializationMode);
        if !var.settable(initializing) {
            let when = if var.causality == Causality::Parameter { " after initialization" } else { "" };
            return Err(format!(
                "variable \"{}\" (value reference {vr}, causality {}) cannot be set{when}",
                var.name,
                var.causality.as_str()
            ));
        }
        Ok(var)
    }

    fn mark_changed(&mut self) {
        self.current.dirty = true;
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values) {
            let var = self.writable(*vr)?;
            let Field::Real(f) = var.field else { return Err(wrong_type(var, *vr, "Real")) };
            if !value.is_finite() {
                return Err(format!("refused {value} for variable \"{}\": values must be finite", var.name));
            }
            *f(&mut self.current.model) = *value;
        }
        self.mark_changed();
        Ok(Status::Ok)
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values) {
            let var = self.writable(*vr)?;
            let Field::Integer(f) = var.field else { return Err(wrong_type(var, *vr, "Integer")) };
            *f(&mut self.current.model) = *value;
        }
        self.mark_changed();
        Ok(Status::Ok)
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values) {
            let var = self.writable(*vr)?;
            let Field::Boolean(f) = var.field else { return Err(wrong_type(var, *vr, "Boolean")) };
            *f(&mut self.current.model) = *value;
        }
        self.mark_changed();
        Ok(Status::Ok)
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[String]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values) {
            let var = self.writable(*vr)?;
            let Field::String(f) = var.field else { return Err(wrong_type(var, *vr, "String")) };
            f(&mut self.current.model).clone_from(value);
        }
        self.mark_changed();
        Ok(Status::Ok)
    }

    // ----- stepping ------------------------------------------------------

    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        if !(h > 0.0) || !h.is_finite() {
            return Err(format!("communicationStepSize {h} must be positive and finite"));
        }
        let now = self.current.time;
        if !t.is_finite() || (t - now).abs() > TIME_TOLERANCE * now.abs().max(h) {
            return Err(format!("currentCommunicationPoint {t} does not match the FMU's time {now}"));
        }
        if let Some(stop) = self.current.stop_time {
            if t + h > stop + TIME_TOLERANCE * stop.abs().max(h) {
                return Err(format!("the step to {} goes past the stopTime {stop} set in fmi2SetupExperiment", t + h));
            }
        }
        let (model, mut ctx) = self.context();
        let end = model.do_step(t, h, &mut ctx)?;
        check_results(&self.results, &mut self.current.model)?;
        self.current.time = t + h;
        match end {
            StepEnd::Continue => Ok(Status::Ok),
            StepEnd::Terminate(reason) => {
                self.current.terminated = true;
                self.current.phase = Phase::StepFailed;
                self.logger.log(Category::Discard, &format!("fmi2DoStep: the model ends the simulation: {reason}"));
                Ok(Status::Discard)
            }
        }
    }

    pub fn last_successful_time(&self) -> f64 {
        self.current.time
    }

    pub fn terminated(&self) -> bool {
        self.current.terminated
    }

    // ----- FMU state -----------------------------------------------------

    pub fn snapshot(&self) -> Snapshot<M> {
        self.current.clone()
    }

    pub fn restore(&mut self, snapshot: &Snapshot<M>) {
        self.current.clone_from(snapshot);
    }

    pub fn register_state(&mut self, address: usize) {
        self.states.insert(address);
    }

    pub fn owns_state(&self, address: usize) -> bool {
        self.states.contains(&address)
    }

    pub fn forget_state(&mut self, address: usize) -> bool {
        self.states.remove(&address)
    }

    /// The addresses of all states not yet freed, to release with the instance.
    pub fn take_states(&mut self) -> Vec<usize> {
        self.states.drain().collect()
    }

    /// Versioned, pointer-free bytes: tag, format version, GUID, the
    /// model's state layout, then the state.
    pub fn serialize(&self, snapshot: &Snapshot<M>) -> Result<Vec<u8>, String> {
        bincode::serialize(&(STATE_TAG, STATE_FORMAT, &self.guid, M::INFO.state_layout, snapshot)).map_err(|e| e.to_string())
    }

    pub fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot<M>, String> {
        let mut reader = bytes;
        let (tag, format, guid): ([u8; 8], u32, String) =
            bincode::deserialize_from(&mut reader).map_err(|_| "the bytes are not a serialized FMU state".to_string())?;
        if tag != STATE_TAG {
            return Err("the bytes are not a serialized FMU state".into());
        }
        if format != STATE_FORMAT {
            return Err(format!("serialized FMU state has format {format}, this FMU reads format {STATE_FORMAT}"));
        }
        if guid != self.guid {
            return Err(format!("serialized FMU state belongs to GUID {guid}, not {}", self.guid));
        }
        let layout: u32 = bincode::deserialize_from(&mut reader).map_err(|e| format!("serialized FMU state is corrupt: {e}"))?;
        if layout != M::INFO.state_layout {
            return Err(format!(
                "serialized FMU state has layout {layout} of the model's state, this binary reads layout {}",
                M::INFO.state_layout
            ));
        }
        let snapshot: Snapshot<M> =
            bincode::deserialize_from(&mut reader).map_err(|e| format!("serialized FMU state is corrupt: {e}"))?;
        if !reader.is_empty() {
            return Err(format!("serialized FMU state has {} trailing bytes", reader.len()));
        }
        Ok(snapshot)
    }
}

fn wrong_type<M>(var: &Variable<M>, vr: u32, wanted: &str) -> String {
    format!("value reference {vr} is the {} variable \"{}\", not a {wanted}", var.field.type_name(), var.name)
}

/// A model with every start value of its table applied.
pub fn start_values<M: Model>() -> M {
    let mut model = M::default();
    for var in M::variables() {
        match (&var.field, var.start) {
            (Field::Real(f), Some(Start::Real(v))) => *f(&mut model) = v,
            (Field::Integer(f), Some(Start::Integer(v))) => *f(&mut model) = v,
            (Field::Boolean(f), Some(Start::Boolean(v))) => *f(&mut model) = v,
            (Field::String(f), Some(Start::String(v))) => *f(&mut model) = v.to_string(),
            (_, None) => {}
            (field, Some(start)) => panic!("start {start:?} of \"{}\" does not fit a {}", var.name, field.type_name()),
        }
    }
    model
}

/// Each parameter against its own range, then the model's joint checks.
pub fn check_parameters<M: Model>(model: &mut M) -> Result<(), String> {
    for var in M::variables() {
        if !matches!(var.causality, Causality::Parameter | Causality::Input) {
            continue;
        }
        let value = match var.field {
            Field::Real(f) => *f(model),
            Field::Integer(f) => *f(model) as f64,
            _ => continue,
        };
        if let Some(reason) = var.range.violation(value) {
            return Err(format!("{} \"{}\" = {value} {reason}", var.causality.as_str(), var.name));
        }
    }
    model.check_parameters()
}

/// A model that computes a NaN or an infinity has failed.
fn check_results<M: Model>(results: &[&'static Variable<M>], model: &mut M) -> Result<(), String> {
    for var in results {
        if let Field::Real(f) = var.field {
            let value = *f(model);
            if !value.is_finite() {
                return Err(format!("the model computed {value} for \"{}\"", var.name));
            }
        }
    }
    Ok(())
}
