//! A system packed as one FMI 2.0 Co-Simulation FMU. Its binary is this
//! crate's cdylib: the engine (`master`) inside a [`Model`] of the export
//! framework. At fmi2Instantiate it loads `resources/SystemStructure.ssd`
//! and the FMUs it names, and builds its variable table from theirs:
//!
//! - every inner parameter as `component.variable`, with its type, unit,
//!   variability, range and start (the system's bound value where it binds
//!   one); inner calculated parameters as calculated parameters;
//! - every inner output as an output; every inner input that no connection
//!   feeds as an input;
//! - `master.step` (the inner communication step) and `master.gauss_seidel`.
//!
//! fmi2ExitInitializationMode runs the engine's initialization fixed point.
//! fmi2DoStep(t, h) takes inner steps on the grid t0 + k·master.step up to
//! t + h; an end within 1e-9·step of a grid point snaps to it, else the last
//! inner step is shorter (every inner FMU must allow variable steps). The
//! FMU state holds every inner state. Inner messages reach the importer's
//! logger with the instance name in front.

use std::borrow::Cow;
use std::path::Path;
use std::sync::{Arc, Mutex};

use fmi2_export::variables::{Causality, Field, Kind as FieldKind, Start, Variability};
use fmi2_export::{Category, Context, DefaultExperiment, Model, ModelInfo, Range, Slots, StepEnd, Variable};
use master::fmu::ScalarVariable;
use master::instance::Relayed;
use master::spec::Scheme;
use master::system::{Binding, InputPort, System};
use master::value::{Kind, Value};
use serde::{Deserialize, Serialize};

/// The file a packed FMU's system description has in its resources.
pub const SYSTEM_FILE: &str = "SystemStructure.ssd";
/// The component name the packed FMU keeps for its own parameters.
pub const OWN: &str = "master";

/// Where a table entry's value comes from or goes to.
#[derive(Debug, Clone, Copy)]
enum Role {
    Step,
    GaussSeidel,
    Parameter {
        component: usize,
        vr: u32,
        tunable: bool,
    },
    Calculated {
        component: usize,
        vr: u32,
        kind: Kind,
    },
    Output {
        column: usize,
    },
    /// An input of the packed FMU: the inner inputs `ports[first..end]` it feeds.
    Input {
        first: usize,
        end: usize,
    },
}

/// The values behind the table (Field::Slot entries).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
struct Store {
    reals: Vec<f64>,
    integers: Vec<i32>,
    booleans: Vec<bool>,
    strings: Vec<String>,
}

impl Store {
    fn push(&mut self, value: &Value) -> (FieldKind, usize) {
        match value {
            Value::Real(x) => (FieldKind::Real, push(&mut self.reals, *x)),
            Value::Integer(i) => (FieldKind::Integer, push(&mut self.integers, *i)),
            Value::Boolean(b) => (FieldKind::Boolean, push(&mut self.booleans, *b)),
            Value::String(s) => (FieldKind::String, push(&mut self.strings, s.clone())),
        }
    }

    fn get(&self, (kind, k): (FieldKind, usize)) -> Value {
        match kind {
            FieldKind::Real => Value::Real(self.reals[k]),
            FieldKind::Integer => Value::Integer(self.integers[k]),
            FieldKind::Boolean => Value::Boolean(self.booleans[k]),
            FieldKind::String => Value::String(self.strings[k].clone()),
        }
    }

    /// Stores a number read from an inner FMU in a slot of its kind.
    fn put_number(&mut self, (kind, k): (FieldKind, usize), x: f64) {
        match kind {
            FieldKind::Real => self.reals[k] = x,
            FieldKind::Integer => self.integers[k] = x as i32,
            FieldKind::Boolean => self.booleans[k] = x != 0.0,
            FieldKind::String => {}
        }
    }
}

fn push<T>(v: &mut Vec<T>, x: T) -> usize {
    v.push(x);
    v.len() - 1
}

pub struct PackedSystem {
    info: ModelInfo,
    table: Vec<Variable<PackedSystem>>,
    roles: Vec<Role>,
    /// Table positions by what each step does with them.
    inputs: Vec<usize>,
    /// The inner inputs the packed inputs feed (a system input connector feeds several).
    ports: Vec<InputPort>,
    tunables: Vec<usize>,
    outputs: Vec<usize>,
    /// Each table entry's slot.
    slots: Vec<(FieldKind, usize)>,
    start: Store,
    store: Store,
    /// Tunable parameters as last handed to the inner FMUs.
    applied: Vec<(usize, Value)>,
    system: System,
    relay: Arc<Mutex<Vec<Relayed>>>,
    row: Vec<f64>,
    t0: f64,
    /// Inner communication points taken on the grid, and the inner time.
    k: u64,
    inner_time: f64,
    inner_ready: bool,
}

