//! The FMI 2.0 C ABI. Every entry point looks its handle up in the
//! [`registry`](crate::registry) of live instances, checks its pointers,
//! runs inside `catch_unwind` and hands over to the safe [`Instance`]. The
//! [`export_fmu!`](crate::export_fmu) macro names these functions `fmi2...`
//! in a model's cdylib.
//!
//! Safety contract of the `unsafe fn`s here: each pointer argument is null
//! or valid for the access FMI 2.0 describes for it (arrays of `n`
//! elements, NUL-terminated strings). Handles need no such promise: an
//! unknown or freed one is refused without being read.

use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use fmi2_sys::{Boolean, CallbackFunctions, Component, FmuState, RawStatus, Status, ValueReference};

use crate::instance::{allowed, Instance, Saved};
use crate::logger::{Category, Logger};
use crate::model::{Context, Model};
use crate::model_description;
use crate::registry;

const ERROR: RawStatus = Status::Error as RawStatus;
/// Booleans converted per call without allocating, this many at a time.
const BOOLEAN_CHUNK: usize = 32;

/// Runs `body` on the live instance behind `c` in a phase of `mask`; an
/// unknown handle is fmi2Error, with nothing logged (there is no logger to
/// trust).
#[inline]
fn with_instance<M: Model>(
    c: Component,
    function: &str,
    mask: u8,
    body: impl FnOnce(&mut Instance<M>) -> Result<Status, String>,
) -> RawStatus {
    let Some(pointer) = registry::get::<Instance<M>>(c as usize) else { return ERROR };
    // SAFETY: the registry hands out only live instances, boxed by
    // `instantiate` and freed only through `registry::remove`. FMI 2.0
    // forbids concurrent calls on one instance, so this is the only
    // reference for the duration of the call.
    let instance = unsafe { &mut *pointer };
    match catch_unwind(AssertUnwindSafe(|| instance.call(function, mask, body))) {
        Ok(status) => status.raw(),
        Err(payload) => report_panic(instance, function, payload),
    }
}

/// A panic caught in `function`: logged, and the instance enters the Error state.
#[cold]
#[inline(never)]
fn report_panic<M: Model>(instance: &mut Instance<M>, function: &str, payload: Box<dyn std::any::Any + Send>) -> RawStatus {
    let message = panic_message(payload.as_ref());
    let _ = catch_unwind(AssertUnwindSafe(|| instance.fail(function, &format!("internal error: {message}"))));
    ERROR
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
///
/// # Safety
/// A non-null `ptr` must point to `n` valid elements that outlive `'a`.
unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(null_pointer(what));
    }
    // SAFETY: non-null, and the caller promises n valid elements.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

#[cold]
#[inline(never)]
fn null_pointer(what: &str) -> String {
    format!("{what} is a null pointer")
}

/// # Safety
/// As [`slice`], and the elements must not be aliased during `'a`.
unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(null_pointer(what));
    }
    // SAFETY: non-null, and the caller promises n valid, unaliased elements.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// # Safety
/// A non-null `ptr` must be valid for writes during `'a`.
unsafe fn out_ptr<'a, T>(ptr: *mut T, what: &str) -> Result<&'a mut T, String> {
    // SAFETY: as_mut checks for null; the caller promises validity otherwise.
    unsafe { ptr.as_mut() }.ok_or_else(|| null_pointer(what))
}

/// # Safety
/// A non-null `ptr` must be a NUL-terminated string.
unsafe fn string(ptr: *const c_char, what: &str) -> Result<String, String> {
    if ptr.is_null() {
        return Err(null_pointer(what));
    }
    // SAFETY: non-null and NUL-terminated, as the caller promises.
    Ok(unsafe { CStr::from_ptr(ptr) }.to_string_lossy().into_owned())
}

// ----- functions without an instance --------------------------------------

