//! A system of FMU instances: loaded from an `.ssp`, an `.ssd` or a single
//! `.fmu`, parameterized, initialized by propagating outputs to inputs, and
//! stepped with a fixed communication step, Jacobi or Gauss-Seidel.
//!
//! Jacobi (the default) gives every instance the outputs of the last
//! communication point, then steps them all: the right scheme for
//! transmission-line (TLM) coupling, which the tubes' lag compensation
//! assumes. Gauss-Seidel steps instances in the order of the connection
//! graph, each seeing the outputs its predecessors just computed; use it
//! for signal chains without such compensation (and set the tubes'
//! `lag_compensation = false` if it is used on the rig).

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use crate::fmu::{unpack, Fmu, ScalarVariable, Unpacked, VarType};
use crate::input::InputTable;
use crate::instance::{CallError, Instance, Step};
use crate::parallel::Team;
use crate::ssp::{parse_ssd, Ssd};
use crate::Error;

/// Most rounds of output-to-input propagation during initialization.
const INIT_ROUNDS: usize = 100;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    Jacobi,
    GaussSeidel,
}

pub struct Component {
    pub name: String,
    pub instance: Instance,
    /// Every output of the FMU, in modelDescription order: (name, vr, type).
    pub outputs: Vec<(String, u32, VarType)>,
    /// Their value references when all are Real, to read them in one call.
    real_outputs: Option<Vec<u32>>,
}

#[derive(Debug, Clone, Copy)]
struct Link {
    from: usize,
    from_vr: u32,
    from_type: VarType,
    to: usize,
    to_vr: u32,
    to_type: VarType,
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
    /// Threads for Jacobi's doSteps (see [`crate::parallel`]); 1 is serial.
    threads: std::cell::Cell<usize>,
    bindings: Vec<(usize, String, String)>,
    pub default_start: Option<f64>,
    pub default_stop: Option<f64>,
    pub default_step: Option<f64>,
    /// Unpacked .ssp, kept while the FMUs are in use.
    _unpacked: Option<Unpacked>,
}

#[derive(Default)]
struct Plan {
    /// Per source component: the value references to read, and where each
    /// value goes in `values`.
    reads: Vec<(usize, Vec<u32>, Vec<usize>)>,
    /// Per target component: the value references to set and which
    /// `values` slot feeds each.
    writes: Vec<(usize, Vec<u32>, Vec<usize>)>,
    values: Vec<f64>,
    read_buffer: Vec<f64>,
    write_buffer: Vec<f64>,
    /// Links that are not Real, propagated one by one, and their values.
    others: Vec<Link>,
    other_values: Vec<f64>,
}

impl Plan {
    fn new<'a>(links: impl IntoIterator<Item = &'a Link>) -> Plan {
        let mut plan = Plan::default();
        let mut slot = 0;
        for l in links {
            if l.from_type != VarType::Real || l.to_type != VarType::Real {
                plan.others.push(*l);
                continue;
            }
            match plan.reads.iter_mut().find(|r| r.0 == l.from) {
                Some(r) => {
                    r.1.push(l.from_vr);
                    r.2.push(slot);
                }
                None => plan.reads.push((l.from, vec![l.from_vr], vec![slot])),
            }
            match plan.writes.iter_mut().find(|w| w.0 == l.to) {
                Some(w) => {
                    w.1.push(l.to_vr);
                    w.2.push(slot);
                }
                None => plan.writes.push((l.to, vec![l.to_vr], vec![slot])),
            }
            slot += 1;
        }
        plan.values = vec![0.0; slot];
        plan.read_buffer = vec![0.0; slot];
        plan.write_buffer = vec![0.0; slot];
        plan.other_values = Vec::with_capacity(plan.others.len());
        plan
    }
}