/// A C identifier from a system name, for the modelIdentifier.
pub fn identifier(name: &str) -> String {
    let mut id: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    if id.is_empty() || id.starts_with(|c: char| c.is_ascii_digit()) {
        id.insert(0, '_');
    }
    id
}

fn variability(v: &ScalarVariable) -> Variability {
    match v.variability.as_deref() {
        Some("fixed") => Variability::Fixed,
        Some("tunable") => Variability::Tunable,
        Some("discrete") => Variability::Discrete,
        _ if v.causality() == "parameter" || v.causality() == "calculatedParameter" => Variability::Fixed,
        _ => Variability::Continuous,
    }
}

fn range(v: &ScalarVariable) -> Range {
    match v.bounds() {
        (Some(lo), Some(hi)) => Range::Between(lo, hi),
        (Some(0.0), None) => Range::NonNegative,
        _ => Range::Any,
    }
}

fn start_of(v: &ScalarVariable) -> Value {
    let text = v.start().unwrap_or("");
    Value::parse(text, v.kind(), None, None).unwrap_or(match v.kind() {
        Kind::Real => Value::Real(0.0),
        Kind::Integer => Value::Integer(0),
        Kind::Boolean => Value::Boolean(false),
        Kind::String => Value::String(text.to_string()),
    })
}

fn start_field(value: &Value) -> Start {
    match value {
        Value::Real(x) => Start::Real(*x),
        Value::Integer(i) => Start::Integer(*i),
        Value::Boolean(b) => Start::Boolean(*b),
        Value::String(s) => Start::String(Cow::Owned(s.clone())),
    }
}

