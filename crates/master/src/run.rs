//! A run of a system: its options and bound inputs in one [`Run`], made
//! once from what the user and the system say, then executed with
//! observers watching.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::input::InputTable;
use crate::observer::{Column, Ended, Flow, Observer};
use crate::parallel::Team;
use crate::spec::Scheme;
use crate::system::{Binding, InputPort, System};
use crate::Error;

/// What a user may say about a run; everything left `None` comes from the system.
#[derive(Debug, Clone, Default)]
pub struct Settings {
    pub stop_time: Option<f64>,
    pub step: Option<f64>,
    pub scheme: Option<Scheme>,
    /// Threads for the doSteps of a Jacobi step; 1 (or 0) is serial.
    pub threads: usize,
    /// `component.variable` = text, set after the system's own bindings.
    pub parameters: Vec<(String, String)>,
    /// A CSV feeding unconnected inputs.
    pub input: Option<PathBuf>,
    /// Let NaN and infinite outputs go on into inputs and results.
    pub allow_nonfinite: bool,
    /// End the process, keeping the rows so far, when one doStep takes longer.
    pub step_timeout: Option<Duration>,
}

/// Unconnected inputs fed from a table, interpolated in time.
pub struct BoundInputs {
    table: InputTable,
    /// Each port and its table column.
    ports: Vec<(InputPort, usize)>,
}

impl BoundInputs {
    fn at(&self, t: f64) -> impl Iterator<Item = (InputPort, f64)> + '_ {
        self.ports.iter().map(move |&(port, column)| (port, self.table.value(column, t)))
    }
}

pub struct Run {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
    pub scheme: Scheme,
    pub threads: usize,
    pub parameters: Vec<Binding>,
    pub inputs: Option<BoundInputs>,
    pub allow_nonfinite: bool,
    pub step_timeout: Option<Duration>,
}

/// What a finished run reports.
#[derive(Debug)]
pub struct Report {
    pub simulated: f64,
    pub wall: f64,
    pub steps: u64,
    pub ended: Ended,
}

