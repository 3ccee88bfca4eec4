//! A system as a typed specification, before anything is loaded: its
//! components (name, FMU source, parameter bindings), its connections and
//! its run defaults. An SSP 1.0 `.ssd` (with `.ssv` files) is read into it
//! in two passes: a structural one that refuses, with its line, what is
//! malformed or what this master does not support, and serde for the
//! content. Annotations and geometry are ignored, as SSP intends; so is
//! any element outside the SSP namespaces.
//!
//! The run defaults come from an annotation of type [`RUN_ANNOTATION`] on
//! the DefaultExperiment: `<fmimaster:Run step="2e-4" scheme="jacobi"/>`.

use std::path::{Component as PathPart, Path, PathBuf};

use quick_xml::events::Event;
use serde::Deserialize;

use crate::value::{xml_boolean, Kind};
use crate::Error;

/// The annotation type this master reads.
pub const RUN_ANNOTATION: &str = "org.fmimaster.run";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    Jacobi,
    GaussSeidel,
}

impl Scheme {
    pub fn parse(text: &str) -> Option<Scheme> {
        match text {
            "jacobi" => Some(Scheme::Jacobi),
            "gauss-seidel" => Some(Scheme::GaussSeidel),
            _ => None,
        }
    }
}

/// One parameter value as the system file gives it: its declared kind and
/// its text, parsed against the FMU variable's type when the system is built.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterSpec {
    pub name: String,
    pub kind: Kind,
    pub text: String,
    /// Where it was bound, for error messages.
    pub origin: String,
    /// A Real's `unit`, and its definition in the parameter set's Units;
    /// the value is converted to the variable's unit when bound.
    pub unit: Option<(String, Option<crate::fmu::BaseUnit>)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ComponentSpec {
    pub name: String,
    /// The FMU, resolved inside the system's folder or package.
    pub source: PathBuf,
    pub parameters: Vec<ParameterSpec>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ConnectionSpec {
    pub from: (String, String),
    pub to: (String, String),
    /// An SSC LinearTransformation: the input gets factor·output + offset.
    pub linear: Option<(f64, f64)>,
    /// An SSC Boolean, Integer or EnumerationMappingTransformation:
    /// (source, target) entries; unmapped values pass (enumeration items
    /// by name, resolved against the FMUs when the system is built).
    pub mapping: Option<Mapping>,
    /// `suppressUnitConversion`: connect different units as they are.
    pub suppress_unit_conversion: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Mapping {
    Boolean(Vec<(bool, bool)>),
    Integer(Vec<(i32, i32)>),
    /// By item name.
    Enumeration(Vec<(String, String)>),
}

impl Mapping {
    /// The type of the values it maps.
    pub fn kind(&self) -> Kind {
        match self {
            Mapping::Boolean(_) => Kind::Boolean,
            Mapping::Integer(_) | Mapping::Enumeration(_) => Kind::Integer,
        }
    }

    /// The entries as numbers, the way connections carry Integers and
    /// Booleans; None for enumeration items, which need their types' values.
    pub fn entries(&self) -> Option<Vec<(f64, f64)>> {
        match self {
            Mapping::Boolean(e) => Some(e.iter().map(|&(s, t)| (s as u8 as f64, t as u8 as f64)).collect()),
            Mapping::Integer(e) => Some(e.iter().map(|&(s, t)| (s as f64, t as f64)).collect()),
            Mapping::Enumeration(_) => None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct SystemSpec {
    pub name: String,
    pub components: Vec<ComponentSpec>,
    /// A connection's element is "" at a system connector.
    pub connections: Vec<ConnectionSpec>,
    /// The system's own connectors: (name, kind), kind input, output or parameter.
    pub connectors: Vec<(String, String)>,
    /// The system's bindings of its parameter connectors, applied to the
    /// component parameters they connect to.
    pub connector_bindings: Vec<ParameterSpec>,
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step: Option<f64>,
    pub scheme: Option<Scheme>,
    /// Every file the description names (FMUs, parameter files), relative
    /// to its folder, for packing the system with them.
    pub files: Vec<PathBuf>,
}

// ----- pass 1: structure -----------------------------------------------------

const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const SSM: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping";
const SSB: &str = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary";

/// SSP elements this master reads.
const READ: &[&str] = &[
    "SystemStructureDescription",
    "System",
    "Elements",
    "Component",
    "Connectors",
    "Connector",
    "ParameterBindings",
    "ParameterBinding",
    "ParameterValues",
    "ParameterSet",
    "Parameters",
    "Parameter",
    "Connections",
    "Connection",
    "LinearTransformation",
    "BooleanMappingTransformation",
    "IntegerMappingTransformation",
    "EnumerationMappingTransformation",
    "MapEntry",
    "ParameterMapping",
    "MappingEntry",
    "SignalDictionaries",
    "SignalDictionary",
    "DictionaryEntry",
    "SignalDictionaryReference",
    "DefaultExperiment",
    "Real",
    "Integer",
    "Boolean",
    "String",
    "Enumeration",
    "Binary",
    "Units",
    "Unit",
    "BaseUnit",
];
/// SSP elements that do not change what runs, skipped with their content
/// (enumeration types come from the FMUs' own declarations).
const IGNORED: &[&str] = &[
    "Enumerations",
    "Annotations",
    "Annotation",
    "ElementGeometry",
    "ConnectorGeometry",
    "ConnectionGeometry",
    "SystemGeometry",
    "GraphicalElements",
    "Note",
];

fn line_of(xml: &str, position: u64) -> usize {
    xml.as_bytes()[..(position as usize).min(xml.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// How deep elements may nest in a system description (nested systems
/// included): below the XML reader's own recursion limit of 128.
const MAX_DEPTH: usize = 120;

/// Refuses malformed XML, unknown SSP elements and what is not supported,
/// each with its line.
fn check_structure(xml: &str, what: &str, root: &str) -> Result<(), Error> {
    let mut reader = quick_xml::NsReader::from_str(xml);
    let mut stack: Vec<String> = Vec::new();
    let mut skipping: Option<usize> = None;
    let mut seen_root = false;
    loop {
        let position = reader.buffer_position();
        let (resolve, event) = match reader.read_resolved_event() {
            Ok(read) => read,
            Err(e) => {
                return Err(Error::new(format!("{what}: invalid XML at line {}: {e}", line_of(xml, reader.error_position()))))
            }
        };
        let at = || format!("{what}, line {}", line_of(xml, position));
        match event {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let empty = matches!(event, Event::Empty(_));
                let local = e.local_name().as_ref().to_string();
                let namespace = match resolve {
                    quick_xml::name::ResolveResult::Bound(ns) => ns.as_ref().to_string(),
                    _ => String::new(),
                };
                if stack.is_empty() {
                    if local != root {
                        return Err(Error::new(format!(
                            "{what} is not an SSP {}",
                            match root {
                                "ParameterSet" => "parameter set (.ssv)",
                                "ParameterMapping" => "parameter mapping (.ssm)",
                                "SignalDictionary" => "signal dictionary (.ssb)",
                                _ => "system structure description",
                            }
                        )));
                    }
                    seen_root = true;
                }
                let parent = stack.last().map(String::as_str).unwrap_or("");
                if skipping.is_none() && [SSD, SSC, SSV, SSM, SSB].contains(&namespace.as_str()) {
                    let mapping_place = matches!(
                        (local.as_str(), parent),
                        ("ParameterMapping", "ParameterBinding" | "ParameterMapping" | "") | ("MappingEntry", "ParameterMapping")
                    );
                    if (namespace == SSM || local == "ParameterMapping") && !mapping_place {
                        return Err(Error::new(format!("{}: <{local}> does not belong here", at())));
                    }
                    let supported = [
                        "LinearTransformation",
                        "BooleanMappingTransformation",
                        "IntegerMappingTransformation",
                        "EnumerationMappingTransformation",
                    ];
                    if local.ends_with("Transformation")
                        && !(supported.contains(&local.as_str()) && matches!(parent, "Connection" | "MappingEntry"))
                    {
                        return Err(Error::new(format!("{}: connection transformations ({local}) are not supported", at())));
                    }
                    if IGNORED.contains(&local.as_str()) {
                        if !empty {
                            skipping = Some(stack.len());
                        }
                    } else if !READ.contains(&local.as_str()) {
                        return Err(Error::new(format!("{}: unknown SSP element <{local}>", at())));
                    }
                }
                if !empty {
                    // The content is read recursively: a bound keeps a hostile file off the stack's end.
                    if stack.len() >= MAX_DEPTH {
                        return Err(Error::new(format!("{}: elements nest deeper than {MAX_DEPTH} levels", at())));
                    }
                    stack.push(local);
                }
            }
            Event::End(_) => {
                stack.pop();
                if skipping == Some(stack.len()) {
                    skipping = None;
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if !seen_root {
        return Err(Error::new(format!("{what} is not an SSP system structure description")));
    }
    if !stack.is_empty() {
        return Err(Error::new(format!("{what} ends before its elements are closed (truncated?)")));
    }
    Ok(())
}

// ----- pass 2: content -----------------------------------------------------

#[derive(Deserialize)]
struct Ssd {
    #[serde(rename = "@name", default)]
    name: String,
    #[serde(rename = "System")]
    system: SsdSystem,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: Option<SsdExperiment>,
}

#[derive(Deserialize)]
struct SsdSystem {
    #[serde(rename = "@name", default)]
    name: String,
    #[serde(rename = "Connectors")]
    connectors: Option<SsdConnectors>,
    #[serde(rename = "Elements")]
    elements: Option<SsdElements>,
    #[serde(rename = "Connections")]
    connections: Option<SsdConnections>,
    #[serde(rename = "ParameterBindings")]
    bindings: Option<SsdBindings>,
    #[serde(rename = "SignalDictionaries")]
    dictionaries: Option<SsdDictionaries>,
}

#[derive(Deserialize, Default)]
struct SsdDictionaries {
    #[serde(rename = "SignalDictionary", default)]
    dictionaries: Vec<SsdDictionary>,
}

/// An ssd:SignalDictionary: an .ssb file, or an ssb:SignalDictionary inline.
#[derive(Deserialize)]
struct SsdDictionary {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@source")]
    source: Option<String>,
    #[serde(rename = "@type")]
    kind: Option<String>,
    #[serde(rename = "SignalDictionary")]
    inline: Option<SsbDictionary>,
}

#[derive(Deserialize)]
struct SsbDictionary {
    #[serde(rename = "DictionaryEntry", default)]
    entries: Vec<SsbEntry>,
}

#[derive(Deserialize)]
struct SsbEntry {
    #[serde(rename = "@name")]
    name: String,
}

/// An ssd:SignalDictionaryReference; once flattened, `resolved` holds the
/// dictionary it names (an id unique in the whole system) and its entries.
#[derive(Deserialize)]
struct SsdReference {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@dictionary")]
    dictionary: Option<String>,
    #[serde(skip)]
    resolved: Option<(String, Vec<String>)>,
}

#[derive(Deserialize, Default)]
struct SsdConnectors {
    #[serde(rename = "Connector", default)]
    connectors: Vec<SsdConnector>,
}

#[derive(Deserialize)]
struct SsdConnector {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@kind")]
    kind: Option<String>,
}

#[derive(Deserialize, Default)]
struct SsdElements {
    #[serde(rename = "Component", default)]
    components: Vec<SsdComponent>,
    #[serde(rename = "System", default)]
    systems: Vec<SsdSystem>,
    #[serde(rename = "SignalDictionaryReference", default)]
    references: Vec<SsdReference>,
}

#[derive(Deserialize)]
struct SsdComponent {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@source")]
    source: Option<String>,
    #[serde(rename = "@type")]
    kind: Option<String>,
    #[serde(rename = "@implementation")]
    implementation: Option<String>,
    #[serde(rename = "ParameterBindings")]
    bindings: Option<SsdBindings>,
}

#[derive(Deserialize, Default)]
struct SsdBindings {
    #[serde(rename = "ParameterBinding", default)]
    bindings: Vec<SsdBinding>,
}

#[derive(Deserialize)]
struct SsdBinding {
    #[serde(rename = "@source")]
    source: Option<String>,
    #[serde(rename = "@type")]
    kind: Option<String>,
    #[serde(rename = "@prefix", default)]
    prefix: String,
    #[serde(rename = "ParameterValues")]
    values: Option<SsdValues>,
    #[serde(rename = "ParameterMapping")]
    mapping: Option<SsdParameterMapping>,
}

/// An ssd:ParameterMapping: an .ssm file, or an ssm:ParameterMapping inline.
#[derive(Deserialize)]
struct SsdParameterMapping {
    #[serde(rename = "@source")]
    source: Option<String>,
    #[serde(rename = "@type")]
    kind: Option<String>,
    #[serde(rename = "ParameterMapping")]
    inline: Option<SsmMapping>,
}

#[derive(Deserialize)]
struct SsmMapping {
    #[serde(rename = "MappingEntry", default)]
    entries: Vec<SsmEntry>,
}

#[derive(Deserialize)]
struct SsmEntry {
    #[serde(rename = "@source")]
    source: Option<String>,
    #[serde(rename = "@target")]
    target: Option<String>,
    #[serde(rename = "@suppressUnitConversion")]
    suppress_unit_conversion: Option<String>,
    #[serde(rename = "LinearTransformation")]
    linear: Option<SsdLinear>,
    #[serde(rename = "BooleanMappingTransformation")]
    boolean_mapping: Option<SsdMapping>,
    #[serde(rename = "IntegerMappingTransformation")]
    integer_mapping: Option<SsdMapping>,
    #[serde(rename = "EnumerationMappingTransformation")]
    enumeration_mapping: Option<SsdMapping>,
}

#[derive(Deserialize)]
struct SsdValues {
    #[serde(rename = "ParameterSet")]
    set: ParameterSet,
}

#[derive(Deserialize)]
struct ParameterSet {
    #[serde(rename = "Parameters")]
    parameters: Option<Parameters>,
    #[serde(rename = "Units")]
    units: Option<SsvUnits>,
}

#[derive(Deserialize)]
struct SsvUnits {
    #[serde(rename = "Unit", default)]
    units: Vec<crate::fmu::UnitDefinition>,
}

#[derive(Deserialize)]
struct Parameters {
    #[serde(rename = "Parameter", default)]
    parameters: Vec<Parameter>,
}

#[derive(Deserialize)]
struct Parameter {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "Real")]
    real: Option<ValueAttribute>,
    #[serde(rename = "Integer")]
    integer: Option<ValueAttribute>,
    #[serde(rename = "Boolean")]
    boolean: Option<ValueAttribute>,
    #[serde(rename = "String")]
    string: Option<ValueAttribute>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<ValueAttribute>,
    #[serde(rename = "Binary")]
    binary: Option<ValueAttribute>,
}

#[derive(Deserialize)]
struct ValueAttribute {
    #[serde(rename = "@value")]
    value: Option<String>,
    #[serde(rename = "@unit")]
    unit: Option<String>,
}

#[derive(Deserialize, Default)]
struct SsdConnections {
    #[serde(rename = "Connection", default)]
    connections: Vec<SsdConnection>,
}

#[derive(Deserialize, Clone, Default)]
struct SsdConnection {
    #[serde(rename = "@startElement")]
    start_element: Option<String>,
    #[serde(rename = "@startConnector")]
    start_connector: Option<String>,
    #[serde(rename = "@endElement")]
    end_element: Option<String>,
    #[serde(rename = "@endConnector")]
    end_connector: Option<String>,
    #[serde(rename = "@suppressUnitConversion")]
    suppress_unit_conversion: Option<String>,
    #[serde(rename = "LinearTransformation")]
    linear: Option<SsdLinear>,
    #[serde(rename = "BooleanMappingTransformation")]
    boolean_mapping: Option<SsdMapping>,
    #[serde(rename = "IntegerMappingTransformation")]
    integer_mapping: Option<SsdMapping>,
    #[serde(rename = "EnumerationMappingTransformation")]
    enumeration_mapping: Option<SsdMapping>,
}

#[derive(Deserialize, Clone, Default)]
struct SsdMapping {
    #[serde(rename = "MapEntry", default)]
    entries: Vec<SsdMapEntry>,
}

#[derive(Deserialize, Clone, Default)]
struct SsdMapEntry {
    #[serde(rename = "@source")]
    source: Option<String>,
    #[serde(rename = "@target")]
    target: Option<String>,
}

impl SsdMapping {
    /// The entries, each parsed by `parse`; a source given twice is refused.
    fn entries<T: PartialEq + Clone>(
        &self,
        at: &str,
        parse: impl Fn(&str) -> Option<T>,
        kind: &str,
    ) -> Result<Vec<(T, T)>, Error> {
        let mut out: Vec<(T, T)> = Vec::new();
        for e in &self.entries {
            let value = |v: &Option<String>, which: &str| {
                let text = v.as_deref().ok_or_else(|| Error::new(format!("{at}: a MapEntry lacks its {which}")))?;
                parse(text.trim()).ok_or_else(|| Error::new(format!("{at}: MapEntry {which} \"{text}\" is not {kind}")))
            };
            let (source, target) = (value(&e.source, "source")?, value(&e.target, "target")?);
            if out.iter().any(|(s, _)| *s == source) {
                return Err(Error::new(format!(
                    "{at}: the source {} is mapped twice (SSP: entries must be unambiguous)",
                    e.source.as_deref().unwrap_or("")
                )));
            }
            out.push((source, target));
        }
        Ok(out)
    }
}

#[derive(Deserialize, Clone, Default)]
struct SsdLinear {
    #[serde(rename = "@factor")]
    factor: Option<String>,
    #[serde(rename = "@offset")]
    offset: Option<String>,
}

#[derive(Deserialize)]
struct SsdExperiment {
    #[serde(rename = "@startTime")]
    start_time: Option<String>,
    #[serde(rename = "@stopTime")]
    stop_time: Option<String>,
    #[serde(rename = "Annotations")]
    annotations: Option<SsdAnnotations>,
}

#[derive(Deserialize)]
struct SsdAnnotations {
    #[serde(rename = "Annotation", default)]
    annotations: Vec<SsdAnnotation>,
}

#[derive(Deserialize)]
struct SsdAnnotation {
    #[serde(rename = "@type")]
    kind: String,
    #[serde(rename = "Run")]
    run: Option<RunAnnotation>,
}

#[derive(Deserialize)]
struct RunAnnotation {
    #[serde(rename = "@step")]
    step: Option<String>,
    #[serde(rename = "@scheme")]
    scheme: Option<String>,
}

/// A path the system names, resolved inside `base`: relative, without `..`.
pub fn inside(base: &Path, named: &str, what: &str) -> Result<PathBuf, Error> {
    let path = Path::new(named);
    if named.is_empty() || path.components().any(|c| !matches!(c, PathPart::Normal(_) | PathPart::CurDir)) {
        return Err(Error::new(format!("{what}: \"{named}\" leaves the system's folder (absolute, or with ..); refused")));
    }
    Ok(base.join(path))
}

/// A `suppressUnitConversion` attribute; `at` names its element.
fn suppress_unit_conversion(attribute: Option<&str>, at: &str) -> Result<bool, Error> {
    match attribute {
        None => Ok(false),
        Some(text) => xml_boolean(text)
            .ok_or_else(|| Error::new(format!("{at}: suppressUnitConversion \"{}\" is not true or false", text.trim()))),
    }
}

/// A connection's or mapping entry's Boolean, Integer or Enumeration
/// mapping transformation, if any.
fn mapping_transformation(
    boolean: Option<&SsdMapping>,
    integer: Option<&SsdMapping>,
    enumeration: Option<&SsdMapping>,
    at: &str,
) -> Result<Option<Mapping>, Error> {
    match (boolean, integer, enumeration) {
        (Some(m), None, None) => {
            Ok(Some(Mapping::Boolean(m.entries(&format!("{at}: BooleanMappingTransformation"), xml_boolean, "true or false")?)))
        }
        (None, Some(m), None) => Ok(Some(Mapping::Integer(m.entries(
            &format!("{at}: IntegerMappingTransformation"),
            |t| t.parse::<i32>().ok(),
            "an Integer",
        )?))),
        (None, None, Some(m)) => Ok(Some(Mapping::Enumeration(m.entries(
            &format!("{at}: EnumerationMappingTransformation"),
            |t| (!t.is_empty()).then(|| t.to_string()),
            "an item name",
        )?))),
        (None, None, None) => Ok(None),
        _ => Err(Error::new(format!("{at}: give one transformation, not two"))),
    }
}

fn number(text: Option<&str>, what: &str) -> Result<Option<f64>, Error> {
    match text {
        None => Ok(None),
        Some(t) => t.trim().parse().map(Some).map_err(|_| Error::new(format!("{what}: \"{t}\" is not a number"))),
    }
}

fn parameters(set: ParameterSet, prefix: &str, origin: &str) -> Result<Vec<ParameterSpec>, Error> {
    let mut out = Vec::new();
    let units = set.units.map(|u| u.units).unwrap_or_default();
    for p in set.parameters.map(|p| p.parameters).unwrap_or_default() {
        // An Enumeration value is an item name, which the binding resolves
        // against the variable's enumeration type.
        let typed = [
            (Kind::Real, p.real),
            (Kind::Integer, p.integer),
            (Kind::Boolean, p.boolean),
            (Kind::String, p.string),
            (Kind::Integer, p.enumeration),
        ];
        if p.binary.is_some() {
            return Err(Error::new(format!("{origin}: parameter \"{}\": Binary values are not supported", p.name)));
        }
        let mut given = typed.into_iter().filter_map(|(k, v)| v.map(|v| (k, v)));
        let (kind, value) = given.next().ok_or_else(|| Error::new(format!("{origin}: parameter \"{}\" has no value", p.name)))?;
        if given.next().is_some() {
            return Err(Error::new(format!("{origin}: parameter \"{}\" has more than one value", p.name)));
        }
        let text =
            value.value.ok_or_else(|| Error::new(format!("{origin}: parameter \"{}\" lacks its value attribute", p.name)))?;
        let unit = value.unit.filter(|_| kind == Kind::Real).map(|u| {
            let base = units.iter().find(|d| d.name == u).and_then(|d| d.base);
            (u, base)
        });
        out.push(ParameterSpec { name: format!("{prefix}{}", p.name), kind, text, origin: origin.to_string(), unit });
    }
    Ok(out)
}

fn deserialize<T: serde::de::DeserializeOwned>(xml: &str, what: &str) -> Result<T, Error> {
    quick_xml::de::from_str(xml).map_err(|e| Error::new(format!("{what}: {e}")))
}

/// The parameters a ParameterBindings element binds, in order; `owner`
/// names its element in errors, and the .ssv files read join `files`.
fn read_bindings(
    bindings: Option<SsdBindings>,
    base: &Path,
    what: &str,
    owner: &str,
    files: &mut Vec<PathBuf>,
) -> Result<Vec<ParameterSpec>, Error> {
    let mut bound = Vec::new();
    for b in bindings.map(|b| b.bindings).unwrap_or_default() {
        let first = bound.len();
        if let Some(t) = b.kind.filter(|t| t != "application/x-ssp-parameter-set") {
            return Err(Error::new(format!("{what}: {owner}: parameter binding of type {t} is not supported")));
        }
        match (b.source, b.values) {
            (Some(file), None) => {
                let (text, origin) = read_file_of(base, &file, what, &format!("{owner} parameter file"), files, "ParameterSet")?;
                bound.extend(parameters(deserialize(&text, &origin)?, &b.prefix, &origin)?);
            }
            (None, Some(values)) => bound.extend(parameters(values.set, &b.prefix, what)?),
            (Some(_), Some(_)) => {
                return Err(Error::new(format!("{what}: {owner}: a binding has both a source and inline values")))
            }
            (None, None) => return Err(Error::new(format!("{what}: {owner}: a binding has no values"))),
        }
        if let Some(m) = b.mapping {
            let mapped = read_mapping(m, base, what, owner, files)?;
            let from = bound.split_off(first);
            bound.extend(apply_mapping(&mapped, from, &format!("{what}: {owner}: the parameter mapping"))?);
        }
    }
    Ok(bound)
}

/// The text of a file the SSD names (it must stay inside `base`), checked
/// for its SSP structure under `root`, and its name for messages; the file
/// joins `files`.
fn read_file_of(
    base: &Path,
    file: &str,
    what: &str,
    role: &str,
    files: &mut Vec<PathBuf>,
    root: &str,
) -> Result<(String, String), Error> {
    let origin = format!("{what}: {file}");
    let path = inside(base, file, &format!("{what}: {role}"))?;
    if !files.contains(&PathBuf::from(file)) {
        files.push(PathBuf::from(file));
    }
    let text = std::fs::read_to_string(&path).map_err(|e| Error::new(format!("{what}: cannot read {role} {file}: {e}")))?;
    check_structure(&text, &origin, root)?;
    Ok((text, origin))
}

/// A binding's parameter mapping, from its .ssm file or inline.
fn read_mapping(
    m: SsdParameterMapping,
    base: &Path,
    what: &str,
    owner: &str,
    files: &mut Vec<PathBuf>,
) -> Result<SsmMapping, Error> {
    if let Some(t) = m.kind.filter(|t| t != "application/x-ssp-parameter-mapping") {
        return Err(Error::new(format!("{what}: {owner}: a parameter mapping of type {t} is not supported")));
    }
    match (m.source, m.inline) {
        (Some(file), None) => {
            let (text, origin) =
                read_file_of(base, &file, what, &format!("{owner} parameter mapping"), files, "ParameterMapping")?;
            deserialize(&text, &origin)
        }
        (None, Some(inline)) => Ok(inline),
        (Some(_), Some(_)) => {
            Err(Error::new(format!("{what}: {owner}: a parameter mapping has both a source and inline entries")))
        }
        (None, None) => Err(Error::new(format!("{what}: {owner}: a parameter mapping has neither a source nor entries"))),
    }
}

/// SSP §7: only mapped parameters apply, each under its target name (a
/// source may feed several), after its transformation; two sources may
/// not map to one target.
fn apply_mapping(mapping: &SsmMapping, from: Vec<ParameterSpec>, at: &str) -> Result<Vec<ParameterSpec>, Error> {
    let mut out: Vec<ParameterSpec> = Vec::new();
    for e in &mapping.entries {
        let (Some(source), Some(target)) = (e.source.as_deref(), e.target.as_deref()) else {
            return Err(Error::new(format!("{at}: a MappingEntry needs a source and a target")));
        };
        let entry = format!("{at}: entry {source} -> {target}");
        let p = from.iter().rev().find(|p| p.name == source).ok_or_else(|| {
            let names: Vec<&str> = from.iter().map(|p| p.name.as_str()).collect();
            Error::new(format!("{entry}: the binding has no parameter \"{source}\"; it has {}", names.join(", ")))
        })?;
        if out.iter().any(|o| o.name == target) {
            return Err(Error::new(format!("{entry}: another entry already maps to {target}")));
        }
        let mapping = mapping_transformation(
            e.boolean_mapping.as_ref(),
            e.integer_mapping.as_ref(),
            e.enumeration_mapping.as_ref(),
            &entry,
        )?;
        let text = match (&e.linear, mapping) {
            (None, None) => p.text.clone(),
            (Some(l), None) if p.kind == Kind::Real => {
                let factor = number(l.factor.as_deref(), &format!("{entry}: factor"))?.unwrap_or(1.0);
                let offset = number(l.offset.as_deref(), &format!("{entry}: offset"))?.unwrap_or(0.0);
                let value = number(Some(&p.text), &entry)?.unwrap_or_default();
                (factor * value + offset).to_string()
            }
            (None, Some(Mapping::Enumeration(entries))) if p.kind == Kind::Integer => {
                let item = p.text.trim();
                entries.iter().find(|(s, _)| s == item).map_or_else(|| item.to_string(), |(_, t)| t.clone())
            }
            (None, Some(m)) if m.kind() == p.kind => {
                let value = match p.kind {
                    Kind::Boolean => xml_boolean(&p.text).map(|b| b as u8 as f64),
                    _ => p.text.trim().parse::<i32>().ok().map(f64::from),
                }
                .ok_or_else(|| {
                    let kind = if p.kind == Kind::Boolean { "a Boolean" } else { "an Integer" };
                    Error::new(format!("{entry}: \"{}\" is not {kind}", p.text))
                })?;
                let entries = m.entries().unwrap_or_default();
                let mapped = entries.into_iter().find(|(s, _)| *s == value).map_or(value, |(_, t)| t);
                if p.kind == Kind::Boolean {
                    (mapped != 0.0).to_string()
                } else {
                    (mapped as i32).to_string()
                }
            }
            _ => {
                return Err(Error::new(format!("{entry}: one transformation that fits a {} parameter, at most", p.kind.as_str())))
            }
        };
        let suppress = suppress_unit_conversion(e.suppress_unit_conversion.as_deref(), &entry)?;
        out.push(ParameterSpec {
            name: target.to_string(),
            kind: p.kind,
            text,
            origin: format!("{} (mapped from {source})", p.origin),
            unit: if suppress { None } else { p.unit.clone() },
        });
    }
    Ok(out)
}

/// A system with its nested systems flattened into it (SSP §5.3.3): their
/// components become components named `sub.name`, their bindings apply
/// with the prefix `sub.`, their parameter connectors become connectors
/// `sub.name` of this system, and every connection through one of their
/// input or output connectors is rewritten to run between components.
fn flatten(mut system: SsdSystem, base: &Path, what: &str, files: &mut Vec<PathBuf>) -> Result<SsdSystem, Error> {
    let dictionaries = read_dictionaries(system.dictionaries.take(), base, what, files)?;
    let mut elements = system.elements.take().unwrap_or_default();
    let mut connections = system.connections.take().map(|c| c.connections).unwrap_or_default();
    let mut bindings = system.bindings.take().map(|b| b.bindings).unwrap_or_default();
    let mut connectors = system.connectors.take().map(|c| c.connectors).unwrap_or_default();
    for sub in std::mem::take(&mut elements.systems) {
        let sub = flatten(sub, base, what, files)?;
        let name = sub.name.clone();
        if name.is_empty() {
            return Err(Error::new(format!("{what}: a nested System has no name")));
        }
        if elements.components.iter().any(|c| c.name.as_deref() == Some(name.as_str())) {
            return Err(Error::new(format!("{what}: a component and a nested system are both named \"{name}\"")));
        }
        let qualified = |n: &str| format!("{name}.{n}");
        let sub_elements = sub.elements.unwrap_or_default();
        for mut c in sub_elements.components {
            c.name = c.name.map(|n| qualified(&n));
            elements.components.push(c);
        }
        for mut r in sub_elements.references {
            r.name = r.name.map(|n| qualified(&n));
            r.resolved = r.resolved.map(|(id, entries)| (qualified(&id), entries));
            elements.references.push(r);
        }
        for mut b in sub.bindings.map(|b| b.bindings).unwrap_or_default() {
            b.prefix = qualified(&b.prefix);
            bindings.push(b);
        }
        let kinds: Vec<(String, String)> = sub
            .connectors
            .map(|c| c.connectors)
            .unwrap_or_default()
            .into_iter()
            .map(|c| (c.name.unwrap_or_default(), c.kind.unwrap_or_default()))
            .collect();
        let kind_of = |c: &str| kinds.iter().find(|(n, _)| n == c).map(|(_, k)| k.as_str()).unwrap_or("");
        for (n, k) in kinds.iter().filter(|(_, k)| k == "parameter") {
            connectors.push(SsdConnector { name: Some(qualified(n)), kind: Some(k.clone()) });
        }
        // Inside the sub: what each of its input connectors feeds, and what feeds each output.
        let mut feeds: Vec<(String, SsdConnection)> = Vec::new();
        let mut fed_by: Vec<(String, SsdConnection)> = Vec::new();
        for mut c in sub.connections.map(|c| c.connections).unwrap_or_default() {
            let at_start = c.start_element.is_none();
            c.start_element = c.start_element.map(|e| qualified(&e));
            c.end_element = c.end_element.map(|e| qualified(&e));
            let (sc, ec) = (c.start_connector.clone().unwrap_or_default(), c.end_connector.clone().unwrap_or_default());
            match (at_start, c.end_element.is_none()) {
                (false, false) => connections.push(c),
                (true, false) if kind_of(&sc) == "parameter" => {
                    c.start_connector = Some(qualified(&sc));
                    connections.push(c);
                }
                (true, false) if kind_of(&sc) == "input" => feeds.push((sc, c)),
                (false, true) if kind_of(&ec) == "output" => fed_by.push((ec, c)),
                _ => {
                    return Err(Error::new(format!(
                        "{what}: in nested system {name}, connection {sc} -> {ec} does not run from an input or parameter \
                         connector to a component, or from a component to an output connector"
                    )))
                }
            }
        }
        let mut rewritten = Vec::new();
        for c in connections {
            let into = c.end_element.as_deref() == Some(name.as_str());
            let out_of = c.start_element.as_deref() == Some(name.as_str());
            if !into && !out_of {
                rewritten.push(c);
                continue;
            }
            let at = format!(
                "connection {}.{} -> {}.{}",
                c.start_element.as_deref().unwrap_or(""),
                c.start_connector.as_deref().unwrap_or(""),
                c.end_element.as_deref().unwrap_or(""),
                c.end_connector.as_deref().unwrap_or("")
            );
            // The source, resolved through the sub's output connector.
            let mut source = c.clone();
            if out_of {
                let sc = c.start_connector.clone().unwrap_or_default();
                let inner = fed_by.iter().find(|(n, _)| *n == sc).map(|(_, i)| i).ok_or_else(|| {
                    Error::new(format!("{what}: {at}: nested system {name} has no output {sc} fed from inside"))
                })?;
                source = running(joined(&c, inner, &format!("{what}: {at}"))?, inner, &c);
            }
            if into {
                let ec = c.end_connector.clone().unwrap_or_default();
                let targets: Vec<&SsdConnection> = feeds.iter().filter(|(n, _)| *n == ec).map(|(_, i)| i).collect();
                if targets.is_empty() {
                    return Err(Error::new(format!("{what}: {at}: nested system {name}'s input {ec} feeds nothing inside")));
                }
                for inner in targets {
                    rewritten.push(running(joined(&source, inner, &format!("{what}: {at}"))?, &source, inner));
                }
            } else {
                rewritten.push(source);
            }
        }
        connections = rewritten;
    }
    // This system's dictionaries serve the references within it that no
    // inner system's dictionary of that name served (SSP: lookup goes outwards).
    for r in elements.references.iter_mut().filter(|r| r.resolved.is_none()) {
        if let Some((name, entries)) = dictionaries.iter().find(|(n, _)| Some(n) == r.dictionary.as_ref()) {
            r.resolved = Some((name.clone(), entries.clone()));
        }
    }
    system.elements = Some(elements);
    system.connections = Some(SsdConnections { connections });
    system.bindings = Some(SsdBindings { bindings });
    system.connectors = Some(SsdConnectors { connectors });
    Ok(system)
}

/// Two connections joined end to start through a connector (of a nested
/// system or a signal dictionary): at most one of them may transform.
fn joined(outer: &SsdConnection, inner: &SsdConnection, at: &str) -> Result<SsdConnection, Error> {
    let has = |c: &SsdConnection| {
        c.linear.is_some() || c.boolean_mapping.is_some() || c.integer_mapping.is_some() || c.enumeration_mapping.is_some()
    };
    if has(outer) && has(inner) {
        return Err(Error::new(format!("{at}: transformations on both sides of a connector")));
    }
    let mut joined = if has(inner) { inner.clone() } else { outer.clone() };
    joined.suppress_unit_conversion = outer.suppress_unit_conversion.clone().or(inner.suppress_unit_conversion.clone());
    Ok(joined)
}

/// `c` (its transformation) running from `from`'s start to `to`'s end.
fn running(mut c: SsdConnection, from: &SsdConnection, to: &SsdConnection) -> SsdConnection {
    c.start_element = from.start_element.clone();
    c.start_connector = from.start_connector.clone();
    c.end_element = to.end_element.clone();
    c.end_connector = to.end_connector.clone();
    c
}

/// A system's signal dictionaries: each name with its entries' names.
fn read_dictionaries(
    dictionaries: Option<SsdDictionaries>,
    base: &Path,
    what: &str,
    files: &mut Vec<PathBuf>,
) -> Result<Vec<(String, Vec<String>)>, Error> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for d in dictionaries.map(|d| d.dictionaries).unwrap_or_default() {
        let name = d.name.ok_or_else(|| Error::new(format!("{what}: a SignalDictionary has no name")))?;
        if let Some(t) = d.kind.filter(|t| t != "application/x-ssp-signal-dictionary") {
            return Err(Error::new(format!("{what}: signal dictionary {name} of type {t} is not supported")));
        }
        let dictionary: SsbDictionary = match (d.source, d.inline) {
            (Some(file), None) => {
                let role = format!("signal dictionary {name}");
                let (text, origin) = read_file_of(base, &file, what, &role, files, "SignalDictionary")?;
                deserialize(&text, &origin)?
            }
            (None, Some(inline)) => inline,
            (Some(_), Some(_)) => {
                return Err(Error::new(format!("{what}: signal dictionary {name} has both a source and inline entries")))
            }
            (None, None) => SsbDictionary { entries: vec![] },
        };
        if out.iter().any(|(n, _)| *n == name) {
            return Err(Error::new(format!("{what}: two signal dictionaries of one system are named {name}")));
        }
        out.push((name, dictionary.entries.into_iter().map(|e| e.name).collect()));
    }
    Ok(out)
}

/// SSP §5.3.5: every reference to a dictionary shares its entries. Each
/// connection that reads an entry (from a reference's connector) becomes
/// one from the entry's single writer (the connection into a reference's
/// connector of that name), with the transformation of either.
fn resolve_dictionaries(system: &mut SsdSystem, what: &str) -> Result<(), Error> {
    let elements = system.elements.as_mut().expect("flattened");
    let mut references: Vec<(String, String, Vec<String>)> = Vec::new();
    for r in std::mem::take(&mut elements.references) {
        let name = r.name.ok_or_else(|| Error::new(format!("{what}: a SignalDictionaryReference has no name")))?;
        let dictionary = r.dictionary.unwrap_or_default();
        let (id, entries) = r.resolved.ok_or_else(|| {
            Error::new(format!(
                "{what}: signal dictionary reference {name} names the dictionary \"{dictionary}\", which neither its \
                 system nor any enclosing one defines"
            ))
        })?;
        if elements.components.iter().any(|c| c.name.as_deref() == Some(name.as_str()))
            || references.iter().any(|(n, ..)| *n == name)
        {
            return Err(Error::new(format!("{what}: two elements are named {name}")));
        }
        references.push((name, id, entries));
    }
    if references.is_empty() {
        return Ok(());
    }
    let entry_of = |element: &Option<String>, connector: &Option<String>| -> Result<Option<(String, String)>, Error> {
        let Some((name, id, entries)) = references.iter().find(|(n, ..)| Some(n) == element.as_ref()) else { return Ok(None) };
        let connector = connector.clone().unwrap_or_default();
        if !entries.contains(&connector) {
            return Err(Error::new(format!(
                "{what}: signal dictionary reference {name} has no entry {connector}; its dictionary's entries are {}",
                if entries.is_empty() { "none".to_string() } else { entries.join(", ") }
            )));
        }
        Ok(Some((id.clone(), connector)))
    };
    let connections = system.connections.take().map(|c| c.connections).unwrap_or_default();
    let (mut kept, mut writers, mut readers) = (Vec::new(), Vec::new(), Vec::new());
    for c in connections {
        match (entry_of(&c.start_element, &c.start_connector)?, entry_of(&c.end_element, &c.end_connector)?) {
            (None, None) => kept.push(c),
            (Some(_), Some(_)) => {
                return Err(Error::new(format!(
                    "{what}: a connection joins two signal dictionary connectors ({} and {})",
                    c.start_element.unwrap_or_default(),
                    c.end_element.unwrap_or_default()
                )))
            }
            (None, Some(entry)) => writers.push((entry, c)),
            (Some(entry), None) => readers.push((entry, c)),
        }
    }
    for (entry, reader) in &readers {
        let mut from = writers.iter().filter(|(e, _)| e == entry).map(|(_, w)| w);
        let at = format!("{what}: signal dictionary entry {}", entry.1);
        let writer = from.next().ok_or_else(|| Error::new(format!("{at} is read but nothing writes it")))?;
        if from.next().is_some() {
            return Err(Error::new(format!("{at} has more than one writer")));
        }
        kept.push(running(joined(writer, reader, &at)?, writer, reader));
    }
    system.connections = Some(SsdConnections { connections: kept });
    Ok(())
}

/// The component a qualified `component.variable` names, by the longest
/// component name it starts with (nested components have dotted names).
pub(crate) fn owner_of<'a, 'q>(names: impl Iterator<Item = &'a str>, qualified: &'q str) -> Option<(&'a str, &'q str)> {
    names
        .filter(|n| qualified.len() > n.len() + 1 && qualified.starts_with(n) && qualified.as_bytes()[n.len()] == b'.')
        .max_by_key(|n| n.len())
        .map(|n| (n, &qualified[n.len() + 1..]))
}

impl SystemSpec {
    /// Reads an SSD's text; `base` is the folder its relative paths start
    /// from (the unpacked package, or the SSD's folder), and nothing outside
    /// it is read.
    pub fn from_ssd(xml: &str, base: &Path, what: &str) -> Result<SystemSpec, Error> {
        check_structure(xml, what, "SystemStructureDescription")?;
        let mut ssd: Ssd = deserialize(xml, what)?;
        let mut files = Vec::new();
        ssd.system = flatten(ssd.system, base, what, &mut files)?;
        resolve_dictionaries(&mut ssd.system, what)?;
        let mut spec =
            SystemSpec { name: if ssd.name.is_empty() { ssd.system.name } else { ssd.name }, files, ..Default::default() };
        for c in ssd.system.connectors.map(|c| c.connectors).unwrap_or_default() {
            let name = c.name.ok_or_else(|| Error::new(format!("{what}: a system Connector has no name")))?;
            let kind = c.kind.unwrap_or_default();
            if !["input", "output", "parameter"].contains(&kind.as_str()) {
                return Err(Error::new(format!(
                    "{what}: system connector {name} of kind \"{kind}\" is not supported (input, output and parameter are)"
                )));
            }
            if spec.connectors.iter().any(|(n, _)| *n == name) {
                return Err(Error::new(format!("{what}: the system has two connectors named {name}")));
            }
            spec.connectors.push((name, kind));
        }
        for c in ssd.system.elements.map(|e| e.components).unwrap_or_default() {
            let name = c.name.ok_or_else(|| Error::new(format!("{what}: a Component has no name")))?;
            let source = c.source.ok_or_else(|| Error::new(format!("{what}: component \"{name}\" has no source")))?;
            let kind = c.kind.unwrap_or_else(|| "application/x-fmu-sharedlibrary".into());
            if kind != "application/x-fmu-sharedlibrary" {
                return Err(Error::new(format!("{what}: component \"{name}\" has type {kind}; only FMUs are supported")));
            }
            if let Some(i) = c.implementation.filter(|i| i != "CoSimulation" && i != "any") {
                return Err(Error::new(format!(
                    "{what}: component \"{name}\" asks for implementation {i}; only CoSimulation is supported"
                )));
            }
            let bound = read_bindings(c.bindings, base, what, &format!("component \"{name}\""), &mut spec.files)?;
            if spec.components.iter().any(|o: &ComponentSpec| o.name == name) {
                return Err(Error::new(format!("{what}: two components are named \"{name}\"")));
            }
            if !spec.files.contains(&PathBuf::from(&source)) {
                spec.files.push(PathBuf::from(&source));
            }
            let source = inside(base, &source, &format!("{what}: component \"{name}\" source"))?;
            spec.components.push(ComponentSpec { name, source, parameters: bound });
        }
        if spec.components.is_empty() {
            return Err(Error::new(format!("{what} has no components")));
        }
        // The system's own bindings reach its components' parameters by
        // their qualified names (component.variable) and, being higher in
        // the hierarchy, override the components' own bindings.
        for p in read_bindings(ssd.system.bindings, base, what, "the system", &mut spec.files)? {
            let owner = owner_of(spec.components.iter().map(|c| c.name.as_str()), &p.name)
                .map(|(c, rest)| (c.to_string(), rest.to_string()))
                .and_then(|(c, rest)| spec.components.iter_mut().find(|o| o.name == c).map(|o| (o, rest)));
            let Some((component, name)) = owner else {
                if spec.connectors.iter().any(|(n, kind)| *n == p.name && kind == "parameter") {
                    spec.connector_bindings.push(p);
                    continue;
                }
                let parameters: Vec<&str> =
                    spec.connectors.iter().filter(|(_, k)| k == "parameter").map(|(n, _)| n.as_str()).collect();
                return Err(Error::new(format!(
                    "{}: system parameter \"{}\" names no component (component.variable) and no parameter connector of the system ({})",
                    p.origin,
                    p.name,
                    if parameters.is_empty() { "it has none".to_string() } else { parameters.join(", ") }
                )));
            };
            component.parameters.push(ParameterSpec { name, ..p });
        }
        for c in ssd.system.connections.map(|c| c.connections).unwrap_or_default() {
            let end = |v: Option<String>, k: &str| v.ok_or_else(|| Error::new(format!("{what}: a Connection lacks {k}")));
            let (sc, ec) = (end(c.start_connector, "startConnector")?, end(c.end_connector, "endConnector")?);
            let (se, ee) = (c.start_element.unwrap_or_default(), c.end_element.unwrap_or_default());
            let kind_of = |name: &str| spec.connectors.iter().find(|(n, _)| n == name).map(|(_, k)| k.clone());
            match (se.is_empty(), ee.is_empty()) {
                (true, true) => {
                    return Err(Error::new(format!(
                        "{what}: connection {sc} -> {ec} joins two system connectors, which is not supported"
                    )))
                }
                (true, false) => match kind_of(&sc).as_deref() {
                    Some("input" | "parameter") => {}
                    Some(k) => {
                        return Err(Error::new(format!("{what}: connection {sc} -> {ee}.{ec} starts at the system's {k} {sc}")))
                    }
                    None => {
                        return Err(Error::new(format!("{what}: connection {sc} -> {ee}.{ec}: the system has no connector {sc}")))
                    }
                },
                (false, true) => match kind_of(&ec).as_deref() {
                    Some("output") => {}
                    Some(k) => {
                        return Err(Error::new(format!("{what}: connection {se}.{sc} -> {ec} ends at the system's {k} {ec}")))
                    }
                    None => {
                        return Err(Error::new(format!("{what}: connection {se}.{sc} -> {ec}: the system has no connector {ec}")))
                    }
                },
                (false, false) => {}
            }
            let linear = match c.linear {
                None => None,
                Some(l) => {
                    let at = format!("{what}: the LinearTransformation of {se}.{sc} -> {ee}.{ec}");
                    let factor = number(l.factor.as_deref(), &format!("{at}: factor"))?.unwrap_or(1.0);
                    let offset = number(l.offset.as_deref(), &format!("{at}: offset"))?.unwrap_or(0.0);
                    Some((factor, offset))
                }
            };
            let at = format!("{what}: connection {se}.{sc} -> {ee}.{ec}");
            let mapping = mapping_transformation(
                c.boolean_mapping.as_ref(),
                c.integer_mapping.as_ref(),
                c.enumeration_mapping.as_ref(),
                &at,
            )?;
            if mapping.is_some() && linear.is_some() {
                return Err(Error::new(format!("{at}: give one transformation, not two")));
            }
            let suppress_unit_conversion = suppress_unit_conversion(c.suppress_unit_conversion.as_deref(), &at)?;
            spec.connections.push(ConnectionSpec { from: (se, sc), to: (ee, ec), linear, mapping, suppress_unit_conversion });
        }
        if let Some(e) = ssd.default_experiment {
            spec.start_time = number(e.start_time.as_deref(), &format!("{what}: DefaultExperiment startTime"))?;
            spec.stop_time = number(e.stop_time.as_deref(), &format!("{what}: DefaultExperiment stopTime"))?;
            for a in e.annotations.map(|a| a.annotations).unwrap_or_default().into_iter().filter(|a| a.kind == RUN_ANNOTATION) {
                let run = a.run.ok_or_else(|| Error::new(format!("{what}: annotation {RUN_ANNOTATION} has no <Run> element")))?;
                spec.step = number(run.step.as_deref(), &format!("{what}: {RUN_ANNOTATION} step"))?;
                if let Some(s) = run.scheme {
                    spec.scheme = Some(Scheme::parse(&s).ok_or_else(|| {
                        Error::new(format!("{what}: {RUN_ANNOTATION} scheme \"{s}\" is neither jacobi nor gauss-seidel"))
                    })?);
                }
            }
        }
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = r#"<?xml version="1.0"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="s">
  <ssd:System name="s">
    <ssd:Elements>"#;

    #[test]
    fn a_parameter_mapping_maps_booleans_and_integers_and_checks_its_attributes() {
        let spec = |kind: Kind, text: &str| ParameterSpec {
            name: "p".into(),
            kind,
            text: text.into(),
            origin: "o".into(),
            unit: Some(("bar".into(), None)),
        };
        let entry = |inner: &str, extra: &str| -> SsmMapping {
            deserialize(
                &format!(
                    r#"<ParameterMapping><MappingEntry source="p" target="q"{extra}>{inner}</MappingEntry></ParameterMapping>"#
                ),
                "m",
            )
            .unwrap()
        };
        let boolean =
            entry(r#"<BooleanMappingTransformation><MapEntry source="true" target="false"/></BooleanMappingTransformation>"#, "");
        assert_eq!(apply_mapping(&boolean, vec![spec(Kind::Boolean, "1")], "m").unwrap()[0].text, "false");
        assert_eq!(apply_mapping(&boolean, vec![spec(Kind::Boolean, "false")], "m").unwrap()[0].text, "false");
        let integer =
            entry(r#"<IntegerMappingTransformation><MapEntry source="2" target="-7"/></IntegerMappingTransformation>"#, "");
        assert_eq!(apply_mapping(&integer, vec![spec(Kind::Integer, "2")], "m").unwrap()[0].text, "-7");
        assert_eq!(apply_mapping(&integer, vec![spec(Kind::Integer, "3")], "m").unwrap()[0].text, "3");
        let kept = apply_mapping(&entry("", ""), vec![spec(Kind::Real, "1")], "m").unwrap();
        assert!(kept[0].unit.is_some(), "units are converted unless suppressed");
        let suppressed = apply_mapping(&entry("", r#" suppressUnitConversion="true""#), vec![spec(Kind::Real, "1")], "m");
        assert!(suppressed.unwrap()[0].unit.is_none());
        let bad = apply_mapping(&entry("", r#" suppressUnitConversion="maybe""#), vec![spec(Kind::Real, "1")], "m");
        assert!(bad.unwrap_err().0.contains(r#"suppressUnitConversion "maybe" is not true or false"#));
    }

    #[test]
    fn reads_components_connections_bindings_and_the_run_annotation() {
        let xml = format!(
            r#"{HEAD}
      <ssd:Component name="a" source="resources/x.fmu">
        <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
            <ssv:Parameter name="k"><ssv:Real value="2.5"/></ssv:Parameter>
            <ssv:Parameter name="n"><ssv:Integer value="3"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
        <ssd:ElementGeometry x1="0" y1="0" x2="1" y2="1"/>
      </ssd:Component>
      <ssd:Component name="b" source="resources/x.fmu"/>
    </ssd:Elements>
    <ssd:Connections><ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/></ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="4">
    <ssd:Annotations><ssc:Annotation type="org.fmimaster.run">
      <fmimaster:Run xmlns:fmimaster="urn:fmimaster" step="1e-3" scheme="gauss-seidel"/>
    </ssc:Annotation><ssc:Annotation type="com.other.tool"><other:Thing xmlns:other="urn:x"/></ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"#
        );
        let spec = SystemSpec::from_ssd(&xml, Path::new("/pkg"), "test").unwrap();
        assert_eq!(spec.components.len(), 2);
        assert_eq!(spec.components[0].source, Path::new("/pkg/resources/x.fmu"));
        let bound: Vec<_> = spec.components[0].parameters.iter().map(|p| (p.name.as_str(), p.kind, p.text.as_str())).collect();
        assert_eq!(bound, vec![("k", Kind::Real, "2.5"), ("n", Kind::Integer, "3")]);
        assert_eq!(
            spec.connections,
            vec![ConnectionSpec {
                from: ("a".into(), "y".into()),
                to: ("b".into(), "u".into()),
                linear: None,
                mapping: None,
                suppress_unit_conversion: false
            }]
        );
        assert_eq!((spec.stop_time, spec.step, spec.scheme), (Some(4.0), Some(1e-3), Some(Scheme::GaussSeidel)));
    }

    #[test]
    fn refuses_what_it_does_not_support_and_paths_that_leave_the_package() {
        let close = "</ssd:Elements></ssd:System></ssd:SystemStructureDescription>";
        for (body, words) in [
            (r#"<ssd:Component name="a" source="/etc/x.fmu"/>"#, "leaves the system's folder"),
            (r#"<ssd:Component name="a" source="../x.fmu"/>"#, "leaves the system's folder"),
            (
                r#"<ssd:Component name="a" source="x.fmu"/><ssd:Component name="a" source="x.fmu"/>"#,
                "two components are named \"a\"",
            ),
            (r#"<ssd:System/>"#, "a nested System has no name"),
            (&"<ssd:System name=\"s\"><ssd:Elements>".repeat(70), "elements nest deeper than 120 levels"),
            (
                r#"<ssd:Component name="a" source="x.fmu"/><ssd:System name="a"/>"#,
                "a component and a nested system are both named \"a\"",
            ),
            (r#"<ssd:Frobnicate/>"#, "unknown SSP element <Frobnicate>"),
            (
                r#"<ssd:Component name="a" source="x.fmu"><ssd:ParameterBindings><ssd:ParameterBinding source="/etc/passwd"/></ssd:ParameterBindings></ssd:Component>"#,
                "leaves the system's folder",
            ),
        ] {
            let err = SystemSpec::from_ssd(&format!("{HEAD}\n{body}{close}"), Path::new("/pkg"), "test").unwrap_err();
            assert!(err.0.contains(words), "{body}: {err}");
        }
    }
}
