//! Parameter studies: a TOML study file names a system, the cases (a grid,
//! an explicit list, or random draws), parameters tied to case variables or
//! fixed, and metrics of the outputs. [`run_study`] runs the cases on
//! threads that each load the system once and reset it between cases, and
//! hands back each case's row in case order, whatever the thread count.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};

use rand::SeedableRng;
use rand_distr::Distribution;
use serde::Deserialize;

use crate::observer::{find, Column, Ended, Flow, Metric, Metrics, Observer};
use crate::results::{CsvWriter, Recorded};
use crate::run::{Run, Settings};
use crate::system::{run_kept, Kept, System};
use crate::Error;

/// The study file, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    system: PathBuf,
    variant: Option<String>,
    stop_time: Option<f64>,
    step: Option<f64>,
    #[serde(default)]
    grid: Vec<GridAxis>,
    #[serde(default)]
    case: Vec<toml::Table>,
    random: Option<RandomCases>,
    #[serde(default)]
    ties: toml::Table,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    metric: Vec<MetricSpec>,
    series: Option<SeriesSpec>,
}

/// What `--series` writes of each case.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesSpec {
    /// Globs on component.variable, as `master run --record`; default: every output.
    #[serde(default)]
    pub record: Vec<String>,
    /// Time between rows [s], a whole multiple of the step; default: every step.
    pub interval: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridAxis {
    variable: String,
    values: Option<Vec<toml::Value>>,
    range: Option<Range>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Range {
    from: f64,
    to: f64,
    count: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RandomCases {
    count: usize,
    seed: u64,
    #[serde(default)]
    variable: Vec<RandomVariable>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RandomVariable {
    variable: String,
    uniform: Option<[f64; 2]>,
    normal: Option<[f64; 2]>,
}

/// One metric of a study: a statistic of `signal` (less `minus`) from
/// `after` on, or a metric of a kind a client adds ([`MetricKinds`]),
/// which reads its own keys from `options`.
#[derive(Debug, Clone, Deserialize)]
pub struct MetricSpec {
    pub name: String,
    pub kind: String,
    pub signal: Option<String>,
    pub minus: Option<String>,
    pub after: Option<f64>,
    #[serde(flatten)]
    pub options: toml::Table,
}

/// Metric kinds a client adds to the engine's (the rig adds DESIGN §6's
/// measures). A metric of several values gives a column `name.part` each.
pub trait MetricKinds: Send + Sync {
    /// The kinds it offers.
    fn kinds(&self) -> Vec<&'static str>;
    /// The parts of a metric of one of its kinds (empty: one value, the
    /// metric's name), or why the metric is wrong.
    fn parts(&self, spec: &MetricSpec) -> Result<Vec<String>, Error>;
    /// A metric for a case that sets `parameters`.
    fn metric(&self, spec: &MetricSpec, parameters: &[(String, String)]) -> Result<Box<dyn Metric>, Error>;
}

/// A study's client kinds, shared by the threads that run its cases.
#[derive(Clone)]
pub struct Kinds(pub std::sync::Arc<dyn MetricKinds>);

impl std::fmt::Debug for Kinds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Kinds({:?})", self.0.kinds())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MetricKind {
    /// Root mean square over the communication points.
    Rms,
    /// Largest absolute value.
    Maxabs,
    /// Mean over the communication points.
    Mean,
    /// The value at the last point.
    Final,
    /// Trapezoidal integral over time.
    Integral,
}

impl MetricKind {
    const ALL: [(&'static str, MetricKind); 5] = [
        ("rms", MetricKind::Rms),
        ("maxabs", MetricKind::Maxabs),
        ("mean", MetricKind::Mean),
        ("final", MetricKind::Final),
        ("integral", MetricKind::Integral),
    ];

    fn named(name: &str) -> Option<MetricKind> {
        MetricKind::ALL.iter().find(|(n, _)| *n == name).map(|(_, k)| *k)
    }
}

/// A statistic's spec, checked.
#[derive(Debug, Clone)]
pub struct StatisticSpec {
    pub name: String,
    pub kind: MetricKind,
    pub signal: String,
    pub minus: Option<String>,
    pub after: Option<f64>,
}

/// A metric of a study, resolved: the engine's statistic, or a client's
/// kind with its columns.
#[derive(Debug, Clone)]
pub enum StudyMetric {
    Statistic(StatisticSpec),
    Client { spec: MetricSpec, columns: Vec<String> },
}

impl StudyMetric {
    /// Its columns in the results table.
    pub fn columns(&self) -> Vec<String> {
        match self {
            StudyMetric::Statistic(s) => vec![s.name.clone()],
            StudyMetric::Client { columns, .. } => columns.clone(),
        }
    }
}

/// A study ready to run: the system, the cases and what to measure.
#[derive(Debug, Clone)]
pub struct Study {
    pub system: PathBuf,
    /// Which SSD of the .ssp; None for SystemStructure.ssd.
    pub variant: Option<String>,
    pub stop_time: Option<f64>,
    pub step: Option<f64>,
    /// The case variables, in column order.
    pub variables: Vec<String>,
    /// Per case, one value (as text) per case variable.
    pub cases: Vec<Vec<String>>,
    /// Set from a case variable: (target, source).
    pub ties: Vec<(String, String)>,
    /// Set in every case.
    pub set: Vec<(String, String)>,
    pub metrics: Vec<StudyMetric>,
    /// What `--series` writes.
    pub series: SeriesSpec,
    /// The folder the case variable `system` is relative to.
    pub base: PathBuf,
    /// A client's metric kinds, if any.
    pub kinds: Option<Kinds>,
}

/// The case variable that picks a case's system file instead of setting a parameter.
pub const SYSTEM_VARIABLE: &str = "system";

fn text_of(value: &toml::Value, what: &str) -> Result<String, Error> {
    match value {
        toml::Value::Float(x) => Ok(x.to_string()),
        toml::Value::Integer(i) => Ok(i.to_string()),
        toml::Value::Boolean(b) => Ok(b.to_string()),
        toml::Value::String(s) => Ok(s.clone()),
        other => Err(Error::new(format!("{what}: {other} is not a number, Boolean or string"))),
    }
}

impl Study {
    /// Reads a study file; its `system` is relative to the file.
    pub fn from_file(path: &Path) -> Result<Study, Error> {
        Study::from_file_with(path, None)
    }

    /// [`Study::from_file`] with a client's metric kinds besides the engine's.
    pub fn from_file_with(path: &Path, kinds: Option<Kinds>) -> Result<Study, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::new(format!("cannot read {}: {e}", path.display())))?;
        Study::parse_with(&text, &path.display().to_string(), path.parent().unwrap_or(Path::new(".")), kinds)
    }

    /// Reads a study from TOML text whose `system` is relative to `base`.
    pub fn parse_in(text: &str, what: &str, base: &Path) -> Result<Study, Error> {
        Study::parse_with(text, what, base, None)
    }

    /// Reads a study from TOML text; `what` names it in errors.
    pub fn parse(text: &str, what: &str) -> Result<Study, Error> {
        Study::parse_with(text, what, Path::new(""), None)
    }

    /// Reads a study from TOML text whose paths are relative to `base`,
    /// with a client's metric kinds besides the engine's.
    pub fn parse_with(text: &str, what: &str, base: &Path, kinds: Option<Kinds>) -> Result<Study, Error> {
        let file: StudyFile = toml::from_str(text).map_err(|e| Error::new(format!("{what}: {e}")))?;
        let sources = [!file.grid.is_empty(), !file.case.is_empty(), file.random.is_some()];
        if sources.iter().filter(|s| **s).count() != 1 {
            return Err(Error::new(format!("{what}: give the cases one way: [[grid]], [[case]] or [random]")));
        }
        let (variables, cases) = if !file.grid.is_empty() {
            grid_cases(&file.grid, what)?
        } else if !file.case.is_empty() {
            listed_cases(&file.case, what)?
        } else {
            random_cases(file.random.as_ref().expect("one source"), what)?
        };
        let mut unique = std::collections::HashSet::new();
        if let Some(v) = variables.iter().find(|v| !unique.insert(v.as_str())) {
            return Err(Error::new(format!("{what}: the case variable \"{v}\" is given twice")));
        }
        let mut ties = Vec::new();
        for (target, source) in &file.ties {
            let source =
                source.as_str().ok_or_else(|| Error::new(format!("{what}: ties.\"{target}\" must name a case variable")))?;
            if !variables.iter().any(|v| v == source) {
                return Err(Error::new(format!(
                    "{what}: ties.\"{target}\" = \"{source}\", which is not a case variable ({})",
                    variables.join(", ")
                )));
            }
            ties.push((target.clone(), source.to_string()));
        }
        let set = file
            .set
            .iter()
            .map(|(k, v)| Ok((k.clone(), text_of(v, &format!("{what}: set.\"{k}\""))?)))
            .collect::<Result<Vec<_>, Error>>()?;
        let metrics = file.metric.iter().map(|m| resolve_metric(m, kinds.as_ref(), what)).collect::<Result<Vec<_>, _>>()?;
        let mut names = std::collections::HashSet::new();
        for column in metrics.iter().flat_map(StudyMetric::columns) {
            if !names.insert(column.clone())
                || variables.contains(&column)
                || ["case", "status", "error"].contains(&column.as_str())
            {
                return Err(Error::new(format!("{what}: the metric column \"{column}\" is taken")));
            }
        }
        let series = file.series.unwrap_or_default();
        if series.interval.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
            return Err(Error::new(format!("{what}: series.interval must be a finite positive number")));
        }
        for (label, value) in [("stop_time", file.stop_time), ("step", file.step)] {
            if value.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
                return Err(Error::new(format!("{what}: {label} must be a finite positive number")));
            }
        }
        if ties.iter().any(|(_, source)| source == SYSTEM_VARIABLE) {
            return Err(Error::new(format!("{what}: the case variable \"{SYSTEM_VARIABLE}\" picks a system; it cannot be tied")));
        }
        let system = if file.system.is_relative() { base.join(&file.system) } else { file.system };
        Ok(Study {
            system,
            variant: file.variant,
            stop_time: file.stop_time,
            step: file.step,
            variables,
            cases,
            ties,
            set,
            metrics,
            series,
            base: base.to_path_buf(),
            kinds,
        })
    }

    /// The system file of case `k` (the case variable `system`, relative to
    /// the study file, else the study's) and its variant.
    pub fn system_of(&self, k: usize) -> (std::borrow::Cow<'_, Path>, Option<&str>) {
        let variant = self.variant.as_deref();
        match self.variables.iter().position(|v| v == SYSTEM_VARIABLE) {
            Some(at) => (std::borrow::Cow::Owned(self.base.join(&self.cases[k][at])), variant),
            None => (std::borrow::Cow::Borrowed(self.system.as_path()), variant),
        }
    }

    /// The parameters of case `k`: the fixed ones, the case's, then the tied ones.
    pub fn parameters(&self, k: usize) -> Vec<(String, String)> {
        let case = &self.cases[k];
        let mut parameters = self.set.clone();
        parameters
            .extend(self.variables.iter().cloned().zip(case.iter().cloned()).filter(|(variable, _)| variable != SYSTEM_VARIABLE));
        for (target, source) in &self.ties {
            let at = self.variables.iter().position(|v| v == source).expect("checked at parse");
            parameters.push((target.clone(), case[at].clone()));
        }
        parameters
    }

    /// Case `k`'s row of the results table, under [`Study::header`].
    pub fn row(&self, k: usize, outcome: &Outcome) -> Vec<String> {
        let mut row = vec![k.to_string()];
        row.extend(self.cases[k].iter().cloned());
        match outcome {
            Ok(values) => {
                row.extend(values.iter().map(|v| v.to_string()));
                row.extend(["ok".to_string(), String::new()]);
            }
            Err(e) => {
                row.extend(self.metrics.iter().flat_map(StudyMetric::columns).map(|_| String::new()));
                row.extend(["failed".to_string(), e.clone()]);
            }
        }
        row
    }

    /// The results table's header.
    pub fn header(&self) -> Vec<String> {
        let mut header = vec!["case".to_string()];
        header.extend(self.variables.iter().cloned());
        header.extend(self.metrics.iter().flat_map(StudyMetric::columns));
        header.extend(["status".to_string(), "error".to_string()]);
        header
    }
}

