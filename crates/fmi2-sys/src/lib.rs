//! The FMI 2.0 C types (fmi2TypesPlatform.h, fmi2FunctionTypes.h), declared
//! once for both sides: the export framework that writes FMUs and the
//! master that imports them.
//!
//! Statuses cross the ABI as plain `c_int` ([`RawStatus`]): an importer
//! cannot trust an FMU to return one of the six values, so [`Status`] is
//! made from it by [`Status::from_raw`], never by a cast.

use std::ffi::{c_char, c_int, c_uint, c_void};

pub type Component = *mut c_void;
pub type ComponentEnvironment = *mut c_void;
pub type FmuState = *mut c_void;
pub type ValueReference = c_uint;
pub type Real = f64;
pub type Integer = c_int;
pub type Boolean = c_int;
pub type Byte = c_char;
/// fmi2Status as it crosses the ABI.
pub type RawStatus = c_int;

/// The FMI 2.0 value types (an Enumeration is an Integer here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
    String,
}

impl Kind {
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
            Kind::String => "String",
        }
    }
}

pub const TRUE: Boolean = 1;
pub const FALSE: Boolean = 0;

/// fmi2Type.
pub const MODEL_EXCHANGE: c_int = 0;
pub const CO_SIMULATION: c_int = 1;

/// fmi2StatusKind.
pub const DO_STEP_STATUS: c_int = 0;
pub const PENDING_STATUS: c_int = 1;
pub const LAST_SUCCESSFUL_TIME: c_int = 2;
pub const TERMINATED: c_int = 3;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(i32)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

impl Status {
    pub const ALL: [Status; 6] = [Status::Ok, Status::Warning, Status::Discard, Status::Error, Status::Fatal, Status::Pending];

    /// The status an FMU returned, or `None` for a value FMI does not define.
    pub fn from_raw(raw: RawStatus) -> Option<Status> {
        Status::ALL.get(usize::try_from(raw).ok()?).copied()
    }

    pub fn raw(self) -> RawStatus {
        self as RawStatus
    }

    /// "OK", "Warning", ...: the name after "fmi2".
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "OK",
            Status::Warning => "Warning",
            Status::Discard => "Discard",
            Status::Error => "Error",
            Status::Fatal => "Fatal",
            Status::Pending => "Pending",
        }
    }
}

/// fmi2CallbackLogger: C-variadic, the message is a printf format.
pub type CallbackLogger = unsafe extern "C" fn(
    env: ComponentEnvironment,
    instance: *const c_char,
    status: RawStatus,
    category: *const c_char,
    message: *const c_char,
    ...
);
pub type CallbackAllocateMemory = unsafe extern "C" fn(n: usize, size: usize) -> *mut c_void;
pub type CallbackFreeMemory = unsafe extern "C" fn(object: *mut c_void);
pub type StepFinished = unsafe extern "C" fn(env: ComponentEnvironment, status: RawStatus);

/// fmi2CallbackFunctions. The logger is optional here so that an FMU can
/// refuse a null one with a message instead of calling through it.
#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<CallbackLogger>,
    pub allocate_memory: Option<CallbackAllocateMemory>,
    pub free_memory: Option<CallbackFreeMemory>,
    pub step_finished: Option<StepFinished>,
    pub component_environment: ComponentEnvironment,
}

/// Declares each Co-Simulation function once: its type, its symbol, and
/// its field in [`Functions`].
macro_rules! functions {
    ($( $field:ident : $ty:ident = $symbol:literal fn($($arg:ty),*) $(-> $ret:ty)? ;)*) => {
        $( pub type $ty = unsafe extern "C" fn($($arg),*) $(-> $ret)?; )*

        /// The symbol names of every FMI 2.0 Co-Simulation function.
        pub const FUNCTION_NAMES: [&str; [$($symbol),*].len()] = [$($symbol),*];

        /// Every FMI 2.0 Co-Simulation function of one loaded library.
        #[derive(Clone, Copy)]
        pub struct Functions {
            $( pub $field: $ty, )*
        }

        #[cfg(feature = "loader")]
        impl Functions {
            /// Resolves every function, each through its declared type;
            /// `Err` names the ones the library does not export.
            ///
            /// # Safety
            /// The library must be an FMI 2.0 binary: a symbol of one of
            /// these names must have the signature the standard gives it.
            pub unsafe fn load(library: &libloading::Library) -> Result<Functions, Vec<&'static str>> {
                let mut missing = Vec::new();
                $(
                    // SAFETY: the caller guarantees the symbol's type; the
                    // pointer is copied out and used only while `library` lives.
                    let $field: Option<$ty> = unsafe { library.get::<$ty>(concat!($symbol, "\0").as_bytes()) }.ok().map(|s| *s);
                    if $field.is_none() {
                        missing.push($symbol);
                    }
                )*
                match ($($field,)*) {
                    ($(Some($field),)*) => Ok(Functions { $($field,)* }),
                    _ => Err(missing),
                }
            }
        }
    };
}

