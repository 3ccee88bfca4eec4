//! Importing an FMU: its modelDescription (quick-xml and serde), and its
//! shared library with every fmi2 function resolved through its type.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::archive::{unpack, Budget, Unpacked};
use crate::value::{xml_boolean, Kind};
use crate::Error;

// ----- modelDescription ----------------------------------------------------

#[derive(Debug, Clone)]
pub struct ModelDescription {
    pub fmi_version: String,
    pub model_name: String,
    pub guid: String,
    pub version: Option<String>,
    pub description: Option<String>,
    pub co_simulation: Option<CoSimulation>,
    pub default_experiment: Option<DefaultExperiment>,
    pub unit_definitions: Option<UnitDefinitions>,
    pub type_definitions: Option<TypeDefinitions>,
    pub model_variables: ModelVariables,
}

/// An element's attributes by name, normalized and unescaped; borrowed
/// from the document unless an escape had to be replaced.
type Attributes<'a> = Vec<(&'a str, std::borrow::Cow<'a, str>)>;

fn attributes<'e>(e: &'e quick_xml::events::BytesStart) -> Result<Attributes<'e>, String> {
    let fail = |err: &dyn std::fmt::Display| format!("<{}>: {err}", e.local_name().as_ref());
    e.attributes()
        .map(|a| {
            let a = a.map_err(|err| fail(&err))?;
            let value = a.normalized_value(quick_xml::XmlVersion::Implicit1_0).map_err(|err| fail(&err))?;
            Ok((a.key.local_name().into_inner(), value))
        })
        .collect()
}

fn attribute<'a>(attrs: &'a Attributes, name: &str) -> Option<&'a str> {
    attrs.iter().find(|(k, _)| *k == name).map(|(_, v)| v.as_ref())
}

fn required(attrs: &Attributes, name: &str, element: &str) -> Result<String, String> {
    attribute(attrs, name).map(str::to_string).ok_or_else(|| format!("<{element}> lacks its {name} attribute"))
}

fn parsed<T: std::str::FromStr>(attrs: &Attributes, name: &str, element: &str) -> Result<Option<T>, String> {
    attribute(attrs, name)
        .map(|text| text.trim().parse::<T>().map_err(|_| format!("<{element}>: {name} \"{text}\" is not a valid value")))
        .transpose()
}

fn boolean(attrs: &Attributes, name: &str, element: &str) -> Result<Option<bool>, String> {
    attribute(attrs, name)
        .map(|text| xml_boolean(text).ok_or_else(|| format!("<{element}>: {name} \"{}\" is not true or false", text.trim())))
        .transpose()
}

