//! One FMU instance: the FMI 2.0 Co-Simulation state machine, value access
//! through the variable table, and FMU state snapshots. Safe Rust; the C
//! ABI in `abi` only converts pointers and catches panics.

use std::collections::HashSet;
use std::ffi::CString;
use std::path::PathBuf;

use fmi2_sys::Status;

use crate::logger::{Category, Logger};
use crate::model::{Context, Model, StepEnd};
use crate::state::{self, Frame};
use crate::variables::{Causality, Field, Kind, RealField, Variable};

/// The states of FMI 2.0 §4.2.4 that this framework can be in. It never
/// runs asynchronously, so StepInProgress and StepCanceled do not occur.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

impl Phase {
    const ALL: [Phase; 6] =
        [Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::StepFailed, Phase::Terminated, Phase::Error];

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

/// Relative tolerance on currentCommunicationPoint: importers accumulate
/// `time += h`, which drifts by a few ulps a step.
const TIME_TOLERANCE: f64 = 1e-9;

/// The shortest communication step [s] an FMU of this framework takes. A
/// step below a picosecond is no physical time scale of these models and
/// would need some 10^13 calls a simulated second: it is refused as absurd.
/// Masters that round (fmpy compares times with isclose) stay far above it.
pub const MIN_STEP: f64 = 1e-12;

/// An FMU state held in memory (fmi2GetFMUstate): the framework's fields
/// and the model's own bytes.
pub struct Saved {
    frame: Frame,
    model: Vec<u8>,
}

pub struct Instance<M: Model> {
    model: M,
    phase: Phase,
    time: f64,
    stop_time: Option<f64>,
    terminated: bool,
    /// In Initialization Mode: a value changed since the model last initialized.
    dirty: bool,
    pub logger: Logger,
    guid: String,
    resources: Option<PathBuf>,
    /// FMU states handed out and not yet freed, by address.
    states: HashSet<usize>,
    /// Keeps the strings returned by fmi2GetString alive until the next call.
    strings: Vec<CString>,
    /// Per value reference − 1: where the value lives and when it may be
    /// set, resolved once so that a get or set is an index and a mask test.
    access: Vec<Access<M>>,
    /// Per value reference − 1: the Real field a get reads, or None for
    /// anything else; the same for a set of a finite value that needs no
    /// other check, per column of [`Access::settable`]. Dense, so that the
    /// common get or set is an index, a test and a load or store.
    quick_get: Vec<Option<RealField<M>>>,
    quick_set: [Vec<Option<RealField<M>>>; 2],
    /// The Real outputs, checked after every step, then the calculated
    /// parameters, checked after initialization too: table position and
    /// where each lives.
    results: Vec<(usize, Field<M>)>,
    /// The same, as plain lists to test quickly: the outputs, and all.
    step_checks: Checks<M>,
    init_checks: Checks<M>,
}

/// Real values to test for finiteness: fields, and value-store entries.
struct Checks<M> {
    fields: Vec<RealField<M>>,
    slots: Vec<usize>,
}

impl<M: Model> Checks<M> {
    fn of(results: &[(usize, Field<M>)]) -> Self {
        let mut checks = Checks { fields: Vec::new(), slots: Vec::new() };
        for (_, field) in results {
            match *field {
                Field::Real(f) => checks.fields.push(f),
                Field::Slot(_, slot) => checks.slots.push(slot),
                _ => {}
            }
        }
        checks
    }

