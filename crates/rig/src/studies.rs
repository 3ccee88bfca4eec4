//! The rig's studies as study files (`crates/rig/studies/`), run on the
//! engine's study runner with the rig's own metric kind: `thesis`, DESIGN
//! §6's measures (settling, errors, phase lag, air, work, efficiencies,
//! the limit-cycle content), which also ends each case once measured.

use std::path::Path;
use std::sync::Arc;

use master::observer::Metric;
use master::study::{run_study, Kinds, MetricKinds, MetricSpec, Study, StudyMetric};
use master::Error;

use crate::study::{Measures, ThesisMetric, CONTROLLERS, PARTS};
use crate::variants::Variant;

/// The thesis's gain scan, its matrix, and the tube-length study.
pub const THESIS_SCAN: &str = include_str!("../studies/thesis-scan.toml");
pub const THESIS: &str = include_str!("../studies/thesis.toml");
pub const TUBES: &str = include_str!("../studies/tubes.toml");

/// The rig's metric kinds for study files.
pub struct RigMetrics;

impl MetricKinds for RigMetrics {
    fn kinds(&self) -> Vec<&'static str> {
        vec!["thesis"]
    }

    fn parts(&self, spec: &MetricSpec) -> Result<Vec<String>, Error> {
        if spec.signal.is_some() || spec.minus.is_some() || spec.after.is_some() || !spec.options.is_empty() {
            return Err(Error::new("a thesis metric takes no signal, minus, after or options: it reads the rig's outputs"));
        }
        Ok(PARTS.iter().map(|p| p.to_string()).collect())
    }

    fn metric(&self, _spec: &MetricSpec, parameters: &[(String, String)]) -> Result<Box<dyn Metric>, Error> {
        let frequency = parameter(parameters, "controller.ref_frequency")
            .ok_or_else(|| Error::new("a thesis metric needs controller.ref_frequency set by the study"))?;
        if !(frequency.is_finite() && frequency > 0.0) {
            return Err(Error::new(format!("controller.ref_frequency = {frequency}: the thesis metric needs a positive one")));
        }
        Ok(Box::new(ThesisMetric::new(Variant::Short, 0.0, "", frequency, 0.0)))
    }
}

/// The last value a case sets for `name`, as a number.
fn parameter(parameters: &[(String, String)], name: &str) -> Option<f64> {
    parameters.iter().rev().find(|(n, _)| n == name).and_then(|(_, v)| v.parse().ok())
}

/// A study file's text, read with the rig's metric kinds; its systems are relative to `systems`.
pub fn parse(text: &str, what: &str, systems: &Path) -> Result<Study, Error> {
    Study::parse_with(text, what, systems, Some(Kinds(Arc::new(RigMetrics))))
}

/// Sets `variable` in every case: a new case variable (a column of the
/// results), its value for case k from `value(study, k)`.
pub fn add_variable(study: &mut Study, variable: &str, value: impl Fn(&Study, usize) -> String) {
    let values: Vec<String> = (0..study.cases.len()).map(|k| value(study, k)).collect();
    study.variables.push(variable.to_string());
    for (case, v) in study.cases.iter_mut().zip(values) {
        case.push(v);
    }
}

/// Sets `name` in every case, replacing the file's [set] value.
pub fn set(study: &mut Study, name: &str, value: String) {
    study.set.retain(|(n, _)| n != name);
    study.set.push((name.to_string(), value));
}

/// The variant whose system case k runs.
pub fn variant_of(study: &Study, k: usize) -> Result<Variant, Error> {
    let (path, _) = study.system_of(k);
    let file = path.file_name().and_then(|f| f.to_str()).unwrap_or("");
    Variant::ALL.into_iter().find(|v| file == format!("{}.ssp", v.name())).ok_or_else(|| {
        Error::new(format!("case {k}: {} is not one of the rig's systems (rig.ssp, rig-long.ssp)", path.display()))
    })
}