/// A metric as the file gives it, checked: an engine statistic, or a kind of `kinds`.
fn resolve_metric(m: &MetricSpec, kinds: Option<&Kinds>, what: &str) -> Result<StudyMetric, Error> {
    let at = format!("{what}: metric \"{}\"", m.name);
    if let Some(kind) = MetricKind::named(&m.kind) {
        if let Some(key) = m.options.keys().next() {
            return Err(Error::new(format!("{at}: unknown key \"{key}\" for a {} metric", m.kind)));
        }
        let signal = m.signal.clone().ok_or_else(|| Error::new(format!("{at}: a {} metric needs a signal", m.kind)))?;
        return Ok(StudyMetric::Statistic(StatisticSpec {
            name: m.name.clone(),
            kind,
            signal,
            minus: m.minus.clone(),
            after: m.after,
        }));
    }
    match kinds.filter(|k| k.0.kinds().contains(&m.kind.as_str())) {
        Some(kinds) => {
            let parts = kinds.0.parts(m).map_err(|e| Error::new(format!("{at}: {e}")))?;
            let columns =
                if parts.is_empty() { vec![m.name.clone()] } else { parts.iter().map(|p| format!("{}.{p}", m.name)).collect() };
            Ok(StudyMetric::Client { spec: m.clone(), columns })
        }
        None => {
            let mut offered: Vec<&str> = MetricKind::ALL.iter().map(|(n, _)| *n).collect();
            offered.extend(kinds.map(|k| k.0.kinds()).unwrap_or_default());
            Err(Error::new(format!("{at}: unknown kind \"{}\"; the kinds are {}", m.kind, offered.join(", "))))
        }
    }
}