/// Takes one element of a modelDescription, by where it stands.
fn read_element(e: &quick_xml::events::BytesStart, path: &[String], md: &mut Option<ModelDescription>) -> Result<(), String> {
    let name = e.local_name();
    let name = name.as_ref();
    let parents: Vec<&str> = path.iter().map(String::as_str).collect();
    if parents.is_empty() {
        if name != "fmiModelDescription" {
            return Err(format!("the root element is <{name}>, not <fmiModelDescription>"));
        }
        let a = attributes(e)?;
        let at = "fmiModelDescription";
        *md = Some(ModelDescription {
            fmi_version: required(&a, "fmiVersion", at)?,
            model_name: required(&a, "modelName", at)?,
            guid: required(&a, "guid", at)?,
            version: attribute(&a, "version").map(str::to_string),
            description: attribute(&a, "description").map(str::to_string),
            co_simulation: None,
            default_experiment: None,
            unit_definitions: None,
            type_definitions: None,
            model_variables: ModelVariables::default(),
        });
        return Ok(());
    }
    let Some(md) = md.as_mut() else { return Ok(()) };
    match (&parents[1..], name) {
        ([], "CoSimulation") => {
            let a = attributes(e)?;
            let at = "CoSimulation";
            md.co_simulation = Some(CoSimulation {
                model_identifier: required(&a, "modelIdentifier", at)?,
                can_handle_variable_step: boolean(&a, "canHandleVariableCommunicationStepSize", at)?,
                can_get_and_set_state: boolean(&a, "canGetAndSetFMUstate", at)?,
                can_serialize_state: boolean(&a, "canSerializeFMUstate", at)?,
                once_per_process: boolean(&a, "canBeInstantiatedOnlyOncePerProcess", at)?,
            });
        }
        ([], "DefaultExperiment") => {
            let a = attributes(e)?;
            let at = "DefaultExperiment";
            md.default_experiment = Some(DefaultExperiment {
                start_time: parsed(&a, "startTime", at)?,
                stop_time: parsed(&a, "stopTime", at)?,
                step_size: parsed(&a, "stepSize", at)?,
            });
        }
        ([], "UnitDefinitions") => md.unit_definitions = Some(UnitDefinitions::default()),
        ([], "TypeDefinitions") => md.type_definitions = Some(TypeDefinitions::default()),
        (["UnitDefinitions"], "Unit") => {
            let a = attributes(e)?;
            let unit = UnitDefinition { name: required(&a, "name", "Unit")?, base: None };
            md.unit_definitions.get_or_insert_with(Default::default).units.push(unit);
        }
        (["UnitDefinitions", "Unit"], "BaseUnit") => {
            let a = attributes(e)?;
            let exponent = |n: &str| parsed::<i32>(&a, n, "BaseUnit").map(Option::unwrap_or_default);
            let base = BaseUnit {
                kg: exponent("kg")?,
                m: exponent("m")?,
                s: exponent("s")?,
                a: exponent("A")?,
                k: exponent("K")?,
                mol: exponent("mol")?,
                cd: exponent("cd")?,
                rad: exponent("rad")?,
                factor: parsed(&a, "factor", "BaseUnit")?.unwrap_or(1.0),
                offset: parsed(&a, "offset", "BaseUnit")?.unwrap_or(0.0),
            };
            if let Some(unit) = md.unit_definitions.as_mut().and_then(|u| u.units.last_mut()) {
                unit.base = Some(base);
            }
        }
        (["TypeDefinitions"], "SimpleType") => {
            let a = attributes(e)?;
            let simple = SimpleType { name: required(&a, "name", "SimpleType")?, enumeration: None };
            md.type_definitions.get_or_insert_with(Default::default).types.push(simple);
        }
        (["TypeDefinitions", "SimpleType"], "Enumeration") => {
            if let Some(t) = md.type_definitions.as_mut().and_then(|t| t.types.last_mut()) {
                t.enumeration = Some(EnumerationType { items: vec![] });
            }
        }
        (["TypeDefinitions", "SimpleType", "Enumeration"], "Item") => {
            let a = attributes(e)?;
            let item = Item {
                name: required(&a, "name", "Item")?,
                value: parsed(&a, "value", "Item")?.ok_or("<Item> lacks its value attribute")?,
            };
            if let Some(enumeration) = md.type_definitions.as_mut().and_then(|t| t.types.last_mut()?.enumeration.as_mut()) {
                enumeration.items.push(item);
            }
        }
        (["ModelVariables"], "ScalarVariable") => {
            let a = attributes(e)?;
            let at = "ScalarVariable";
            let name = required(&a, "name", at)?;
            let variable = ScalarVariable {
                value_reference: parsed(&a, "valueReference", at)
                    .map_err(|e| format!("variable \"{name}\": {e}"))?
                    .ok_or_else(|| format!("variable \"{name}\" lacks its valueReference"))?,
                name,
                causality: attribute(&a, "causality").map(str::to_string),
                variability: attribute(&a, "variability").map(str::to_string),
                initial: attribute(&a, "initial").map(str::to_string),
                description: attribute(&a, "description").map(str::to_string),
                real: None,
                integer: None,
                enumeration: None,
                boolean: None,
                string: None,
            };
            md.model_variables.variables.push(variable);
        }
        (["ModelVariables", "ScalarVariable"], kind @ ("Real" | "Integer" | "Enumeration" | "Boolean" | "String")) => {
            let a = attributes(e)?;
            let Some(v) = md.model_variables.variables.last_mut() else { return Ok(()) };
            let at = |e: String| format!("variable \"{}\": {e}", v.name);
            let typed = TypeAttributes {
                start: attribute(&a, "start").map(str::to_string),
                unit: attribute(&a, "unit").map(str::to_string),
                min: parsed(&a, "min", kind).map_err(at)?,
                max: parsed(&a, "max", kind).map_err(at)?,
                declared_type: attribute(&a, "declaredType").map(str::to_string),
            };
            let slot = match kind {
                "Real" => &mut v.real,
                "Integer" => &mut v.integer,
                "Enumeration" => &mut v.enumeration,
                "Boolean" => &mut v.boolean,
                _ => &mut v.string,
            };
            if slot.is_some() {
                return Err(format!("variable \"{}\" has two <{kind}> elements", v.name));
            }
            *slot = Some(typed);
        }
        _ => {}
    }
    Ok(())
}