impl Run {
    /// Resolves the settings against the system: parameters parsed and
    /// checked, inputs bound, times and step validated.
    pub fn new(system: &System, settings: &Settings) -> Result<Run, Error> {
        let parameters = settings
            .parameters
            .iter()
            .map(|(target, text)| {
                system.binding(target, text).map_err(|e| {
                    if e.0.contains(target.as_str()) {
                        e
                    } else {
                        Error::new(format!("{target} = {text}: {e}"))
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let inputs = match &settings.input {
            None => None,
            Some(path) => {
                let table = InputTable::read(path)?;
                let ports = table
                    .names
                    .iter()
                    .enumerate()
                    .map(|(column, name)| {
                        system
                            .free_input(name)
                            .map_err(|e| Error::new(format!("--input column: {e}")))
                            .map(|ports| ports.into_iter().map(move |p| (p, column)))
                    })
                    .collect::<Result<Vec<_>, _>>()?
                    .into_iter()
                    .flatten()
                    .collect();
                Some(BoundInputs { table, ports })
            }
        };
        let d = &system.defaults;
        let start = d.start.unwrap_or(0.0);
        let stop = settings.stop_time.or(d.stop).unwrap_or(start + 1.0);
        let h = settings
            .step
            .or(d.step)
            .ok_or_else(|| Error::new("no communication step: give --step (neither the system nor its FMUs name one)"))?;
        let valid = h.is_finite() && h > 0.0 && stop.is_finite() && start.is_finite() && stop > start;
        if !valid {
            return Err(Error::new(format!(
                "need a finite positive step and a finite stop time after {start}; got step {h}, stop {stop}"
            )));
        }
        if h > stop - start {
            return Err(Error::new(format!("the step {h} is longer than the run from {start} to {stop}: it would take no step")));
        }
        if let Some(limit) = settings.step_timeout {
            if limit.is_zero() {
                return Err(Error::new("--step-timeout must be positive"));
            }
        }
        let whole = ((stop - start) / h + 1e-9).floor();
        let stop = if start + whole * h < stop - 1e-9 * h && !system.variable_steps() {
            let end = start + whole * h;
            eprintln!(
                "warning: an FMU cannot take a shorter last step, so the run ends at {end}, the last full step before {stop}"
            );
            end
        } else {
            stop
        };
        let scheme = settings.scheme.or(d.scheme).unwrap_or(Scheme::Jacobi);
        let threads = settings.threads.max(1);
        if scheme == Scheme::GaussSeidel && threads > 1 {
            return Err(Error::new("--threads needs the Jacobi scheme: Gauss-Seidel steps one instance after another"));
        }
        Ok(Run {
            start,
            stop,
            step: h,
            scheme,
            threads,
            parameters,
            inputs,
            allow_nonfinite: settings.allow_nonfinite,
            step_timeout: settings.step_timeout,
        })
    }

    /// Communication steps from start to stop; the last may be shorter.
    pub fn steps(&self) -> u64 {
        ((self.stop - self.start) / self.step - 1e-9).ceil().max(0.0) as u64
    }

    /// Initializes the system and steps it to the stop time, an observer's
    /// stop or the first failure. The observers see every point they want;
    /// a failure of the run itself is in the report, not an `Err`.
    /// A watchdog thread ends the process when a doStep outlasts the
    /// step timeout. (`isolate::execute` runs the same in a child process.)
    pub fn execute(&self, system: &System, observers: &mut [&mut dyn Observer]) -> Result<Report, Error> {
        self.execute_with(system, observers, self.step_timeout)
    }

    /// [`Run::execute`] with the watchdog's limit given: none in an isolated child, whose parent watches.
    pub fn execute_with(
        &self,
        system: &System,
        observers: &mut [&mut dyn Observer],
        step_timeout: Option<Duration>,
    ) -> Result<Report, Error> {
        let initial: Vec<_> = self.inputs.iter().flat_map(|i| i.at(self.start)).collect();
        system.initialize(self.start, &self.parameters, &initial)?;
        let columns: Vec<Column> = system.outputs().into_iter().map(|(name, unit)| Column { name, unit }).collect();
        for o in observers.iter_mut() {
            o.start(&columns)?;
        }
        system.allow_nonfinite.set(self.allow_nonfinite);
        let began = Instant::now();
        let watchdog = step_timeout.map(|limit| Watchdog::start(system, observers, limit));
        let (steps, ended) = if self.scheme == Scheme::Jacobi && self.threads > 1 {
            let board = Team::board(system.instances());
            std::thread::scope(|scope| {
                let mut team = Team::start(scope, &board, self.threads);
                self.steps_with(system, observers, Some(&mut team))
            })
        } else {
            self.steps_with(system, observers, None)
        }?;
        drop(watchdog);
        let wall = began.elapsed().as_secs_f64();
        if matches!(ended, Ended::Completed) {
            system.terminate();
        }
        for o in observers.iter_mut() {
            o.finish(&ended)?;
        }
        let simulated = match &ended {
            Ended::Completed => self.stop - self.start,
            Ended::Stopped { time }
            | Ended::TerminatedBy { time, .. }
            | Ended::Failed { time, .. }
            | Ended::Crashed { time, .. } => time - self.start,
        };
        Ok(Report { simulated, wall, steps, ended })
    }

    /// The stepping loop: the communication points t = start + k·h.
    fn steps_with(
        &self,
        system: &System,
        observers: &mut [&mut dyn Observer],
        mut team: Option<&mut Team>,
    ) -> Result<(u64, Ended), Error> {
        let total = self.steps();
        let mut row = Vec::new();
        let mut sample = |k: u64, t: f64, last: bool, row: &mut Vec<f64>| -> Result<Option<Ended>, Error> {
            if !observers.iter().any(|o| o.wants(k, last)) {
                return Ok(None);
            }
            if let Err(error) = system.sample(row) {
                return Ok(Some(Ended::Failed { time: t, error }));
            }
            let mut flow = Flow::Continue;
            for o in observers.iter_mut().filter(|o| o.wants(k, last)) {
                if o.sample(t, row)? == Flow::Stop {
                    flow = Flow::Stop;
                }
            }
            Ok((flow == Flow::Stop).then_some(Ended::Stopped { time: t }))
        };
        if let Some(ended) = sample(0, self.start, total == 0, &mut row)? {
            return Ok((0, ended));
        }
        for k in 0..total {
            let t = self.start + k as f64 * self.step;
            let t_next = (self.start + (k + 1) as f64 * self.step).min(self.stop);
            // The step as given, not t_next − t, which wanders in its last
            // bits: FMUs keep what they derive from h (a valve's exact
            // spool map) while it stays the same. Only a shorter last step differs.
            let h = if t_next - t < self.step * (1.0 - 1e-9) { t_next - t } else { self.step };
            let stepped = match &self.inputs {
                Some(inputs) => inputs.at(t).try_for_each(|(port, value)| system.set_input(port, value)),
                None => Ok(()),
            }
            .and_then(|()| system.step(t, h, self.scheme, team.as_deref_mut()));
            match stepped {
                Ok(None) => {
                    if let Some(ended) = sample(k + 1, t_next, k + 1 == total, &mut row)? {
                        return Ok((k + 1, ended));
                    }
                }
                Ok(Some(c)) => {
                    sample(k + 1, t_next, true, &mut row)?;
                    return Ok((k + 1, Ended::TerminatedBy { instance: system.components[c].name.clone(), time: t_next }));
                }
                Err(error) => return Ok((k, Ended::Failed { time: t, error })),
            }
        }
        Ok((total, Ended::Completed))
    }
}

/// Watches the doSteps of a run from a thread of its own. A doStep that
/// runs past the limit cannot be interrupted, so the watchdog saves what
/// the observers can save (the rows so far), says which instance hung at
/// what time, and ends the process with status 1.
struct Watchdog {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Watchdog {
    fn start(system: &System, observers: &[&mut dyn Observer], limit: Duration) -> Watchdog {
        let rescues: Vec<Box<dyn Fn() + Send>> = observers.iter().filter_map(|o| o.rescue()).collect();
        let names: Vec<String> = system.components.iter().map(|c| c.name.clone()).collect();
        let clock = system.clock.clone();
        clock.time_steps();
        let stop = Arc::new(AtomicBool::new(false));
        let quit = stop.clone();
        let thread = std::thread::spawn(move || {
            let poll = (limit / 10).clamp(Duration::from_millis(1), Duration::from_millis(50));
            while !quit.load(Ordering::Relaxed) {
                std::thread::sleep(poll);
                if let Some(hung) = clock.overdue(limit) {
                    for rescue in &rescues {
                        rescue();
                    }
                    eprintln!(
                        "master: {}: fmi2DoStep from t = {} has not returned after {:.1} s (--step-timeout {} s); \
                         the rows so far are written",
                        names.get(hung.instance).map_or("an instance", String::as_str),
                        hung.time,
                        hung.for_seconds,
                        limit.as_secs_f64()
                    );
                    std::process::exit(1);
                }
            }
        });
        Watchdog { stop, thread: Some(thread) }
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
