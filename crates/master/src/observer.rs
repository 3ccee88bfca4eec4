//! What watches a run: the run calls its observers with the values of every
//! output at the communication points they want, and tells them how it
//! ended. The results writer, the plotter and a study's metrics are
//! observers; an observer may also end the run (a study's settling test).

use crate::instance::CallError;
use crate::Error;

/// One sampled column: `component.variable` and its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: String,
    pub unit: Option<String>,
}

/// Where a column is, by name; the error lists what there is.
pub fn find(columns: &[Column], name: &str) -> Result<usize, Error> {
    columns.iter().position(|c| c.name == name).ok_or_else(|| {
        let names: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
        Error::new(format!("the system has no output \"{name}\"; its outputs are {}", names.join(", ")))
    })
}

/// Whether the run goes on after a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// How a run ended.
#[derive(Debug)]
pub enum Ended {
    Completed,
    /// An observer ended the run.
    Stopped {
        time: f64,
    },
    /// An FMU ended the simulation (fmi2Discard with fmi2Terminated).
    TerminatedBy {
        instance: String,
        time: f64,
    },
    Failed {
        time: f64,
        error: CallError,
    },
    /// The process that ran the engine died or hung (an isolated run):
    /// `cause` names the instance, its call and the signal.
    Crashed {
        time: f64,
        cause: String,
    },
}

pub trait Observer {
    /// Called once before the first sample.
    fn start(&mut self, _columns: &[Column]) -> Result<(), Error> {
        Ok(())
    }

    /// Whether this observer wants the sample after communication step
    /// `step` (0 is the start; `last` marks the run's final point).
    fn wants(&self, _step: u64, _last: bool) -> bool {
        true
    }

    /// The outputs at time t, in column order.
    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error>;

    /// Called once when the run has ended, however it ended.
    fn finish(&mut self, _ended: &Ended) -> Result<(), Error> {
        Ok(())
    }

    /// What a watchdog on another thread calls to save this observer's
    /// work when the run is stuck and the process must end.
    fn rescue(&self) -> Option<Box<dyn Fn() + Send>> {
        None
    }
}

/// A number a study computes from a run, as an observer sees it. The rig
/// crate adds its own; [`Metrics`] runs a set of them as one observer.
pub trait Metric {
    /// Finds the columns it reads.
    fn start(&mut self, columns: &[Column]) -> Result<(), Error>;
    /// One communication point; a metric may end the run.
    fn observe(&mut self, t: f64, values: &[f64]) -> Flow;
    /// Its results, named.
    fn results(&self) -> Vec<(String, f64)>;
    /// Why it has no results after the run (the case then fails).
    fn failure(&self) -> Option<String> {
        None
    }
}

/// Metrics evaluated at every communication point; the run ends as soon as
/// one of them says so.
pub struct Metrics<'a>(pub Vec<&'a mut dyn Metric>);

impl Observer for Metrics<'_> {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        self.0.iter_mut().try_for_each(|m| m.start(columns))
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        let mut flow = Flow::Continue;
        for m in self.0.iter_mut() {
            if m.observe(t, values) == Flow::Stop {
                flow = Flow::Stop;
            }
        }
        Ok(flow)
    }
}