    /// Not short-circuited: one well-predicted pass.
    fn all_finite(&self, model: &mut M) -> bool {
        let mut finite = true;
        for f in &self.fields {
            finite &= f.get(model).is_finite();
        }
        if !self.slots.is_empty() {
            let reals = model.slots().reals;
            for &slot in &self.slots {
                finite &= reals[slot].is_finite();
            }
        }
        finite
    }
}

/// A variable as the value functions need it.
struct Access<M> {
    field: Field<M>,
    /// Settable in Instantiated/InitializationMode, and after.
    settable: [bool; 2],
    /// A parameter with a range: checked as it is set, so that the error
    /// names the setter (inputs are checked at initialization and by the model).
    ranged: bool,
}

/// A function body's result: its status, or the message of an fmi2Error.
type Outcome = Result<Status, String>;

impl<M: Model> Instance<M> {
    pub fn new(model: M, logger: Logger, guid: String, resources: Option<PathBuf>) -> Self {
        let table = model.variables();
        let access: Vec<Access<M>> = table
            .iter()
            .map(|v| {
                let settable = [v.settable(true), v.settable(false)];
                let ranged = v.causality == Causality::Parameter && v.range != crate::variables::Range::Any;
                Access { field: v.field, settable, ranged }
            })
            .collect();
        let real_field = |a: &Access<M>| match a.field {
            Field::Real(f) => Some(f),
            _ => None,
        };
        let quick_get = access.iter().map(real_field).collect();
        let quick_set = [0, 1]
            .map(|column| access.iter().map(|a| real_field(a).filter(|_| a.settable[column] && !a.ranged)).collect::<Vec<_>>());
        let reals_of = |causality: Causality| -> Vec<(usize, Field<M>)> {
            table
                .iter()
                .enumerate()
                .filter(|(_, v)| v.field.kind() == Kind::Real && v.causality == causality)
                .map(|(k, v)| (k, v.field))
                .collect()
        };
        let mut results = reals_of(Causality::Output);
        let outputs = results.len();
        results.extend(reals_of(Causality::CalculatedParameter));
        let (step_checks, init_checks) = (Checks::of(&results[..outputs]), Checks::of(&results));
        Instance {
            model,
            phase: Phase::Instantiated,
            time: 0.0,
            stop_time: None,
            terminated: false,
            dirty: true,
            logger,
            guid,
            resources,
            states: HashSet::new(),
            strings: Vec::new(),
            access,
            quick_get,
            quick_set,
            results,
            step_checks,
            init_checks,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn model(&self) -> &M {
        &self.model
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Runs one fmi2 function body: checks the state, logs the call, and
    /// turns an error into fmi2Error with a message naming the function.
    #[inline]
    pub fn call(&mut self, function: &str, mask: u8, body: impl FnOnce(&mut Self) -> Outcome) -> Status {
        if self.logger.is_enabled(Category::Calls) {
            self.log_call(function);
        }
        if mask & self.phase.bit() == 0 {
            return self.refuse_call(function);
        }
        match body(self) {
            Ok(status) => status,
            Err(message) => self.fail(function, &message),
        }
    }

    #[cold]
    #[inline(never)]
    fn log_call(&mut self, function: &str) {
        self.logger.log(Category::Calls, &format!("{function} (state {:?})", self.phase));
    }

    #[cold]
    #[inline(never)]
    fn refuse_call(&mut self, function: &str) -> Status {
        self.logger.log(Category::Error, &format!("{function}: illegal call sequence: not allowed in state {:?}", self.phase));
        Status::Error
    }

    /// Logs an error and enters the Error state, as FMI 2.0 §2.1.3 requires
    /// after fmi2Error.
    #[cold]
    #[inline(never)]
    pub fn fail(&mut self, function: &str, message: &str) -> Status {
        self.logger.log(Category::Error, &format!("{function}: {message}"));
        self.phase = Phase::Error;
        Status::Error
    }

    /// Logs that a function is not provided; the modelDescription does not
    /// advertise it.
    pub fn unsupported(&mut self, function: &str, reason: &str) -> Status {
        self.logger.log(Category::Error, &format!("{function} is not supported by this FMU: {reason}"));
        Status::Error
    }

    fn context(&mut self) -> (&mut M, Context<'_>) {
        let ctx = Context { logger: &mut self.logger, resources: self.resources.as_deref(), time: self.time };
        (&mut self.model, ctx)
    }

    // ----- set-up and initialization -------------------------------------

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Outcome {
        if !start_time.is_finite() {
            return Err(format!("startTime {start_time} is not finite"));
        }
        if let Some(stop) = stop_time {
            if stop.is_nan() || stop < start_time {
                return Err(format!("stopTime {stop} lies before startTime {start_time}"));
            }
        }
        self.time = start_time;
        self.stop_time = stop_time;
        Ok(Status::Ok)
    }

    pub fn enter_initialization(&mut self) -> Outcome {
        self.phase = Phase::InitializationMode;
        self.dirty = true;
        Ok(Status::Ok)
    }

    pub fn exit_initialization(&mut self) -> Outcome {
        self.initialize_now()?;
        self.phase = Phase::StepComplete;
        Ok(Status::Ok)
    }

    /// Checks every parameter, then lets the model compute its initial state.
    fn initialize_now(&mut self) -> Result<(), String> {
        self.check_parameters()?;
        let (model, mut ctx) = self.context();
        model.initialize(&mut ctx)?;
        self.check_results(true)?;
        self.dirty = false;
        Ok(())
    }

    pub fn terminate(&mut self) -> Outcome {
        let (model, mut ctx) = self.context();
        model.terminate(&mut ctx)?;
        self.phase = Phase::Terminated;
        Ok(Status::Ok)
    }

    pub fn reset(&mut self) -> Outcome {
        let (model, mut ctx) = self.context();
        model.reset(&mut ctx)?;
        self.phase = Phase::Instantiated;
        self.time = 0.0;
        self.stop_time = None;
        self.terminated = false;
        self.dirty = true;
        Ok(Status::Ok)
    }

    // ----- values --------------------------------------------------------

    /// The table entry of `vr` (not `time`): its position and field.
    #[inline]
    fn field(&self, vr: u32) -> Result<(usize, Field<M>), String> {
        let k = (vr as usize).wrapping_sub(1);
        match self.access.get(k) {
            Some(a) => Ok((k, a.field)),
            None if vr == 0 => Err("value reference 0 is the independent variable \"time\", which cannot be set".into()),
            None => Err(format!("unknown value reference {vr}; this FMU's value references are 0..={}", self.access.len())),
        }
    }

    fn variable(&self, k: usize) -> &Variable<M> {
        &self.model.variables()[k]
    }

    /// In Initialization Mode, values read after a change are recomputed.
    fn refresh(&mut self) -> Result<(), String> {
        if self.phase == Phase::InitializationMode && self.dirty {
            self.initialize_now()?;
        }
        Ok(())
    }

    fn read(&mut self, field: Field<M>) -> Value {
        match field {
            Field::Real(f) => Value::Real(*f.get(&mut self.model)),
            Field::Integer { get, .. } => Value::Integer(get(&self.model)),
            Field::Boolean(f) => Value::Boolean(*f(&mut self.model)),
            Field::String(f) => Value::String(f(&mut self.model).clone()),
            Field::Slot(kind, k) => {
                let slots = self.model.slots();
                match kind {
                    Kind::Real => Value::Real(slots.reals[k]),
                    Kind::Integer => Value::Integer(slots.integers[k]),
                    Kind::Boolean => Value::Boolean(slots.booleans[k]),
                    Kind::String => Value::String(slots.strings[k].clone()),
                }
            }
        }
    }

    /// Any Real: `time`, a value-store entry, or the error for another kind.
    #[inline(never)]
    fn real(&mut self, vr: u32) -> Result<f64, String> {
        if vr == 0 {
            return Ok(self.time);
        }
        let (k, field) = self.field(vr)?;
        match field {
            Field::Real(f) => Ok(*f.get(&mut self.model)),
            Field::Slot(Kind::Real, slot) => Ok(self.model.slots().reals[slot]),
            _ => Err(self.wrong_type(k, vr, Kind::Real)),
        }
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Outcome {
        self.refresh()?;
        for (vr, out) in vrs.iter().zip(values.iter_mut()) {
            *out = match self.quick_get.get((*vr as usize).wrapping_sub(1)) {
                Some(Some(f)) => *f.get(&mut self.model),
                _ => self.real(*vr)?,
            };
        }
        Ok(Status::Ok)
    }

    fn readable(&self, vr: u32, kind: Kind) -> Result<Field<M>, String> {
        if vr == 0 {
            return Err(format!("value reference 0 is the Real variable \"time\", not a {}", kind.as_str()));
        }
        let (k, field) = self.field(vr)?;
        if field.kind() != kind {
            return Err(self.wrong_type(k, vr, kind));
        }
        Ok(field)
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Outcome {
        self.refresh()?;
        for (vr, out) in vrs.iter().zip(values.iter_mut()) {
            let field = self.readable(*vr, Kind::Integer)?;
            if let Value::Integer(v) = self.read(field) {
                *out = v;
            }
        }
        Ok(Status::Ok)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Outcome {
        self.refresh()?;
        for (vr, out) in vrs.iter().zip(values.iter_mut()) {
            let field = self.readable(*vr, Kind::Boolean)?;
            if let Value::Boolean(v) = self.read(field) {
                *out = v;
            }
        }
        Ok(Status::Ok)
    }

    /// The returned strings stay valid until the next fmi2GetString call.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<&[CString], String> {
        self.refresh()?;
        self.strings.clear();
        for vr in vrs {
            let field = self.readable(*vr, Kind::String)?;
            if let Value::String(text) = self.read(field) {
                self.strings.push(CString::new(text.replace('\0', " ")).unwrap_or_default());
            }
        }
        Ok(&self.strings)
    }

    /// Checks that `vr` may be written now with a value of `kind`.
    #[inline]
    fn writable(&self, vr: u32, kind: Kind) -> Result<(usize, Field<M>), String> {
        let (k, field) = self.field(vr)?;
        let initializing = matches!(self.phase, Phase::Instantiated | Phase::InitializationMode);
        if self.access[k].settable[!initializing as usize] && field.kind() == kind {
            return Ok((k, field));
        }
        self.refuse_set(k, vr, kind)
    }

    #[cold]
    fn refuse_set(&self, k: usize, vr: u32, kind: Kind) -> Result<(usize, Field<M>), String> {
        let var = self.variable(k);
        let initializing = matches!(self.phase, Phase::Instantiated | Phase::InitializationMode);
        if !var.settable(initializing) {
            let when = if var.causality == Causality::Parameter { " after initialization" } else { "" };
            return Err(format!(
                "variable \"{}\" (value reference {vr}, causality {}) cannot be set{when}",
                var.name,
                var.causality.as_str()
            ));
        }
        Err(self.wrong_type(k, vr, kind))
    }

    /// A value outside the variable's range is refused when it is set.
    fn in_range(&self, k: usize, value: f64) -> Result<(), String> {
        let var = self.variable(k);
        match var.range.violation(value) {
            Some(reason) => Err(format!("refused {value} for {} \"{}\": it {reason}", var.causality.as_str(), var.name)),
            None => Ok(()),
        }
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        // The common case, a settable Real field and a finite value, is an
        // index and two tests; anything else goes the slow way for its message.
        let column = !matches!(self.phase, Phase::Instantiated | Phase::InitializationMode) as usize;
        for (vr, value) in vrs.iter().zip(values) {
            match self.quick_set[column].get((*vr as usize).wrapping_sub(1)) {
                Some(Some(f)) if value.is_finite() => *f.get(&mut self.model) = *value,
                _ => self.set_real_checked(*vr, *value)?,
            }
        }
        self.dirty = true;
        Ok(Status::Ok)
    }

    /// One Real set with every check (value-store entries always come
    /// here), and the message of the one that fails.
    #[inline(never)]
    fn set_real_checked(&mut self, vr: u32, value: f64) -> Result<(), String> {
        let (k, field) = self.writable(vr, Kind::Real)?;
        if !value.is_finite() {
            return Err(format!("refused {value} for variable \"{}\": values must be finite", self.variable(k).name));
        }
        if self.access[k].ranged {
            self.in_range(k, value)?;
        }
        match field {
            Field::Real(f) => *f.get(&mut self.model) = value,
            Field::Slot(_, slot) => self.model.slots().reals[slot] = value,
            _ => unreachable!("writable checked the kind"),
        }
        Ok(())
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values) {
            let (k, field) = self.writable(*vr, Kind::Integer)?;
            self.in_range(k, *value as f64)?;
            match field {
                Field::Integer { set, .. } => set(&mut self.model, *value),
                Field::Slot(_, slot) => self.model.slots().integers[slot] = *value,
                _ => unreachable!("writable checked the kind"),
            }
        }
        self.dirty = true;
        Ok(Status::Ok)
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values) {
            match self.writable(*vr, Kind::Boolean)?.1 {
                Field::Boolean(f) => *f(&mut self.model) = *value,
                Field::Slot(_, slot) => self.model.slots().booleans[slot] = *value,
                _ => unreachable!("writable checked the kind"),
            }
        }
        self.dirty = true;
        Ok(Status::Ok)
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[String]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values) {
            match self.writable(*vr, Kind::String)?.1 {
                Field::String(f) => f(&mut self.model).clone_from(value),
                Field::Slot(_, slot) => self.model.slots().strings[slot].clone_from(value),
                _ => unreachable!("writable checked the kind"),
            }
        }
        self.dirty = true;
        Ok(Status::Ok)
    }

    fn wrong_type(&self, k: usize, vr: u32, wanted: Kind) -> String {
        let var = self.variable(k);
        format!("value reference {vr} is the {} variable \"{}\", not a {}", var.field.kind().as_str(), var.name, wanted.as_str())
    }

    // ----- stepping ------------------------------------------------------

    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        let now = self.time;
        let next = t + h;
        // Written so that a NaN anywhere fails a comparison.
        let fits = (MIN_STEP..f64::INFINITY).contains(&h)
            && (t == now || (t - now).abs() <= TIME_TOLERANCE * now.abs().max(h))
            && next > t
            && next < f64::INFINITY
            && self.stop_time.is_none_or(|stop| next <= stop + TIME_TOLERANCE * stop.abs().max(h));
        if !fits {
            return Err(self.refuse_step(t, h));
        }
        let (model, mut ctx) = self.context();
        let end = model.do_step(t, h, &mut ctx)?;
        self.check_results(false)?;
        self.time = t + h;
        match end {
            StepEnd::Continue => Ok(Status::Ok),
            StepEnd::Terminate(reason) => {
                self.terminated = true;
                self.phase = Phase::StepFailed;
                self.logger.log(Category::Discard, &format!("fmi2DoStep: the model ends the simulation: {reason}"));
                Ok(Status::Discard)
            }
        }
    }

    /// Why `fmi2DoStep(t, h)` cannot be taken.
    #[cold]
    #[inline(never)]
    fn refuse_step(&self, t: f64, h: f64) -> String {
        let now = self.time;
        if h.is_nan() || h <= 0.0 || h.is_infinite() {
            return format!("communicationStepSize {h} must be positive and finite");
        }
        if !t.is_finite() || (t - now).abs() > TIME_TOLERANCE * now.abs().max(h) {
            return format!("currentCommunicationPoint {t} does not match the FMU's time {now}");
        }
        if t + h <= t || !(t + h).is_finite() {
            return format!("communicationStepSize {h:e} does not move the time {t} on (too small or too large)");
        }
        if h < MIN_STEP {
            return format!("communicationStepSize {h:e} is below the shortest step this FMU takes, {MIN_STEP:e} s");
        }
        let stop = self.stop_time.unwrap_or(f64::NAN);
        format!("the step to {} goes past the stopTime {stop} set in fmi2SetupExperiment", t + h)
    }

    pub fn last_successful_time(&self) -> f64 {
        self.time
    }

    pub fn terminated(&self) -> bool {
        self.terminated
    }

    // ----- FMU state -----------------------------------------------------

    fn frame(&self) -> Frame {
        Frame {
            phase: self.phase as u8,
            time: self.time,
            stop_time: self.stop_time,
            terminated: self.terminated,
            dirty: self.dirty,
        }
    }

    pub fn snapshot(&self) -> Result<Saved, String> {
        let mut model = Vec::new();
        self.model.save_state(&mut model)?;
        Ok(Saved { frame: self.frame(), model })
    }

    /// Takes a saved state; a refused one changes nothing.
    pub fn restore(&mut self, saved: &Saved) -> Result<(), String> {
        let phase = *Phase::ALL
            .get(saved.frame.phase as usize)
            .ok_or_else(|| format!("the FMU state holds an unknown phase {}", saved.frame.phase))?;
        self.model.load_state(&saved.model)?;
        self.phase = phase;
        self.time = saved.frame.time;
        self.stop_time = saved.frame.stop_time;
        self.terminated = saved.frame.terminated;
        self.dirty = saved.frame.dirty;
        Ok(())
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

    pub fn serialize(&self, saved: &Saved) -> Vec<u8> {
        state::write(&self.guid, self.model.info().state_layout, &saved.frame, &saved.model)
    }

    /// Reads serialized bytes into a [`Saved`], checking header, checksum,
    /// GUID, layout and the phase; the model's bytes are checked when the
    /// state is set.
    pub fn deserialize(&self, bytes: &[u8]) -> Result<Saved, String> {
        let (frame, model) = state::read(bytes, &self.guid, self.model.info().state_layout)?;
        if Phase::ALL.get(frame.phase as usize).is_none() {
            return Err(format!("serialized FMU state is corrupt: unknown phase {}", frame.phase));
        }
        Ok(Saved { frame, model: model.to_vec() })
    }

    // ----- checks --------------------------------------------------------

    /// Each parameter and input against its own range, then the model's joint checks.
    fn check_parameters(&mut self) -> Result<(), String> {
        for k in 0..self.model.variables().len() {
            let (causality, field) = {
                let var = self.variable(k);
                (var.causality, var.field)
            };
            if !matches!(causality, Causality::Parameter | Causality::Input) {
                continue;
            }
            let value = match self.read(field) {
                Value::Real(x) => x,
                Value::Integer(i) => i as f64,
                _ => continue,
            };
            let var = self.variable(k);
            if let Some(reason) = var.range.violation(value) {
                return Err(format!("{} \"{}\" = {value} {reason}", var.causality.as_str(), var.name));
            }
        }
        self.model.check_parameters()
    }

    /// A model that computes a NaN or an infinity has failed.
    /// A NaN or infinite output (and with `calculated`, calculated
    /// parameter) is an error naming it.
    fn check_results(&mut self, calculated: bool) -> Result<(), String> {
        let checks = if calculated { &self.init_checks } else { &self.step_checks };
        if checks.all_finite(&mut self.model) {
            return Ok(());
        }
        self.name_nonfinite()
    }

    #[cold]
    #[inline(never)]
    fn name_nonfinite(&mut self) -> Result<(), String> {
        for &(k, field) in &self.results {
            let value = match field {
                Field::Real(f) => *f.get(&mut self.model),
                Field::Slot(_, slot) => self.model.slots().reals[slot],
                _ => continue,
            };
            if !value.is_finite() {
                return Err(format!("the model computed {value} for \"{}\"", self.variable(k).name));
            }
        }
        unreachable!("a value was found not finite")
    }
}

enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}