pub fn types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn version() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn instantiate<M: Model>(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: null or a valid struct, per the contract.
        let functions = unsafe { functions.as_ref() }?;
        // SAFETY: null or NUL-terminated, per the contract.
        let name = if instance_name.is_null() { String::new() } else { unsafe { string(instance_name, "") }.ok()? };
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
        if fmu_type != fmi2_sys::CO_SIMULATION {
            return refuse(&mut logger, format!("fmuType {fmu_type} requested, but this is a Co-Simulation FMU only"));
        }
        let resources = if resource_location.is_null() {
            None
        } else {
            // SAFETY: non-null and NUL-terminated, per the contract.
            let uri = unsafe { string(resource_location, "fmuResourceLocation") }.ok()?;
            match resource_path(&uri) {
                Ok(path) => Some(path),
                Err(e) => {
                    logger.log(Category::Warning, &format!("fmi2Instantiate: ignoring fmuResourceLocation: {e}"));
                    None
                }
            }
        };
        let mut ctx = Context { logger: &mut logger, resources: resources.as_deref(), time: 0.0 };
        let model = match M::instantiate(&mut ctx) {
            Ok(model) => model,
            Err(e) => return refuse(&mut logger, e),
        };
        let ours = model_description::guid(&model);
        // SAFETY: null or NUL-terminated, per the contract.
        match unsafe { string(guid, "fmuGUID") } {
            Ok(given) if given == ours => {}
            Ok(given) => return refuse(&mut logger, format!("fmuGUID {given} does not match this binary's GUID {ours}")),
            Err(e) => return refuse(&mut logger, e),
        }
        logger.log(Category::Events, &format!("fmi2Instantiate: {} instantiated", model.info().identifier));
        let handle = registry::insert(Box::new(Instance::<M>::new(model, logger, ours, resources)));
        handle.map(|h| h as Component)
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
    let decoded =
        percent_encoding::percent_decode_str(rest).decode_utf8().map_err(|_| format!("\"{uri}\" does not decode to UTF-8"))?;
    Ok(PathBuf::from(format!("/{}", decoded.trim_start_matches('/'))))
}

/// Frees a live instance and its FMU states; an unknown or already freed
/// handle is ignored (fmi2FreeInstance returns nothing to refuse it with).
pub fn free_instance<M: Model>(c: Component) {
    let Some(mut instance) = registry::remove::<Instance<M>>(c as usize) else { return };
    let _ = catch_unwind(AssertUnwindSafe(|| {
        instance.logger.log(Category::Calls, "fmi2FreeInstance");
        for address in instance.take_states() {
            // SAFETY: every registered state was boxed by `store_state` and
            // is freed once: it was just taken out of the instance's set.
            drop(unsafe { Box::from_raw(address as *mut Saved) });
        }
        drop(instance);
    }));
}

// ----- common functions -----------------------------------------------------

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn set_debug_logging<M: Model>(c: Component, on: Boolean, n: usize, categories: *const *const c_char) -> RawStatus {
    with_instance::<M>(c, "fmi2SetDebugLogging", allowed::ANY_BUT_START, |inst| {
        let mut names = Vec::with_capacity(n);
        // SAFETY: n valid string pointers, per the contract.
        for ptr in unsafe { slice(categories, n, "categories[]") }? {
            // SAFETY: each is NUL-terminated, per the contract.
            names.push(unsafe { string(*ptr, "a category") }?);
        }
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        inst.logger.set_enabled(on != 0, &names)?;
        Ok(Status::Ok)
    })
}

pub fn setup_experiment<M: Model>(
    c: Component,
    _tolerance_defined: Boolean,
    _tolerance: f64,
    start: f64,
    stop_defined: Boolean,
    stop: f64,
) -> RawStatus {
    with_instance::<M>(c, "fmi2SetupExperiment", allowed::INSTANTIATED, |inst| {
        inst.setup_experiment(start, (stop_defined != 0).then_some(stop))
    })
}

pub fn enter_initialization_mode<M: Model>(c: Component) -> RawStatus {
    with_instance::<M>(c, "fmi2EnterInitializationMode", allowed::INSTANTIATED, |inst| inst.enter_initialization())
}

