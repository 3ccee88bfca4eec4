//! One instance of an imported FMU, with its own componentEnvironment, and
//! the importer's logger behind a C shim (fmi2CallbackLogger is variadic).

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::Mutex;

use fmi2_sys::{CallbackFunctions, Component, RawStatus, Status};

use crate::clock::{Call, CallClock};
use crate::fmu::Fmu;
use crate::value::{Kind, Value};
use crate::Error;

extern "C" {
    fn master_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: RawStatus,
        category: *const c_char,
        message: *const c_char,
        ...
    );
}

/// "OK", "Error", ...; a value FMI does not define is named as such.
pub fn status_name(status: RawStatus) -> String {
    Status::from_raw(status).map_or_else(|| format!("an undefined status {status}"), |s| s.name().to_string())
}

/// Where an instance's messages go besides the error reports.
#[derive(Clone)]
pub enum Logging {
    /// Printed, from a status up.
    Echo(Arc<Echo>),
    /// Into a queue the owner drains (a packed system relays them).
    Relay(Arc<Mutex<Vec<Relayed>>>),
}

/// Where echoed messages and the fmi2 call trace are written.
pub struct Echo {
    /// The least status echoed.
    pub from: RawStatus,
    /// The worst status echoed: at the CLI's default level fmi2Error and
    /// fmi2Fatal messages are left to the failing call's report, which
    /// quotes them, so that they are not printed twice.
    pub upto: RawStatus,
    /// Also every fmi2 call with its arguments and status.
    pub trace: bool,
    /// Instead of stderr.
    pub file: Option<Mutex<std::io::BufWriter<std::fs::File>>>,
}

impl Echo {
    /// Messages of `from` and worse to stderr, no trace.
    pub fn stderr(from: RawStatus) -> Logging {
        Logging::Echo(Arc::new(Echo { from, upto: RawStatus::MAX, trace: false, file: None }))
    }

    fn line(&self, text: std::fmt::Arguments) {
        use std::io::Write;
        match &self.file {
            Some(file) => {
                // Flushed line by line: whole up to a crash, and an isolated child exits without destructors.
                if let Ok(mut file) = file.lock() {
                    let _ = writeln!(file, "{text}").and_then(|()| file.flush());
                }
            }
            None => eprintln!("{text}"),
        }
    }
}

/// A message kept for relaying.
#[derive(Debug, Clone, PartialEq)]
pub struct Relayed {
    pub instance: String,
    pub status: RawStatus,
    pub category: String,
    pub message: String,
}

/// What the logger callback sees as componentEnvironment: one per instance.
pub struct Environment {
    pub name: String,
    pub logging: Logging,
    /// Only what an error report quotes is kept, so a chatty FMU costs no memory.
    pub messages: Mutex<LastMessages>,
}

/// The last message logged, and the last at fmi2Warning or worse.
#[derive(Default)]
pub struct LastMessages {
    any: Option<String>,
    flagged: Option<String>,
}

impl LastMessages {
    /// The message that best explains a failure: the last warning-or-worse one, else the last one.
    fn explaining(&self) -> Option<String> {
        self.flagged.as_ref().or(self.any.as_ref()).cloned()
    }
}

/// Called by the C shim with the formatted message.
///
/// # Safety
/// `env` is null or an [`Environment`] of a live instance; the strings are
/// null or NUL-terminated (the shim passes its own buffer).
#[no_mangle]
pub unsafe extern "C" fn master_log_message(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                // SAFETY: not null, and NUL-terminated as the shim guarantees.
                unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
            }
        };
        let (instance, category, message) = (text(instance), text(category), text(message));
        // SAFETY: the componentEnvironment we gave is a boxed Environment
        // that lives as long as its instance.
        let Some(env) = (unsafe { (env as *const Environment).as_ref() }) else {
            eprintln!("[{instance}] {} {category}: {message}", status_name(status));
            return;
        };
        match &env.logging {
            Logging::Echo(echo) if status >= echo.from && status <= echo.upto => {
                echo.line(format_args!("[{}] {} {category}: {message}", env.name, status_name(status)))
            }
            Logging::Echo(_) => {}
            Logging::Relay(queue) => {
                if let Ok(mut queue) = queue.lock() {
                    queue.push(Relayed { instance: env.name.clone(), status, category, message: message.clone() });
                }
            }
        }
        if let Ok(mut messages) = env.messages.lock() {
            if status >= 1 {
                messages.flagged = Some(message.clone());
            }
            messages.any = Some(message);
        }
    });
}

