//! A system of FMU instances, built from a [`SystemSpec`]: its components,
//! their connections (batched into plans: one fmi2GetReal per source and
//! one fmi2SetReal per target), its parameter bindings as typed values,
//! initialization by propagating outputs to inputs until nothing changes,
//! and one communication step, Jacobi or Gauss-Seidel.
//!
//! Jacobi (the default) gives every instance the outputs of the last
//! communication point, then steps them all: the right scheme for
//! transmission-line (TLM) coupling with lag compensation. Gauss-Seidel
//! steps instances in the order of the connection graph, each seeing the
//! outputs its predecessors just computed.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use crate::archive::{unpack, Budget, Unpacked};
use crate::clock::CallClock;
use crate::fmu::{Fmu, ScalarVariable};
use crate::instance::{CallError, Instance, Logging, Relayed, Step};
use crate::parallel::Team;
use crate::spec::{ComponentSpec, Scheme, SystemSpec};
use crate::value::{Kind, Value};
use crate::Error;

/// Most rounds of output-to-input propagation during initialization.
const INIT_ROUNDS: usize = 100;

/// One recorded output of a component.
#[derive(Debug, Clone)]
pub struct Output {
    pub name: String,
    pub vr: u32,
    pub kind: Kind,
    pub unit: Option<String>,
}

pub struct Component {
    pub name: String,
    pub instance: Instance,
    /// Every output of the FMU, in modelDescription order.
    pub outputs: Vec<Output>,
    /// Their value references when all are Real, to read them in one call.
    real_outputs: Option<Vec<u32>>,
}

/// A value to set before initialization, resolved to its instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Binding {
    pub component: usize,
    /// `component.variable`.
    pub name: String,
    pub vr: u32,
    pub value: Value,
}

/// An unconnected input, resolved to its instance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputPort {
    pub component: usize,
    pub vr: u32,
}

#[derive(Debug, Clone, Copy)]
struct Link {
    from: usize,
    from_vr: u32,
    from_kind: Kind,
    to: usize,
    to_vr: u32,
    to_kind: Kind,
    /// The input gets factor·output + offset: the SSC LinearTransformation
    /// after the conversion between the two variables' units.
    linear: Option<(f64, f64)>,
    /// An Integer or Boolean mapping: its entries in `System::mappings`.
    mapping: Option<usize>,
}

/// A connection by name: output, input, and what the input gets: the
/// output times a factor plus an offset (a LinearTransformation and the
/// unit conversion), or the output mapped by (source, target) entries.
pub struct ConnectionView {
    pub from: String,
    pub to: String,
    pub linear: Option<(f64, f64)>,
    pub mapping: Option<Vec<(f64, f64)>>,
}

/// The `.ssd` files at the top of an unpacked .ssp, without the
/// extension, SystemStructure first.
fn ssd_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
                .filter_map(|e| e.file_name().to_str()?.strip_suffix(".ssd").map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    names.sort_by_key(|n| (n != "SystemStructure", n.clone()));
    names
}

/// An enumeration's value by item name or by value.
fn enumeration_value(text: &str, items: &[crate::fmu::Item]) -> Result<Value, String> {
    let t = text.trim();
    let by_value = t.parse::<i32>().ok().filter(|n| items.iter().any(|i| i.value == *n));
    match items.iter().find(|i| i.name == t).map(|i| i.value).or(by_value) {
        Some(n) => Ok(Value::Integer(n)),
        None => {
            let valid: Vec<String> = items.iter().map(|i| format!("{} ({})", i.name, i.value)).collect();
            Err(format!("it is no item of the enumeration; the valid values are {}", valid.join(", ")))
        }
    }
}

/// An EnumerationMappingTransformation's entries as values: each source
/// item goes to its entry's target, or else to the target item of the same
/// name; a source item with neither is refused, since its value would mean
/// nothing to the input.
fn enumeration_entries(
    by_name: &[(String, String)],
    from: &[crate::fmu::Item],
    to: &[crate::fmu::Item],
) -> Result<Vec<(f64, f64)>, String> {
    let names = |items: &[crate::fmu::Item]| items.iter().map(|i| i.name.as_str()).collect::<Vec<_>>().join(", ");
    for (source, target) in by_name {
        if !from.iter().any(|i| i.name == *source) {
            return Err(format!("the output's enumeration has no item \"{source}\"; its items are {}", names(from)));
        }
        if !to.iter().any(|i| i.name == *target) {
            return Err(format!("the input's enumeration has no item \"{target}\"; its items are {}", names(to)));
        }
    }
    from.iter()
        .map(|item| {
            let target = by_name.iter().find(|(s, _)| *s == item.name).map_or(item.name.as_str(), |(_, t)| t.as_str());
            let value = to.iter().find(|i| i.name == target).map(|i| i.value).ok_or_else(|| {
                format!("the output's item \"{}\" has no entry, and the input's enumeration has no item of that name", item.name)
            })?;
            Ok((item.value as f64, value as f64))
        })
        .collect()
}

/// What a connection with `linear` delivers for `value`.
fn transformed(linear: Option<(f64, f64)>, value: f64) -> f64 {
    match linear {
        Some((factor, offset)) => factor * value + offset,
        None => value,
    }
}

/// What a system proposes for a run when the user says nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Defaults {
    pub start: Option<f64>,
    pub stop: Option<f64>,
    pub step: Option<f64>,
    pub scheme: Option<Scheme>,
}