#[derive(Debug, Clone, Default)]
pub struct TypeDefinitions {
    pub types: Vec<SimpleType>,
}

/// A declared type; only enumerations' items matter to an importer.
#[derive(Debug, Clone)]
pub struct SimpleType {
    pub name: String,
    pub enumeration: Option<EnumerationType>,
}

#[derive(Debug, Clone)]
pub struct EnumerationType {
    pub items: Vec<Item>,
}

#[derive(Debug, Clone)]
pub struct Item {
    pub name: String,
    pub value: i32,
}

#[derive(Debug, Clone, Deserialize, Default)]
pub struct UnitDefinitions {
    #[serde(rename = "Unit", default)]
    pub units: Vec<UnitDefinition>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct UnitDefinition {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "BaseUnit")]
    pub base: Option<BaseUnit>,
}

/// A unit in SI base units (FMI 2.0 §2.2.2): value in base units = factor·value + offset.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
pub struct BaseUnit {
    #[serde(rename = "@kg", default)]
    pub kg: i32,
    #[serde(rename = "@m", default)]
    pub m: i32,
    #[serde(rename = "@s", default)]
    pub s: i32,
    #[serde(rename = "@A", default)]
    pub a: i32,
    #[serde(rename = "@K", default)]
    pub k: i32,
    #[serde(rename = "@mol", default)]
    pub mol: i32,
    #[serde(rename = "@cd", default)]
    pub cd: i32,
    #[serde(rename = "@rad", default)]
    pub rad: i32,
    #[serde(rename = "@factor", default = "one")]
    pub factor: f64,
    #[serde(rename = "@offset", default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

impl BaseUnit {
    fn exponents(&self) -> [i32; 8] {
        [self.kg, self.m, self.s, self.a, self.k, self.mol, self.cd, self.rad]
    }

    /// The (factor, offset) that takes a value in `self` to one in `to`,
    /// when both measure the same quantity.
    pub fn conversion_to(&self, to: &BaseUnit) -> Option<(f64, f64)> {
        (self.exponents() == to.exponents() && to.factor != 0.0)
            .then(|| (self.factor / to.factor, (self.offset - to.offset) / to.factor))
    }
}

impl ModelDescription {
    /// The items of an Enumeration variable's type; None for other variables.
    pub fn items(&self, v: &ScalarVariable) -> Option<&[Item]> {
        let declared = v.enumeration.as_ref()?.declared_type.as_deref()?;
        let types = &self.type_definitions.as_ref()?.types;
        Some(&types.iter().find(|t| t.name == declared)?.enumeration.as_ref()?.items)
    }

    /// The SI definition of a unit this FMU declares.
    pub fn base_unit(&self, name: &str) -> Option<BaseUnit> {
        self.unit_definitions.as_ref()?.units.iter().find(|u| u.name == name)?.base
    }
}

#[derive(Debug, Clone)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub can_handle_variable_step: Option<bool>,
    pub can_get_and_set_state: Option<bool>,
    pub can_serialize_state: Option<bool>,
    /// canBeInstantiatedOnlyOncePerProcess.
    pub once_per_process: Option<bool>,
}

