//! The FMI 2.0 C ABI. Every entry point checks its pointers, runs inside
//! `catch_unwind` and hands over to the safe [`Instance`]. The
//! [`export_fmu!`](crate::export_fmu) macro names these functions `fmi2...`
//! in a model's cdylib.

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::instance::{allowed, Instance, Snapshot};
use crate::logger::{Category, Logger};
use crate::model::Model;
use crate::model_description;

pub type Component = *mut c_void;
pub type FmuState = *mut c_void;
pub type ValueReference = c_uint;

/// `fmi2CallbackLogger`: C-variadic; the message is a printf format.
pub type Fmi2CallbackLogger =
    unsafe extern "C" fn(env: *mut c_void, instance: *const c_char, status: c_int, category: *const c_char, message: *const c_char, ...);

#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<Fmi2CallbackLogger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

const ERROR: c_int = Status::Error as c_int;
/// Booleans converted per call without allocating, this many at a time.
const BOOLEAN_CHUNK: usize = 32;
const CO_SIMULATION: c_int = 1;
const LAST_SUCCESSFUL_TIME: c_int = 2;
const TERMINATED: c_int = 3;

/// Runs `body` on the instance behind `c` in a phase of `mask`.
unsafe fn with_instance<M: Model>(
    c: Component,
    function: &str,
    mask: u8,
    body: impl FnOnce(&mut Instance<M>) -> Result<Status, String>,
) -> c_int {
    let Some(instance) = (c as *mut Instance<M>).as_mut() else { return ERROR };
    if !instance.is_valid() {
        return ERROR;
    }
    let result = catch_unwind(AssertUnwindSafe(|| instance.call(function, mask, body)));
    match result {
        Ok(status) => status as c_int,
        Err(payload) => {
            let message = panic_message(payload.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| instance.fail(function, &format!("internal error: {message}"))));
            ERROR
        }
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic".to_string()
    }
}

/// A slice from a C array, refusing a null pointer when `n > 0`.
unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("{what} is a null pointer"));
    }
    Ok(std::slice::from_raw_parts(ptr, n))
}

unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(format!("{what} is a null pointer"));
    }
    Ok(std::slice::from_raw_parts_mut(ptr, n))
}

unsafe fn out_ptr<'a, T>(ptr: *mut T, what: &str) -> Result<&'a mut T, String> {
    ptr.as_mut().ok_or_else(|| format!("{what} is a null pointer"))
}

unsafe fn string(ptr: *const c_char, what: &str) -> Result<String, String> {
    if ptr.is_null() {
        return Err(format!("{what} is a null pointer"));
    }
    Ok(CStr::from_ptr(ptr).to_string_lossy().into_owned())
}

// ----- functions without an instance --------------------------------------

pub fn types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn version() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// The pointers must be null or valid as FMI 2.0 requires.
pub unsafe fn instantiate<M: Model>(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        let functions = functions.as_ref()?;
        let name = if instance_name.is_null() { String::new() } else { string(instance_name, "").ok()? };
        let mut logger = Logger::new(
            functions.logger,
            functions.component_environment,
            CString::new(name.clone()).unwrap_or_default(),
            logging_on != 0,
        );
        let refuse = |logger: &mut Logger, message: String| {
            logger.log(Category::Error, &format!("fmi2Instantiate: {message}"));
            None
        };
        if name.is_empty() {
            return refuse(&mut logger, "instanceName must be a non-empty string".into());
        }
        if fmu_type != CO_SIMULATION {
            return refuse(
                &mut logger,
                format!("fmuType {fmu_type} requested, but \"{}\" is a Co-Simulation FMU only", M::INFO.identifier),
            );
        }
        let ours = model_description::guid::<M>();
        match string(guid, "fmuGUID") {
            Ok(given) if given == ours => {}
            Ok(given) => {
                return refuse(&mut logger, format!("fmuGUID {given} does not match this binary's GUID {ours}"));
            }
            Err(e) => return refuse(&mut logger, e),
        }
        let resources = if resource_location.is_null() {
            None
        } else {
            let uri = string(resource_location, "fmuResourceLocation").ok()?;
            match resource_path(&uri) {
                Ok(path) => Some(path),
                Err(e) => {
                    logger.log(Category::Warning, &format!("fmi2Instantiate: ignoring fmuResourceLocation: {e}"));
                    None
                }
            }
        };
        logger.log(Category::Events, &format!("fmi2Instantiate: {} instantiated", M::INFO.identifier));
        let instance = Box::new(Instance::<M>::new(logger, ours, resources));
        Some(Box::into_raw(instance) as Component)
    }));
    result.ok().flatten().unwrap_or(std::ptr::null_mut())
}

