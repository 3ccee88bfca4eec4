//! modelDescription.xml, written from the same table the binary is compiled
//! from. The GUID is a name-based UUID of the description itself, so any
//! change to the interface changes the GUID.

use std::any::TypeId;
use std::sync::Mutex;

use crate::logger::Category;
use crate::model::{Model, StaticModel};
use crate::variables::{Causality, Kind, Start, Variable};

const GUID_PLACEHOLDER: &str = "{00000000-0000-0000-0000-000000000000}";

/// SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of the units models may use.
fn base_units(unit: &str) -> Option<[i32; 8]> {
    Some(match unit {
        "s" => [0, 0, 1, 0, 0, 0, 0, 0],
        "Hz" => [0, 0, -1, 0, 0, 0, 0, 0],
        "rad/s" => [0, 0, -1, 0, 0, 0, 0, 1],
        "m" => [0, 1, 0, 0, 0, 0, 0, 0],
        "m2" => [0, 2, 0, 0, 0, 0, 0, 0],
        "m3" => [0, 3, 0, 0, 0, 0, 0, 0],
        "m/s" => [0, 1, -1, 0, 0, 0, 0, 0],
        "kg" => [1, 0, 0, 0, 0, 0, 0, 0],
        "kg/s" => [1, 0, -1, 0, 0, 0, 0, 0],
        "N" => [1, 1, -2, 0, 0, 0, 0, 0],
        "N/m" => [1, 0, -2, 0, 0, 0, 0, 0],
        "N.s/m" => [1, 0, -1, 0, 0, 0, 0, 0],
        "Pa" => [1, -1, -2, 0, 0, 0, 0, 0],
        "Pa.s" => [1, -1, -1, 0, 0, 0, 0, 0],
        "Pa.s/kg" => [0, -1, -1, 0, 0, 0, 0, 0],
        "K" => [0, 0, 0, 0, 1, 0, 0, 0],
        "J/(kg.K)" => [0, 2, -2, 0, -1, 0, 0, 0],
        "W/(m2.K)" => [1, 0, -3, 0, -1, 0, 0, 0],
        "A" => [0, 0, 0, 1, 0, 0, 0, 0],
        "A/m" => [0, -1, 0, 1, 0, 0, 0, 0],
        "A.s/m" => [0, -1, 1, 1, 0, 0, 0, 0],
        "W" => [1, 2, -3, 0, 0, 0, 0, 0],
        "J" => [1, 2, -2, 0, 0, 0, 0, 0],
        _ => return None,
    })
}

const BASE_UNIT_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// A real number as written in XML: shortest round-trip form.
pub fn real_text(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e7) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// 1-based indices in ModelVariables: `time` is 1, table entry k is k + 2.
fn index_of<M>(table: &[Variable<M>], name: &str) -> Option<usize> {
    table.iter().position(|v| v.name == name).map(|k| k + 2)
}

fn units_used<M>(table: &[Variable<M>]) -> Vec<&str> {
    let mut units = vec!["s"];
    for v in table {
        if let Some(u) = v.unit.as_deref() {
            if !units.contains(&u) {
                units.push(u);
            }
        }
    }
    units.sort_unstable();
    units
}

/// The GUID of a model: a name-based UUID of its description. A model
/// whose description is static has it computed once per process, since
/// rendering and hashing the description costs more than the rest of
/// fmi2Instantiate.
pub fn guid<M: Model>(model: &M) -> String {
    static KNOWN: Mutex<Vec<(TypeId, String)>> = Mutex::new(Vec::new());
    // UUID v5 (RFC 4122 §4.3): SHA-1 of the namespace and the name.
    let compute = || {
        use sha1::Digest;
        let mut hash = sha1::Sha1::new();
        hash.update(uuid::Uuid::NAMESPACE_OID.as_bytes());
        hash.update(render(model, GUID_PLACEHOLDER));
        let digest: [u8; 20] = hash.finalize().into();
        let bytes: [u8; 16] = digest[..16].try_into().expect("20 bytes");
        format!("{{{}}}", uuid::Builder::from_sha1_bytes(bytes).into_uuid())
    };
    if !M::DESCRIPTION_IS_STATIC {
        return compute();
    }
    let id = TypeId::of::<M>();
    let known = |list: &Vec<(TypeId, String)>| list.iter().find(|(t, _)| *t == id).map(|(_, g)| g.clone());
    if let Some(guid) = known(&KNOWN.lock().unwrap_or_else(|e| e.into_inner())) {
        return guid;
    }
    let guid = compute();
    KNOWN.lock().unwrap_or_else(|e| e.into_inner()).push((id, guid.clone()));
    guid
}

/// The complete modelDescription.xml of a model.
pub fn model_description<M: Model>(model: &M) -> String {
    String::from_utf8(render(model, &guid(model))).expect("the writer writes UTF-8 from &str")
}