pub struct System {
    pub name: String,
    pub components: Vec<Component>,
    links: Vec<Link>,
    /// The Real links grouped for one fmi2GetReal per source and one
    /// fmi2SetReal per target, with buffers reused every step: all links
    /// (Jacobi), and the links into each component (Gauss-Seidel).
    plan: RefCell<Plan>,
    plans_into: Vec<RefCell<Plan>>,
    /// Gauss-Seidel's order: sources first, cycles in the system's order.
    order: Vec<usize>,
    /// The system's own parameter bindings, applied before initialization.
    pub bindings: Vec<Binding>,
    /// The (source, target) entries of each mapped connection.
    mappings: Vec<Vec<(f64, f64)>>,
    /// The system's input connectors and the component inputs each feeds.
    system_inputs: Vec<(String, Vec<InputPort>)>,
    /// The system's output connectors: name, unit, and where in a sampled
    /// row their component output is.
    system_outputs: Vec<(String, Option<String>, usize)>,
    /// Connections at system connectors, by name, for `connections`.
    system_links: Vec<(String, String)>,
    pub defaults: Defaults,
    /// Whether a NaN or infinite output may go on into inputs and results.
    pub allow_nonfinite: std::cell::Cell<bool>,
    /// Which instance's call is running since when, for a watchdog or the
    /// parent of an isolated run.
    pub clock: Arc<CallClock>,
    /// Where the system description came from, for packing it.
    pub source: Option<Source>,
    /// The unpacked .ssp, kept while the FMUs are in use.
    _unpacked: Option<Unpacked>,
}

/// A system description and the files it names.
#[derive(Debug, Clone)]
pub struct Source {
    /// The folder its relative paths start from.
    pub dir: std::path::PathBuf,
    pub ssd: String,
    /// Relative to `dir`.
    pub files: Vec<std::path::PathBuf>,
}

/// The Real links of one exchange, laid out for a quick pass: every
/// output read once, straight into its place in `values`, and every input
/// gathered from there.
#[derive(Default)]
struct Plan {
    /// Per source component: the value references to read, into
    /// `values[start..start + vrs.len()]`.
    reads: Vec<Read>,
    /// Per target component: the value references to set.
    writes: Vec<Write>,
    values: Vec<f64>,
    write_buffer: Vec<f64>,
    /// Links that are not Real, propagated one by one, and their values.
    others: Vec<Link>,
    other_values: Vec<f64>,
}

struct Read {
    component: usize,
    vrs: Vec<u32>,
    start: usize,
}

struct Write {
    component: usize,
    vrs: Vec<u32>,
    /// Per input: the `values` slot that feeds it.
    sources: Vec<usize>,
    /// Per input: the link's LinearTransformation; empty when none has one.
    linear: Vec<Option<(f64, f64)>>,
}

impl Plan {
    fn new<'a>(links: impl IntoIterator<Item = &'a Link>) -> Plan {
        let mut plan = Plan::default();
        let mut real = Vec::new();
        for l in links {
            if l.from_kind != Kind::Real || l.to_kind != Kind::Real {
                plan.others.push(*l);
            } else {
                real.push(*l);
            }
        }
        // Each output once, grouped by component, in first-seen order.
        let mut outputs: Vec<(usize, Vec<u32>)> = Vec::new();
        for l in &real {
            match outputs.iter_mut().find(|(c, _)| *c == l.from) {
                Some((_, vrs)) if vrs.contains(&l.from_vr) => {}
                Some((_, vrs)) => vrs.push(l.from_vr),
                None => outputs.push((l.from, vec![l.from_vr])),
            }
        }
        let mut start = 0;
        for (component, vrs) in outputs {
            let n = vrs.len();
            plan.reads.push(Read { component, vrs, start });
            start += n;
        }
        let slot_of = |plan: &Plan, l: &Link| {
            let r = plan.reads.iter().find(|r| r.component == l.from).expect("every source is read");
            r.start + r.vrs.iter().position(|&vr| vr == l.from_vr).expect("every output is read")
        };
        for l in &real {
            let slot = slot_of(&plan, l);
            let at = match plan.writes.iter().position(|w| w.component == l.to) {
                Some(at) => at,
                None => {
                    plan.writes.push(Write { component: l.to, vrs: vec![], sources: vec![], linear: vec![] });
                    plan.writes.len() - 1
                }
            };
            let w = &mut plan.writes[at];
            w.vrs.push(l.to_vr);
            w.sources.push(slot);
            w.linear.push(l.linear);
        }
        for w in &mut plan.writes {
            if w.linear.iter().all(Option::is_none) {
                w.linear.clear();
            }
        }
        plan.values = vec![0.0; start];
        plan.write_buffer = vec![0.0; real.len()];
        plan.other_values = Vec::with_capacity(plan.others.len());
        plan
    }
}

/// The systems a case runner keeps between cases, by path and variant.
pub type Kept = Vec<((std::path::PathBuf, Option<String>), System)>;

/// Runs one case on the system `which`: one kept from an earlier case and
/// reset (fmi2Reset), else one loaded anew and readied by `fresh`. A panic
/// is the case's failure, not the runner's; after a success the system is
/// kept for the next case, after a failure it is dropped.
pub fn run_kept<T>(
    kept: &mut Kept,
    which: (std::path::PathBuf, Option<String>),
    fresh: impl FnOnce(&mut System),
    run: impl FnOnce(&System) -> Result<T, String>,
) -> Result<T, String> {
    let reused = kept.iter().position(|(w, _)| *w == which).map(|i| kept.swap_remove(i).1);
    let system = match reused {
        Some(system) if system.reset().is_ok() => system,
        _ => {
            let load = || System::load_variant(&which.0, which.1.as_deref(), false, crate::instance::Echo::stderr(3));
            let mut system = match load() {
                Ok(system) => system,
                // A kept system may hold what this one needs (the one
                // instance of an FMU that allows one per process).
                Err(_) if kept.iter().any(|(_, k)| k.once_per_process_component().is_some()) => {
                    kept.clear();
                    load().map_err(|e| e.0)?
                }
                Err(e) => return Err(e.0),
            };
            fresh(&mut system);
            system
        }
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&system)))
        .unwrap_or_else(|_| Err("the case panicked in the master (a bug)".to_string()));
    if outcome.is_ok() {
        kept.push((which, system));
    }
    outcome
}