/// How a run ended.
#[derive(Debug)]
pub enum Ended {
    Completed,
    /// An FMU ended the simulation (fmi2Discard with fmi2Terminated).
    TerminatedBy { instance: String, time: f64 },
    Failed { time: f64, error: CallError },
}

fn variable<'a>(fmu: &'a Fmu, component: &str, name: &str) -> Result<&'a ScalarVariable, Error> {
    fmu.description.variable(name).ok_or_else(|| {
        Error::new(format!("component \"{component}\" ({}) has no variable \"{name}\"", fmu.path.display()))
    })
}

impl System {
    /// Loads `path`: an .ssp package, a bare .ssd, or one .fmu.
    pub fn load(path: &Path, logging_on: bool, echo_from: i32) -> Result<System, Error> {
        let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match extension.as_str() {
            "fmu" => {
                let fmu = Rc::new(Fmu::open(path)?);
                let name = fmu.identifier().to_string();
                let step = fmu.description.default_experiment.as_ref().and_then(|d| d.step_size);
                let start = fmu.description.default_experiment.as_ref().and_then(|d| d.start_time);
                let stop = fmu.description.default_experiment.as_ref().and_then(|d| d.stop_time);
                let component = Self::component(fmu, &name, logging_on, echo_from)?;
                Ok(System {
                    name: name.clone(),
                    components: vec![component],
                    links: vec![],
                    plan: Default::default(),
                    plans_into: vec![Default::default()],
                    threads: 1.into(),
                    bindings: vec![],
                    default_start: start,
                    default_stop: stop,
                    default_step: step,
                    _unpacked: None,
                })
            }
            "ssp" => {
                let unpacked = unpack(path)?;
                let ssd_path = unpacked.path().join("SystemStructure.ssd");
                let xml = std::fs::read_to_string(&ssd_path)
                    .map_err(|_| Error::new(format!("{} has no SystemStructure.ssd", path.display())))?;
                let ssd = parse_ssd(&xml, unpacked.path(), &path.display().to_string())?;
                let base = unpacked.path().to_path_buf();
                let mut system = Self::from_ssd(ssd, &base, logging_on, echo_from)?;
                system._unpacked = Some(unpacked);
                Ok(system)
            }
            "ssd" => {
                let xml = std::fs::read_to_string(path).map_err(|e| Error::new(format!("cannot read {}: {e}", path.display())))?;
                let base = path.parent().map(PathBuf::from).unwrap_or_default();
                let ssd = parse_ssd(&xml, &base, &path.display().to_string())?;
                Self::from_ssd(ssd, &base, logging_on, echo_from)
            }
            _ => Err(Error::new(format!("{}: expected a .ssp, .ssd or .fmu file", path.display()))),
        }
    }

    fn component(fmu: Rc<Fmu>, name: &str, logging_on: bool, echo_from: i32) -> Result<Component, Error> {
        let outputs: Vec<_> = fmu
            .description
            .with_causality("output")
            .map(|v| (v.name.clone(), v.value_reference, v.var_type()))
            .collect();
        let real_outputs = outputs.iter().all(|o| o.2 == VarType::Real).then(|| outputs.iter().map(|o| o.1).collect());
        let instance = Instance::new(fmu, name, logging_on, echo_from)?;
        Ok(Component { name: name.to_string(), instance, outputs, real_outputs })
    }