functions! {
    get_types_platform: GetTypesPlatform = "fmi2GetTypesPlatform" fn() -> *const c_char;
    get_version: GetVersion = "fmi2GetVersion" fn() -> *const c_char;
    set_debug_logging: SetDebugLogging = "fmi2SetDebugLogging" fn(Component, Boolean, usize, *const *const c_char) -> RawStatus;
    instantiate: Instantiate = "fmi2Instantiate" fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, Boolean, Boolean) -> Component;
    free_instance: FreeInstance = "fmi2FreeInstance" fn(Component);
    setup_experiment: SetupExperiment = "fmi2SetupExperiment" fn(Component, Boolean, Real, Real, Boolean, Real) -> RawStatus;
    enter_initialization_mode: EnterInitializationMode = "fmi2EnterInitializationMode" fn(Component) -> RawStatus;
    exit_initialization_mode: ExitInitializationMode = "fmi2ExitInitializationMode" fn(Component) -> RawStatus;
    terminate: Terminate = "fmi2Terminate" fn(Component) -> RawStatus;
    reset: Reset = "fmi2Reset" fn(Component) -> RawStatus;
    get_real: GetReal = "fmi2GetReal" fn(Component, *const ValueReference, usize, *mut Real) -> RawStatus;
    get_integer: GetInteger = "fmi2GetInteger" fn(Component, *const ValueReference, usize, *mut Integer) -> RawStatus;
    get_boolean: GetBoolean = "fmi2GetBoolean" fn(Component, *const ValueReference, usize, *mut Boolean) -> RawStatus;
    get_string: GetString = "fmi2GetString" fn(Component, *const ValueReference, usize, *mut *const c_char) -> RawStatus;
    set_real: SetReal = "fmi2SetReal" fn(Component, *const ValueReference, usize, *const Real) -> RawStatus;
    set_integer: SetInteger = "fmi2SetInteger" fn(Component, *const ValueReference, usize, *const Integer) -> RawStatus;
    set_boolean: SetBoolean = "fmi2SetBoolean" fn(Component, *const ValueReference, usize, *const Boolean) -> RawStatus;
    set_string: SetString = "fmi2SetString" fn(Component, *const ValueReference, usize, *const *const c_char) -> RawStatus;
    get_fmu_state: GetFmuState = "fmi2GetFMUstate" fn(Component, *mut FmuState) -> RawStatus;
    set_fmu_state: SetFmuState = "fmi2SetFMUstate" fn(Component, FmuState) -> RawStatus;
    free_fmu_state: FreeFmuState = "fmi2FreeFMUstate" fn(Component, *mut FmuState) -> RawStatus;
    serialized_fmu_state_size: SerializedFmuStateSize = "fmi2SerializedFMUstateSize" fn(Component, FmuState, *mut usize) -> RawStatus;
    serialize_fmu_state: SerializeFmuState = "fmi2SerializeFMUstate" fn(Component, FmuState, *mut Byte, usize) -> RawStatus;
    deserialize_fmu_state: DeSerializeFmuState = "fmi2DeSerializeFMUstate" fn(Component, *const Byte, usize, *mut FmuState) -> RawStatus;
    get_directional_derivative: GetDirectionalDerivative = "fmi2GetDirectionalDerivative" fn(Component, *const ValueReference, usize, *const ValueReference, usize, *const Real, *mut Real) -> RawStatus;
    set_real_input_derivatives: SetRealInputDerivatives = "fmi2SetRealInputDerivatives" fn(Component, *const ValueReference, usize, *const Integer, *const Real) -> RawStatus;
    get_real_output_derivatives: GetRealOutputDerivatives = "fmi2GetRealOutputDerivatives" fn(Component, *const ValueReference, usize, *const Integer, *mut Real) -> RawStatus;
    do_step: DoStep = "fmi2DoStep" fn(Component, Real, Real, Boolean) -> RawStatus;
    cancel_step: CancelStep = "fmi2CancelStep" fn(Component) -> RawStatus;
    get_status: GetStatus = "fmi2GetStatus" fn(Component, c_int, *mut RawStatus) -> RawStatus;
    get_real_status: GetRealStatus = "fmi2GetRealStatus" fn(Component, c_int, *mut Real) -> RawStatus;
    get_integer_status: GetIntegerStatus = "fmi2GetIntegerStatus" fn(Component, c_int, *mut Integer) -> RawStatus;
    get_boolean_status: GetBooleanStatus = "fmi2GetBooleanStatus" fn(Component, c_int, *mut Boolean) -> RawStatus;
    get_string_status: GetStringStatus = "fmi2GetStringStatus" fn(Component, c_int, *mut *const c_char) -> RawStatus;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_34_functions_and_unknown_statuses_are_refused() {
        assert_eq!(FUNCTION_NAMES.len(), 34);
        assert_eq!(Status::from_raw(3), Some(Status::Error));
        assert_eq!(Status::from_raw(6), None);
        assert_eq!(Status::from_raw(-1), None);
    }
}