impl System {
    /// Loads `path`: an .ssp package, a bare .ssd, or one .fmu (a system of
    /// one, named after its modelIdentifier). FMU messages at `echo_from`
    /// (an fmi2Status) or worse go to stderr.
    pub fn load(path: &Path, logging_on: bool, echo_from: i32) -> Result<System, Error> {
        Self::load_with(path, logging_on, crate::instance::Echo::stderr(echo_from))
    }

    /// Loads `path` with every FMU message kept in `queue` instead of printed.
    pub fn load_relaying(path: &Path, logging_on: bool, queue: Arc<std::sync::Mutex<Vec<Relayed>>>) -> Result<System, Error> {
        Self::load_with(path, logging_on, Logging::Relay(queue))
    }

    /// Loads `path` with FMU messages (and the call trace) going where `logging` says.
    pub fn load_with(path: &Path, logging_on: bool, logging: Logging) -> Result<System, Error> {
        Self::load_variant(path, None, logging_on, logging)
    }

    /// The SSDs an .ssp holds, by name without `.ssd`, SystemStructure first.
    pub fn variants(path: &Path) -> Result<Vec<String>, Error> {
        let unpacked = unpack(path, &Budget::new())?;
        Ok(ssd_names(unpacked.path()))
    }

    /// Loads `path`; `variant` names one of an .ssp's SSDs (its file name
    /// without `.ssd`), by default SystemStructure.ssd.
    pub fn load_variant(path: &Path, variant: Option<&str>, logging_on: bool, logging: Logging) -> Result<System, Error> {
        let what = path.display().to_string();
        let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let budget = Budget::new();
        if variant.is_some() && extension != "ssp" {
            return Err(Error::new(format!("{what}: a variant names one of the SSDs of an .ssp; this is not one")));
        }
        match extension.as_str() {
            "fmu" => {
                let fmu = Arc::new(Fmu::open(path, &budget)?);
                let name = fmu.identifier().to_string();
                let experiment = fmu.description.default_experiment.clone();
                let spec = SystemSpec {
                    name: name.clone(),
                    components: vec![ComponentSpec { name, source: path.to_path_buf(), parameters: vec![] }],
                    start_time: experiment.as_ref().and_then(|d| d.start_time),
                    stop_time: experiment.as_ref().and_then(|d| d.stop_time),
                    step: experiment.as_ref().and_then(|d| d.step_size),
                    ..Default::default()
                };
                Self::build(spec, HashMap::from([(path.to_path_buf(), fmu)]), &budget, logging_on, logging.clone())
            }
            "ssp" => {
                let unpacked = unpack(path, &budget)?;
                let name = variant.unwrap_or("SystemStructure");
                let names = ssd_names(unpacked.path());
                if !names.iter().any(|n| n == name) {
                    return Err(Error::new(format!(
                        "{what} has no {name}.ssd; its system structures are {}",
                        if names.is_empty() { "none".to_string() } else { names.join(", ") }
                    )));
                }
                let xml = std::fs::read_to_string(unpacked.path().join(format!("{name}.ssd")))
                    .map_err(|e| Error::new(format!("{what}: cannot read {name}.ssd: {e}")))?;
                let spec = SystemSpec::from_ssd(&xml, unpacked.path(), &what)?;
                let source = Source { dir: unpacked.path().to_path_buf(), ssd: xml, files: spec.files.clone() };
                let mut system = Self::build(spec, HashMap::new(), &budget, logging_on, logging)?;
                system.source = Some(source);
                system._unpacked = Some(unpacked);
                Ok(system)
            }
            "ssd" => {
                let xml = std::fs::read_to_string(path).map_err(|e| Error::new(format!("cannot read {what}: {e}")))?;
                let base = path.parent().unwrap_or(Path::new("."));
                let spec = SystemSpec::from_ssd(&xml, base, &what)?;
                let source = Source { dir: base.to_path_buf(), ssd: xml, files: spec.files.clone() };
                let mut system = Self::build(spec, HashMap::new(), &budget, logging_on, logging)?;
                system.source = Some(source);
                Ok(system)
            }
            _ => Err(Error::new(format!("{what}: expected a .ssp, .ssd or .fmu file"))),
        }
    }

