//! One instance of an imported FMU, with its own componentEnvironment, and
//! the importer's logger behind a C shim (fmi2CallbackLogger is variadic).

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::rc::Rc;
use std::sync::Mutex;

use crate::fmu::{CallbackFunctions, Component, Fmu, VarType};
use crate::Error;

extern "C" {
    fn master_logger(env: *mut c_void, instance: *const c_char, status: c_int, category: *const c_char, message: *const c_char, ...);
}

const STATUS_NAMES: [&str; 6] = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"];

pub fn status_name(status: c_int) -> &'static str {
    STATUS_NAMES.get(status as usize).copied().unwrap_or("an unknown status")
}

/// What the logger callback sees as componentEnvironment: one per instance.
pub struct Environment {
    pub name: String,
    /// Messages at or above this status go to stderr.
    pub echo_from: c_int,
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
#[no_mangle]
pub unsafe extern "C" fn master_log_message(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        let text = |p: *const c_char| if p.is_null() { String::new() } else { CStr::from_ptr(p).to_string_lossy().into_owned() };
        let (instance, category, message) = (text(instance), text(category), text(message));
        let Some(env) = (env as *const Environment).as_ref() else {
            eprintln!("[{instance}] {} {category}: {message}", status_name(status));
            return;
        };
        if status >= env.echo_from {
            eprintln!("[{}] {} {category}: {message}", env.name, status_name(status));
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
    pub status: c_int,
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

/// How a communication step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    Done,
    /// fmi2Discard with fmi2Terminated true: the FMU ends the simulation.
    Terminated,
}

pub struct Instance {
    pub fmu: Rc<Fmu>,
    component: Component,
    env: Box<Environment>,
    _callbacks: Box<CallbackFunctions>,
    pub name: String,
}

impl Instance {
    pub fn new(fmu: Rc<Fmu>, name: &str, logging_on: bool, echo_from: c_int) -> Result<Instance, Error> {
        let env = Box::new(Environment { name: name.to_string(), echo_from, messages: Mutex::default() });
        let callbacks = Box::new(CallbackFunctions {
            logger: master_logger,
            allocate_memory: Some(calloc),
            free_memory: Some(free),
            step_finished: None,
            component_environment: &*env as *const Environment as *mut c_void,
        });
        let c_name = CString::new(name).map_err(|_| Error::new("instance name holds a NUL"))?;
        let guid = CString::new(fmu.description.guid.clone()).map_err(|_| Error::new("GUID holds a NUL"))?;
        let resources = CString::new(fmu.resource_uri()).map_err(|_| Error::new("path holds a NUL"))?;
        // SAFETY: all strings outlive the call; the callbacks and env are
        // boxed and live as long as the instance.
        let component = unsafe {
            (fmu.library.functions.instantiate)(c_name.as_ptr(), 1, guid.as_ptr(), resources.as_ptr(), &*callbacks, 0, logging_on as c_int)
        };
        let mut instance = Instance { fmu, component, env, _callbacks: callbacks, name: name.to_string() };
        if instance.component.is_null() {
            let detail = instance.last_message().map(|m| format!(": {m}")).unwrap_or_default();
            instance.component = std::ptr::null_mut();
            return Err(Error::new(format!(
                "{name}: fmi2Instantiate of {} failed{detail}",
                instance.fmu.path.display()
            )));
        }
        Ok(instance)
    }

    pub fn last_message(&self) -> Option<String> {
        self.env.messages.lock().ok()?.explaining()
    }

    fn check(&self, function: &'static str, status: c_int) -> Result<c_int, CallError> {
        if status <= 1 {
            Ok(status)
        } else {
            Err(CallError { instance: self.name.clone(), function, status, message: self.last_message() })
        }
    }

    pub fn setup_experiment(&self, start: f64) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        self.check("fmi2SetupExperiment", unsafe { (f.setup_experiment)(self.component, 0, 0.0, start, 0, 0.0) })?;
        Ok(())
    }

    pub fn enter_initialization_mode(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        self.check("fmi2EnterInitializationMode", unsafe { (f.enter_initialization_mode)(self.component) })?;
        Ok(())
    }

    pub fn exit_initialization_mode(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        self.check("fmi2ExitInitializationMode", unsafe { (f.exit_initialization_mode)(self.component) })?;
        Ok(())
    }

    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        self.check("fmi2GetReal", unsafe { (f.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) })?;
        Ok(())
    }

    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        self.check("fmi2SetReal", unsafe { (f.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr()) })?;
        Ok(())
    }

    /// Reads one variable of any type as f64 (Booleans as 0/1).
    pub fn get_value(&self, vr: u32, ty: VarType) -> Result<f64, CallError> {
        let f = &self.fmu.library.functions;
        match ty {
            VarType::Real => {
                let mut v = [0.0];
                self.get_real(&[vr], &mut v)?;
                Ok(v[0])
            }
            VarType::Integer => {
                let mut v = [0];
                self.check("fmi2GetInteger", unsafe { (f.get_integer)(self.component, &vr, 1, v.as_mut_ptr()) })?;
                Ok(v[0] as f64)
            }
            VarType::Boolean => {
                let mut v = [0];
                self.check("fmi2GetBoolean", unsafe { (f.get_boolean)(self.component, &vr, 1, v.as_mut_ptr()) })?;
                Ok(v[0] as f64)
            }
            VarType::String => Ok(f64::NAN),
        }
    }

    /// Sets one Real, Integer or Boolean variable from a value as
    /// get_value gives it (an Integer rounded, a Boolean true when not 0).
    pub fn set_value(&self, vr: u32, ty: VarType, value: f64) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        match ty {
            VarType::Real => self.set_real(&[vr], &[value]),
            VarType::Integer => {
                let v = value.round() as c_int;
                self.check("fmi2SetInteger", unsafe { (f.set_integer)(self.component, &vr, 1, &v) }).map(|_| ())
            }
            VarType::Boolean => {
                let v = (value != 0.0) as c_int;
                self.check("fmi2SetBoolean", unsafe { (f.set_boolean)(self.component, &vr, 1, &v) }).map(|_| ())
            }
            // System::load refuses String connections.
            VarType::String => Err(CallError {
                instance: self.name.clone(),
                function: "fmi2SetString",
                status: 3,
                message: Some("a String variable cannot be set from a number".into()),
            }),
        }
    }

    /// Sets one variable from its text: a number, or true/false.
    pub fn set_text(&self, vr: u32, ty: VarType, text: &str) -> Result<(), CallError> {
        let value = match ty {
            VarType::Real => text.parse::<f64>().unwrap_or(f64::NAN),
            VarType::Integer => text.parse::<c_int>().unwrap_or(0) as f64,
            VarType::Boolean => matches!(text, "true" | "1") as c_int as f64,
            VarType::String => {
                let f = &self.fmu.library.functions;
                let s = CString::new(text).unwrap_or_default();
                let p = s.as_ptr();
                return self.check("fmi2SetString", unsafe { (f.set_string)(self.component, &vr, 1, &p) }).map(|_| ());
            }
        };
        self.set_value(vr, ty, value)
    }

    pub fn do_step(&self, t: f64, h: f64) -> Result<Step, CallError> {
        let f = &self.fmu.library.functions;
        let status = unsafe { (f.do_step)(self.component, t, h, 1) };
        if status == 2 {
            let mut terminated: c_int = 0;
            let s = unsafe { (f.get_boolean_status)(self.component, 3, &mut terminated) };
            if s == 0 && terminated != 0 {
                return Ok(Step::Terminated);
            }
        }
        self.check("fmi2DoStep", status).map(|_| Step::Done)
    }

    pub fn terminate(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        self.check("fmi2Terminate", unsafe { (f.terminate)(self.component) }).map(|_| ())
    }

    /// fmi2Reset: back to the state right after instantiation.
    pub fn reset(&self) -> Result<(), CallError> {
        let f = &self.fmu.library.functions;
        self.check("fmi2Reset", unsafe { (f.reset)(self.component) }).map(|_| ())
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        if !self.component.is_null() {
            // SAFETY: a live instance of this library, freed once.
            unsafe { (self.fmu.library.functions.free_instance)(self.component) };
        }
    }
}

unsafe extern "C" fn calloc(n: usize, size: usize) -> *mut c_void {
    libc::calloc(n, size)
}

unsafe extern "C" fn free(p: *mut c_void) {
    libc::free(p)
}