impl PackedSystem {
    /// Loads a system and builds the packed FMU's table from it.
    pub fn load(ssd: &Path, logging_on: bool) -> Result<PackedSystem, String> {
        let relay = Arc::new(Mutex::new(Vec::new()));
        let system = System::load_relaying(ssd, logging_on, relay.clone()).map_err(|e| e.to_string())?;
        if system.index(OWN).is_some() {
            return Err(format!("a component is named \"{OWN}\", the name the packed FMU keeps for its own parameters"));
        }
        let mut table = Vec::new();
        let mut roles = Vec::new();
        let mut slots = Vec::new();
        let mut store = Store::default();
        let step = system.defaults.step.ok_or("the system names no communication step (neither its annotation nor its FMUs)")?;
        let mut add = |table: &mut Vec<Variable<PackedSystem>>, var: Variable<PackedSystem>, role: Role, slot| {
            table.push(var);
            roles.push(role);
            slots.push(slot);
        };
        let slot = store.push(&Value::Real(step));
        let mut own =
            Variable::owned(format!("{OWN}.step"), Field::Slot(slot.0, slot.1), Causality::Parameter, Variability::Fixed)
                .unit("s")
                .describe("The inner communication step: inner points lie on t0 + k*step")
                .range(Range::Positive);
        own.start = Some(Start::Real(step));
        add(&mut table, own, Role::Step, slot);
        let gauss_seidel = system.defaults.scheme == Some(Scheme::GaussSeidel);
        let slot = store.push(&Value::Boolean(gauss_seidel));
        let mut own =
            Variable::owned(format!("{OWN}.gauss_seidel"), Field::Slot(slot.0, slot.1), Causality::Parameter, Variability::Fixed)
                .describe("Step the inner FMUs in the order of the connection graph instead of Jacobi");
        own.start = Some(Start::Boolean(gauss_seidel));
        add(&mut table, own, Role::GaussSeidel, slot);

        let mut ports: Vec<InputPort> = Vec::new();
        let outputs = system.outputs();
        let free = system.free_inputs();
        let mut column = 0;
        for (c, component) in system.components.iter().enumerate() {
            for v in &component.instance.fmu.description.model_variables.variables {
                let name = format!("{}.{}", component.name, v.name);
                let role = match v.causality() {
                    "parameter" => {
                        Role::Parameter { component: c, vr: v.value_reference, tunable: variability(v) == Variability::Tunable }
                    }
                    "calculatedParameter" => Role::Calculated { component: c, vr: v.value_reference, kind: v.kind() },
                    "output" => {
                        debug_assert_eq!(outputs[column].0, name);
                        column += 1;
                        Role::Output { column: column - 1 }
                    }
                    "input" if free.contains(&name) => {
                        let first = ports.len();
                        ports.extend(system.free_input(&name).map_err(|e| e.to_string())?);
                        Role::Input { first, end: ports.len() }
                    }
                    _ => continue,
                };
                let causality = match role {
                    Role::Parameter { .. } => Causality::Parameter,
                    Role::Calculated { .. } => Causality::CalculatedParameter,
                    Role::Output { .. } => Causality::Output,
                    _ => Causality::Input,
                };
                let bound =
                    system.bindings.iter().find(|b| b.component == c && b.vr == v.value_reference).map(|b| b.value.clone());
                let value = bound.unwrap_or_else(|| start_of(v));
                let slot = store.push(&value);
                let mut var = Variable::owned(name, Field::Slot(slot.0, slot.1), causality, variability(v));
                var.unit = v.unit().map(|u| Cow::Owned(u.to_string()));
                var.description = Cow::Owned(v.description.clone().unwrap_or_default());
                if matches!(causality, Causality::Parameter | Causality::Input) {
                    var.start = Some(start_field(&value));
                    var.range = range(v);
                }
                if causality == Causality::Output {
                    // Outputs change only in fmi2DoStep: no direct feedthrough.
                    var.initial_dependencies = None;
                }
                add(&mut table, var, role, slot);
            }
        }
        // The system's own input connectors (each feeds its component inputs,
        // starting from the first one's start) and output connectors.
        for (name, fed) in system.system_inputs() {
            let (c, vr) = (fed[0].component, fed[0].vr);
            let v = system.components[c]
                .instance
                .fmu
                .description
                .model_variables
                .variables
                .iter()
                .find(|v| v.value_reference == vr && v.causality() == "input");
            let value = v.map_or(Value::Real(0.0), start_of);
            let slot = store.push(&value);
            let mut var = Variable::owned(name.clone(), Field::Slot(slot.0, slot.1), Causality::Input, Variability::Continuous);
            var.unit = v.and_then(|v| v.unit()).map(|u| Cow::Owned(u.to_string()));
            var.description = Cow::Owned(format!("The system's input connector {name}"));
            var.start = Some(start_field(&value));
            let first = ports.len();
            ports.extend(fed.iter().copied());
            add(&mut table, var, Role::Input { first, end: ports.len() }, slot);
        }
        for (k, (name, unit)) in outputs.iter().enumerate().skip(column) {
            let slot = store.push(&Value::Real(0.0));
            let mut var = Variable::owned(name.clone(), Field::Slot(slot.0, slot.1), Causality::Output, Variability::Continuous);
            var.unit = unit.clone().map(Cow::Owned);
            var.description = Cow::Owned(format!("The system's output connector {name}"));
            var.initial_dependencies = None;
            add(&mut table, var, Role::Output { column: k }, slot);
        }
        let cs = |f: fn(&master::fmu::CoSimulation) -> Option<bool>| {
            system.components.iter().all(|c| c.instance.fmu.description.co_simulation.as_ref().and_then(f) == Some(true))
        };
        let info = ModelInfo {
            identifier: Cow::Owned(identifier(&system.name)),
            description: Cow::Owned(format!(
                "The system {} packed as one FMU: {} instances coupled by the fmimaster engine",
                system.name,
                system.components.len()
            )),
            version: Cow::Borrowed(env!("CARGO_PKG_VERSION")),
            default_experiment: DefaultExperiment {
                start_time: system.defaults.start.unwrap_or(0.0),
                stop_time: system.defaults.stop.unwrap_or(1.0),
                step_size: step,
            },
            state_layout: 1,
            can_handle_variable_step: true,
            can_get_and_set_state: cs(|c| c.can_get_and_set_state) && cs(|c| c.can_serialize_state),
            // Two instances of the packed FMU would be two of each inner one.
            once_per_process: system.once_per_process_component().is_some(),
        };
        let row = Vec::with_capacity(outputs.len());
        let having = |keep: fn(&Role) -> bool| (0..roles.len()).filter(|&k| keep(&roles[k])).collect::<Vec<_>>();
        let inputs = having(|r| matches!(r, Role::Input { .. }));
        let tunables = having(|r| matches!(r, Role::Parameter { tunable: true, .. }));
        let outputs_at = having(|r| matches!(r, Role::Output { .. }));
        Ok(PackedSystem {
            info,
            table,
            inputs,
            ports,
            tunables,
            outputs: outputs_at,
            roles,
            slots,
            start: store.clone(),
            store,
            applied: Vec::new(),
            system,
            relay,
            row,
            t0: 0.0,
            k: 0,
            inner_time: 0.0,
            inner_ready: false,
        })
    }