    fn from_ssd(ssd: Ssd, base: &Path, logging_on: bool, echo_from: i32) -> Result<System, Error> {
        // One loaded library per FMU file, shared by its instances.
        let mut fmus: HashMap<String, Rc<Fmu>> = HashMap::new();
        let mut components = Vec::new();
        let mut bindings = Vec::new();
        for c in &ssd.components {
            let fmu = match fmus.get(&c.source) {
                Some(f) => f.clone(),
                None => {
                    let source = base.join(&c.source);
                    if !source.exists() {
                        return Err(Error::new(format!("component \"{}\": its source {} does not exist", c.name, c.source)));
                    }
                    let f = Rc::new(Fmu::open(&source)?);
                    fmus.insert(c.source.clone(), f.clone());
                    f
                }
            };
            for (var, value) in &c.parameters {
                bindings.push((components.len(), var.clone(), value.clone()));
            }
            components.push(Self::component(fmu, &c.name, logging_on, echo_from)?);
        }
        let index = |name: &str| components.iter().position(|c: &Component| c.name == name);
        let mut links = Vec::new();
        for (se, sc, ee, ec) in &ssd.connections {
            let from = index(se).ok_or_else(|| Error::new(format!("connection from unknown component \"{se}\"")))?;
            let to = index(ee).ok_or_else(|| Error::new(format!("connection to unknown component \"{ee}\"")))?;
            let out = variable(&components[from].instance.fmu, se, sc)?;
            let inp = variable(&components[to].instance.fmu, ee, ec)?;
            if out.causality() != "output" {
                return Err(Error::new(format!("connection {se}.{sc} -> {ee}.{ec}: {se}.{sc} is not an output")));
            }
            if inp.causality() != "input" {
                return Err(Error::new(format!("connection {se}.{sc} -> {ee}.{ec}: {ee}.{ec} is not an input")));
            }
            if out.var_type() == VarType::String || inp.var_type() == VarType::String {
                return Err(Error::new(format!(
                    "connection {se}.{sc} -> {ee}.{ec}: String connections are not supported (only Real, Integer and Boolean)"
                )));
            }
            links.push(Link {
                from,
                from_vr: out.value_reference,
                from_type: out.var_type(),
                to,
                to_vr: inp.value_reference,
                to_type: inp.var_type(),
            });
        }
        let default_step = ssd.step.or_else(|| {
            components
                .iter()
                .filter_map(|c| c.instance.fmu.description.default_experiment.as_ref().and_then(|d| d.step_size))
                .reduce(f64::min)
        });
        let plan = RefCell::new(Plan::new(&links));
        let plans_into = (0..components.len()).map(|k| RefCell::new(Plan::new(links.iter().filter(|l| l.to == k)))).collect();
        Ok(System {
            name: ssd.name,
            components,
            links,
            plan,
            plans_into,
            threads: 1.into(),
            bindings,
            default_start: ssd.start_time,
            default_stop: ssd.stop_time,
            default_step,
            _unpacked: None,
        })
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.components.iter().position(|c| c.name == name)
    }

    /// Checks `component.variable=value` overrides before any run.
    pub fn check_parameter(&self, text: &str) -> Result<(usize, String, String), Error> {
        let (target, value) = text
            .split_once('=')
            .ok_or_else(|| Error::new(format!("--param \"{text}\": expected component.variable=value")))?;
        let (component, var) = target
            .split_once('.')
            .ok_or_else(|| Error::new(format!("--param \"{text}\": expected component.variable=value")))?;
        let names: Vec<&str> = self.components.iter().map(|c| c.name.as_str()).collect();
        let Some(k) = self.index(component) else {
            return Err(Error::new(format!("--param \"{text}\": no component \"{component}\"; the components are {}", names.join(", "))));
        };
        let md = &self.components[k].instance.fmu.description;
        let parameters: Vec<&str> = md.with_causality("parameter").map(|v| v.name.as_str()).collect();
        let Some(v) = md.variable(var) else {
            return Err(Error::new(format!(
                "--param \"{text}\": \"{component}\" has no variable \"{var}\"; its parameters are {}",
                parameters.join(", ")
            )));
        };
        if !v.is_parameter() {
            return Err(Error::new(format!(
                "--param \"{text}\": \"{component}.{var}\" has causality {}, so it is not a parameter; its parameters are {}",
                v.causality(),
                parameters.join(", ")
            )));
        }
        let valid = match v.var_type() {
            VarType::Real => value.trim().parse::<f64>().map(|x| x.is_finite()).unwrap_or(false),
            VarType::Integer => value.trim().parse::<i32>().is_ok(),
            VarType::Boolean => matches!(value.trim(), "true" | "false" | "0" | "1"),
            VarType::String => true,
        };
        if !valid {
            return Err(Error::new(format!("--param \"{text}\": \"{value}\" is not a valid {:?} value", v.var_type())));
        }
        Ok((k, var.to_string(), value.trim().to_string()))
    }