fn grid_cases(axes: &[GridAxis], what: &str) -> Result<(Vec<String>, Vec<Vec<String>>), Error> {
    let mut variables = Vec::new();
    let mut cases: Vec<Vec<String>> = vec![vec![]];
    for axis in axes {
        let at = format!("{what}: grid \"{}\"", axis.variable);
        let values: Vec<String> = match (&axis.values, &axis.range) {
            (Some(values), None) => values.iter().map(|v| text_of(v, &at)).collect::<Result<_, _>>()?,
            (None, Some(r)) => {
                if r.count == 0 || !(r.from.is_finite() && r.to.is_finite()) {
                    return Err(Error::new(format!("{at}: range needs finite ends and a count of at least 1")));
                }
                (0..r.count)
                    .map(|k| if r.count == 1 { r.from } else { r.from + (r.to - r.from) * k as f64 / (r.count - 1) as f64 })
                    .map(|x| x.to_string())
                    .collect()
            }
            _ => return Err(Error::new(format!("{at}: give either values or range"))),
        };
        if values.is_empty() {
            return Err(Error::new(format!("{at}: no values")));
        }
        variables.push(axis.variable.clone());
        cases = cases
            .iter()
            .flat_map(|case| {
                values.iter().map(move |v| {
                    let mut next = case.clone();
                    next.push(v.clone());
                    next
                })
            })
            .collect();
    }
    Ok((variables, cases))
}

