//! The `fmimaster._fmimaster` extension: a system that runs in memory, and
//! study cases run to rows. The Python side (`fmimaster/__init__.py`)
//! makes numpy arrays and pandas tables of them.

use std::path::{Path, PathBuf};

use master::observer::{Column, Ended, Flow, Observer};
use master::results::Recorded;
use master::run::{Run, Settings};
use master::study::{run_study, Study};
use master::Error;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

fn failure(e: Error) -> PyErr {
    PyRuntimeError::new_err(e.0)
}

/// Every sample of a run, row after row.
#[derive(Default)]
struct Table {
    names: Vec<String>,
    values: Vec<f64>,
}

impl Observer for Table {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        self.names = std::iter::once("time".to_string()).chain(columns.iter().map(|c| c.name.clone())).collect();
        Ok(())
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        self.values.push(t);
        self.values.extend_from_slice(values);
        Ok(Flow::Continue)
    }
}

/// A variable as `variables` lists it: name, causality, type, unit, start.
type VariableRow = (String, String, String, Option<String>, Option<String>);

/// A loaded system. It lives on the thread that made it (FMU instances are
/// not shared between threads).
#[pyclass(unsendable)]
struct System {
    system: master::system::System,
    ran: bool,
}

#[pymethods]
impl System {
    #[new]
    #[pyo3(signature = (path, variant=None))]
    fn new(path: PathBuf, variant: Option<String>) -> PyResult<Self> {
        let logging = master::instance::Echo::stderr(3);
        let system = master::system::System::load_variant(&path, variant.as_deref(), false, logging).map_err(failure)?;
        Ok(System { system, ran: false })
    }

    /// Every variable: (component.name, causality, type, unit, start).
    fn variables(&self) -> Vec<VariableRow> {
        let mut all = Vec::new();
        for c in &self.system.components {
            for v in &c.instance.fmu.description.model_variables.variables {
                all.push((
                    format!("{}.{}", c.name, v.name),
                    v.causality().to_string(),
                    v.kind().as_str().to_string(),
                    v.unit().map(str::to_string),
                    v.start().map(str::to_string),
                ));
            }
        }
        all
    }

    /// Runs once: (column names, the samples as little-endian f64 rows, row count).
    #[pyo3(signature = (params, input=None, stop_time=None, step=None, record=vec![]))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        params: Vec<(String, String)>,
        input: Option<PathBuf>,
        stop_time: Option<f64>,
        step: Option<f64>,
        record: Vec<String>,
    ) -> PyResult<(Vec<String>, Bound<'py, PyBytes>, usize)> {
        if self.ran {
            self.system.reset().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        }
        self.ran = true;
        let settings = Settings { stop_time, step, parameters: params, input, ..Default::default() };
        let run = Run::new(&self.system, &settings).map_err(failure)?;
        let mut table = Recorded::new(Table::default(), record);
        let report = run.execute(&self.system, &mut [&mut table]).map_err(failure)?;
        if let Ended::Failed { time, error } = report.ended {
            return Err(PyRuntimeError::new_err(format!("the run failed at t = {time}: {error}")));
        }
        let table = table.inner;
        let rows = table.values.len() / table.names.len().max(1);
        let bytes: Vec<u8> = table.values.iter().flat_map(|v| v.to_le_bytes()).collect();
        Ok((table.names, PyBytes::new(py, &bytes), rows))
    }
}

fn study_of(text: &str, json: bool, base: &Path) -> PyResult<Study> {
    let toml_text = if json {
        let table: toml::Table = serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("the study: {e}")))?;
        toml::to_string(&table).map_err(|e| PyValueError::new_err(format!("the study: {e}")))?
    } else {
        text.to_string()
    };
    Study::parse_in(&toml_text, "the study", base).map_err(|e| PyValueError::new_err(e.0))
}

/// The header and the rows of cases first..last of a study (TOML, or JSON
/// when `json`), run on `jobs` threads.
#[pyfunction]
fn study_rows(
    text: &str,
    json: bool,
    base: PathBuf,
    first: Option<usize>,
    last: Option<usize>,
    jobs: usize,
) -> PyResult<(Vec<String>, Vec<Vec<String>>)> {
    let study = study_of(text, json, &base)?;
    let (first, last) = (first.unwrap_or(0), last.unwrap_or(study.cases.len()).min(study.cases.len()));
    let mut rows = Vec::with_capacity(last.saturating_sub(first));
    // One thread per job, each loading the system once for its cases.
    run_study(&study, first..last, jobs.max(1), None, None, |k, outcome| {
        rows.push(study.row(k, outcome));
        Ok(())
    })
    .map_err(failure)?;
    Ok((study.header(), rows))
}

/// How many cases a study has.
#[pyfunction]
fn study_size(text: &str, json: bool, base: PathBuf) -> PyResult<usize> {
    Ok(study_of(text, json, &base)?.cases.len())
}

#[pymodule]
fn _fmimaster(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<System>()?;
    m.add_function(wrap_pyfunction!(study_rows, m)?)?;
    m.add_function(wrap_pyfunction!(study_size, m)?)?;
    Ok(())
}