/// The modelDescription.xml of a static model.
pub fn describe<M: StaticModel>() -> String {
    model_description(&M::with_start_values())
}

/// The description's bytes, in UTF-8.
fn render<M: Model>(model: &M, guid: &str) -> Vec<u8> {
    // Sized for the largest description here, so that it is written without regrowing.
    let mut xml = Xml { out: Vec::with_capacity(64 << 10), level: 0 };
    xml.declaration();
    let info = model.info();
    let table = model.variables();
    let yes_no = |b: bool| if b { "true" } else { "false" };
    xml.open(
        "fmiModelDescription",
        &[
            ("fmiVersion", "2.0"),
            ("modelName", &info.identifier),
            ("guid", guid),
            ("description", &info.description),
            ("version", &info.version),
            ("generationTool", concat!("fmi2-export ", env!("CARGO_PKG_VERSION"))),
            ("variableNamingConvention", "flat"),
            ("numberOfEventIndicators", "0"),
        ],
    );
    xml.empty(
        "CoSimulation",
        &[
            ("modelIdentifier", &info.identifier),
            ("needsExecutionTool", "false"),
            ("canHandleVariableCommunicationStepSize", yes_no(info.can_handle_variable_step)),
            ("canInterpolateInputs", "false"),
            ("maxOutputDerivativeOrder", "0"),
            ("canRunAsynchronuously", "false"),
            ("canBeInstantiatedOnlyOncePerProcess", yes_no(info.once_per_process)),
            ("canNotUseMemoryManagementFunctions", "true"),
            ("canGetAndSetFMUstate", yes_no(info.can_get_and_set_state)),
            ("canSerializeFMUstate", yes_no(info.can_get_and_set_state)),
            ("providesDirectionalDerivative", "false"),
        ],
    );

    xml.open("UnitDefinitions", &[]);
    for unit in units_used(table) {
        // A unit of unknown dimension is declared by name only.
        let Some(exponents) = base_units(unit) else {
            xml.empty("Unit", &[("name", unit)]);
            continue;
        };
        xml.open("Unit", &[("name", unit)]);
        let attrs: Vec<(&str, String)> =
            BASE_UNIT_NAMES.iter().zip(exponents).filter(|(_, e)| *e != 0).map(|(n, e)| (*n, e.to_string())).collect();
        let attrs: Vec<(&str, &str)> = attrs.iter().map(|(n, e)| (*n, e.as_str())).collect();
        xml.empty("BaseUnit", &attrs);
        xml.close("Unit");
    }
    xml.close("UnitDefinitions");

    xml.open("LogCategories", &[]);
    for c in Category::ALL {
        xml.empty("Category", &[("name", c.name()), ("description", c.description())]);
    }
    xml.close("LogCategories");

    let e = &info.default_experiment;
    xml.empty(
        "DefaultExperiment",
        &[("startTime", &real_text(e.start_time)), ("stopTime", &real_text(e.stop_time)), ("stepSize", &real_text(e.step_size))],
    );

    xml.open("ModelVariables", &[]);
    xml.open(
        "ScalarVariable",
        &[
            ("name", "time"),
            ("valueReference", "0"),
            ("description", "Simulation time"),
            ("causality", "independent"),
            ("variability", "continuous"),
        ],
    );
    xml.empty("Real", &[("unit", "s")]);
    xml.close("ScalarVariable");
    for (k, var) in table.iter().enumerate() {
        write_variable(&mut xml, var, k as u32 + 1);
    }
    xml.close("ModelVariables");

    xml.open("ModelStructure", &[]);
    if table.iter().any(|v| v.causality == Causality::Output) {
        // No direct feedthrough: outputs change only in fmi2DoStep.
        xml.open("Outputs", &[]);
        for (k, _) in table.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output) {
            xml.empty("Unknown", &[("index", &(k + 2).to_string()), ("dependencies", "")]);
        }
        xml.close("Outputs");
    }
    let initial: Vec<_> = table
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.causality, Causality::Output | Causality::CalculatedParameter))
        .collect();
    if !initial.is_empty() {
        xml.open("InitialUnknowns", &[]);
        for (k, var) in initial {
            let index = (k + 2).to_string();
            match var.initial_dependencies {
                None => xml.empty("Unknown", &[("index", &index)]),
                Some(names) => {
                    let deps = dependency_indices(table, var, names);
                    let kinds = vec!["dependent"; deps.len()].join(" ");
                    let deps: Vec<String> = deps.iter().map(usize::to_string).collect();
                    xml.empty("Unknown", &[("index", &index), ("dependencies", &deps.join(" ")), ("dependenciesKind", &kinds)]);
                }
            }
        }
        xml.close("InitialUnknowns");
    }
    xml.close("ModelStructure");
    xml.close("fmiModelDescription");
    let mut bytes = xml.out;
    bytes.push(b'\n');
    bytes
}

