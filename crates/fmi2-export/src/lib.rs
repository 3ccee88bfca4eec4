//! A small FMI 2.0 Co-Simulation export framework.
//!
//! A component crate describes its variables once, in a static table of
//! [`Variable`]s pointing into its physics parameters, and implements
//! [`StaticModel`] (parameter checks, initialization, one communication
//! step). A model whose table is known only at run time (a packed system)
//! implements [`Model`] directly. From either the framework provides:
//!
//! - all 34 FMI 2.0 Co-Simulation functions with the C ABI, through
//!   [`export_fmu!`], each wrapped in `catch_unwind` and checking its pointers;
//! - handles checked against a registry of live instances, so a freed or
//!   foreign handle is refused without being read;
//! - the state machine of FMI 2.0 §4.2.4 ("illegal call sequence" otherwise);
//! - logging through the importer's callback, with declared categories;
//! - FMU state get/set/free and a versioned, checksummed serialization;
//! - the modelDescription.xml ([`model_description::model_description`]),
//!   whose GUID is derived from its own text.
//!
//! Value references are positions: `time` is 0, table entry k is k + 1.
//! Outputs change only in `fmi2DoStep`, so ModelStructure declares no direct
//! feedthrough; Initialization Mode dependencies come from
//! [`Variable::depends_on`].

pub mod abi;
mod instance;
mod logger;
mod model;
pub mod model_description;
mod registry;
mod state;
pub mod variables;

pub use fmi2_sys;
pub use fmi2_sys::Status;
pub use instance::{Instance, Phase, MIN_STEP};
pub use logger::{Category, Logger};
pub use model::{Context, DefaultExperiment, Model, ModelInfo, Slots, StaticModel, StepEnd};
pub use variables::{Range, RealField, Variable};

/// The one symbol a library exports besides the 34 FMI functions: its
/// modelDescription.xml as a C string, read by the packager.
pub const DESCRIPTION_SYMBOL: &str = "fmi2_export_model_description";

#[cfg(test)]
mod tests;

/// Writes the 34 FMI 2.0 Co-Simulation functions for a [`Model`] into the
/// calling cdylib, and [`DESCRIPTION_SYMBOL`]. Invoke once, at the crate root.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        mod fmi2_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use super::*;
            use ::std::ffi::{c_char, c_int};
            use $crate::abi;
            use $crate::fmi2_sys::{Boolean, CallbackFunctions, Component, FmuState, RawStatus, ValueReference};
            type M = $model;

            // Each export has exactly the type fmi2-sys declares for it.
            const _: (
                $crate::fmi2_sys::Instantiate,
                $crate::fmi2_sys::DoStep,
                $crate::fmi2_sys::GetReal,
                $crate::fmi2_sys::SetReal,
                $crate::fmi2_sys::GetBoolean,
                $crate::fmi2_sys::SerializeFmuState,
                $crate::fmi2_sys::DeSerializeFmuState,
                $crate::fmi2_sys::GetDirectionalDerivative,
                $crate::fmi2_sys::GetStringStatus,
            ) = (
                fmi2Instantiate,
                fmi2DoStep,
                fmi2GetReal,
                fmi2SetReal,
                fmi2GetBoolean,
                fmi2SerializeFMUstate,
                fmi2DeSerializeFMUstate,
                fmi2GetDirectionalDerivative,
                fmi2GetStringStatus,
            );

            #[no_mangle]
            pub extern "C" fn fmi2_export_model_description() -> *const c_char {
                static TEXT: ::std::sync::OnceLock<Option<::std::ffi::CString>> = ::std::sync::OnceLock::new();
                TEXT.get_or_init(abi::model_description_text::<M>).as_ref().map_or(::std::ptr::null(), |t| t.as_ptr())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                abi::types_platform()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
                abi::version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Component,
                on: Boolean,
                n: usize,
                cats: *const *const c_char,
            ) -> RawStatus {
                abi::set_debug_logging::<M>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: *const c_char,
                fmu_type: c_int,
                guid: *const c_char,
                resources: *const c_char,
                functions: *const CallbackFunctions,
                visible: Boolean,
                logging_on: Boolean,
            ) -> Component {
                abi::instantiate::<M>(name, fmu_type, guid, resources, functions, visible, logging_on)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
                abi::free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Component,
                tol_def: Boolean,
                tol: f64,
                start: f64,
                stop_def: Boolean,
                stop: f64,
            ) -> RawStatus {
                abi::setup_experiment::<M>(c, tol_def, tol, start, stop_def, stop)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> RawStatus {
                abi::enter_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> RawStatus {
                abi::exit_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: Component) -> RawStatus {
                abi::terminate::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: Component) -> RawStatus {
                abi::reset::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(c: Component, vr: *const ValueReference, n: usize, v: *mut f64) -> RawStatus {
                abi::get_real::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *mut c_int,
            ) -> RawStatus {
                abi::get_integer::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *mut Boolean,
            ) -> RawStatus {
                abi::get_boolean::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *mut *const c_char,
            ) -> RawStatus {
                abi::get_string::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(c: Component, vr: *const ValueReference, n: usize, v: *const f64) -> RawStatus {
                abi::set_real::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *const c_int,
            ) -> RawStatus {
                abi::set_integer::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *const Boolean,
            ) -> RawStatus {
                abi::set_boolean::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *const *const c_char,
            ) -> RawStatus {
                abi::set_string::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, s: *mut FmuState) -> RawStatus {
                abi::get_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, s: FmuState) -> RawStatus {
                abi::set_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, s: *mut FmuState) -> RawStatus {
                abi::free_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Component, s: FmuState, size: *mut usize) -> RawStatus {
                abi::serialized_fmu_state_size::<M>(c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Component,
                s: FmuState,
                bytes: *mut c_char,
                size: usize,
            ) -> RawStatus {
                abi::serialize_fmu_state::<M>(c, s, bytes, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Component,
                bytes: *const c_char,
                size: usize,
                s: *mut FmuState,
            ) -> RawStatus {
                abi::deserialize_fmu_state::<M>(c, bytes, size, s)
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
            ) -> RawStatus {
                abi::unsupported::<M>(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=\"false\"")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _order: *const c_int,
                _v: *const f64,
            ) -> RawStatus {
                abi::unsupported::<M>(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=\"false\"")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _order: *const c_int,
                _v: *mut f64,
            ) -> RawStatus {
                abi::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=\"0\"")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(c: Component, t: f64, h: f64, no_prior: Boolean) -> RawStatus {
                abi::do_step::<M>(c, t, h, no_prior)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> RawStatus {
                abi::unsupported::<M>(c, "fmi2CancelStep", "canRunAsynchronuously=\"false\", so no step is ever pending")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, v: *mut RawStatus) -> RawStatus {
                abi::get_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, v: *mut f64) -> RawStatus {
                abi::get_real_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Component, kind: c_int, v: *mut c_int) -> RawStatus {
                abi::get_integer_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, v: *mut Boolean) -> RawStatus {
                abi::get_boolean_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, kind: c_int, v: *mut *const c_char) -> RawStatus {
                abi::get_string_status::<M>(c, kind, v)
            }
        }
    };
}
