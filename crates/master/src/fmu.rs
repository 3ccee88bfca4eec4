//! Importing an FMU: a safe unzip into a private temporary folder, the
//! modelDescription (quick-xml and serde), and the shared library with every
//! fmi2 function resolved.

use std::collections::HashMap;
use std::ffi::{c_char, c_int, c_void, CString};
use std::io::Read;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::Error;

/// Largest total size an archive may unpack to, unless the environment
/// variable MASTER_UNPACKED_LIMIT (bytes) says otherwise.
pub const UNPACKED_LIMIT: u64 = 1 << 30;

fn unpacked_limit() -> u64 {
    std::env::var("MASTER_UNPACKED_LIMIT").ok().and_then(|v| v.parse().ok()).unwrap_or(UNPACKED_LIMIT)
}
/// Most entries an archive may hold.
pub const ENTRY_LIMIT: usize = 100_000;

/// A private temporary folder with an archive's contents, removed on drop.
pub struct Unpacked {
    pub dir: tempfile::TempDir,
}

impl Unpacked {
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

/// Unzips `archive`, refusing entries that are absolute, contain `..`,
/// are symbolic links, or that would exceed the size or count limits.
pub fn unpack(archive: &Path) -> Result<Unpacked, Error> {
    let what = archive.display().to_string();
    let file = std::fs::File::open(archive).map_err(|e| Error::new(format!("cannot open {what}: {e}")))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| Error::new(format!("{what} is not a zip archive: {e}")))?;
    if zip.len() > ENTRY_LIMIT {
        return Err(Error::new(format!("{what} has {} entries, more than the limit of {ENTRY_LIMIT}", zip.len())));
    }
    let dir = tempfile::Builder::new()
        .prefix("master-")
        .tempdir()
        .map_err(|e| Error::new(format!("cannot create a temporary folder: {e}")))?;
    let limit = unpacked_limit();
    let mut total: u64 = 0;
    for k in 0..zip.len() {
        let mut entry = zip.by_index(k).map_err(|e| Error::new(format!("{what}: entry {k} is unreadable: {e}")))?;
        let name = entry.name().map(|n| n.to_string()).unwrap_or_else(|_| format!("entry {k}"));
        if entry.is_symlink() {
            return Err(Error::new(format!("{what}: refusing symbolic link entry \"{name}\"")));
        }
        let absolute = name.starts_with('/') || name.starts_with('\\') || name.get(1..2) == Some(":");
        let parent = name.split(['/', '\\']).any(|part| part == "..");
        if absolute || parent {
            return Err(Error::new(format!("{what}: refusing entry \"{name}\", which escapes the archive (absolute or ..)")));
        }
        let relative = entry
            .enclosed_name()
            .ok_or_else(|| Error::new(format!("{what}: refusing entry \"{name}\", which escapes the archive (absolute or ..)")))?;
        let target = dir.path().join(&relative);
        if !target.starts_with(dir.path()) {
            return Err(Error::new(format!("{what}: refusing entry \"{name}\", which escapes the archive")));
        }
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
        }
        // Count what is really written, whatever the entry claims.
        let mut data = Vec::new();
        let room = limit - total;
        (&mut entry)
            .take(room + 1)
            .read_to_end(&mut data)
            .map_err(|e| Error::new(format!("{what}: cannot read \"{name}\": {e}")))?;
        total += data.len() as u64;
        if total > limit {
            return Err(Error::new(format!("{what} unpacks to more than the limit of {limit} bytes")));
        }
        std::fs::write(&target, data).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
    }
    Ok(Unpacked { dir })
}

// ----- modelDescription ----------------------------------------------------

#[derive(Debug, Clone, Deserialize)]
pub struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    pub fmi_version: String,
    #[serde(rename = "@modelName")]
    pub model_name: String,
    #[serde(rename = "@guid")]
    pub guid: String,
    #[serde(rename = "CoSimulation")]
    pub co_simulation: Option<CoSimulation>,
    #[serde(rename = "DefaultExperiment")]
    pub default_experiment: Option<DefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    pub model_variables: ModelVariables,
}