/// A failed fmi2 call: which instance, function and status, and the last
/// message the FMU logged.
#[derive(Debug, Clone)]
pub struct CallError {
    pub instance: String,
    pub function: &'static str,
    pub status: RawStatus,
    pub message: Option<String>,
}

impl std::fmt::Display for CallError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} returned fmi2{}", self.instance, self.function, status_name(self.status))?;
        if let Some(m) = &self.message {
            write!(f, " ({m})")?;
        }
        Ok(())
    }
}

/// An FMU state an instance read back from bytes, to be set or dropped by
/// [`Instance::take_state`] on the same instance.
pub struct ReadState(fmi2_sys::FmuState);

/// How a communication step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    Done,
    /// fmi2Discard with fmi2Terminated true: the FMU ends the simulation.
    Terminated,
}

/// The FMUs that may be instantiated only once per process and have an
/// instance now: their unpacked folder (the same bytes load as one
/// library) and the instance's name.
static ONLY_INSTANCES: Mutex<Vec<(PathBuf, String)>> = Mutex::new(Vec::new());

/// Whether the FMU declares canBeInstantiatedOnlyOncePerProcess.
pub fn once_per_process(fmu: &Fmu) -> bool {
    fmu.description.co_simulation.as_ref().and_then(|cs| cs.once_per_process) == Some(true)
}

pub struct Instance {
    pub fmu: Arc<Fmu>,
    component: Component,
    env: Box<Environment>,
    _callbacks: Box<CallbackFunctions>,
    pub name: String,
    /// The clock this instance's calls are noted on, and its slot.
    watch: Option<(Arc<CallClock>, usize)>,
    /// Every call is traced (`--trace-fmi-calls`): read once, so that a
    /// call that returns fmi2OK untraced needs no other test.
    tracing: bool,
}