/// Runs a study whose metrics include one `thesis` metric, `jobs` cases at
/// a time, with the cases' series in `series` when given; writes the
/// results table (the columns of `master study`'s results.csv) to `table`,
/// and gives each case's measures, labelled from its parameters. A failed
/// case fails the whole, after the table is written.
pub fn run_measured(
    study: &Study,
    jobs: usize,
    series: Option<&Path>,
    table: &Path,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<Measures>, Error> {
    let offset = thesis_columns(study)?;
    let write_error = |e: &dyn std::fmt::Display| Error::new(format!("cannot write {}: {e}", table.display()));
    let mut writer = csv::Writer::from_path(table).map_err(|e| write_error(&e))?;
    writer.write_record(study.header()).map_err(|e| write_error(&e))?;
    let mut outcomes = Vec::with_capacity(study.cases.len());
    if let Some(dir) = series {
        std::fs::create_dir_all(dir).map_err(|e| Error::new(format!("cannot create {}: {e}", dir.display())))?;
    }
    run_study(study, 0..study.cases.len(), jobs, series, None, |k, outcome| {
        writer.write_record(study.row(k, outcome)).map_err(|e| write_error(&e))?;
        bar.inc(1);
        outcomes.push(outcome.clone());
        Ok(())
    })?;
    writer.flush().map_err(|e| write_error(&e))?;
    outcomes
        .iter()
        .enumerate()
        .map(|(k, outcome)| {
            let values = outcome.as_ref().map_err(|e| Error::new(format!("case {k} failed: {e}")))?;
            let parts: [f64; 20] = values[offset..offset + PARTS.len()].try_into().expect("the thesis metric's columns");
            labelled(study, k, &parts)
        })
        .collect()
}

/// Where the `thesis` metric's values start in a case's metric values.
fn thesis_columns(study: &Study) -> Result<usize, Error> {
    let mut offset = 0;
    for m in &study.metrics {
        match m {
            StudyMetric::Client { spec, .. } if spec.kind == "thesis" => return Ok(offset),
            other => offset += other.columns().len(),
        }
    }
    Err(Error::new("the study has no thesis metric"))
}

/// Case k's measures, labelled from what it sets.
fn labelled(study: &Study, k: usize, parts: &[f64; 20]) -> Result<Measures, Error> {
    let parameters = study.parameters(k);
    let number = |name: &str| parameter(&parameters, name).ok_or_else(|| Error::new(format!("case {k} sets no {name}")));
    let variant = variant_of(study, k)?;
    let mode = number("controller.mode")? as i32;
    let controller = CONTROLLERS.iter().find(|c| c.1 == mode).map_or("?", |c| c.0);
    let length = parameter(&parameters, "tube_a.length").unwrap_or(variant.tube_length());
    Ok(Measures::from_parts(parts, variant, length, controller, number("controller.ref_frequency")?, number("controller.Kp")?))
}

/// The (t, r, x) of a series file of a case.
pub fn read_trace(path: &Path) -> Result<Vec<(f64, f64, f64)>, Error> {
    let fail = |e: &dyn std::fmt::Display| Error::new(format!("{}: {e}", path.display()));
    let mut reader = csv::Reader::from_path(path).map_err(|e| fail(&e))?;
    let header = reader.headers().map_err(|e| fail(&e))?.clone();
    let at = |name: &str| header.iter().position(|h| h == name).ok_or_else(|| fail(&format!("no column {name}")));
    let (t, r, x) = (at("time")?, at("controller.x_ref")?, at("cylinder.x")?);
    reader
        .records()
        .map(|row| {
            let row = row.map_err(|e| fail(&e))?;
            let value = |k: usize| row.get(k).and_then(|v| v.parse::<f64>().ok()).ok_or_else(|| fail(&"a number"));
            Ok((value(t)?, value(r)?, value(x)?))
        })
        .collect()
}

/// Runs a study file of the user's with the rig's metric kinds besides the
/// engine's, `jobs` cases at a time, into DIR/results.csv (and with
/// `series`, DIR/cases/<case>.csv), as `master study` does. A failed case
/// is recorded and the others run. Returns the cases run and failed.
pub fn run_file(path: &Path, out: &Path, jobs: usize, series: bool) -> Result<(usize, usize), Error> {
    let study = Study::from_file_with(path, Some(Kinds(Arc::new(RigMetrics))))?;
    std::fs::create_dir_all(out).map_err(|e| Error::new(format!("cannot create {}: {e}", out.display())))?;
    let cases = series.then(|| out.join("cases"));
    if let Some(dir) = &cases {
        std::fs::create_dir_all(dir).map_err(|e| Error::new(format!("cannot create {}: {e}", dir.display())))?;
    }
    let table = out.join("results.csv");
    let write_error = |e: &dyn std::fmt::Display| Error::new(format!("cannot write {}: {e}", table.display()));
    let mut writer = csv::Writer::from_path(&table).map_err(|e| write_error(&e))?;
    writer.write_record(study.header()).map_err(|e| write_error(&e))?;
    let bar = indicatif::ProgressBar::new(study.cases.len() as u64);
    let mut failed = 0;
    run_study(&study, 0..study.cases.len(), jobs, cases.as_deref(), None, |k, outcome| {
        failed += outcome.is_err() as usize;
        writer
            .write_record(study.row(k, outcome))
            .and_then(|()| writer.flush().map_err(csv::Error::from))
            .map_err(|e| write_error(&e))?;
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    Ok((study.cases.len(), failed))
}