    /// Opens each FMU once (instances of one file share its library),
    /// instantiates every component, resolves the connections and bindings.
    fn build(
        spec: SystemSpec,
        mut fmus: HashMap<std::path::PathBuf, Arc<Fmu>>,
        budget: &Budget,
        logging_on: bool,
        logging: Logging,
    ) -> Result<System, Error> {
        let mut components = Vec::with_capacity(spec.components.len());
        let clock = Arc::new(CallClock::new(spec.components.len())?);
        for c in &spec.components {
            let fmu = match fmus.get(&c.source) {
                Some(f) => f.clone(),
                None => {
                    if !c.source.exists() {
                        return Err(Error::new(format!(
                            "component \"{}\": its source {} does not exist",
                            c.name,
                            c.source.display()
                        )));
                    }
                    let f = Arc::new(Fmu::open(&c.source, budget)?);
                    fmus.insert(c.source.clone(), f.clone());
                    f
                }
            };
            let outputs: Vec<Output> = fmu
                .description
                .with_causality("output")
                .map(|v| Output {
                    name: v.name.clone(),
                    vr: v.value_reference,
                    kind: v.kind(),
                    unit: v.unit().map(str::to_string),
                })
                .collect();
            let real_outputs = outputs.iter().all(|o| o.kind == Kind::Real).then(|| outputs.iter().map(|o| o.vr).collect());
            let mut instance = Instance::new(fmu, &c.name, logging_on, logging.clone())?;
            instance.watch(clock.clone(), components.len());
            components.push(Component { name: c.name.clone(), instance, outputs, real_outputs });
        }
        let mut system = System {
            name: spec.name.clone(),
            components,
            links: vec![],
            plan: Default::default(),
            plans_into: vec![],
            order: vec![],
            bindings: vec![],
            mappings: vec![],
            system_inputs: vec![],
            system_outputs: vec![],
            system_links: vec![],
            defaults: Defaults { start: spec.start_time, stop: spec.stop_time, step: spec.step, scheme: spec.scheme },
            allow_nonfinite: false.into(),
            clock,
            source: None,
            _unpacked: None,
        };
        let mut parameter_targets: Vec<(String, usize, String)> = Vec::new();
        for conn in &spec.connections {
            let ((se, sc), (ee, ec)) = (&conn.from, &conn.to);
            if se.is_empty() || ee.is_empty() {
                system.connect_system(&spec, conn, &mut parameter_targets)?;
                continue;
            }
            let text = format!("connection {se}.{sc} -> {ee}.{ec}");
            let from =
                system.index(se).ok_or_else(|| Error::new(format!("{text}: connection from unknown component \"{se}\"")))?;
            let to = system.index(ee).ok_or_else(|| Error::new(format!("{text}: connection to unknown component \"{ee}\"")))?;
            let out = system.variable(from, sc)?;
            let inp = system.variable(to, ec)?;
            if out.causality() != "output" {
                return Err(Error::new(format!("{text}: {se}.{sc} is not an output")));
            }
            if inp.causality() != "input" {
                return Err(Error::new(format!("{text}: {ee}.{ec} is not an input")));
            }
            if out.kind() == Kind::String || inp.kind() == Kind::String {
                return Err(Error::new(format!("{text}: String connections are not supported (only Real, Integer and Boolean)")));
            }
            if let Some((factor, offset)) = conn.linear {
                if out.kind() != Kind::Real || inp.kind() != Kind::Real {
                    return Err(Error::new(format!("{text}: a LinearTransformation needs a Real output and a Real input")));
                }
                if !(factor.is_finite() && offset.is_finite()) {
                    return Err(Error::new(format!(
                        "{text}: LinearTransformation factor {factor} and offset {offset} must be finite"
                    )));
                }
            }
            let mapping = match &conn.mapping {
                None => None,
                Some(m) => {
                    let (wanted, name) = match m {
                        crate::spec::Mapping::Boolean(_) => (Kind::Boolean, "BooleanMappingTransformation"),
                        crate::spec::Mapping::Integer(_) => (Kind::Integer, "IntegerMappingTransformation"),
                        crate::spec::Mapping::Enumeration(_) => (Kind::Integer, "EnumerationMappingTransformation"),
                    };
                    if out.kind() != wanted || inp.kind() != wanted {
                        let (article, values) = match m {
                            crate::spec::Mapping::Enumeration(_) => ("an", "Enumeration"),
                            _ => ("a", wanted.as_str()),
                        };
                        return Err(Error::new(format!(
                            "{text}: {article} {name} maps {values} values, but the output is {} and the input {}",
                            out.kind().as_str(),
                            inp.kind().as_str()
                        )));
                    }
                    match m {
                        crate::spec::Mapping::Enumeration(by_name) => {
                            let items = |k: usize, v: &ScalarVariable, end: &str| {
                                let md = &system.components[k].instance.fmu.description;
                                md.items(v).map(<[_]>::to_vec).ok_or_else(|| {
                                    Error::new(format!("{text}: an {name} needs Enumeration variables with a declared type; the {end} is not one"))
                                })
                            };
                            let (from_items, to_items) = (items(from, out, "output")?, items(to, inp, "input")?);
                            Some(
                                enumeration_entries(by_name, &from_items, &to_items)
                                    .map_err(|e| Error::new(format!("{text}: {e}")))?,
                            )
                        }
                        numbers => numbers.entries(),
                    }
                }
            };
            let units = if conn.suppress_unit_conversion || out.kind() != Kind::Real {
                None
            } else {
                system.unit_conversion(from, out, to, inp).map_err(|e| Error::new(format!("{text}: {e}")))?
            };
            let linear = match (units, conn.linear) {
                (None, linear) => linear,
                // SSP: the units are converted before the LinearTransformation.
                (Some((a, b)), None) => Some((a, b)),
                (Some((a, b)), Some((factor, offset))) => Some((factor * a, factor * b + offset)),
            };
            let (from_vr, from_kind, to_vr, to_kind) = (out.value_reference, out.kind(), inp.value_reference, inp.kind());
            let mapping = mapping.map(|entries| {
                system.mappings.push(entries);
                system.mappings.len() - 1
            });
            let link = Link { from, from_vr, from_kind, to, to_vr, to_kind, linear, mapping };
            if system.links.iter().any(|l| l.to == to && l.to_vr == link.to_vr) {
                return Err(Error::new(format!("{text}: {ee}.{ec} is already fed by another connection")));
            }
            system.links.push(link);
        }
        if system.defaults.step.is_none() {
            system.defaults.step = system
                .components
                .iter()
                .filter_map(|c| c.instance.fmu.description.default_experiment.as_ref().and_then(|d| d.step_size))
                .reduce(f64::min);
        }
        for (k, c) in spec.components.iter().enumerate() {
            for p in &c.parameters {
                let declared = system.variable(k, &p.name).map_err(|e| Error::new(format!("{}: {e}", p.origin)))?.kind();
                if declared != p.kind {
                    return Err(Error::new(format!(
                        "{}: parameter {}.{} is bound as {} but the FMU declares it {}",
                        p.origin,
                        c.name,
                        p.name,
                        p.kind.as_str(),
                        declared.as_str()
                    )));
                }
                let text = system.in_variable_unit(k, p).map_err(|e| Error::new(format!("{}: {e}", p.origin)))?;
                let binding = system
                    .binding(&format!("{}.{}", c.name, p.name), &text)
                    .map_err(|e| Error::new(format!("{}: {e}", p.origin)))?;
                system.bindings.push(binding);
            }
        }
        for p in &spec.connector_bindings {
            let targets: Vec<&(String, usize, String)> = parameter_targets.iter().filter(|(c, _, _)| *c == p.name).collect();
            if targets.is_empty() {
                return Err(Error::new(format!("{}: the system's parameter {} is connected to nothing", p.origin, p.name)));
            }
            for (_, k, var) in targets {
                let name = format!("{}.{var}", system.components[*k].name);
                let binding =
                    system.binding(&name, &p.text).map_err(|e| Error::new(format!("{}: {} -> {name}: {e}", p.origin, p.name)))?;
                system.bindings.push(binding);
            }
        }
        system.plan = RefCell::new(Plan::new(&system.links));
        system.plans_into =
            (0..system.components.len()).map(|k| RefCell::new(Plan::new(system.links.iter().filter(|l| l.to == k)))).collect();
        system.order = system.graph_order();
        Ok(system)
    }