impl Instance {
    pub fn new(fmu: Arc<Fmu>, name: &str, logging_on: bool, logging: Logging) -> Result<Instance, Error> {
        let env = Box::new(Environment { name: name.to_string(), logging, messages: Mutex::default() });
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(master_logger),
            allocate_memory: Some(calloc),
            free_memory: Some(free),
            step_finished: None,
            component_environment: &*env as *const Environment as *mut c_void,
        });
        let c_name = CString::new(name).map_err(|_| Error::new("instance name holds a NUL"))?;
        let guid = CString::new(fmu.description.guid.clone()).map_err(|_| Error::new("GUID holds a NUL"))?;
        let resources = CString::new(fmu.resource_uri()).map_err(|_| Error::new("path holds a NUL"))?;
        // Checked last before fmi2Instantiate: from here on the instance's
        // Drop takes the entry out again.
        if once_per_process(&fmu) {
            let mut alive = ONLY_INSTANCES.lock().unwrap_or_else(|e| e.into_inner());
            if let Some((_, other)) = alive.iter().find(|(folder, _)| folder == fmu.unpacked.path()) {
                return Err(Error::new(format!(
                    "{name}: {} declares canBeInstantiatedOnlyOncePerProcess=\"true\", and its instance \"{other}\" \
                     is alive in this process (this master runs a system's instances, and a study's threads, in one process)",
                    fmu.path.display()
                )));
            }
            alive.push((fmu.unpacked.path().to_path_buf(), name.to_string()));
        }
        // SAFETY: all strings outlive the call; the callbacks and env are
        // boxed and live as long as the instance.
        let component = unsafe {
            (fmu.library.functions.instantiate)(
                c_name.as_ptr(),
                fmi2_sys::CO_SIMULATION,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                fmi2_sys::FALSE,
                logging_on as c_int,
            )
        };
        let tracing = matches!(&env.logging, Logging::Echo(echo) if echo.trace);
        let mut instance = Instance { fmu, component, env, _callbacks: callbacks, name: name.to_string(), watch: None, tracing };
        if let Some(echo) = instance.tracer() {
            let outcome = if instance.component.is_null() { "NULL" } else { "an instance" };
            echo.line(format_args!(
                "[{name}] fmi2Instantiate(instanceName = {name:?}, fmuType = fmi2CoSimulation, visible = false, loggingOn = {logging_on}) -> {outcome}"
            ));
        }
        if instance.component.is_null() {
            let detail = instance.last_message().map(|m| format!(": {m}")).unwrap_or_default();
            instance.component = std::ptr::null_mut();
            return Err(Error::new(format!("{name}: fmi2Instantiate of {} failed{detail}", instance.fmu.path.display())));
        }
        Ok(instance)
    }

    /// Notes every later call on `clock`, in slot `slot`.
    pub fn watch(&mut self, clock: Arc<CallClock>, slot: usize) {
        self.watch = Some((clock, slot));
    }

    /// Runs one fmi2 call with it noted on the clock.
    #[inline]
    fn watched<R>(&self, call: Call, time: Option<f64>, f: impl FnOnce() -> R) -> R {
        match &self.watch {
            None => f(),
            Some((clock, slot)) => {
                clock.enter(*slot, call, time);
                let result = f();
                clock.leave(*slot);
                result
            }
        }
    }

    /// The instance has reached communication point `t`.
    fn reached(&self, t: f64) {
        if let Some((clock, slot)) = &self.watch {
            clock.reached(*slot, t);
        }
    }

    pub fn last_message(&self) -> Option<String> {
        self.env.messages.lock().ok()?.explaining()
    }

    /// OK and Warning pass; anything else, an undefined status included, fails.
    fn check(&self, function: &'static str, status: RawStatus) -> Result<(), CallError> {
        self.check_with(function, status, String::new)
    }

    /// Where the call trace goes, when calls are traced.
    fn tracer(&self) -> Option<&Echo> {
        match &self.env.logging {
            Logging::Echo(echo) if self.tracing => Some(echo),
            _ => None,
        }
    }

    /// [`Instance::check`], tracing the call with `args` when asked to.
    #[inline]
    fn check_with(&self, function: &'static str, status: RawStatus, args: impl FnOnce() -> String) -> Result<(), CallError> {
        if status == Status::Ok as RawStatus && !self.tracing {
            return Ok(());
        }
        if let Some(echo) = self.tracer() {
            self.trace(echo, function, status, args());
        }
        match Status::from_raw(status) {
            Some(Status::Ok | Status::Warning) => Ok(()),
            _ => Err(self.failed(function, status)),
        }
    }

    #[cold]
    #[inline(never)]
    fn trace(&self, echo: &Echo, function: &str, status: RawStatus, args: String) {
        echo.line(format_args!("[{}] {function}({args}) -> {}", self.name, status_name(status)));
    }

    #[cold]
    #[inline(never)]
    fn failed(&self, function: &'static str, status: RawStatus) -> CallError {
        CallError { instance: self.name.clone(), function, status, message: self.last_message() }
    }

    // SAFETY (every call below): `component` is a live instance of this
    // library (instantiated in `new`, freed only in `drop`), each slice
    // passed with its length outlives the call, and FMI 2.0 lets the FMU
    // write only the `n` elements given.

    pub fn setup_experiment(&self, start: f64) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let status = self.watched(Call::SetupExperiment, Some(start), || unsafe {
            (f.setup_experiment)(self.component, fmi2_sys::FALSE, 0.0, start, fmi2_sys::FALSE, 0.0)
        });
        self.check_with("fmi2SetupExperiment", status, || {
            format!("toleranceDefined = false, startTime = {start}, stopTimeDefined = false")
        })
    }

    pub fn enter_initialization_mode(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let call = || unsafe { (f.enter_initialization_mode)(self.component) };
        let status = self.watched(Call::EnterInitializationMode, None, call);
        self.check("fmi2EnterInitializationMode", status)
    }

    pub fn exit_initialization_mode(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let call = || unsafe { (f.exit_initialization_mode)(self.component) };
        let status = self.watched(Call::ExitInitializationMode, None, call);
        self.check("fmi2ExitInitializationMode", status)
    }

    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), out.len());
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let call = || unsafe { (f.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        let status = self.watched(Call::GetReal, None, call);
        self.check_with("fmi2GetReal", status, || format!("vr = {vrs:?}, value = {out:?}"))
    }

    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), values.len());
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let call = || unsafe { (f.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        let status = self.watched(Call::SetReal, None, call);
        self.check_with("fmi2SetReal", status, || format!("vr = {vrs:?}, value = {values:?}"))
    }

    /// Reads one Real, Integer or Boolean variable as f64 (Booleans as 0/1).
    pub fn get_number(&self, vr: u32, kind: Kind) -> Result<f64, CallError> {
        let f = &self.fmu.library.functions;
        match kind {
            Kind::Real => {
                let mut v = [0.0];
                self.get_real(&[vr], &mut v)?;
                Ok(v[0])
            }
            Kind::Integer => {
                let mut v = [0];
                // SAFETY: a live instance; buffers of the lengths given (see the note above).
                let call = || unsafe { (f.get_integer)(self.component, &vr, 1, v.as_mut_ptr()) };
                let status = self.watched(Call::GetInteger, None, call);
                self.check_with("fmi2GetInteger", status, || format!("vr = [{vr}], value = {v:?}"))?;
                Ok(v[0] as f64)
            }
            Kind::Boolean => {
                let mut v = [0];
                // SAFETY: a live instance; buffers of the lengths given (see the note above).
                let call = || unsafe { (f.get_boolean)(self.component, &vr, 1, v.as_mut_ptr()) };
                let status = self.watched(Call::GetBoolean, None, call);
                self.check_with("fmi2GetBoolean", status, || format!("vr = [{vr}], value = {v:?}"))?;
                Ok((v[0] != 0) as i32 as f64)
            }
            // System::build refuses String connections and outputs are read as numbers.
            Kind::String => Ok(f64::NAN),
        }
    }

    /// Sets one variable to a typed value, through the setter of its type.
    pub fn set(&self, vr: u32, value: &Value) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        match value {
            Value::Real(x) => self.set_real(&[vr], &[*x]),
            Value::Integer(i) => {
                // SAFETY: a live instance; buffers of the lengths given (see the note above).
                let call = || unsafe { (f.set_integer)(self.component, &vr, 1, i) };
                let status = self.watched(Call::SetInteger, None, call);
                self.check_with("fmi2SetInteger", status, || format!("vr = [{vr}], value = [{i}]"))
            }
            Value::Boolean(b) => {
                let v = *b as c_int;
                // SAFETY: a live instance; buffers of the lengths given (see the note above).
                let call = || unsafe { (f.set_boolean)(self.component, &vr, 1, &v) };
                let status = self.watched(Call::SetBoolean, None, call);
                self.check_with("fmi2SetBoolean", status, || format!("vr = [{vr}], value = [{v}]"))
            }
            Value::String(text) => {
                let s = CString::new(text.as_str()).map_err(|_| CallError {
                    instance: self.name.clone(),
                    function: "fmi2SetString",
                    status: Status::Error.raw(),
                    message: Some("the string holds a NUL character".into()),
                })?;
                let p = s.as_ptr();
                // SAFETY: a live instance; buffers of the lengths given (see the note above).
                let call = || unsafe { (f.set_string)(self.component, &vr, 1, &p) };
                let status = self.watched(Call::SetString, None, call);
                self.check_with("fmi2SetString", status, || format!("vr = [{vr}], value = [{text:?}]"))
            }
        }
    }

    /// Sets a number read from an output into an input of `kind`: an
    /// Integer rounded, a Boolean true when not 0.
    pub fn set_number(&self, vr: u32, kind: Kind, value: f64) -> Result<(), CallError> {
        match kind {
            Kind::Real => self.set_real(&[vr], &[value]),
            Kind::Integer => self.set(vr, &Value::Integer(value.round() as i32)),
            Kind::Boolean => self.set(vr, &Value::Boolean(value != 0.0)),
            Kind::String => unreachable!("System::build refuses String connections"),
        }
    }

    pub fn do_step(&self, t: f64, h: f64) -> Result<Step, CallError> {
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let call = || unsafe { (f.do_step)(self.component, t, h, fmi2_sys::TRUE) };
        let status = self.watched(Call::DoStep, Some(t), call);
        self.reached(t + h);
        let checked = self.check_with("fmi2DoStep", status, || {
            format!("currentCommunicationPoint = {t}, communicationStepSize = {h}, noSetFMUStatePriorToCurrentPoint = true")
        });
        if Status::from_raw(status) == Some(Status::Discard) {
            let mut terminated = fmi2_sys::FALSE;
            // SAFETY: a live instance; buffers of the lengths given (see the note above).
            let s = unsafe { (f.get_boolean_status)(self.component, fmi2_sys::TERMINATED, &mut terminated) };
            if Status::from_raw(s) == Some(Status::Ok) && terminated != 0 {
                return Ok(Step::Terminated);
            }
        }
        checked.map(|_| Step::Done)
    }

    pub fn terminate(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let call = || unsafe { (f.terminate)(self.component) };
        let status = self.watched(Call::Terminate, None, call);
        self.check("fmi2Terminate", status)
    }

    /// The instance's whole state as bytes (fmi2GetFMUstate, then serialized).
    pub fn save_state(&self) -> Result<Vec<u8>, CallError> {
        let f = &self.fmu.library.functions;
        let mut state: fmi2_sys::FmuState = std::ptr::null_mut();
        // SAFETY: a live instance; `state` is a valid slot for the FMU to fill.
        let call = || unsafe { (f.get_fmu_state)(self.component, &mut state) };
        let status = self.watched(Call::GetFmuState, None, call);
        self.check("fmi2GetFMUstate", status)?;
        let mut size = 0usize;
        // SAFETY: a live instance and the state it just gave.
        let status = unsafe { (f.serialized_fmu_state_size)(self.component, state, &mut size) };
        let sized = self.check("fmi2SerializedFMUstateSize", status);
        let mut bytes = vec![0u8; if sized.is_ok() { size } else { 0 }];
        let written = sized.and_then(|()| {
            // SAFETY: `bytes` holds the `size` bytes the FMU asked for.
            let status = self.watched(Call::SerializeFmuState, None, || unsafe {
                (f.serialize_fmu_state)(self.component, state, bytes.as_mut_ptr() as *mut fmi2_sys::Byte, size)
            });
            self.check("fmi2SerializeFMUstate", status)
        });
        // SAFETY: the state came from this instance and is freed once.
        let _ = unsafe { (f.free_fmu_state)(self.component, &mut state) };
        written.map(|()| bytes)
    }

    /// Reads bytes of [`Instance::save_state`] into an FMU state, without setting it.
    pub fn read_state(&self, bytes: &[u8]) -> Result<ReadState, CallError> {
        let f = &self.fmu.library.functions;
        let mut state: fmi2_sys::FmuState = std::ptr::null_mut();
        // SAFETY: a live instance; `bytes` is valid for its length.
        let status = self.watched(Call::DeSerializeFmuState, None, || unsafe {
            (f.deserialize_fmu_state)(self.component, bytes.as_ptr() as *const fmi2_sys::Byte, bytes.len(), &mut state)
        });
        self.check("fmi2DeSerializeFMUstate", status)?;
        Ok(ReadState(state))
    }

    /// Sets (when `set`) and frees a state from [`Instance::read_state`] of
    /// this instance.
    pub fn take_state(&self, state: ReadState, set: bool) -> Result<(), CallError> {
        let mut state = state.0;
        let f = &self.fmu.library.functions;
        let result = if set {
            // SAFETY: a live instance and a state it made.
            let call = || unsafe { (f.set_fmu_state)(self.component, state) };
            let status = self.watched(Call::SetFmuState, None, call);
            self.check("fmi2SetFMUstate", status)
        } else {
            Ok(())
        };
        // SAFETY: the state came from this instance and is freed once.
        let _ = unsafe { (f.free_fmu_state)(self.component, &mut state) };
        result
    }

    /// Asks the FMU for its debug logging, all categories.
    pub fn set_debug_logging(&self, on: bool) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; no categories are passed.
        let status = self.watched(Call::SetDebugLogging, None, || unsafe {
            (f.set_debug_logging)(self.component, on as c_int, 0, std::ptr::null())
        });
        self.check("fmi2SetDebugLogging", status)
    }

    /// fmi2Reset: back to the state right after instantiation.
    pub fn reset(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        // SAFETY: a live instance; buffers of the lengths given (see the note above).
        let call = || unsafe { (f.reset)(self.component) };
        let status = self.watched(Call::Reset, None, call);
        self.check("fmi2Reset", status)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        if !self.component.is_null() {
            // SAFETY: a live instance of this library, freed once.
            unsafe { (self.fmu.library.functions.free_instance)(self.component) };
            if let Some(echo) = self.tracer() {
                echo.line(format_args!("[{}] fmi2FreeInstance()", self.name));
            }
        }
        if once_per_process(&self.fmu) {
            let mut alive = ONLY_INSTANCES.lock().unwrap_or_else(|e| e.into_inner());
            alive.retain(|(folder, name)| !(folder == self.fmu.unpacked.path() && *name == self.name));
        }
    }
}

/// fmi2CallbackAllocateMemory.
unsafe extern "C" fn calloc(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc accepts any sizes and returns null on failure.
    unsafe { libc::calloc(n, size) }
}

/// fmi2CallbackFreeMemory.
unsafe extern "C" fn free(p: *mut c_void) {
    // SAFETY: the FMU frees only what `calloc` gave it, or null.
    unsafe { libc::free(p) }
}