    /// The inner messages since the last call, relayed with their instance.
    fn relay(&self, ctx: &mut Context) {
        let messages = std::mem::take(&mut *self.relay.lock().unwrap_or_else(|e| e.into_inner()));
        for m in messages {
            let category = match m.status {
                0 => Category::Events,
                1 => Category::Warning,
                2 => Category::Discard,
                3 => Category::Error,
                _ => Category::Fatal,
            };
            ctx.log(category, &format!("[{}] {}: {}", m.instance, m.category, m.message));
        }
    }

    fn step_size(&self) -> f64 {
        let k = self.roles.iter().position(|r| matches!(r, Role::Step)).expect("the table has master.step");
        self.store.reals[self.slots[k].1]
    }

    fn scheme(&self) -> Scheme {
        let k = self.roles.iter().position(|r| matches!(r, Role::GaussSeidel)).expect("the table has master.gauss_seidel");
        if self.store.booleans[self.slots[k].1] {
            Scheme::GaussSeidel
        } else {
            Scheme::Jacobi
        }
    }

    /// Reads the inner outputs (and calculated parameters) into the store.
    fn read_back(&mut self, calculated: bool) -> Result<(), String> {
        self.system.sample(&mut self.row).map_err(|e| e.to_string())?;
        for &k in &self.outputs {
            if let Role::Output { column } = self.roles[k] {
                self.store.put_number(self.slots[k], self.row[column]);
            }
        }
        if calculated {
            for (k, role) in self.roles.iter().enumerate() {
                if let Role::Calculated { component, vr, kind } = *role {
                    let x = self.system.components[component].instance.get_number(vr, kind).map_err(|e| e.to_string())?;
                    self.store.put_number(self.slots[k], x);
                }
            }
        }
        Ok(())
    }

    /// Hands the inputs, and tunable parameters that changed, to the inner FMUs.
    fn hand_in(&mut self) -> Result<(), String> {
        for &k in &self.inputs {
            if let Role::Input { first, end } = self.roles[k] {
                for &port in &self.ports[first..end] {
                    self.system.set_input(port, self.store.reals[self.slots[k].1]).map_err(|e| e.to_string())?;
                }
            }
        }
        for &k in &self.tunables {
            if let Role::Parameter { component, vr, .. } = self.roles[k] {
                let value = self.store.get(self.slots[k]);
                if !self.applied.iter().any(|(j, v)| *j == k && *v == value) {
                    self.system.components[component].instance.set(vr, &value).map_err(|e| e.to_string())?;
                    self.applied.retain(|(j, _)| *j != k);
                    self.applied.push((k, value));
                }
            }
        }
        Ok(())
    }

    fn inner_step(&mut self, end: f64, scheme: Scheme) -> Result<Option<usize>, String> {
        // The inner step as given, as the master's run passes it; only a shorter one differs.
        let (step, gap) = (self.step_size(), end - self.inner_time);
        let h = if gap < step * (1.0 - 1e-9) { gap } else { step };
        self.hand_in()?;
        let ended = self.system.step(self.inner_time, h, scheme, None).map_err(|e| e.to_string())?;
        self.inner_time = end;
        Ok(ended)
    }
}

impl Model for PackedSystem {
    fn instantiate(ctx: &mut Context) -> Result<Self, String> {
        let resources = ctx.resources.ok_or("no fmuResourceLocation: the packed system's FMUs are in its resources")?;
        let model = PackedSystem::load(&resources.join(SYSTEM_FILE), false);
        if let Ok(m) = &model {
            m.relay(ctx);
        }
        model
    }

    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn variables(&self) -> &[Variable<Self>] {
        &self.table
    }