pub fn exit_initialization_mode<M: Model>(c: Component) -> RawStatus {
    with_instance::<M>(c, "fmi2ExitInitializationMode", allowed::INITIALIZATION, |inst| inst.exit_initialization())
}

pub fn terminate<M: Model>(c: Component) -> RawStatus {
    with_instance::<M>(c, "fmi2Terminate", allowed::TERMINATE, |inst| inst.terminate())
}

pub fn reset<M: Model>(c: Component) -> RawStatus {
    with_instance::<M>(c, "fmi2Reset", allowed::ANY_BUT_START, |inst| inst.reset())
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn get_real<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut f64) -> RawStatus {
    // SAFETY: arrays of n elements, per the contract.
    with_instance::<M>(c, "fmi2GetReal", allowed::GET, |inst| unsafe {
        inst.get_real(slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn get_integer<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut c_int) -> RawStatus {
    // SAFETY: arrays of n elements, per the contract.
    with_instance::<M>(c, "fmi2GetInteger", allowed::GET, |inst| unsafe {
        inst.get_integer(slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn get_boolean<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut Boolean) -> RawStatus {
    with_instance::<M>(c, "fmi2GetBoolean", allowed::GET, |inst| {
        // SAFETY: arrays of n elements, per the contract.
        let (vrs, out) = unsafe { (slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?) };
        // fmi2Boolean is an int and the model's a bool: through a stack buffer.
        for (vrs, out) in vrs.chunks(BOOLEAN_CHUNK).zip(out.chunks_mut(BOOLEAN_CHUNK)) {
            let mut values = [false; BOOLEAN_CHUNK];
            inst.get_boolean(vrs, &mut values[..vrs.len()])?;
            for (o, v) in out.iter_mut().zip(values) {
                *o = v as Boolean;
            }
        }
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn get_string<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *mut *const c_char) -> RawStatus {
    with_instance::<M>(c, "fmi2GetString", allowed::GET, |inst| {
        // SAFETY: arrays of n elements, per the contract.
        let (vrs, out) = unsafe { (slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?) };
        for (o, s) in out.iter_mut().zip(inst.get_string(vrs)?) {
            *o = s.as_ptr();
        }
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn set_real<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const f64) -> RawStatus {
    // SAFETY: arrays of n elements, per the contract.
    with_instance::<M>(c, "fmi2SetReal", allowed::SET, |inst| unsafe {
        inst.set_real(slice(vr, n, "vr[]")?, slice(value, n, "value[]")?)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn set_integer<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const c_int) -> RawStatus {
    // SAFETY: arrays of n elements, per the contract.
    with_instance::<M>(c, "fmi2SetInteger", allowed::SET, |inst| unsafe {
        inst.set_integer(slice(vr, n, "vr[]")?, slice(value, n, "value[]")?)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn set_boolean<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const Boolean) -> RawStatus {
    with_instance::<M>(c, "fmi2SetBoolean", allowed::SET, |inst| {
        // SAFETY: arrays of n elements, per the contract.
        let (vrs, given) = unsafe { (slice(vr, n, "vr[]")?, slice(value, n, "value[]")?) };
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
/// Pointers as the module's contract says.
pub unsafe fn set_string<M: Model>(c: Component, vr: *const ValueReference, n: usize, value: *const *const c_char) -> RawStatus {
    with_instance::<M>(c, "fmi2SetString", allowed::SET, |inst| {
        let mut values = Vec::with_capacity(n);
        // SAFETY: n valid string pointers, per the contract.
        for ptr in unsafe { slice(value, n, "value[]") }? {
            // SAFETY: each is NUL-terminated, per the contract.
            values.push(unsafe { string(*ptr, "a value[] string") }?);
        }
        // SAFETY: an array of n elements, per the contract.
        inst.set_string(unsafe { slice(vr, n, "vr[]") }?, &values)
    })
}

// ----- FMU state ------------------------------------------------------------

/// Stores `saved` in `*slot`: in place if it is one of ours, else new.
fn store_state<M: Model>(inst: &mut Instance<M>, slot: &mut FmuState, saved: Saved) -> Result<Status, String> {
    let address = *slot as usize;
    if address == 0 {
        let ptr = Box::into_raw(Box::new(saved));
        inst.register_state(ptr as usize);
        *slot = ptr as FmuState;
    } else if inst.owns_state(address) {
        // SAFETY: a registered state is a live Box<Saved> of this instance.
        unsafe { *(address as *mut Saved) = saved };
    } else {
        return Err(format!("FMUstate {address:#x} was not created by this instance"));
    }
    Ok(Status::Ok)
}

/// The saved state behind a pointer this instance handed out and still owns.
fn own_state<'a, M: Model>(inst: &Instance<M>, state: FmuState) -> Result<&'a Saved, String> {
    if state.is_null() {
        return Err("FMUstate is a null pointer".into());
    }
    if !inst.owns_state(state as usize) {
        return Err(format!("FMUstate {:#x} was not created by this instance or was freed", state as usize));
    }
    // SAFETY: a registered state is a live Box<Saved> until fmi2FreeFMUstate
    // or fmi2FreeInstance, neither of which can run during this call.
    Ok(unsafe { &*(state as *const Saved) })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn get_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> RawStatus {
    with_instance::<M>(c, "fmi2GetFMUstate", allowed::ANY_BUT_START, |inst| {
        // SAFETY: null or valid for writes, per the contract.
        let slot = unsafe { out_ptr(state, "FMUstate") }?;
        let saved = inst.snapshot()?;
        store_state(inst, slot, saved)
    })
}

pub fn set_fmu_state<M: Model>(c: Component, state: FmuState) -> RawStatus {
    with_instance::<M>(c, "fmi2SetFMUstate", allowed::ANY_BUT_START, |inst| {
        let saved = own_state(inst, state)?;
        inst.restore(saved)?;
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn free_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> RawStatus {
    with_instance::<M>(c, "fmi2FreeFMUstate", allowed::ANY_BUT_START, |inst| {
        // SAFETY: null or valid for writes, per the contract.
        let slot = unsafe { out_ptr(state, "FMUstate") }?;
        if slot.is_null() {
            return Ok(Status::Ok);
        }
        own_state(inst, *slot)?;
        inst.forget_state(*slot as usize);
        // SAFETY: it was registered, so it is a live Box<Saved>, now forgotten.
        drop(unsafe { Box::from_raw(*slot as *mut Saved) });
        *slot = std::ptr::null_mut();
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn serialized_fmu_state_size<M: Model>(c: Component, state: FmuState, size: *mut usize) -> RawStatus {
    with_instance::<M>(c, "fmi2SerializedFMUstateSize", allowed::ANY_BUT_START, |inst| {
        // SAFETY: null or valid for writes, per the contract.
        let size = unsafe { out_ptr(size, "size") }?;
        *size = inst.serialize(own_state(inst, state)?).len();
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn serialize_fmu_state<M: Model>(c: Component, state: FmuState, bytes: *mut c_char, size: usize) -> RawStatus {
    with_instance::<M>(c, "fmi2SerializeFMUstate", allowed::ANY_BUT_START, |inst| {
        let data = inst.serialize(own_state(inst, state)?);
        if size < data.len() {
            return Err(format!("the buffer of {size} bytes is smaller than the {} bytes the state needs", data.len()));
        }
        // SAFETY: the caller's buffer holds `size` >= data.len() bytes.
        let out = unsafe { slice_mut(bytes as *mut u8, data.len(), "serializedState[]") }?;
        out.copy_from_slice(&data);
        Ok(Status::Ok)
    })
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: Component,
    bytes: *const c_char,
    size: usize,
    state: *mut FmuState,
) -> RawStatus {
    with_instance::<M>(c, "fmi2DeSerializeFMUstate", allowed::ANY_BUT_START, |inst| {
        // SAFETY: null or valid for writes, and `size` readable bytes, per the contract.
        let (slot, data) = unsafe { (out_ptr(state, "FMUstate")?, slice(bytes as *const u8, size, "serializedState[]")?) };
        let saved = inst.deserialize(data)?;
        store_state(inst, slot, saved)
    })
}

// ----- functions this framework does not provide ----------------------------

pub fn unsupported<M: Model>(c: Component, function: &str, reason: &str) -> RawStatus {
    with_instance::<M>(c, function, allowed::ANY_BUT_START, |inst| Ok(inst.unsupported(function, reason)))
}

// ----- co-simulation --------------------------------------------------------

pub fn do_step<M: Model>(c: Component, t: f64, h: f64, _no_set_prior: Boolean) -> RawStatus {
    with_instance::<M>(c, "fmi2DoStep", allowed::DO_STEP, |inst| inst.do_step(t, h))
}

/// Asks for a status kind this FMU does not provide: fmi2Discard, as the
/// standard prescribes for status values that are not available.
fn status_not_provided<M: Model>(inst: &mut Instance<M>, function: &str, kind: c_int) -> Result<Status, String> {
    inst.logger
        .log(Category::Discard, &format!("{function}: status kind {kind} is not provided (this FMU never returns fmi2Pending)"));
    Ok(Status::Discard)
}

pub fn get_status<M: Model>(c: Component, kind: c_int, _value: *mut RawStatus) -> RawStatus {
    with_instance::<M>(c, "fmi2GetStatus", allowed::STATUS, |inst| status_not_provided(inst, "fmi2GetStatus", kind))
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn get_real_status<M: Model>(c: Component, kind: c_int, value: *mut f64) -> RawStatus {
    with_instance::<M>(c, "fmi2GetRealStatus", allowed::STATUS, |inst| {
        if kind != fmi2_sys::LAST_SUCCESSFUL_TIME {
            return status_not_provided(inst, "fmi2GetRealStatus", kind);
        }
        // SAFETY: null or valid for writes, per the contract.
        *unsafe { out_ptr(value, "value") }? = inst.last_successful_time();
        Ok(Status::Ok)
    })
}

pub fn get_integer_status<M: Model>(c: Component, kind: c_int, _value: *mut c_int) -> RawStatus {
    with_instance::<M>(c, "fmi2GetIntegerStatus", allowed::STATUS, |inst| status_not_provided(inst, "fmi2GetIntegerStatus", kind))
}

/// # Safety
/// Pointers as the module's contract says.
pub unsafe fn get_boolean_status<M: Model>(c: Component, kind: c_int, value: *mut Boolean) -> RawStatus {
    with_instance::<M>(c, "fmi2GetBooleanStatus", allowed::STATUS, |inst| {
        if kind != fmi2_sys::TERMINATED {
            return status_not_provided(inst, "fmi2GetBooleanStatus", kind);
        }
        // SAFETY: null or valid for writes, per the contract.
        *unsafe { out_ptr(value, "value") }? = inst.terminated() as Boolean;
        Ok(Status::Ok)
    })
}

pub fn get_string_status<M: Model>(c: Component, kind: c_int, _value: *mut *const c_char) -> RawStatus {
    with_instance::<M>(c, "fmi2GetStringStatus", allowed::STATUS, |inst| status_not_provided(inst, "fmi2GetStringStatus", kind))
}

/// The modelDescription.xml of a model whose table needs no resources, as
/// a C string for the packager; null for one that does.
pub fn model_description_text<M: Model>() -> Option<CString> {
    let mut logger = Logger::new(None, std::ptr::null_mut(), CString::new("describe").unwrap_or_default(), false);
    let mut ctx = Context { logger: &mut logger, resources: None, time: 0.0 };
    let model = M::instantiate(&mut ctx).ok()?;
    CString::new(model_description::model_description(&model)).ok()
}