fn listed_cases(list: &[toml::Table], what: &str) -> Result<(Vec<String>, Vec<Vec<String>>), Error> {
    let variables: Vec<String> = list[0].keys().cloned().collect();
    let mut cases = Vec::with_capacity(list.len());
    for (k, table) in list.iter().enumerate() {
        let mut keys: Vec<&String> = table.keys().collect();
        keys.sort();
        let mut expected: Vec<&String> = variables.iter().collect();
        expected.sort();
        if keys != expected {
            return Err(Error::new(format!("{what}: case {k} sets other variables than case 0 ({})", variables.join(", "))));
        }
        cases
            .push(variables.iter().map(|v| text_of(&table[v], &format!("{what}: case {k}, \"{v}\""))).collect::<Result<_, _>>()?);
    }
    Ok((variables, cases))
}

fn random_cases(random: &RandomCases, what: &str) -> Result<(Vec<String>, Vec<Vec<String>>), Error> {
    if random.variable.is_empty() || random.count == 0 {
        return Err(Error::new(format!("{what}: [random] needs a count of at least 1 and [[random.variable]] entries")));
    }
    enum Draw {
        Uniform(rand_distr::Uniform<f64>),
        Normal(rand_distr::Normal<f64>),
    }
    let draws = random
        .variable
        .iter()
        .map(|v| {
            let at = format!("{what}: random variable \"{}\"", v.variable);
            match (v.uniform, v.normal) {
                (Some([a, b]), None) => rand_distr::Uniform::new_inclusive(a, b)
                    .map(Draw::Uniform)
                    .map_err(|e| Error::new(format!("{at}: uniform [{a}, {b}]: {e}"))),
                (None, Some([mean, sd])) => rand_distr::Normal::new(mean, sd)
                    .map(Draw::Normal)
                    .map_err(|e| Error::new(format!("{at}: normal [{mean}, {sd}]: {e}"))),
                _ => Err(Error::new(format!("{at}: give either uniform = [a, b] or normal = [mean, sd]"))),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    // A generator with a defined algorithm, so that a seed gives the same cases.
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(random.seed);
    let cases = (0..random.count)
        .map(|_| {
            draws
                .iter()
                .map(|d| match d {
                    Draw::Uniform(u) => u.sample(&mut rng),
                    Draw::Normal(n) => n.sample(&mut rng),
                })
                .map(|x| x.to_string())
                .collect()
        })
        .collect();
    Ok((random.variable.iter().map(|v| v.variable.clone()).collect(), cases))
}

/// One metric of [`MetricKind`] as the engine's [`Metric`].
pub struct Statistic {
    spec: StatisticSpec,
    columns: (usize, Option<usize>),
    count: u64,
    sum: f64,
    sum_squares: f64,
    max_abs: f64,
    last: Option<(f64, f64)>,
    integral: f64,
}

impl Statistic {
    pub fn new(spec: StatisticSpec) -> Statistic {
        Statistic { spec, columns: (0, None), count: 0, sum: 0.0, sum_squares: 0.0, max_abs: 0.0, last: None, integral: 0.0 }
    }

    pub fn value(&self) -> f64 {
        let n = self.count as f64;
        match self.spec.kind {
            _ if self.count == 0 => f64::NAN,
            MetricKind::Rms => (self.sum_squares / n).sqrt(),
            MetricKind::Maxabs => self.max_abs,
            MetricKind::Mean => self.sum / n,
            MetricKind::Final => self.last.map_or(f64::NAN, |(_, v)| v),
            MetricKind::Integral => self.integral,
        }
    }
}

impl Metric for Statistic {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        let at = |name: &str| find(columns, name).map_err(|e| Error::new(format!("metric \"{}\": {}", self.spec.name, e.0)));
        self.columns = (at(&self.spec.signal.clone())?, self.spec.minus.clone().as_deref().map(at).transpose()?);
        Ok(())
    }

    fn observe(&mut self, t: f64, values: &[f64]) -> Flow {
        if t < self.spec.after.unwrap_or(f64::NEG_INFINITY) - 1e-12 {
            return Flow::Continue;
        }
        let v = values[self.columns.0] - self.columns.1.map_or(0.0, |k| values[k]);
        self.count += 1;
        self.sum += v;
        self.sum_squares += v * v;
        self.max_abs = self.max_abs.max(v.abs());
        if let Some((t0, v0)) = self.last {
            self.integral += 0.5 * (v + v0) * (t - t0);
        }
        self.last = Some((t, v));
        Flow::Continue
    }

    fn results(&self) -> Vec<(String, f64)> {
        vec![(self.spec.name.clone(), self.value())]
    }
}

/// What one case gave: its metrics, or why it failed.
pub type Outcome = Result<Vec<f64>, String>;

/// Runs one case on a loaded system, just instantiated or reset; with
/// `series`, also writes its time series there.
pub fn run_case(system: &System, study: &Study, k: usize, series: Option<&Path>) -> Outcome {
    let parameters = study.parameters(k);
    let settings =
        Settings { stop_time: study.stop_time, step: study.step, parameters: parameters.clone(), ..Default::default() };
    let run = Run::new(system, &settings).map_err(|e| e.0)?;
    let mut statistics = Vec::new();
    let mut clients = Vec::new();
    for m in &study.metrics {
        match m {
            StudyMetric::Statistic(spec) => statistics.push(Statistic::new(spec.clone())),
            StudyMetric::Client { spec, .. } => {
                let kinds = study.kinds.as_ref().expect("a client metric was resolved by the study's kinds");
                clients.push(kinds.0.metric(spec, &parameters).map_err(|e| format!("metric \"{}\": {e}", spec.name))?);
            }
        }
    }
    let mut watching: Vec<&mut dyn Metric> = Vec::new();
    for s in statistics.iter_mut() {
        watching.push(s);
    }
    for c in clients.iter_mut() {
        watching.push(&mut **c);
    }
    let mut metrics = Metrics(watching);
    let every = crate::results::every(study.series.interval, run.step).map_err(|e| format!("series.interval: {e}"))?;
    let mut writer = series.map(|p| Recorded::new(CsvWriter::new(p, every, false), study.series.record.clone()));
    let mut observers: Vec<&mut dyn Observer> = vec![&mut metrics];
    if let Some(w) = writer.as_mut() {
        observers.push(w);
    }
    let report = run.execute(system, &mut observers).map_err(|e| e.0)?;
    drop(observers);
    drop(metrics);
    match report.ended {
        Ended::Completed | Ended::Stopped { .. } | Ended::TerminatedBy { .. } => {}
        Ended::Failed { time, error } => return Err(format!("at t = {time}: {error}")),
        Ended::Crashed { time, cause } => return Err(format!("at t = {time}: {cause}")),
    }
    if let Some(why) = clients.iter().find_map(|c| c.failure()) {
        return Err(why);
    }
    let (mut statistics, mut clients) = (statistics.iter(), clients.iter());
    let mut values = Vec::new();
    for m in &study.metrics {
        match m {
            StudyMetric::Statistic(_) => values.push(statistics.next().expect("one per statistic").value()),
            StudyMetric::Client { spec, columns } => {
                let results = clients.next().expect("one per client metric").results();
                for column in columns {
                    let part = column.strip_prefix(&format!("{}.", spec.name)).unwrap_or(column);
                    let single = columns.len() == 1 && column == &spec.name;
                    values.push(results.iter().find(|(name, _)| single || name == part).map_or(f64::NAN, |(_, v)| *v));
                }
            }
        }
    }
    Ok(values)
}

/// How a study's cases run in worker processes (see [`crate::isolate::run_cases`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Isolation {
    /// A case whose doStep takes longer fails.
    pub step_timeout: Option<std::time::Duration>,
}

/// Runs the cases `todo` of `study` on `jobs` threads (see [`run_cases`]),
/// or with `isolation` on `jobs` worker processes; `done` gets each
/// case's outcome in case order.
pub fn run_study(
    study: &Study,
    todo: std::ops::Range<usize>,
    jobs: usize,
    series: Option<&Path>,
    isolation: Option<Isolation>,
    done: impl FnMut(usize, &Outcome) -> Result<(), Error> + Send,
) -> Result<(), Error> {
    let system_of = |k: usize| {
        let (path, variant) = study.system_of(k);
        (path.into_owned(), variant.map(str::to_string))
    };
    let run = |system: &System, k: usize| {
        let path = series.map(|dir| dir.join(format!("{k}.csv")));
        run_case(system, study, k, path.as_deref())
    };
    match isolation {
        Some(isolation) => crate::isolate::run_cases(todo, jobs, system_of, run, isolation.step_timeout, done),
        None => {
            if jobs > 1 && todo.len() > 1 {
                refuse_threads_for_one_instance_fmus(&system_of(todo.start))?;
            }
            run_cases(todo, jobs, system_of, run, done)
        }
    }
}

/// Threads share one process, which an FMU that declares
/// canBeInstantiatedOnlyOncePerProcess does not allow. A system that does
/// not load is left to fail as its cases' own outcome.
fn refuse_threads_for_one_instance_fmus((path, variant): &(PathBuf, Option<String>)) -> Result<(), Error> {
    let Ok(system) = System::load_variant(path, variant.as_deref(), false, crate::instance::Echo::stderr(3)) else {
        return Ok(());
    };
    match system.once_per_process_component() {
        Some(c) => Err(Error::new(format!(
            "component \"{}\": {} declares canBeInstantiatedOnlyOncePerProcess=\"true\", so its cases cannot run on \
             threads of one process: run the study with one job, or isolated (each worker a process)",
            c.name,
            c.instance.fmu.path.display()
        ))),
        None => Ok(()),
    }
}

/// Runs cases `todo` on `jobs` threads: case k on the system (path and
/// variant) `system_of(k)`, by `run`. Each thread keeps the systems it loaded and
/// resets one (fmi2Reset) for its next case; after a failed case it loads
/// it anew. `done` gets every outcome in case order, as soon as it and
/// every case before it have run; a failed case does not stop the others,
/// an error of `done` does.
pub fn run_cases<T: Send>(
    todo: std::ops::Range<usize>,
    jobs: usize,
    system_of: impl Fn(usize) -> (PathBuf, Option<String>) + Sync,
    run: impl Fn(&System, usize) -> Result<T, String> + Sync,
    mut done: impl FnMut(usize, &Result<T, String>) -> Result<(), Error> + Send,
) -> Result<(), Error> {
    let next = AtomicUsize::new(todo.start);
    let finished: Mutex<BTreeMap<usize, Result<T, String>>> = Mutex::default();
    let ready = Condvar::new();
    let threads = jobs.clamp(1, todo.len().max(1));
    let workers_left = AtomicUsize::new(threads);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut kept = Kept::new();
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= todo.end {
                        break;
                    }
                    let outcome = run_kept(&mut kept, system_of(k), |_| {}, |system| run(system, k));
                    finished.lock().unwrap_or_else(|e| e.into_inner()).insert(k, outcome);
                    ready.notify_one();
                }
                workers_left.fetch_sub(1, Ordering::Relaxed);
                ready.notify_one();
            });
        }
        // This thread hands the outcomes on in case order.
        for k in todo.clone() {
            let mut finished_now = finished.lock().unwrap_or_else(|e| e.into_inner());
            while !finished_now.contains_key(&k) {
                if workers_left.load(Ordering::Relaxed) == 0 {
                    return Err(Error::new(format!("case {k} did not run")));
                }
                finished_now =
                    ready.wait_timeout(finished_now, std::time::Duration::from_millis(50)).unwrap_or_else(|e| e.into_inner()).0;
            }
            let outcome = finished_now.remove(&k).expect("present");
            drop(finished_now);
            if let Err(e) = done(k, &outcome) {
                // Let the workers finish early.
                next.store(todo.end, Ordering::Relaxed);
                return Err(e);
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_is_the_product_with_the_last_axis_fastest() {
        let study = Study::parse(
            r#"system = "s.ssp"
               [[grid]]
               variable = "a.x"
               values = [1, 2]
               [[grid]]
               variable = "b.y"
               range = { from = 0.0, to = 1.0, count = 3 }
               [ties]
               "c.z" = "a.x"
               [set]
               "d.w" = true
            "#,
            "s",
        )
        .unwrap();
        assert_eq!(study.variables, ["a.x", "b.y"]);
        let cases: Vec<Vec<&str>> = study.cases.iter().map(|c| c.iter().map(String::as_str).collect()).collect();
        assert_eq!(cases, [["1", "0"], ["1", "0.5"], ["1", "1"], ["2", "0"], ["2", "0.5"], ["2", "1"]]);
        let p = study.parameters(4);
        assert_eq!(p, [("d.w", "true"), ("a.x", "2"), ("b.y", "0.5"), ("c.z", "2")].map(|(a, b)| (a.to_string(), b.to_string())));
    }

    #[test]
    fn random_cases_follow_the_seed_and_the_bounds() {
        let text = |seed: u64| {
            format!(
                "system = \"s.ssp\"\n[random]\ncount = 200\nseed = {seed}\n[[random.variable]]\nvariable = \"a.x\"\nuniform = [2.0, 3.0]\n\
                 [[random.variable]]\nvariable = \"b.y\"\nnormal = [10.0, 0.5]\n"
            )
        };
        let a = Study::parse(&text(1), "s").unwrap();
        assert_eq!(a.cases, Study::parse(&text(1), "s").unwrap().cases);
        assert_ne!(a.cases, Study::parse(&text(2), "s").unwrap().cases);
        let column = |k: usize| a.cases.iter().map(|c| c[k].parse::<f64>().unwrap()).collect::<Vec<_>>();
        assert!(column(0).iter().all(|x| (2.0..=3.0).contains(x)));
        let mean = column(1).iter().sum::<f64>() / 200.0;
        assert!((mean - 10.0).abs() < 0.15, "{mean}");
    }

    #[test]
    fn bad_study_files_say_what_is_wrong() {
        for (text, words) in [
            ("system = \"s\"\n", "one way"),
            ("system = \"s\"\n[[grid]]\nvariable = \"a\"\n", "either values or range"),
            ("system = \"s\"\n[[grid]]\nvariable = \"a\"\nvalues = [1]\n[ties]\n\"b\" = \"c\"\n", "not a case variable"),
            ("system = \"s\"\n[[case]]\na = 1\n[[case]]\nb = 2\n", "other variables"),
            ("system = \"s\"\nstop = 1\n[[case]]\na = 1\n", "unknown field"),
            ("system = \"s\"\n[[case]]\na = 1\n[[metric]]\nname = \"a\"\nkind = \"rms\"\nsignal = \"x\"\n", "is taken"),
            (
                "system = \"s\"\n[[case]]\na = 1\n[[metric]]\nname = \"m\"\nkind = \"median\"\nsignal = \"x\"\n",
                "unknown kind \"median\"; the kinds are rms, maxabs",
            ),
            (
                "system = \"s\"\n[[case]]\na = 1\n[[metric]]\nname = \"m\"\nkind = \"rms\"\nsignal = \"x\"\nwindow = 2\n",
                "unknown key \"window\"",
            ),
            ("system = \"s\"\n[[case]]\na = 1\n[[metric]]\nname = \"m\"\nkind = \"rms\"\n", "needs a signal"),
            ("system = \"s\"\n[[case]]\nsystem = \"t\"\n[ties]\n\"b\" = \"system\"\n", "cannot be tied"),
            ("system = \"s\"\n[[case]]\na = 1\n[series]\ninterval = -1\n", "series.interval"),
            ("system = \"s\"\nstep = -1\n[[case]]\na = 1\n", "finite positive"),
        ] {
            let e = Study::parse(text, "s").unwrap_err();
            assert!(e.0.contains(words), "{text}: {}", e.0);
        }
    }

    /// A client kind of two parts that counts the points it sees and reads a case parameter.
    struct Counting;

    impl MetricKinds for Counting {
        fn kinds(&self) -> Vec<&'static str> {
            vec!["count"]
        }
        fn parts(&self, spec: &MetricSpec) -> Result<Vec<String>, Error> {
            match spec.options.get("scale") {
                Some(toml::Value::Float(_)) => Ok(vec!["points".into(), "scaled".into()]),
                _ => Err(Error::new("needs a scale")),
            }
        }
        fn metric(&self, spec: &MetricSpec, parameters: &[(String, String)]) -> Result<Box<dyn Metric>, Error> {
            struct Points(f64, f64);
            impl Metric for Points {
                fn start(&mut self, _: &[Column]) -> Result<(), Error> {
                    Ok(())
                }
                fn observe(&mut self, _: f64, _: &[f64]) -> Flow {
                    self.0 += 1.0;
                    Flow::Continue
                }
                fn results(&self) -> Vec<(String, f64)> {
                    vec![("scaled".into(), self.0 * self.1), ("points".into(), self.0)]
                }
            }
            let scale = spec.options["scale"].as_float().expect("checked by parts");
            let gain: f64 = parameters.iter().find(|(n, _)| n == "a.k").map_or(1.0, |(_, v)| v.parse().unwrap());
            Ok(Box::new(Points(0.0, scale * gain)))
        }
    }

    #[test]
    fn a_client_kind_gives_named_columns_and_a_system_variable_picks_files() {
        let text = "system = \"s.ssp\"\n[[grid]]\nvariable = \"system\"\nvalues = [\"x.ssp\", \"y/z.ssp\"]\n\
                    [[grid]]\nvariable = \"a.k\"\nvalues = [2.0]\n[[metric]]\nname = \"n\"\nkind = \"count\"\nscale = 0.5\n";
        let kinds = Some(Kinds(std::sync::Arc::new(Counting)));
        let study = Study::parse_with(text, "s", Path::new("/base"), kinds.clone()).unwrap();
        assert_eq!(study.header(), ["case", "system", "a.k", "n.points", "n.scaled", "status", "error"]);
        assert_eq!(study.system_of(1).0, Path::new("/base/y/z.ssp"));
        assert_eq!(study.parameters(1), [("a.k".to_string(), "2".to_string())], "system sets no parameter");
        let refused = Study::parse(text, "s").unwrap_err();
        assert!(refused.0.contains("unknown kind \"count\""), "{refused}");
        let bad = Study::parse_with(&text.replace("scale = 0.5", ""), "s", Path::new("/"), kinds).unwrap_err();
        assert!(bad.0.contains("metric \"n\": needs a scale"), "{bad}");
        let Kinds(counting) = study.kinds.clone().unwrap();
        let StudyMetric::Client { spec, .. } = &study.metrics[0] else { panic!("a client metric") };
        let mut metric = counting.metric(spec, &study.parameters(0)).unwrap();
        metric.observe(0.0, &[]);
        assert_eq!(metric.results()[0], ("scaled".to_string(), 1.0));
    }

    #[test]
    fn statistics_match_their_definitions() {
        let spec = |kind| StatisticSpec { name: "m".into(), kind, signal: "a".into(), minus: Some("b".into()), after: Some(1.0) };
        let columns = [Column { name: "a".into(), unit: None }, Column { name: "b".into(), unit: None }];
        let results = |kind| {
            let mut s = Statistic::new(spec(kind));
            s.start(&columns).unwrap();
            for k in 0..=30 {
                let t = k as f64 * 0.1;
                s.observe(t, &[t * t + 1.0, 1.0]);
            }
            s.value()
        };
        // a − b = t² on [1, 3], sampled every 0.1.
        let samples: Vec<f64> = (10..=30).map(|k| (k as f64 * 0.1).powi(2)).collect();
        let n = samples.len() as f64;
        assert!((results(MetricKind::Mean) - samples.iter().sum::<f64>() / n).abs() < 1e-12);
        assert!((results(MetricKind::Rms) - (samples.iter().map(|x| x * x).sum::<f64>() / n).sqrt()).abs() < 1e-12);
        assert!((results(MetricKind::Maxabs) - 9.0).abs() < 1e-12);
        assert!((results(MetricKind::Final) - 9.0).abs() < 1e-12);
        // Trapezoids on t²: 26/3 plus h²/6·(3 − 1) = 26/3 + 0.00333.
        assert!((results(MetricKind::Integral) - (26.0 / 3.0 + 0.01 / 6.0 * 2.0)).abs() < 1e-9);
    }
}