    fn slots(&mut self) -> Slots<'_> {
        Slots {
            reals: &mut self.store.reals,
            integers: &mut self.store.integers,
            booleans: &mut self.store.booleans,
            strings: &mut self.store.strings,
        }
    }

    /// Each parameter's own range is the framework's; the inner FMUs check
    /// theirs when the system initializes.
    fn check_parameters(&self) -> Result<(), String> {
        Ok(())
    }

    fn initialize(&mut self, ctx: &mut Context) -> Result<(), String> {
        if self.inner_ready {
            self.system.reset().map_err(|e| e.to_string())?;
        }
        let mut bindings = Vec::new();
        let mut inputs = Vec::new();
        for (k, role) in self.roles.iter().enumerate() {
            match *role {
                Role::Parameter { component, vr, .. } => bindings.push(Binding {
                    component,
                    name: self.table[k].name.to_string(),
                    vr,
                    value: self.store.get(self.slots[k]),
                }),
                Role::Input { first, end } => {
                    inputs.extend(self.ports[first..end].iter().map(|&port| (port, self.store.reals[self.slots[k].1])))
                }
                _ => {}
            }
        }
        self.t0 = ctx.time;
        self.k = 0;
        self.inner_time = ctx.time;
        let initialized = self.system.initialize(ctx.time, &bindings, &inputs).map_err(|e| e.to_string());
        self.inner_ready = true;
        self.relay(ctx);
        initialized?;
        self.applied.clear();
        self.read_back(true)
    }

    fn do_step(&mut self, t: f64, h: f64, ctx: &mut Context) -> Result<StepEnd, String> {
        let step = self.step_size();
        let scheme = self.scheme();
        let target = t + h;
        let snap = 1e-9 * step;
        let mut ended = None;
        while ended.is_none() && self.inner_time < target - snap {
            let grid = self.t0 + (self.k + 1) as f64 * step;
            let (end, on_grid) = if (grid - target).abs() <= snap || grid < target { (grid, true) } else { (target, false) };
            if !on_grid && !self.system.variable_steps() {
                return Err(format!(
                    "a step to {target} ends off the inner grid of {OWN}.step = {step}, and not every inner FMU can take a shorter step"
                ));
            }
            let stepped = self.inner_step(end, scheme);
            self.relay(ctx);
            ended = stepped?;
            if on_grid {
                self.k += 1;
            }
        }
        self.read_back(false)?;
        self.relay(ctx);
        Ok(match ended {
            Some(c) => StepEnd::Terminate(format!("{} ended the simulation", self.system.components[c].name)),
            None => StepEnd::Continue,
        })
    }

    fn reset(&mut self, _ctx: &mut Context) -> Result<(), String> {
        self.system.reset().map_err(|e| e.to_string())?;
        self.store = self.start.clone();
        self.inner_ready = false;
        self.applied.clear();
        Ok(())
    }

    fn terminate(&mut self, ctx: &mut Context) -> Result<(), String> {
        self.system.terminate();
        self.relay(ctx);
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), String> {
        let inner = self
            .system
            .components
            .iter()
            .map(|c| c.instance.save_state().map_err(|e| e.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        let state = (self.k, self.inner_time, self.t0, self.inner_ready, &self.store, inner);
        bincode::serialize_into(out, &state).map_err(|e| e.to_string())
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        use bincode::Options;
        type Saved = (u64, f64, f64, bool, Store, Vec<Vec<u8>>);
        let (k, inner_time, t0, inner_ready, store, inner): Saved = bincode::DefaultOptions::new()
            .with_fixint_encoding()
            .with_limit(bytes.len() as u64)
            .deserialize(bytes)
            .map_err(|e| format!("the packed system's state is corrupt: {e}"))?;
        let shapes = |s: &Store| (s.reals.len(), s.integers.len(), s.booleans.len(), s.strings.len());
        if inner.len() != self.system.components.len() || shapes(&store) != shapes(&self.store) || !inner_time.is_finite() {
            return Err("the state is of another system".into());
        }
        // Every inner state is read before any is set, so a refused one changes nothing.
        let mut read = Vec::with_capacity(inner.len());
        for (c, bytes) in self.system.components.iter().zip(&inner) {
            match c.instance.read_state(bytes) {
                Ok(state) => read.push(state),
                Err(e) => {
                    for (c, state) in self.system.components.iter().zip(read) {
                        let _ = c.instance.take_state(state, false);
                    }
                    return Err(e.to_string());
                }
            }
        }
        for (c, state) in self.system.components.iter().zip(read) {
            c.instance.take_state(state, true).map_err(|e| e.to_string())?;
        }
        (self.k, self.inner_time, self.t0, self.inner_ready, self.store) = (k, inner_time, t0, inner_ready, store);
        self.applied.clear();
        Ok(())
    }
}

fmi2_export::export_fmu!(crate::PackedSystem);