    /// Inputs that no connection feeds, as "component.variable".
    pub fn free_inputs(&self) -> Vec<String> {
        let mut free = Vec::new();
        for (k, c) in self.components.iter().enumerate() {
            for v in c.instance.fmu.description.with_causality("input") {
                if !self.links.iter().any(|l| l.to == k && l.to_vr == v.value_reference) {
                    free.push(format!("{}.{}", c.name, v.name));
                }
            }
        }
        free
    }

    fn set_parameter(&self, k: usize, var: &str, value: &str) -> Result<(), Error> {
        let c = &self.components[k];
        let v = variable(&c.instance.fmu, &c.name, var)?;
        c.instance.set_text(v.value_reference, v.var_type(), value).map_err(|e| Error::new(e.to_string()))
    }

    /// Propagates the connections into `only` (or all): every source value
    /// is read before any input is set, as Jacobi requires. With `measure`,
    /// returns the largest relative change of an input.
    fn propagate(&self, only: Option<usize>, measure: bool) -> Result<f64, CallError> {
        if !measure {
            let plan = match only {
                None => &self.plan,
                Some(k) => &self.plans_into[k],
            };
            return self.run_plan(&mut plan.borrow_mut());
        }
        let links: Vec<&Link> = self.links.iter().filter(|l| only.is_none_or(|k| l.to == k)).collect();
        let mut values = Vec::with_capacity(links.len());
        for l in &links {
            values.push(self.components[l.from].instance.get_value(l.from_vr, l.from_type)?);
        }
        let mut change: f64 = 0.0;
        for (l, value) in links.iter().zip(values) {
            if measure {
                let old = self.components[l.to].instance.get_value(l.to_vr, l.to_type).unwrap_or(f64::NAN);
                if old != value {
                    let scale = value.abs().max(old.abs()).max(1e-300);
                    change = change.max(if old.is_finite() { (value - old).abs() / scale } else { f64::INFINITY });
                }
            }
            self.set_link_input(l, value)?;
        }
        Ok(change)
    }

    /// The plan's connections, batched: reads all sources first, then sets.
    fn run_plan(&self, plan: &mut Plan) -> Result<f64, CallError> {
        let Plan { reads, writes, values, read_buffer, write_buffer, others, other_values } = plan;
        for (component, vrs, slots) in reads.iter() {
            let out = &mut read_buffer[..vrs.len()];
            self.components[*component].instance.get_real(vrs, out)?;
            for (slot, v) in slots.iter().zip(out.iter()) {
                values[*slot] = *v;
            }
        }
        other_values.clear();
        for l in others.iter() {
            other_values.push(self.components[l.from].instance.get_value(l.from_vr, l.from_type)?);
        }
        for (component, vrs, slots) in writes.iter() {
            let input = &mut write_buffer[..vrs.len()];
            for (x, slot) in input.iter_mut().zip(slots) {
                *x = values[*slot];
            }
            self.components[*component].instance.set_real(vrs, input)?;
        }
        for (l, value) in others.iter().zip(other_values.iter()) {
            self.set_link_input(l, *value)?;
        }
        Ok(0.0)
    }

    /// Sets a connection's input through the setter of its type.
    fn set_link_input(&self, l: &Link, value: f64) -> Result<(), CallError> {
        self.components[l.to].instance.set_value(l.to_vr, l.to_type, value)
    }