#[derive(Debug, Clone)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step_size: Option<f64>,
}

#[derive(Debug, Clone, Default)]
pub struct ModelVariables {
    pub variables: Vec<ScalarVariable>,
}

#[derive(Debug, Clone)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub causality: Option<String>,
    pub variability: Option<String>,
    pub initial: Option<String>,
    pub description: Option<String>,
    pub real: Option<TypeAttributes>,
    pub integer: Option<TypeAttributes>,
    pub enumeration: Option<TypeAttributes>,
    pub boolean: Option<TypeAttributes>,
    pub string: Option<TypeAttributes>,
}

#[derive(Debug, Clone)]
pub struct TypeAttributes {
    pub start: Option<String>,
    pub unit: Option<String>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub declared_type: Option<String>,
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

    /// The start value as the modelDescription writes it.
    pub fn start(&self) -> Option<&str> {
        self.attributes().and_then(|a| a.start.as_deref())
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

    pub fn variability(&self) -> &str {
        self.variability.as_deref().unwrap_or("continuous")
    }

    pub fn is_parameter(&self) -> bool {
        self.causality() == "parameter"
    }
}

/// The initial of a variable that names none (FMI 2.0, Table 2.2.7).
pub fn default_initial(causality: &str, variability: &str) -> Option<&'static str> {
    match (variability, causality) {
        ("constant", "output" | "local") | ("fixed" | "tunable", "parameter") => Some("exact"),
        ("fixed" | "tunable", "calculatedParameter" | "local") | ("discrete" | "continuous", "output" | "local") => {
            Some("calculated")
        }
        _ => None,
    }
}

