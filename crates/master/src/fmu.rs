//! Importing an FMU: its modelDescription (quick-xml and serde), and its
//! shared library with every fmi2 function resolved through its type.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::archive::{unpack, Unpacked};
use crate::value::Kind;
use crate::Error;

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
    #[serde(rename = "@min")]
    pub min: Option<f64>,
    #[serde(rename = "@max")]
    pub max: Option<f64>,
}

impl ScalarVariable {
    pub fn kind(&self) -> Kind {
        if self.real.is_some() {
            Kind::Real
        } else if self.integer.is_some() || self.enumeration.is_some() {
            Kind::Integer
        } else if self.boolean.is_some() {
            Kind::Boolean
        } else {
            Kind::String
        }
    }

    fn attributes(&self) -> Option<&TypeAttributes> {
        self.real
            .as_ref()
            .or(self.integer.as_ref())
            .or(self.enumeration.as_ref())
            .or(self.boolean.as_ref())
            .or(self.string.as_ref())
    }

    pub fn unit(&self) -> Option<&str> {
        self.attributes().and_then(|a| a.unit.as_deref())
    }

    /// The declared (min, max), for range checks of set values.
    pub fn bounds(&self) -> (Option<f64>, Option<f64>) {
        self.attributes().map_or((None, None), |a| (a.min, a.max))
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

/// A loaded FMU binary and its 34 functions.
pub struct Library {
    pub functions: fmi2_sys::Functions,
    /// Kept loaded while the functions are in use; dropped last.
    _library: libloading::Library,
}

impl Library {
    /// Loads the library and resolves every fmi2 function, naming any missing.
    pub fn load(path: &Path) -> Result<Library, Error> {
        // SAFETY: loading runs the library's initializers; that is what
        // importing an FMU means, and it is why the loader refuses archives
        // that escape their folder before this point.
        let library = unsafe { libloading::os::unix::Library::open(Some(path), libc::RTLD_NOW | libc::RTLD_LOCAL) }
            .map_err(|e| Error::new(format!("cannot load {}: {e}", path.display())))?;
        let library = libloading::Library::from(library);
        // SAFETY: an FMI 2.0 binary's symbols of these names have the
        // standard's signatures, which fmi2-sys declares.
        let functions = unsafe { fmi2_sys::Functions::load(&library) }
            .map_err(|missing| Error::new(format!("{} does not export {}", path.display(), missing.join(", "))))?;
        Ok(Library { functions, _library: library })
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
        let xml = std::fs::read_to_string(&md_path).map_err(|_| Error::new(format!("{what} has no modelDescription.xml")))?;
        let description =
            ModelDescription::parse(&xml).map_err(|e| Error::new(format!("{what}: invalid modelDescription.xml: {e}")))?;
        if description.fmi_version != "2.0" {
            return Err(Error::new(format!("{what} is an FMI {} FMU; this master runs FMI 2.0", description.fmi_version)));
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
        assert_eq!(md.model_variables.variables[0].kind(), Kind::Real);
        assert_eq!(md.model_variables.variables[1].value_reference, 4);
        assert!(md.model_variables.variables[1].is_parameter());
    }
}