#[derive(Debug, Clone, Deserialize)]
pub struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@canHandleVariableCommunicationStepSize", default)]
    pub can_handle_variable_step: Option<bool>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct DefaultExperiment {
    #[serde(rename = "@startTime")]
    pub start_time: Option<f64>,
    #[serde(rename = "@stopTime")]
    pub stop_time: Option<f64>,
    #[serde(rename = "@stepSize")]
    pub step_size: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct ModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    pub variables: Vec<ScalarVariable>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct ScalarVariable {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@valueReference")]
    pub value_reference: u32,
    #[serde(rename = "@causality", default)]
    pub causality: Option<String>,
    #[serde(rename = "@variability", default)]
    pub variability: Option<String>,
    #[serde(rename = "@description", default)]
    pub description: Option<String>,
    #[serde(rename = "Real")]
    pub real: Option<TypeAttributes>,
    #[serde(rename = "Integer")]
    pub integer: Option<TypeAttributes>,
    #[serde(rename = "Enumeration")]
    pub enumeration: Option<TypeAttributes>,
    #[serde(rename = "Boolean")]
    pub boolean: Option<TypeAttributes>,
    #[serde(rename = "String")]
    pub string: Option<TypeAttributes>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct TypeAttributes {
    #[serde(rename = "@start")]
    pub start: Option<String>,
    #[serde(rename = "@unit")]
    pub unit: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

impl ScalarVariable {
    pub fn var_type(&self) -> VarType {
        if self.real.is_some() {
            VarType::Real
        } else if self.integer.is_some() || self.enumeration.is_some() {
            VarType::Integer
        } else if self.boolean.is_some() {
            VarType::Boolean
        } else {
            VarType::String
        }
    }

    pub fn causality(&self) -> &str {
        self.causality.as_deref().unwrap_or("local")
    }

    pub fn is_parameter(&self) -> bool {
        self.causality() == "parameter"
    }
}

impl ModelDescription {
    pub fn parse(xml: &str) -> Result<ModelDescription, String> {
        quick_xml::de::from_str(xml).map_err(|e| e.to_string())
    }

    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.model_variables.variables.iter().find(|v| v.name == name)
    }

    pub fn with_causality<'a>(&'a self, causality: &'a str) -> impl Iterator<Item = &'a ScalarVariable> + 'a {
        self.model_variables.variables.iter().filter(move |v| v.causality() == causality)
    }
}

// ----- the shared library --------------------------------------------------

pub type Component = *mut c_void;
type Status = c_int;

#[repr(C)]
pub struct CallbackFunctions {
    pub logger: unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...),
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

/// The fmi2 functions the master calls, resolved from the library.
#[allow(clippy::type_complexity)]
pub struct Functions {
    pub instantiate: unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int) -> Component,
    pub free_instance: unsafe extern "C" fn(Component),
    pub setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status,
    pub enter_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    pub exit_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    pub terminate: unsafe extern "C" fn(Component) -> Status,
    pub reset: unsafe extern "C" fn(Component) -> Status,
    pub get_real: unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> Status,
    pub get_integer: unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> Status,
    pub get_boolean: unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> Status,
    pub set_real: unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> Status,
    pub set_integer: unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> Status,
    pub set_boolean: unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> Status,
    pub set_string: unsafe extern "C" fn(Component, *const u32, usize, *const *const c_char) -> Status,
    pub do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> Status,
    pub get_boolean_status: unsafe extern "C" fn(Component, c_int, *mut c_int) -> Status,
}

/// Every function of the FMI 2.0 Co-Simulation interface.
pub const FMI2_CS_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset",
    "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger",
    "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
];

pub struct Library {
    handle: *mut c_void,
    pub functions: Functions,
}