    /// Sets the free inputs fed from the input table at time t.
    fn apply_inputs(&self, inputs: &[(usize, u32, usize)], table: Option<&InputTable>, t: f64) -> Result<(), CallError> {
        let Some(table) = table else { return Ok(()) };
        for &(k, vr, column) in inputs {
            self.components[k].instance.set_real(&[vr], &[table.value(column, t)])?;
        }
        Ok(())
    }

    /// Resolves the input table's columns to free inputs.
    pub fn bind_inputs(&self, table: &InputTable) -> Result<Vec<(usize, u32, usize)>, Error> {
        let free = self.free_inputs();
        let mut bound = Vec::new();
        for (column, name) in table.names.iter().enumerate() {
            if !free.contains(name) {
                return Err(Error::new(format!(
                    "--input column \"{name}\" is not an unconnected input; the unconnected inputs are {}",
                    free.join(", ")
                )));
            }
            let (c, v) = name.split_once('.').unwrap();
            let k = self.index(c).unwrap();
            let var = variable(&self.components[k].instance.fmu, c, v)?;
            if var.var_type() != VarType::Real {
                return Err(Error::new(format!("--input column \"{name}\" is not a Real input")));
            }
            bound.push((k, var.value_reference, column));
        }
        Ok(bound)
    }

    /// Every instance back to the state right after instantiation
    /// (fmi2Reset), to run the system again without loading it again.
    pub fn reset(&self) -> Result<(), CallError> {
        self.components.iter().try_for_each(|c| c.instance.reset())
    }