    /// The component and variable of `component.variable`, by the longest
    /// component name (nested systems' components have dotted names).
    pub fn split<'q>(&self, qualified: &'q str) -> Option<(usize, &'q str)> {
        let (component, variable) = crate::spec::owner_of(self.components.iter().map(|c| c.name.as_str()), qualified)?;
        Some((self.index(component)?, variable))
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.components.iter().position(|c| c.name == name)
    }

    fn variable(&self, k: usize, name: &str) -> Result<&ScalarVariable, Error> {
        let c = &self.components[k];
        c.instance.fmu.description.variable(name).ok_or_else(|| {
            Error::new(format!("component \"{}\" ({}) has no variable \"{name}\"", c.name, c.instance.fmu.path.display()))
        })
    }

    fn component_names(&self) -> String {
        self.components.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
    }

    /// A parameter value `component.variable` = `text`, parsed and range-checked
    /// against the variable's declaration: the one rule for system bindings and `--param`.
    pub fn binding(&self, target: &str, text: &str) -> Result<Binding, Error> {
        if !target.contains('.') {
            return Err(Error::new(format!("\"{target}\": expected component.variable")));
        }
        let Some((k, var)) = self.split(target) else {
            let component = target.split_once('.').map_or(target, |(c, _)| c);
            return Err(Error::new(format!("no component \"{component}\"; the components are {}", self.component_names())));
        };
        let component = self.components[k].name.as_str();
        let md = &self.components[k].instance.fmu.description;
        let parameters: Vec<&str> = md.with_causality("parameter").map(|v| v.name.as_str()).collect();
        let Some(v) = md.variable(var) else {
            return Err(Error::new(format!(
                "\"{component}\" has no variable \"{var}\"; its parameters are {}",
                parameters.join(", ")
            )));
        };
        if !v.is_parameter() {
            let hint = if v.causality() == "input" { " (feed an unconnected input with --input)" } else { "" };
            return Err(Error::new(format!(
                "\"{component}.{var}\" has causality {}, so it is not a parameter{hint}; its parameters are {}",
                v.causality(),
                parameters.join(", ")
            )));
        }
        let (min, max) = v.bounds();
        let value = match md.items(v) {
            Some(items) => enumeration_value(text, items),
            None => Value::parse(text, v.kind(), min, max),
        }
        .map_err(|e| Error::new(format!("\"{text}\" is not a valid {} value for {component}.{var}: {e}", v.kind().as_str())))?;
        Ok(Binding { component: k, name: target.to_string(), vr: v.value_reference, value })
    }

    /// Every connection as ("from.output", "to.input", its LinearTransformation's factor and offset).
    pub fn connections(&self) -> Vec<ConnectionView> {
        let name = |k: usize, vr: u32, causality: &str| {
            let c = &self.components[k];
            let v = c.instance.fmu.description.with_causality(causality).find(|v| v.value_reference == vr);
            format!("{}.{}", c.name, v.map_or("?", |v| v.name.as_str()))
        };
        self.links
            .iter()
            .map(|l| ConnectionView {
                from: name(l.from, l.from_vr, "output"),
                to: name(l.to, l.to_vr, "input"),
                linear: l.linear,
                mapping: l.mapping.map(|m| self.mappings[m].clone()),
            })
            .chain(self.system_links.iter().map(|(from, to)| ConnectionView {
                from: from.clone(),
                to: to.clone(),
                linear: None,
                mapping: None,
            }))
            .collect()
    }

    /// Inputs that no connection feeds, as "component.variable".
    pub fn free_inputs(&self) -> Vec<String> {
        let mut free: Vec<String> = self.system_inputs.iter().map(|(name, _)| name.clone()).collect();
        for (k, c) in self.components.iter().enumerate() {
            for v in c.instance.fmu.description.with_causality("input") {
                let fed = self.links.iter().any(|l| l.to == k && l.to_vr == v.value_reference)
                    || self
                        .system_inputs
                        .iter()
                        .any(|(_, ports)| ports.contains(&InputPort { component: k, vr: v.value_reference }));
                if !fed {
                    free.push(format!("{}.{}", c.name, v.name));
                }
            }
        }
        free
    }

    /// The system's input connectors and the component inputs each feeds.
    pub fn system_inputs(&self) -> &[(String, Vec<InputPort>)] {
        &self.system_inputs
    }

    /// The inputs one name feeds: a system input connector's component
    /// inputs, or one unconnected Real input `component.variable`.
    pub fn free_input(&self, name: &str) -> Result<Vec<InputPort>, Error> {
        if let Some((_, ports)) = self.system_inputs.iter().find(|(n, _)| n == name) {
            return Ok(ports.clone());
        }
        let free = self.free_inputs();
        if !free.iter().any(|f| f == name) {
            return Err(Error::new(format!(
                "\"{name}\" is not an unconnected input; the unconnected inputs are {}",
                free.join(", ")
            )));
        }
        let (k, v) = self.split(name).expect("a free input names its component");
        let var = self.variable(k, v)?;
        if var.kind() != Kind::Real {
            return Err(Error::new(format!("\"{name}\" is not a Real input")));
        }
        Ok(vec![InputPort { component: k, vr: var.value_reference }])
    }

    pub fn set_input(&self, port: InputPort, value: f64) -> Result<(), CallError> {
        self.components[port.component].instance.set_real(&[port.vr], &[value])
    }

    /// Propagates every connection, measuring the largest relative change of an input.
    fn propagate_measured(&self) -> Result<f64, CallError> {
        let mut values = Vec::with_capacity(self.links.len());
        for l in &self.links {
            values.push(self.delivered(l, self.components[l.from].instance.get_number(l.from_vr, l.from_kind)?));
        }
        let mut change: f64 = 0.0;
        for (l, value) in self.links.iter().zip(values) {
            let old = self.components[l.to].instance.get_number(l.to_vr, l.to_kind).unwrap_or(f64::NAN);
            if old != value {
                let scale = value.abs().max(old.abs()).max(1e-300);
                change = change.max(if old.is_finite() { (value - old).abs() / scale } else { f64::INFINITY });
            }
            self.components[l.to].instance.set_number(l.to_vr, l.to_kind, value)?;
        }
        Ok(change)
    }

    /// The plan's connections, batched: reads all sources first, then sets.
    fn run_plan(&self, plan: &mut Plan) -> Result<(), CallError> {
        let Plan { reads, writes, values, write_buffer, others, other_values } = plan;
        let check = !self.allow_nonfinite.get();
        for Read { component, vrs, start } in reads.iter() {
            let out = &mut values[*start..*start + vrs.len()];
            self.components[*component].instance.get_real(vrs, out)?;
            if check && !out.iter().all(|v| v.is_finite()) {
                let k = out.iter().position(|v| !v.is_finite()).expect("one is not finite");
                return Err(self.nonfinite(*component, vrs[k], out[k]));
            }
        }
        other_values.clear();
        for l in others.iter() {
            other_values.push(self.components[l.from].instance.get_number(l.from_vr, l.from_kind)?);
        }
        for Write { component, vrs, sources, linear } in writes.iter() {
            let input = &mut write_buffer[..vrs.len()];
            if linear.is_empty() {
                for (x, &slot) in input.iter_mut().zip(sources) {
                    *x = values[slot];
                }
            } else {
                for ((x, &slot), &l) in input.iter_mut().zip(sources).zip(linear) {
                    *x = transformed(l, values[slot]);
                }
            }
            self.components[*component].instance.set_real(vrs, input)?;
        }
        for (l, value) in others.iter().zip(other_values.iter()) {
            self.components[l.to].instance.set_number(l.to_vr, l.to_kind, self.delivered(l, *value))?;
        }
        Ok(())
    }

    /// The error for an output that came back NaN or infinite with fmi2OK.
    #[cold]
    fn nonfinite(&self, component: usize, vr: u32, value: f64) -> CallError {
        let c = &self.components[component];
        let name =
            c.outputs.iter().find(|o| o.vr == vr).map_or_else(|| format!("value reference {vr}"), |o| format!("\"{}\"", o.name));
        CallError {
            instance: c.name.clone(),
            function: "fmi2GetReal",
            status: fmi2_sys::Status::Ok.raw(),
            message: Some(format!("{value} for output {name}; --allow-nonfinite lets a run go on with such values")),
        }
    }

    /// A bound Real's text in its variable's unit: converted from the unit
    /// the parameter set gives (defined there or by the FMU), unchanged when
    /// it gives none or the variable has none.
    fn in_variable_unit(&self, k: usize, p: &crate::spec::ParameterSpec) -> Result<String, String> {
        let Some((unit, defined)) = &p.unit else { return Ok(p.text.clone()) };
        let md = &self.components[k].instance.fmu.description;
        let Some(target) = md.variable(&p.name).and_then(|v| v.unit()) else { return Ok(p.text.clone()) };
        if target == unit {
            return Ok(p.text.clone());
        }
        let from = defined.or_else(|| md.base_unit(unit));
        let to = md.base_unit(target);
        let at = format!("parameter {} = {} {unit}", p.name, p.text);
        let (Some(from), Some(to)) = (from, to) else {
            return Err(format!("{at}: the variable is in {target} and no BaseUnit defines both units to convert"));
        };
        let (factor, offset) =
            from.conversion_to(&to).ok_or_else(|| format!("{at}: {unit} and {target} measure different quantities"))?;
        let value: f64 = p.text.trim().parse().map_err(|_| format!("{at}: \"{}\" is not a number", p.text))?;
        Ok((factor * value + offset).to_string())
    }

    /// A connection at one of the system's connectors: an input connector
    /// feeds component inputs, a parameter connector component parameters
    /// (collected in `parameters`), an output connector takes a component
    /// output. Transformations there are not supported.
    fn connect_system(
        &mut self,
        spec: &SystemSpec,
        conn: &crate::spec::ConnectionSpec,
        parameters: &mut Vec<(String, usize, String)>,
    ) -> Result<(), Error> {
        let ((se, sc), (ee, ec)) = (&conn.from, &conn.to);
        let shown = |e: &str, c: &str| if e.is_empty() { c.to_string() } else { format!("{e}.{c}") };
        let text = format!("connection {} -> {}", shown(se, sc), shown(ee, ec));
        if conn.linear.is_some() || conn.mapping.is_some() {
            return Err(Error::new(format!("{text}: transformations at system connectors are not supported")));
        }
        let component = |name: &str| self.index(name).ok_or_else(|| Error::new(format!("{text}: no component \"{name}\"")));
        if se.is_empty() {
            let k = component(ee)?;
            let v = self.variable(k, ec)?;
            let kind = spec.connectors.iter().find(|(n, _)| n == sc).map(|(_, kind)| kind.as_str()).unwrap_or("");
            match (kind, v.causality()) {
                ("input", "input") if v.kind() == Kind::Real => {
                    let port = InputPort { component: k, vr: v.value_reference };
                    if self.system_inputs.iter().any(|(_, ports)| ports.contains(&port)) {
                        return Err(Error::new(format!("{text}: {ee}.{ec} is already fed by another connection")));
                    }
                    match self.system_inputs.iter_mut().find(|(n, _)| n == sc) {
                        Some((_, ports)) => ports.push(port),
                        None => self.system_inputs.push((sc.clone(), vec![port])),
                    }
                }
                ("input", "input") => {
                    return Err(Error::new(format!(
                        "{text}: system inputs feed Real inputs only; {ee}.{ec} is {}",
                        v.kind().as_str()
                    )))
                }
                ("parameter", "parameter") => parameters.push((sc.clone(), k, ec.clone())),
                (kind, causality) => {
                    return Err(Error::new(format!(
                        "{text}: the system's {kind} {sc} cannot feed {ee}.{ec} (causality {causality})"
                    )))
                }
            }
        } else {
            let k = component(se)?;
            let v = self.variable(k, sc)?;
            if v.causality() != "output" {
                return Err(Error::new(format!("{text}: {se}.{sc} is not an output")));
            }
            let at = self.outputs().iter().position(|(name, _)| *name == format!("{se}.{sc}")).expect("an output is sampled");
            if self.system_outputs.iter().any(|(n, _, _)| n == ec) {
                return Err(Error::new(format!("{text}: the system's output {ec} is already fed by another connection")));
            }
            self.system_outputs.push((ec.clone(), v.unit().map(str::to_string), at));
        }
        self.system_links.push((shown(se, sc), shown(ee, ec)));
        Ok(())
    }

    /// What link `l` delivers for an output `value`: mapped, or transformed.
    fn delivered(&self, l: &Link, value: f64) -> f64 {
        match l.mapping {
            Some(m) => self.mappings[m].iter().find(|(source, _)| *source == value).map_or(value, |&(_, target)| target),
            None => transformed(l.linear, value),
        }
    }

    /// The (factor, offset) that converts `out`'s unit into `inp`'s: none
    /// when they are the same or either has none (SSP lets unitless Reals
    /// connect); an error when the units differ and their SI definitions
    /// are missing or measure different quantities.
    fn unit_conversion(
        &self,
        from: usize,
        out: &ScalarVariable,
        to: usize,
        inp: &ScalarVariable,
    ) -> Result<Option<(f64, f64)>, String> {
        let (Some(a), Some(b)) = (out.unit(), inp.unit()) else { return Ok(None) };
        if a == b {
            return Ok(None);
        }
        let hint = "set suppressUnitConversion=\"true\" on the connection to pass the value as it is";
        let (from_md, to_md) = (&self.components[from].instance.fmu.description, &self.components[to].instance.fmu.description);
        let (Some(ua), Some(ub)) = (from_md.base_unit(a), to_md.base_unit(b)) else {
            return Err(format!("the units {a} and {b} differ, and their FMUs give no BaseUnit to convert between them; {hint}"));
        };
        match ua.conversion_to(&ub) {
            Some((factor, offset)) if factor == 1.0 && offset == 0.0 => Ok(None),
            Some(conversion) => Ok(Some(conversion)),
            None => Err(format!("the units {a} and {b} measure different quantities; {hint}")),
        }
    }

    /// Notes every call on `clock` from now on: one a parent process made
    /// before forking this one, to read what its child is running.
    pub fn watch_on(&mut self, clock: Arc<CallClock>) {
        for (k, c) in self.components.iter_mut().enumerate() {
            c.instance.watch(clock.clone(), k);
        }
        self.clock = clock;
    }

    /// Every instance back to the state right after instantiation
    /// (fmi2Reset), to run the system again without loading it again.
    pub fn reset(&self) -> Result<(), CallError> {
        self.components.iter().try_for_each(|c| c.instance.reset())
    }

    /// Instantiation to initialized: the system's bindings, then `extra`
    /// (later ones win), then Initialization Mode with `inputs` set, then
    /// outputs propagated to inputs until they stop changing.
    pub fn initialize(&self, start: f64, extra: &[Binding], inputs: &[(InputPort, f64)]) -> Result<(), Error> {
        let call = |e: CallError| Error::new(format!("initialization: {e}"));
        for c in &self.components {
            c.instance.setup_experiment(start).map_err(call)?;
        }
        for b in self.bindings.iter().chain(extra) {
            self.components[b.component]
                .instance
                .set(b.vr, &b.value)
                .map_err(|e| Error::new(format!("parameter {} = {}: {e}", b.name, b.value)))?;
        }
        for c in &self.components {
            c.instance.enter_initialization_mode().map_err(call)?;
        }
        for (port, value) in inputs {
            self.set_input(*port, *value).map_err(call)?;
        }
        let mut converged = self.links.is_empty();
        for _ in 0..INIT_ROUNDS {
            if self.propagate_measured().map_err(call)? == 0.0 {
                converged = true;
                break;
            }
        }
        if !converged {
            eprintln!("warning: outputs still changed after {INIT_ROUNDS} rounds of propagation in initialization");
        }
        for c in &self.components {
            c.instance.exit_initialization_mode().map_err(call)?;
        }
        Ok(())
    }

    /// Components in the order of the connection graph (sources first;
    /// cycles keep the system's order).
    fn graph_order(&self) -> Vec<usize> {
        let n = self.components.len();
        let mut indegree = vec![0usize; n];
        for l in &self.links {
            if l.from != l.to {
                indegree[l.to] += 1;
            }
        }
        let mut order = Vec::with_capacity(n);
        let mut done = vec![false; n];
        while order.len() < n {
            let next =
                (0..n).find(|&k| !done[k] && indegree[k] == 0).or_else(|| (0..n).find(|&k| !done[k])).expect("one is left");
            done[next] = true;
            order.push(next);
            for l in self.links.iter().filter(|l| l.from == next && !done[l.to]) {
                indegree[l.to] = indegree[l.to].saturating_sub(1);
            }
        }
        order
    }

    /// One communication step of every instance from t over h. Every
    /// instance steps, even after one ends the simulation, so that the
    /// results are of one time; the first that ended it is returned.
    pub fn step(&self, t: f64, h: f64, scheme: Scheme, team: Option<&mut Team>) -> Result<Option<usize>, CallError> {
        let mut ended = None;
        let mut note = |c: usize, step: Step| {
            if step == Step::Terminated {
                ended.get_or_insert(c);
            }
        };
        match (scheme, team) {
            (Scheme::Jacobi, Some(team)) => {
                self.run_plan(&mut self.plan.borrow_mut())?;
                team.step(t, h, |c, result| {
                    note(c, result?);
                    Ok(())
                })?;
            }
            (Scheme::Jacobi, None) => {
                // Every input from the outputs of the last point, then every step.
                self.run_plan(&mut self.plan.borrow_mut())?;
                for (c, component) in self.components.iter().enumerate() {
                    note(c, component.instance.do_step(t, h)?);
                }
            }
            (Scheme::GaussSeidel, _) => {
                for &c in &self.order {
                    self.run_plan(&mut self.plans_into[c].borrow_mut())?;
                    note(c, self.components[c].instance.do_step(t, h)?);
                }
            }
        }
        Ok(ended)
    }

    /// fmi2Terminate on every instance, at the end of a completed run.
    pub fn terminate(&self) {
        for c in &self.components {
            let _ = c.instance.terminate();
        }
    }

    /// Every output's value now, in [`System::outputs`] order; a NaN or
    /// infinity is an error unless allowed.
    pub fn sample(&self, row: &mut Vec<f64>) -> Result<(), CallError> {
        row.clear();
        for (k, c) in self.components.iter().enumerate() {
            let start = row.len();
            match &c.real_outputs {
                Some(vrs) => {
                    let start = row.len();
                    row.resize(start + vrs.len(), 0.0);
                    c.instance.get_real(vrs, &mut row[start..])?;
                }
                None => {
                    for o in &c.outputs {
                        row.push(c.instance.get_number(o.vr, o.kind)?);
                    }
                }
            }
            if !self.allow_nonfinite.get() {
                if let Some(i) = row[start..].iter().position(|v| !v.is_finite()) {
                    return Err(self.nonfinite(k, c.outputs[i].vr, row[start + i]));
                }
            }
        }
        for &(_, _, at) in &self.system_outputs {
            row.push(row[at]);
        }
        Ok(())
    }

    /// Every output as (`component.variable`, unit), in sampling order.
    pub fn outputs(&self) -> Vec<(String, Option<String>)> {
        self.components
            .iter()
            .flat_map(|c| c.outputs.iter().map(move |o| (format!("{}.{}", c.name, o.name), o.unit.clone())))
            .chain(self.system_outputs.iter().map(|(name, unit, _)| (name.clone(), unit.clone())))
            .collect()
    }

    /// Whether every FMU accepts a step of another size (for the last one).
    pub fn variable_steps(&self) -> bool {
        self.components
            .iter()
            .all(|c| c.instance.fmu.description.co_simulation.as_ref().and_then(|cs| cs.can_handle_variable_step) == Some(true))
    }

    /// The first component whose FMU declares
    /// canBeInstantiatedOnlyOncePerProcess, if one does.
    pub fn once_per_process_component(&self) -> Option<&Component> {
        self.components.iter().find(|c| crate::instance::once_per_process(&c.instance.fmu))
    }

    /// The instances, for a parallel team.
    pub fn instances(&self) -> Vec<&Instance> {
        self.components.iter().map(|c| &c.instance).collect()
    }
}