/// `file:///a%20b`, `file:/a%20b` and `file://localhost/a%20b` all give `/a b`.
pub fn resource_path(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file://localhost/")
        .or_else(|| uri.strip_prefix("file:///"))
        .or_else(|| uri.strip_prefix("file:/"))
        .ok_or_else(|| format!("\"{uri}\" is not a file: URI"))?;
    let decoded = percent_encoding::percent_decode_str(rest)
        .decode_utf8()
        .map_err(|_| format!("\"{uri}\" does not decode to UTF-8"))?;
    Ok(PathBuf::from(format!("/{}", decoded.trim_start_matches('/'))))
}

/// # Safety
/// `c` must be null or an instance of this FMU not yet freed.
pub unsafe fn free_instance<M: Model>(c: Component) {
    let ptr = c as *mut Instance<M>;
    let Some(instance) = ptr.as_mut() else { return };
    if !instance.is_valid() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if instance.call("fmi2FreeInstance", allowed::ANY_BUT_START, |_| Ok(Status::Ok)) != Status::Ok {
            return;
        }
        for address in instance.take_states() {
            drop(Box::from_raw(address as *mut Snapshot<M>));
        }
        drop(Box::from_raw(ptr));
    }));
}

// ----- common functions -----------------------------------------------------

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn set_debug_logging<M: Model>(c: Component, on: c_int, n: usize, categories: *const *const c_char) -> c_int {
    with_instance::<M>(c, "fmi2SetDebugLogging", allowed::ANY_BUT_START, |inst| {
        let mut names = Vec::with_capacity(n);
        for ptr in slice(categories, n, "categories[]")? {
            names.push(string(*ptr, "a category")?);
        }
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        inst.logger.set_enabled(on != 0, &names)?;
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn setup_experiment<M: Model>(
    c: Component,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: c_int,
    stop_time: f64,
) -> c_int {
    with_instance::<M>(c, "fmi2SetupExperiment", allowed::INSTANTIATED, |inst| {
        inst.setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn enter_initialization_mode<M: Model>(c: Component) -> c_int {
    with_instance::<M>(c, "fmi2EnterInitializationMode", allowed::INSTANTIATED, |inst| inst.enter_initialization())
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn exit_initialization_mode<M: Model>(c: Component) -> c_int {
    with_instance::<M>(c, "fmi2ExitInitializationMode", allowed::INITIALIZATION, |inst| inst.exit_initialization())
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn terminate<M: Model>(c: Component) -> c_int {
    with_instance::<M>(c, "fmi2Terminate", allowed::TERMINATE, |inst| inst.terminate())
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn reset<M: Model>(c: Component) -> c_int {
    with_instance::<M>(c, "fmi2Reset", allowed::ANY_BUT_START, |inst| inst.reset())
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_real<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut f64) -> c_int {
    with_instance::<M>(c, "fmi2GetReal", allowed::GET, |inst| {
        inst.get_real(slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_integer<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut c_int) -> c_int {
    with_instance::<M>(c, "fmi2GetInteger", allowed::GET, |inst| {
        inst.get_integer(slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_boolean<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut c_int) -> c_int {
    with_instance::<M>(c, "fmi2GetBoolean", allowed::GET, |inst| {
        let vrs = slice(vr, n, "vr[]")?;
        let out = slice_mut(value, n, "value[]")?;
        // fmi2Boolean is an int and the model's a bool: through a stack buffer.
        for (vrs, out) in vrs.chunks(BOOLEAN_CHUNK).zip(out.chunks_mut(BOOLEAN_CHUNK)) {
            let mut values = [false; BOOLEAN_CHUNK];
            inst.get_boolean(vrs, &mut values[..vrs.len()])?;
            for (o, v) in out.iter_mut().zip(values) {
                *o = v as c_int;
            }
        }
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_string<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut *const c_char) -> c_int {
    with_instance::<M>(c, "fmi2GetString", allowed::GET, |inst| {
        let vrs = slice(vr, n, "vr[]")?;
        let out = slice_mut(value, n, "value[]")?;
        for (o, s) in out.iter_mut().zip(inst.get_string(vrs)?) {
            *o = s.as_ptr();
        }
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn set_real<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const f64) -> c_int {
    with_instance::<M>(c, "fmi2SetReal", allowed::SET, |inst| inst.set_real(slice(vr, n, "vr[]")?, slice(value, n, "value[]")?))
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn set_integer<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const c_int) -> c_int {
    with_instance::<M>(c, "fmi2SetInteger", allowed::SET, |inst| {
        inst.set_integer(slice(vr, n, "vr[]")?, slice(value, n, "value[]")?)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn set_boolean<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const c_int) -> c_int {
    with_instance::<M>(c, "fmi2SetBoolean", allowed::SET, |inst| {
        let (vrs, given) = (slice(vr, n, "vr[]")?, slice(value, n, "value[]")?);
        for (vrs, given) in vrs.chunks(BOOLEAN_CHUNK).zip(given.chunks(BOOLEAN_CHUNK)) {
            let mut values = [false; BOOLEAN_CHUNK];
            for (v, g) in values.iter_mut().zip(given) {
                *v = *g != 0;
            }
            inst.set_boolean(vrs, &values[..vrs.len()])?;
        }
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn set_string<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const *const c_char) -> c_int {
    with_instance::<M>(c, "fmi2SetString", allowed::SET, |inst| {
        let mut values = Vec::with_capacity(n);
        for ptr in slice(value, n, "value[]")? {
            values.push(string(*ptr, "a value[] string")?);
        }
        inst.set_string(slice(vr, n, "vr[]")?, &values)
    })
}

// ----- FMU state ------------------------------------------------------------

/// Stores `snapshot` in `*slot`: in place if it is one of ours, else new.
unsafe fn store_state<M: Model>(inst: &mut Instance<M>, slot: &mut FmuState, snapshot: Snapshot<M>) -> Result<Status, String> {
    let address = *slot as usize;
    if address == 0 {
        let ptr = Box::into_raw(Box::new(snapshot));
        inst.register_state(ptr as usize);
        *slot = ptr as FmuState;
    } else if inst.owns_state(address) {
        *(address as *mut Snapshot<M>) = snapshot;
    } else {
        return Err(format!("FMUstate {address:#x} was not created by this instance"));
    }
    Ok(Status::Ok)
}

unsafe fn own_state<'a, M: Model>(inst: &Instance<M>, state: FmuState) -> Result<&'a Snapshot<M>, String> {
    if state.is_null() {
        return Err("FMUstate is a null pointer".into());
    }
    if !inst.owns_state(state as usize) {
        return Err(format!("FMUstate {:#x} was not created by this instance or was freed", state as usize));
    }
    Ok(&*(state as *const Snapshot<M>))
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> c_int {
    with_instance::<M>(c, "fmi2GetFMUstate", allowed::ANY_BUT_START, |inst| {
        let slot = out_ptr(state, "FMUstate")?;
        let snapshot = inst.snapshot();
        store_state(inst, slot, snapshot)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn set_fmu_state<M: Model>(c: Component, state: FmuState) -> c_int {
    with_instance::<M>(c, "fmi2SetFMUstate", allowed::ANY_BUT_START, |inst| {
        let snapshot = own_state(inst, state)?;
        inst.restore(snapshot);
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn free_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> c_int {
    with_instance::<M>(c, "fmi2FreeFMUstate", allowed::ANY_BUT_START, |inst| {
        let slot = out_ptr(state, "FMUstate")?;
        if slot.is_null() {
            return Ok(Status::Ok);
        }
        own_state(inst, *slot)?;
        inst.forget_state(*slot as usize);
        drop(Box::from_raw(*slot as *mut Snapshot<M>));
        *slot = std::ptr::null_mut();
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn serialized_fmu_state_size<M: Model>(c: Component, state: FmuState, size: *mut usize) -> c_int {
    with_instance::<M>(c, "fmi2SerializedFMUstateSize", allowed::ANY_BUT_START, |inst| {
        let size = out_ptr(size, "size")?;
        *size = inst.serialize(own_state(inst, state)?)?.len();
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn serialize_fmu_state<M: Model>(c: Component, state: FmuState, bytes: *mut c_char, size: usize) -> c_int {
    with_instance::<M>(c, "fmi2SerializeFMUstate", allowed::ANY_BUT_START, |inst| {
        let data = inst.serialize(own_state(inst, state)?)?;
        if size < data.len() {
            return Err(format!("the buffer of {size} bytes is smaller than the {} bytes the state needs", data.len()));
        }
        let out = slice_mut(bytes as *mut u8, data.len(), "serializedState[]")?;
        out.copy_from_slice(&data);
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn deserialize_fmu_state<M: Model>(c: Component, bytes: *const c_char, size: usize, state: *mut FmuState) -> c_int {
    with_instance::<M>(c, "fmi2DeSerializeFMUstate", allowed::ANY_BUT_START, |inst| {
        let slot = out_ptr(state, "FMUstate")?;
        let data = slice(bytes as *const u8, size, "serializedState[]")?;
        let snapshot = inst.deserialize(data)?;
        store_state(inst, slot, snapshot)
    })
}

// ----- functions this framework does not provide ----------------------------

/// # Safety
/// `c` must be null or a live instance.
pub unsafe fn unsupported<M: Model>(c: Component, function: &str, reason: &str) -> c_int {
    with_instance::<M>(c, function, allowed::ANY_BUT_START, |inst| Ok(inst.unsupported(function, reason)))
}

// ----- co-simulation --------------------------------------------------------

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn do_step<M: Model>(c: Component, t: f64, h: f64, _no_set_prior: c_int) -> c_int {
    with_instance::<M>(c, "fmi2DoStep", allowed::DO_STEP, |inst| inst.do_step(t, h))
}

/// Asks for a status kind this FMU does not provide: fmi2Discard, as the
/// standard prescribes for status values that are not available.
fn status_not_provided<M: Model>(inst: &mut Instance<M>, function: &str, kind: c_int) -> Result<Status, String> {
    inst.logger.log(
        Category::Discard,
        &format!("{function}: status kind {kind} is not provided (this FMU never returns fmi2Pending)"),
    );
    Ok(Status::Discard)
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_status<M: Model>(c: Component, kind: c_int, _value: *mut c_int) -> c_int {
    with_instance::<M>(c, "fmi2GetStatus", allowed::STATUS, |inst| status_not_provided(inst, "fmi2GetStatus", kind))
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_real_status<M: Model>(c: Component, kind: c_int, value: *mut f64) -> c_int {
    with_instance::<M>(c, "fmi2GetRealStatus", allowed::STATUS, |inst| {
        if kind != LAST_SUCCESSFUL_TIME {
            return status_not_provided(inst, "fmi2GetRealStatus", kind);
        }
        *out_ptr(value, "value")? = inst.last_successful_time();
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_integer_status<M: Model>(c: Component, kind: c_int, _value: *mut c_int) -> c_int {
    with_instance::<M>(c, "fmi2GetIntegerStatus", allowed::STATUS, |inst| {
        status_not_provided(inst, "fmi2GetIntegerStatus", kind)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_boolean_status<M: Model>(c: Component, kind: c_int, value: *mut c_int) -> c_int {
    with_instance::<M>(c, "fmi2GetBooleanStatus", allowed::STATUS, |inst| {
        if kind != TERMINATED {
            return status_not_provided(inst, "fmi2GetBooleanStatus", kind);
        }
        *out_ptr(value, "value")? = inst.terminated() as c_int;
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as FMI 2.0 requires.
pub unsafe fn get_string_status<M: Model>(c: Component, kind: c_int, _value: *mut *const c_char) -> c_int {
    with_instance::<M>(c, "fmi2GetStringStatus", allowed::STATUS, |inst| {
        status_not_provided(inst, "fmi2GetStringStatus", kind)
    })
}

/// Writes the 34 FMI 2.0 Co-Simulation functions for a [`Model`] into the
/// calling cdylib. Invoke once, at the crate root.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        mod fmi2_exports {
            #![allow(non_snake_case, unused_imports, clippy::missing_safety_doc)]
            use super::*;
            use ::std::ffi::{c_char, c_int};
            use $crate::ffi::{self, CallbackFunctions, Component, FmuState, ValueReference};
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                ffi::types_platform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                ffi::version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(c: Component, on: c_int, n: usize, cats: *const *const c_char) -> c_int {
                ffi::set_debug_logging::<M>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: *const c_char,
                fmu_type: c_int,
                guid: *const c_char,
                resources: *const c_char,
                functions: *const CallbackFunctions,
                visible: c_int,
                logging_on: c_int,
            ) -> Component {
                ffi::instantiate::<M>(name, fmu_type, guid, resources, functions, visible, logging_on)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
                ffi::free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(c: Component, tol_def: c_int, tol: f64, start: f64, stop_def: c_int, stop: f64) -> c_int {
                ffi::setup_experiment::<M>(c, tol_def, tol, start, stop_def, stop)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> c_int {
                ffi::enter_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> c_int {
                ffi::exit_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: Component) -> c_int {
                ffi::terminate::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: Component) -> c_int {
                ffi::reset::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(c: Component, vr: *const ValueReference, n: usize, v: *mut f64) -> c_int {
                ffi::get_real::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(c: Component, vr: *const ValueReference, n: usize, v: *mut c_int) -> c_int {
                ffi::get_integer::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(c: Component, vr: *const ValueReference, n: usize, v: *mut c_int) -> c_int {
                ffi::get_boolean::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(c: Component, vr: *const ValueReference, n: usize, v: *mut *const c_char) -> c_int {
                ffi::get_string::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(c: Component, vr: *const ValueReference, n: usize, v: *const f64) -> c_int {
                ffi::set_real::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(c: Component, vr: *const ValueReference, n: usize, v: *const c_int) -> c_int {
                ffi::set_integer::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(c: Component, vr: *const ValueReference, n: usize, v: *const c_int) -> c_int {
                ffi::set_boolean::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(c: Component, vr: *const ValueReference, n: usize, v: *const *const c_char) -> c_int {
                ffi::set_string::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, s: *mut FmuState) -> c_int {
                ffi::get_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, s: FmuState) -> c_int {
                ffi::set_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, s: *mut FmuState) -> c_int {
                ffi::free_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Component, s: FmuState, size: *mut usize) -> c_int {
                ffi::serialized_fmu_state_size::<M>(c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Component, s: FmuState, bytes: *mut c_char, size: usize) -> c_int {
                ffi::serialize_fmu_state::<M>(c, s, bytes, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Component, bytes: *const c_char, size: usize, s: *mut FmuState) -> c_int {
                ffi::deserialize_fmu_state::<M>(c, bytes, size, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Component,
                _unknown: *const ValueReference,
                _n_unknown: usize,
                _known: *const ValueReference,
                _n_known: usize,
                _dv_known: *const f64,
                _dv_unknown: *mut f64,
            ) -> c_int {
                ffi::unsupported::<M>(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=\"false\"")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _order: *const c_int,
                _v: *const f64,
            ) -> c_int {
                ffi::unsupported::<M>(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=\"false\"")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _order: *const c_int,
                _v: *mut f64,
            ) -> c_int {
                ffi::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=\"0\"")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(c: Component, t: f64, h: f64, no_prior: c_int) -> c_int {
                ffi::do_step::<M>(c, t, h, no_prior)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> c_int {
                ffi::unsupported::<M>(c, "fmi2CancelStep", "canRunAsynchronuously=\"false\", so no step is ever pending")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, v: *mut c_int) -> c_int {
                ffi::get_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, v: *mut f64) -> c_int {
                ffi::get_real_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Component, kind: c_int, v: *mut c_int) -> c_int {
                ffi::get_integer_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, v: *mut c_int) -> c_int {
                ffi::get_boolean_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, kind: c_int, v: *mut *const c_char) -> c_int {
                ffi::get_string_status::<M>(c, kind, v)
            }
        }
    };
}