/// Sorted indices of the knowns a variable depends on; each must be an
/// input or a parameter of the table.
fn dependency_indices<M>(table: &[Variable<M>], var: &Variable<M>, names: &[&str]) -> Vec<usize> {
    let mut indices: Vec<usize> = names
        .iter()
        .map(|name| {
            let index =
                index_of(table, name).unwrap_or_else(|| panic!("\"{}\" depends on unknown variable \"{name}\"", var.name));
            let known = &table[index - 2];
            assert!(
                matches!(known.causality, Causality::Input | Causality::Parameter),
                "\"{}\" depends on \"{name}\", which is not an input or parameter",
                var.name
            );
            index
        })
        .collect();
    indices.sort_unstable();
    indices.dedup();
    indices
}

fn write_variable<M>(xml: &mut Xml, var: &Variable<M>, vr: u32) {
    let vr = vr.to_string();
    let mut attrs = vec![("name", var.name.as_ref()), ("valueReference", vr.as_str())];
    if !var.description.is_empty() {
        attrs.push(("description", var.description.as_ref()));
    }
    attrs.push(("causality", var.causality.as_str()));
    attrs.push(("variability", var.variability.as_str()));
    if let Some(initial) = var.initial() {
        attrs.push(("initial", initial));
    }
    xml.open("ScalarVariable", &attrs);

    let start = var.start.as_ref().map(|s| match s {
        Start::Real(x) => real_text(*x),
        Start::Integer(i) => i.to_string(),
        Start::Boolean(b) => b.to_string(),
        Start::String(s) => s.to_string(),
    });
    let (min, max) = var.range.bounds();
    let kind = var.field.kind();
    let (min, max) = match kind {
        Kind::Integer => (min.map(|x| (x as i64).to_string()), max.map(|x| (x as i64).to_string())),
        _ => (min.map(real_text), max.map(real_text)),
    };
    let mut type_attrs: Vec<(&str, &str)> = Vec::new();
    if let Some(unit) = var.unit.as_deref() {
        type_attrs.push(("unit", unit));
    }
    if matches!(kind, Kind::Real | Kind::Integer) {
        if let Some(m) = &min {
            type_attrs.push(("min", m));
        }
        if let Some(m) = &max {
            type_attrs.push(("max", m));
        }
    }
    if let Some(s) = &start {
        type_attrs.push(("start", s));
    }
    xml.empty(kind.as_str(), &type_attrs);
    xml.close("ScalarVariable");
}

/// An indenting XML writer, two spaces a level, straight into bytes:
/// quick-xml's escaping without building an event per element, which made
/// the description (and so the GUID at fmi2Instantiate) several times dearer.
struct Xml {
    out: Vec<u8>,
    level: usize,
}

impl Xml {
    fn line(&mut self) {
        if !self.out.is_empty() {
            self.out.push(b'\n');
            self.out.resize(self.out.len() + 2 * self.level, b' ');
        }
    }

    fn tag(&mut self, name: &str, attrs: &[(&str, &str)], end: &[u8]) {
        self.line();
        self.out.push(b'<');
        self.out.extend_from_slice(name.as_bytes());
        for (key, value) in attrs {
            self.out.push(b' ');
            self.out.extend_from_slice(key.as_bytes());
            self.out.extend_from_slice(b"=\"");
            self.out.extend_from_slice(quick_xml::escape::escape(*value).as_bytes());
            self.out.push(b'"');
        }
        self.out.extend_from_slice(end);
    }

    fn declaration(&mut self) {
        self.out.extend_from_slice(br#"<?xml version="1.0" encoding="UTF-8"?>"#);
    }

    fn open(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.tag(name, attrs, b">");
        self.level += 1;
    }

    fn empty(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.tag(name, attrs, b"/>");
    }

    fn close(&mut self, name: &str) {
        self.level -= 1;
        self.line();
        self.out.extend_from_slice(b"</");
        self.out.extend_from_slice(name.as_bytes());
        self.out.push(b'>');
    }
}

/// Compares a static model's description with its reviewed copy (the
/// `xml/` files), for a test in the model's crate.
pub fn check_reviewed<M: StaticModel>(reviewed: &std::path::Path) -> Result<(), String> {
    let text = std::fs::read_to_string(reviewed).map_err(|e| format!("{}: {e}", reviewed.display()))?;
    if text == describe::<M>() {
        Ok(())
    } else {
        Err(format!(
            "{} differs from the modelDescription the code writes; review the change and run \
             `bash fmu/build.sh --update-xml`",
            reviewed.display()
        ))
    }
}