impl Library {
    /// Loads the library and resolves every fmi2 function, naming any missing.
    pub fn load(path: &Path) -> Result<Library, Error> {
        let c_path = CString::new(path.as_os_str().as_encoded_bytes()).map_err(|_| Error::new("library path holds a NUL"))?;
        // SAFETY: dlopen with a valid C string; the handle is checked.
        let handle = unsafe { libc::dlopen(c_path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        if handle.is_null() {
            // SAFETY: dlerror returns a C string or null.
            let reason = unsafe { libc::dlerror() };
            let reason = if reason.is_null() {
                "unknown reason".to_string()
            } else {
                unsafe { std::ffi::CStr::from_ptr(reason) }.to_string_lossy().into_owned()
            };
            return Err(Error::new(format!("cannot load {}: {reason}", path.display())));
        }
        let mut found = HashMap::new();
        let mut missing = Vec::new();
        for name in FMI2_CS_FUNCTIONS {
            let c_name = CString::new(name).unwrap();
            // SAFETY: a valid handle and symbol name.
            let symbol = unsafe { libc::dlsym(handle, c_name.as_ptr()) };
            if symbol.is_null() {
                missing.push(name);
            } else {
                found.insert(name, symbol);
            }
        }
        if !missing.is_empty() {
            unsafe { libc::dlclose(handle) };
            return Err(Error::new(format!("{} does not export {}", path.display(), missing.join(", "))));
        }
        // SAFETY: each symbol is the FMI 2.0 function of that name, whose
        // signature the standard fixes.
        let f = |name: &str| found[name];
        let functions = unsafe {
            Functions {
                instantiate: std::mem::transmute(f("fmi2Instantiate")),
                free_instance: std::mem::transmute(f("fmi2FreeInstance")),
                setup_experiment: std::mem::transmute(f("fmi2SetupExperiment")),
                enter_initialization_mode: std::mem::transmute(f("fmi2EnterInitializationMode")),
                exit_initialization_mode: std::mem::transmute(f("fmi2ExitInitializationMode")),
                terminate: std::mem::transmute(f("fmi2Terminate")),
                reset: std::mem::transmute(f("fmi2Reset")),
                get_real: std::mem::transmute(f("fmi2GetReal")),
                get_integer: std::mem::transmute(f("fmi2GetInteger")),
                get_boolean: std::mem::transmute(f("fmi2GetBoolean")),
                set_real: std::mem::transmute(f("fmi2SetReal")),
                set_integer: std::mem::transmute(f("fmi2SetInteger")),
                set_boolean: std::mem::transmute(f("fmi2SetBoolean")),
                set_string: std::mem::transmute(f("fmi2SetString")),
                do_step: std::mem::transmute(f("fmi2DoStep")),
                get_boolean_status: std::mem::transmute(f("fmi2GetBooleanStatus")),
            }
        };
        Ok(Library { handle, functions })
    }
}

impl Drop for Library {
    fn drop(&mut self) {
        // SAFETY: the handle came from dlopen; every instance is freed first.
        unsafe { libc::dlclose(self.handle) };
    }
}

/// An imported FMU: its unpacked files, description and library.
pub struct Fmu {
    pub path: PathBuf,
    pub description: ModelDescription,
    pub library: Library,
    /// Kept for the library and the resources; removed on drop.
    pub unpacked: Unpacked,
}

impl Fmu {
    pub fn open(path: &Path) -> Result<Fmu, Error> {
        let what = path.display();
        let unpacked = unpack(path)?;
        let md_path = unpacked.path().join("modelDescription.xml");
        let xml = std::fs::read_to_string(&md_path)
            .map_err(|_| Error::new(format!("{what} has no modelDescription.xml")))?;
        let description = ModelDescription::parse(&xml)
            .map_err(|e| Error::new(format!("{what}: invalid modelDescription.xml: {e}")))?;
        if description.fmi_version != "2.0" {
            return Err(Error::new(format!(
                "{what} is an FMI {} FMU; this master runs FMI 2.0",
                description.fmi_version
            )));
        }
        let Some(cs) = &description.co_simulation else {
            return Err(Error::new(format!("{what} is not a Co-Simulation FMU (no <CoSimulation> element)")));
        };
        let binary = unpacked.path().join("binaries").join("linux64").join(format!("{}.so", cs.model_identifier));
        if !binary.exists() {
            return Err(Error::new(format!(
                "{what} has no binary for linux64: binaries/linux64/{}.so is missing",
                cs.model_identifier
            )));
        }
        let library = Library::load(&binary)?;
        Ok(Fmu { path: path.to_path_buf(), description, library, unpacked })
    }

    pub fn identifier(&self) -> &str {
        &self.description.co_simulation.as_ref().expect("checked at open").model_identifier
    }

    /// The file: URI of the resources folder.
    pub fn resource_uri(&self) -> String {
        format!("file://{}/resources", self.unpacked.path().display())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_model_description() {
        let xml = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{g}">
  <CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="1e-3"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="3" causality="output"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="4" causality="parameter" variability="fixed"><Integer start="2"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>"#;
        let md = ModelDescription::parse(xml).unwrap();
        assert_eq!(md.co_simulation.unwrap().model_identifier, "m");
        assert_eq!(md.default_experiment.unwrap().step_size, Some(1e-3));
        assert_eq!(md.model_variables.variables[0].var_type(), VarType::Real);
        assert_eq!(md.model_variables.variables[1].value_reference, 4);
        assert!(md.model_variables.variables[1].is_parameter());
    }
}