impl ModelDescription {
    /// Reads a modelDescription, one pass over quick-xml's events. serde's
    /// reading took 0.9M instructions for each of the rig's FMUs, a third
    /// of its whole start-up; this takes a fraction of it. Unknown elements
    /// and attributes are passed over, as serde did; the schema is
    /// `validate`'s to check.
    pub fn parse(xml: &str) -> Result<ModelDescription, String> {
        let mut reader = quick_xml::Reader::from_str(xml);
        let mut path: Vec<String> = Vec::new();
        let mut md: Option<ModelDescription> = None;
        let mut variables_seen = false;
        loop {
            let event = reader.read_event().map_err(|e| format!("invalid XML at byte {}: {e}", reader.error_position()))?;
            let (e, opens) = match event {
                quick_xml::events::Event::Start(e) => (e, true),
                quick_xml::events::Event::Empty(e) => (e, false),
                quick_xml::events::Event::End(_) => {
                    path.pop();
                    continue;
                }
                quick_xml::events::Event::Eof => break,
                _ => continue,
            };
            variables_seen |= path.len() == 1 && e.local_name().as_ref() == "ModelVariables";
            read_element(&e, &path, &mut md)?;
            if opens {
                path.push(e.local_name().as_ref().to_string());
            }
        }
        if !path.is_empty() {
            return Err("it ends before its elements are closed (truncated?)".to_string());
        }
        let md = md.ok_or("it has no fmiModelDescription element")?;
        if !variables_seen {
            return Err("it has no ModelVariables element".to_string());
        }
        Ok(md)
    }

    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.model_variables.variables.iter().find(|v| v.name == name)
    }

    /// Every break of FMI 2.0's rules for the variables (§2.2.7) that needs
    /// no schema: unique names, one type element each, known causality,
    /// variability and initial, their allowed combinations, where a start
    /// value must or must not be, and aliases that start alike.
    pub fn problems(&self) -> Vec<String> {
        const CAUSALITIES: [&str; 6] = ["parameter", "calculatedParameter", "input", "output", "local", "independent"];
        const VARIABILITIES: [&str; 5] = ["constant", "fixed", "tunable", "discrete", "continuous"];
        let mut problems = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut independents = 0;
        for v in &self.model_variables.variables {
            let at = format!("variable \"{}\"", v.name);
            if !seen.insert(v.name.as_str()) {
                problems.push(format!("{at} is declared twice"));
            }
            let types = [&v.real, &v.integer, &v.enumeration, &v.boolean, &v.string].iter().filter(|t| t.is_some()).count();
            if types != 1 {
                problems.push(format!(
                    "{at} has {types} type elements; FMI 2.0 needs exactly one of Real, Integer, Enumeration, Boolean, String"
                ));
            }
            let causality = v.causality();
            let variability = v.variability();
            if !CAUSALITIES.contains(&causality) {
                problems.push(format!("{at}: causality \"{causality}\" is not one of {}", CAUSALITIES.join(", ")));
                continue;
            }
            if !VARIABILITIES.contains(&variability) {
                problems.push(format!("{at}: variability \"{variability}\" is not one of {}", VARIABILITIES.join(", ")));
                continue;
            }
            if causality == "independent" {
                independents += 1;
            }
            let pair = format!("{at}: variability \"{variability}\" with causality \"{causality}\"");
            // FMI 2.0 Table 2.2.7: the allowed initial values per combination (cases A to E).
            let allowed: &[&str] = match (variability, causality) {
                ("constant", "output" | "local") | ("fixed" | "tunable", "parameter") => &["exact"],
                ("fixed" | "tunable", "calculatedParameter" | "local") => &["approx", "calculated"],
                ("discrete" | "continuous", "output" | "local") => &["exact", "approx", "calculated"],
                ("discrete" | "continuous", "input") | ("continuous", "independent") => &[],
                ("constant", _) => {
                    problems.push(format!("{pair} is not allowed: a constant has a value; parameters and inputs are set"));
                    continue;
                }
                ("discrete" | "continuous", _) => {
                    problems.push(format!("{pair} is not allowed: parameters are fixed or tunable"));
                    continue;
                }
                _ => {
                    problems.push(format!("{pair} is not allowed (FMI 2.0, section 2.2.7)"));
                    continue;
                }
            };
            if variability == "continuous" && v.kind() != Kind::Real {
                problems.push(format!("{at}: only Real variables can be continuous (the default variability)"));
            }
            let default = default_initial(causality, variability);
            let initial = match v.initial.as_deref() {
                None => default,
                Some(i) if allowed.contains(&i) => Some(i),
                Some(i) => {
                    problems.push(format!(
                        "{pair}: initial \"{i}\" is not allowed{}",
                        if allowed.is_empty() { String::new() } else { format!(" (only {})", allowed.join(", ")) }
                    ));
                    continue;
                }
            };
            let needs_start = causality == "input" || matches!(initial, Some("exact" | "approx"));
            match (needs_start, v.start().is_some()) {
                (true, false) => {
                    problems.push(format!("{at} needs a start value ({causality}, initial {})", initial.unwrap_or("none")))
                }
                (false, true) => problems.push(format!(
                    "{at} must not have a start value ({})",
                    if causality == "independent" {
                        "the independent variable".to_string()
                    } else {
                        "initial calculated".to_string()
                    }
                )),
                _ => {}
            }
        }
        if independents > 1 {
            problems.push(format!("{independents} variables have causality \"independent\"; FMI 2.0 allows at most one"));
        }
        problems.extend(self.alias_problems());
        problems
    }

    /// Variables of one value reference and base type are aliases, with
    /// identical values (FMI 2.0 §2.2.7), so they cannot start differently.
    fn alias_problems(&self) -> Vec<String> {
        let mut sets: std::collections::BTreeMap<(u32, &str), Vec<&ScalarVariable>> = Default::default();
        for v in &self.model_variables.variables {
            sets.entry((v.value_reference, v.kind().as_str())).or_default().push(v);
        }
        sets.iter()
            .filter_map(|((vr, kind), members)| {
                let starts: std::collections::BTreeSet<&str> = members.iter().filter_map(|v| v.start()).collect();
                (starts.len() > 1).then(|| {
                    let names: Vec<String> = members.iter().map(|v| format!("\"{}\"", v.name)).collect();
                    format!(
                        "{} share {kind} value reference {vr}, so they are aliases, but their start values differ ({})",
                        names.join(", "),
                        starts.into_iter().collect::<Vec<_>>().join(", ")
                    )
                })
            })
            .collect()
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

/// Checks that a file is a 64-bit x86-64 ELF shared object whose headers
/// and loaded segments all lie within the file, before dlopen maps it: a
/// truncated library would otherwise fault (SIGBUS) inside the loader.
pub fn check_elf(path: &Path) -> Result<(), Error> {
    use std::os::unix::fs::FileExt;
    let what = path.display();
    let cannot = |e: std::io::Error| Error::new(format!("cannot read {what}: {e}"));
    // Only the headers are read: reading the whole library into fresh
    // memory cost a page fault per 4 KiB, most of the rig's start-up.
    let file = std::fs::File::open(path).map_err(cannot)?;
    let size = file.metadata().map_err(cannot)?.len();
    let read_at = |offset: u64, length: usize| -> Result<Vec<u8>, Error> {
        let mut bytes = vec![0; length];
        file.read_exact_at(&mut bytes, offset).map_err(cannot)?;
        Ok(bytes)
    };
    let bad = |why: &str| Error::new(format!("{what} is not a loadable linux64 library: {why}"));
    let header = read_at(0, 64.min(size as usize))?;
    let field = |bytes: &[u8], at: usize, width: usize| -> Option<u64> {
        let b = bytes.get(at..at + width)?;
        Some(b.iter().rev().fold(0u64, |v, &x| (v << 8) | x as u64))
    };
    if header.get(..4) != Some(b"\x7fELF") {
        return Err(bad("no ELF header"));
    }
    if header.get(4) != Some(&2) || header.get(5) != Some(&1) {
        return Err(bad("not 64-bit little-endian"));
    }
    if field(&header, 16, 2) != Some(3) || field(&header, 18, 2) != Some(62) {
        return Err(bad("not an x86-64 shared object"));
    }
    let table = |offset: usize, count: usize, size_at: usize| -> Option<(u64, u64, u64)> {
        Some((field(&header, offset, 8)?, field(&header, count, 2)?, field(&header, size_at, 2)?))
    };
    let (phoff, phnum, phentsize) = table(32, 56, 54).ok_or_else(|| bad("truncated header"))?;
    let (shoff, shnum, shentsize) = table(40, 60, 58).ok_or_else(|| bad("truncated header"))?;
    for (offset, count, entry, kind) in [(phoff, phnum, phentsize, "program"), (shoff, shnum, shentsize, "section")] {
        if offset.checked_add(count * entry).is_none_or(|end| end > size) {
            return Err(bad(&format!("its {kind} headers lie past the end of the file ({size} bytes): truncated?")));
        }
    }
    if phentsize != 56 && phnum > 0 {
        return Err(bad(&format!("its program header entries are {phentsize} bytes, not ELF64's 56")));
    }
    let program = read_at(phoff, (phnum * phentsize) as usize)?;
    for k in 0..phnum {
        let at = (k * phentsize) as usize;
        let (offset, file_size) =
            (field(&program, at + 8, 8).unwrap_or(u64::MAX), field(&program, at + 32, 8).unwrap_or(u64::MAX));
        if offset.checked_add(file_size).is_none_or(|end| end > size) {
            return Err(bad(&format!("segment {k} lies past the end of the file ({size} bytes): truncated?")));
        }
    }
    Ok(())
}

impl Library {
    /// Loads the library and resolves every fmi2 function, naming any missing.
    pub fn load(path: &Path) -> Result<Library, Error> {
        check_elf(path)?;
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
    /// Where its files are, for the library and the resources.
    pub unpacked: Unpacked,
}

impl Fmu {
    /// Unpacks (charging `budget`), reads and checks the description, and
    /// loads the binary, which must be named by a plain modelIdentifier.
    pub fn open(path: &Path, budget: &Budget) -> Result<Fmu, Error> {
        let what = path.display();
        let unpacked = unpack(path, budget)?;
        let md_path = unpacked.path().join("modelDescription.xml");
        let xml = std::fs::read_to_string(&md_path).map_err(|_| Error::new(format!("{what} has no modelDescription.xml")))?;
        let description =
            ModelDescription::parse(&xml).map_err(|e| Error::new(format!("{what}: invalid modelDescription.xml: {e}")))?;
        if description.fmi_version != "2.0" {
            return Err(Error::new(format!("{what} is an FMI {} FMU; this master runs FMI 2.0", description.fmi_version)));
        }
        let problems = description.problems();
        if !problems.is_empty() {
            return Err(Error::new(format!(
                "{what}: the modelDescription breaks FMI 2.0's rules ({} problem{}):\n  {}",
                problems.len(),
                if problems.len() == 1 { "" } else { "s" },
                problems.join("\n  ")
            )));
        }
        let Some(cs) = &description.co_simulation else {
            return Err(Error::new(format!("{what} is not a Co-Simulation FMU (no <CoSimulation> element)")));
        };
        let id = &cs.model_identifier;
        let plain = !id.is_empty() && id != "." && id != ".." && !id.contains(['/', '\\', '\0']);
        if !plain {
            return Err(Error::new(format!(
                "{what}: modelIdentifier \"{id}\" is not a plain file name; the binary must be binaries/linux64/<modelIdentifier>.so inside the FMU"
            )));
        }
        let binary = unpacked.path().join("binaries").join("linux64").join(format!("{id}.so"));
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

    #[test]
    fn the_variable_rules_of_fmi_2_are_checked() {
        let variable = |attributes: &str, element: &str| {
            let xml = format!(
                r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g"><ModelVariables>
                   <ScalarVariable name="v" valueReference="1" {attributes}>{element}</ScalarVariable>
                   </ModelVariables></fmiModelDescription>"#
            );
            ModelDescription::parse(&xml).unwrap().problems()
        };
        let fine = [
            (r#"causality="output""#, "<Real/>"),
            (r#"causality="parameter" variability="tunable""#, r#"<Real start="1"/>"#),
            (r#"causality="calculatedParameter" variability="fixed""#, "<Real/>"),
            (r#"causality="output" variability="constant""#, r#"<Integer start="3"/>"#),
            (r#"causality="input" variability="discrete""#, r#"<Boolean start="true"/>"#),
            (r#"causality="local" initial="exact""#, r#"<Real start="0"/>"#),
        ];
        for (attributes, element) in fine {
            assert_eq!(variable(attributes, element), Vec::<String>::new(), "{attributes} {element}");
        }
        let broken = [
            (r#"causality="parameter" variability="constant""#, r#"<Real start="1"/>"#, "is not allowed"),
            (r#"causality="parameter" variability="continuous""#, r#"<Real start="1"/>"#, "parameters are fixed or tunable"),
            (r#"causality="input" variability="fixed""#, r#"<Real start="1"/>"#, "is not allowed"),
            (r#"causality="output""#, "<Integer/>", "only Real variables can be continuous"),
            (r#"causality="calculatedParameter" variability="fixed""#, r#"<Real start="1"/>"#, "must not have a start"),
            (r#"causality="parameter" variability="fixed""#, "<Real/>", "needs a start value"),
            (r#"causality="input" initial="exact""#, r#"<Real start="1"/>"#, "initial \"exact\" is not allowed"),
            (r#"causality="independent""#, r#"<Real start="0"/>"#, "must not have a start"),
            (r#"causality="ouput""#, "<Real/>", "is not one of"),
            (r#"causality="output""#, "", "0 type elements"),
        ];
        for (attributes, element, words) in broken {
            let problems = variable(attributes, element);
            assert!(problems.iter().any(|p| p.contains(words)), "{attributes} {element}: {problems:?}");
        }
    }
}