    /// Instantiation to initialized: parameters, then Initialization Mode,
    /// then outputs propagated to inputs until they stop changing.
    pub fn initialize(
        &self,
        start: f64,
        overrides: &[(usize, String, String)],
        inputs: &[(usize, u32, usize)],
        table: Option<&InputTable>,
    ) -> Result<(), Error> {
        let call = |e: CallError| Error::new(format!("initialization: {e}"));
        for c in &self.components {
            c.instance.setup_experiment(start).map_err(call)?;
        }
        for (k, var, value) in self.bindings.iter().chain(overrides) {
            self.set_parameter(*k, var, value)
                .map_err(|e| Error::new(format!("parameter {}.{var} = {value}: {e}", self.components[*k].name)))?;
        }
        for c in &self.components {
            c.instance.enter_initialization_mode().map_err(call)?;
        }
        self.apply_inputs(inputs, table, start).map_err(call)?;
        let mut converged = self.links.is_empty();
        for _ in 0..INIT_ROUNDS {
            if self.propagate(None, true).map_err(call)? == 0.0 {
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
    fn gauss_seidel_order(&self) -> Vec<usize> {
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
            let next = (0..n).find(|&k| !done[k] && indegree[k] == 0).or_else(|| (0..n).find(|&k| !done[k])).unwrap();
            done[next] = true;
            order.push(next);
            for l in self.links.iter().filter(|l| l.from == next && !done[l.to]) {
                indegree[l.to] = indegree[l.to].saturating_sub(1);
            }
        }
        order
    }

    /// Every output's value now, in `columns()` order.
    pub fn sample(&self, row: &mut Vec<f64>) -> Result<(), CallError> {
        row.clear();
        for c in &self.components {
            match &c.real_outputs {
                Some(vrs) => {
                    let start = row.len();
                    row.resize(start + vrs.len(), 0.0);
                    c.instance.get_real(vrs, &mut row[start..])?;
                }
                None => {
                    for (_, vr, ty) in &c.outputs {
                        row.push(c.instance.get_value(*vr, *ty)?);
                    }
                }
            }
        }
        Ok(())
    }

    pub fn columns(&self) -> Vec<String> {
        self.components.iter().flat_map(|c| c.outputs.iter().map(move |(n, _, _)| format!("{}.{n}", c.name))).collect()
    }

    /// Whether every FMU accepts a step of another size (for the last one).
    pub fn variable_steps(&self) -> bool {
        self.components.iter().all(|c| {
            c.instance.fmu.description.co_simulation.as_ref().and_then(|cs| cs.can_handle_variable_step) == Some(true)
        })
    }

    /// Steps the instances of a Jacobi step on this many threads (opt-in;
    /// 1, the default, is serial). The results are bitwise the same.
    pub fn set_threads(&self, threads: usize) {
        self.threads.set(threads.max(1));
    }

    /// Runs from `start` to `stop` in steps of h; the last step is shorter
    /// when h does not divide the span. `record(t)` is called once at the
    /// start and after each step.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &self,
        start: f64,
        h: f64,
        stop: f64,
        scheme: Scheme,
        inputs: &[(usize, u32, usize)],
        table: Option<&InputTable>,
        mut record: impl FnMut(f64, &System) -> Result<(), CallError>,
    ) -> Ended {
        if let Err(error) = record(start, self) {
            return Ended::Failed { time: start, error };
        }
        let order: Vec<usize> = match scheme {
            Scheme::Jacobi => (0..self.components.len()).collect(),
            Scheme::GaussSeidel => self.gauss_seidel_order(),
        };
        let threads = self.threads.get();
        if scheme == Scheme::Jacobi && threads > 1 {
            let board = Team::board(&self.components);
            return std::thread::scope(|scope| {
                let mut team = Team::start(scope, &board, threads);
                self.run_steps(start, h, stop, inputs, table, record, |t, h, ended| {
                    self.propagate(None, false)?;
                    team.step(t, h, |c, result| self.note_step(c, result?, ended))
                })
            });
        }
        self.run_steps(start, h, stop, inputs, table, record, |t, h, ended| {
            if scheme == Scheme::Jacobi {
                // Every input from the outputs of the last point, then every step.
                self.propagate(None, false)?;
            }
            for &c in &order {
                if scheme == Scheme::GaussSeidel {
                    self.propagate(Some(c), false)?;
                }
                self.note_step(c, self.components[c].instance.do_step(t, h)?, ended)?;
            }
            Ok(())
        })
    }

    /// Keeps the first instance that ends the simulation.
    fn note_step(&self, c: usize, step: Step, ended: &mut Option<String>) -> Result<(), CallError> {
        if step == Step::Terminated {
            ended.get_or_insert_with(|| self.components[c].name.clone());
        }
        Ok(())
    }

    /// The stepping loop around `step_all(t, h, ended)`, which steps every
    /// instance (each one, even after one ends the run, so the last row is
    /// of one time) and names in `ended` an instance that ended it.
    #[allow(clippy::too_many_arguments)]
    fn run_steps(
        &self,
        start: f64,
        h: f64,
        stop: f64,
        inputs: &[(usize, u32, usize)],
        table: Option<&InputTable>,
        mut record: impl FnMut(f64, &System) -> Result<(), CallError>,
        mut step_all: impl FnMut(f64, f64, &mut Option<String>) -> Result<(), CallError>,
    ) -> Ended {
        let steps = ((stop - start) / h - 1e-9).ceil().max(0.0) as u64;
        for k in 0..steps {
            let t = start + k as f64 * h;
            let t_next = (start + (k + 1) as f64 * h).min(stop);
            let h = t_next - t;
            let mut ended = None;
            let result = self.apply_inputs(inputs, table, t).and_then(|()| step_all(t, h, &mut ended)).map(|()| ended);
            match result {
                Ok(None) => {
                    if let Err(error) = record(t_next, self) {
                        return Ended::Failed { time: t_next, error };
                    }
                }
                Ok(Some(instance)) => {
                    let _ = record(t_next, self);
                    return Ended::TerminatedBy { instance, time: t_next };
                }
                Err(error) => return Ended::Failed { time: t, error },
            }
        }
        for c in &self.components {
            let _ = c.instance.terminate();
        }
        Ended::Completed
    }
}
