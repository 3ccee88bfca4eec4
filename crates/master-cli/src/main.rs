//! `master`: run FMI 2.0 Co-Simulation FMUs and SSP systems of them; a client of the engine.
//!
//! `master run <system.ssp|system.ssd|model.fmu> [--variant NAME] [--stop-time S] [--step H]
//!   [--param component.variable=value ...] [--input inputs.csv]
//!   [--output results.csv|results.mat] [--record PATTERN ...] [--output-interval DT]
//!   [--plot plot.png [--plot-vars a,b]] [--log-level LEVEL] [--log-file FILE] [--trace-fmi-calls]`
//!
//! `master inspect <system> [--json]` lists components, variables,
//! connections and unconnected inputs; `master study FILE.toml --out DIR`
//! runs a parameter study; `master pack` packs a system as one FMU.
//!
//! Exit status: 0 success, 1 a failed run or a bad model or system, 2 a
//! usage error.

mod study;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use master::observer::{Column, Ended, Flow, Observer};
use master::plot::Plotter;
use master::results::{CsvWriter, MatWriter, Recorded};
use master::run::{Run, Settings};
use master::spec::Scheme;
use master::system::System;
use master::Error;

#[derive(Parser)]
#[command(name = "master", version, about = "Co-simulation master for FMI 2.0 Co-Simulation FMUs and SSP 1.0 systems")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a system (.ssp, .ssd) or a single FMU and write the results (CSV or MAT).
    #[command(allow_negative_numbers = true)]
    Run(Box<RunArgs>),
    /// List the components (FMU, version, GUID), their variables (causality,
    /// type, unit, start, bound value), the connections and the unconnected inputs.
    Inspect {
        system: PathBuf,
        /// Which SSD of an .ssp (its file name without .ssd); default: SystemStructure.
        #[arg(long)]
        variant: Option<String>,
        /// As JSON, for scripts.
        #[arg(long)]
        json: bool,
    },
    /// Check an FMU (.fmu) or a system (.ssp, .ssd) against the FMI 2.0 and
    /// SSP 1.0 schemas and the rules fmpy.validation checks; every problem is
    /// listed, and the exit status is 1 if there is one. A system is also
    /// loaded (its FMUs instantiated, not run) once all its files are valid.
    Validate {
        path: PathBuf,
        /// Which SSD of an .ssp (its file name without .ssd); default: all of them.
        #[arg(long)]
        variant: Option<String>,
    },
    /// Run a parameter study (a TOML study file) into DIR/results.csv.
    Study(study::StudyArgs),
    /// Pack a system (.ssp or .ssd) of FMI 2.0 CS FMUs into one FMI 2.0 CS FMU.
    Pack {
        system: PathBuf,
        /// Which SSD of an .ssp (its file name without .ssd); default: SystemStructure.
        #[arg(long)]
        variant: Option<String>,
        /// The FMU to write.
        #[arg(long)]
        out: PathBuf,
        /// The packed-system engine library; default: libpacked.so beside this program.
        #[arg(long)]
        engine: Option<PathBuf>,
    },
}

/// A progress bar for runs longer than a second.
struct Progress {
    bar: indicatif::ProgressBar,
    steps: u64,
    began: Instant,
    shown: bool,
    seen: u64,
}

impl Observer for Progress {
    fn wants(&self, step: u64, _last: bool) -> bool {
        step.is_multiple_of(256)
    }

    fn sample(&mut self, t: f64, _: &[f64]) -> Result<Flow, Error> {
        self.seen += 256;
        if !self.shown && self.began.elapsed().as_secs_f64() > 1.0 {
            self.shown = true;
            self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            self.bar.set_length(self.steps);
            self.bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% t = {msg} s, {eta} left")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
        if self.shown {
            self.bar.set_position(self.seen.min(self.steps));
            self.bar.set_message(format!("{t:.3}"));
        }
        Ok(Flow::Continue)
    }

    fn finish(&mut self, _: &Ended) -> Result<(), Error> {
        self.bar.finish_and_clear();
        Ok(())
    }

    fn start(&mut self, _: &[Column]) -> Result<(), Error> {
        self.began = Instant::now();
        Ok(())
    }
}

/// Why the command failed: how the user called it (exit 2), or the model,
/// the system or the run (exit 1).
enum Failure {
    Usage(String),
    Run(Error),
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure::Run(e)
    }
}

fn run(cli: RunArgs) -> Result<ExitCode, Failure> {
    let level = if cli.debug_logging { Some("debug") } else { cli.log_level.as_deref() };
    // At the default level, errors are quoted by the report of the call that failed.
    let (echo_from, echo_upto, debug) = match level {
        Some("error") => (3, i32::MAX, false),
        Some("info") => (0, i32::MAX, false),
        Some("debug") => (0, i32::MAX, true),
        _ => (1, 2, false), // warning and discard
    };
    let parameters = cli
        .params
        .iter()
        .map(|p| {
            p.split_once('=')
                .map(|(t, v)| (t.to_string(), v.to_string()))
                .ok_or_else(|| Failure::Usage(format!("--param \"{p}\": expected component.variable=value")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    for (flag, value) in [("--step", cli.step), ("--stop-time", cli.stop_time), ("--output-interval", cli.output_interval)] {
        if let Some(v) = value.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Failure::Usage(format!("{flag} {v}: expected a finite positive number of seconds")));
        }
    }
    let step_timeout = match cli.step_timeout {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => Some(std::time::Duration::from_secs_f64(s)),
        Some(s) => return Err(Failure::Usage(format!("--step-timeout {s}: expected a positive number of seconds"))),
    };
    let extension = cli.output.as_ref().map(|p| p.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase());
    if let Some(e) = extension.as_deref().filter(|e| *e != "csv" && *e != "mat") {
        return Err(Failure::Usage(format!("--output: \".{e}\" is not a results format; give a .csv or a .mat file")));
    }
    let file = match &cli.log_file {
        None => None,
        Some(path) => Some(std::sync::Mutex::new(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| Failure::Usage(format!("--log-file {}: {e}", path.display())))?,
        ))),
    };
    let echo = master::instance::Echo { from: echo_from, upto: echo_upto, trace: cli.trace_fmi_calls, file };
    let logging = master::instance::Logging::Echo(std::sync::Arc::new(echo));
    let system = System::load_variant(&cli.system, cli.variant.as_deref(), debug, logging)?;
    let settings = Settings {
        stop_time: cli.stop_time,
        step: cli.step,
        scheme: cli.gauss_seidel.then_some(Scheme::GaussSeidel),
        threads: cli.threads as usize,
        parameters: parameters.clone(),
        input: cli.input.clone(),
        allow_nonfinite: cli.allow_nonfinite,
        step_timeout,
    };
    let run = Run::new(&system, &settings)?;
    let outputs: Vec<Column> = system.outputs().into_iter().map(|(name, unit)| Column { name, unit }).collect();
    master::results::select(&outputs, &cli.record).map_err(|e| Failure::Usage(e.to_string()))?;
    let every =
        master::results::every(cli.output_interval, run.step).map_err(|e| Failure::Usage(format!("--output-interval: {e}")))?;
    let output = match &cli.output {
        Some(path) => path.clone(),
        None => {
            std::fs::create_dir_all("results").map_err(|e| Error::new(format!("cannot create results/: {e}")))?;
            PathBuf::from("results").join(format!("{}.csv", system.name))
        }
    };
    let mut results: Box<dyn Observer> = if extension.as_deref() == Some("mat") {
        Box::new(Recorded::new(MatWriter::new(&output, every), cli.record.clone()))
    } else {
        Box::new(Recorded::new(CsvWriter::new(&output, every, run.threads <= 1), cli.record.clone()))
    };
    let mut progress =
        Progress { bar: indicatif::ProgressBar::hidden(), steps: run.steps(), began: Instant::now(), shown: false, seen: 0 };
    let title = if parameters.is_empty() {
        system.name.clone()
    } else {
        let set: Vec<String> = parameters.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        format!("{}: {}", system.name, set.join(", "))
    };
    let mut plotter = cli.plot.as_ref().map(|path| Plotter::new(path, &title, cli.plot_vars.clone()));
    let mut observers: Vec<&mut dyn Observer> = vec![results.as_mut(), &mut progress];
    if let Some(p) = plotter.as_mut() {
        observers.push(p);
    }
    let report = if cli.isolate {
        master::isolate::execute(&run, &system, &mut observers)?
    } else {
        run.execute(&system, &mut observers)?
    };
    let instances = system.components.len();
    eprintln!(
        "simulated {:.6} s in {:.3} s wall time (real-time factor {:.1}), {} steps of {instances} instance{}",
        report.simulated,
        report.wall,
        report.simulated / report.wall.max(1e-9),
        report.steps,
        if instances == 1 { "" } else { "s" }
    );
    Ok(match report.ended {
        Ended::Completed | Ended::Stopped { .. } => ExitCode::SUCCESS,
        Ended::TerminatedBy { instance, time } => {
            eprintln!("{instance} ended the simulation at t = {time}");
            ExitCode::SUCCESS
        }
        Ended::Failed { time, error } => {
            eprintln!("master: stopped at t = {time}: {error}; the results so far are in {}", output.display());
            ExitCode::FAILURE
        }
        Ended::Crashed { time, cause } => {
            eprintln!("master: stopped at t = {time}: {cause}; every completed row is in {}", output.display());
            ExitCode::FAILURE
        }
    })
}

#[derive(clap::Args)]
struct RunArgs {
    system: PathBuf,
    /// Which SSD of an .ssp (its file name without .ssd); default: SystemStructure.
    #[arg(long)]
    variant: Option<String>,
    /// Stop time [s]; default: the system's DefaultExperiment.
    #[arg(long)]
    stop_time: Option<f64>,
    /// Communication step [s]; default: the SSD's org.fmimaster.run
    /// annotation, else the smallest DefaultExperiment stepSize of the FMUs.
    #[arg(long)]
    step: Option<f64>,
    /// Set a parameter before initialization: component.variable=value.
    #[arg(long = "param", value_name = "COMPONENT.VARIABLE=VALUE")]
    params: Vec<String>,
    /// Feed unconnected inputs from a CSV (time, component.variable...).
    #[arg(long)]
    input: Option<PathBuf>,
    /// Results file, .csv or .mat (MAT-file version 4); default:
    /// results/<system name>.csv.
    #[arg(long)]
    output: Option<PathBuf>,
    /// Record only the outputs that match (a shell glob on
    /// component.variable; repeatable); default: every output.
    #[arg(long = "record", value_name = "PATTERN")]
    record: Vec<String>,
    /// Echo FMU messages of this status and worse: error, warning
    /// (default), info (every message), debug (info, and the FMUs' debug logging on).
    #[arg(long, value_parser = ["error", "warning", "info", "debug"])]
    log_level: Option<String>,
    /// Write the echoed messages (and the call trace) into this file instead of stderr.
    #[arg(long, value_name = "FILE")]
    log_file: Option<PathBuf>,
    /// Log every fmi2 call with its arguments and status, as fmusim's --log-fmi-calls.
    #[arg(long)]
    trace_fmi_calls: bool,
    /// Time between result rows [s]; default: every step.
    #[arg(long)]
    output_interval: Option<f64>,
    /// Draw the outputs into a PNG, one panel per unit.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The variables --plot draws (comma-separated); default: every output.
    #[arg(long, value_delimiter = ',')]
    plot_vars: Option<Vec<String>>,
    /// Step in the order of the connection graph instead of Jacobi.
    #[arg(long)]
    gauss_seidel: bool,
    /// Step the instances of a Jacobi step on this many threads (results
    /// bitwise the same as serial; pays only for costly doSteps).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
    threads: u32,
    /// The same as --log-level debug.
    #[arg(long)]
    debug_logging: bool,
    /// Go on when an FMU returns NaN or an infinity (by default the run
    /// stops with an error naming the instance, variable and time).
    #[arg(long)]
    allow_nonfinite: bool,
    /// End the run when one doStep takes longer than this [s], keeping
    /// every row so far (exit status 1).
    #[arg(long, value_name = "SECONDS")]
    step_timeout: Option<f64>,
    /// Run the FMUs in a child process: an FMU that crashes, aborts or (with
    /// --step-timeout) hangs ends the run with an error naming it and the
    /// time, and every completed row is kept.
    #[arg(long)]
    isolate: bool,
}

/// Prints what a system holds; a closed pipe (`| head`) ends it quietly.
fn inspect(path: &Path, variant: Option<&str>, json: bool) -> Result<(), Error> {
    let sys = System::load_variant(path, variant, false, master::instance::Echo::stderr(3))?;
    let is_ssp = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("ssp"));
    let variants = if is_ssp { System::variants(path)? } else { vec![] };
    let free = sys.free_inputs();
    let bound = |c: usize, vr: u32| sys.bindings.iter().find(|b| b.component == c && b.vr == vr).map(|b| b.value.to_string());
    let mut out = std::io::stdout().lock();
    let written = if json {
        let components: Vec<serde_json::Value> = sys
            .components
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let md = &c.instance.fmu.description;
                let variables: Vec<serde_json::Value> = md
                    .model_variables
                    .variables
                    .iter()
                    .map(|v| {
                        serde_json::json!({
                            "name": v.name, "causality": v.causality(), "type": v.kind().as_str(), "unit": v.unit(),
                            "start": v.start(), "bound": bound(k, v.value_reference), "description": v.description,
                        })
                    })
                    .collect();
                serde_json::json!({
                    "name": c.name, "fmu": md.model_name, "version": md.version, "guid": md.guid, "variables": variables,
                })
            })
            .collect();
        let connections: Vec<serde_json::Value> = sys
            .connections()
            .into_iter()
            .map(|c| {
                let mut entry = serde_json::json!({"from": c.from, "to": c.to});
                if let Some((factor, offset)) = c.linear {
                    entry["factor"] = factor.into();
                    entry["offset"] = offset.into();
                }
                if let Some(mapping) = c.mapping {
                    entry["mapping"] = mapping.iter().map(|&(s, t)| serde_json::json!([s, t])).collect();
                }
                entry
            })
            .collect();
        let doc = serde_json::json!({
            "system": sys.name, "variants": variants, "components": components, "connections": connections,
            "unconnected_inputs": free,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&doc).unwrap_or_default())
    } else {
        (|| -> std::io::Result<()> {
            let n = sys.components.len();
            writeln!(out, "system {} ({n} component{})", sys.name, if n == 1 { "" } else { "s" })?;
            if variants.len() > 1 {
                writeln!(out, "variants (--variant): {}", variants.join(", "))?;
            }
            for (k, c) in sys.components.iter().enumerate() {
                let md = &c.instance.fmu.description;
                writeln!(
                    out,
                    "  {}: FMU {} version {} GUID {}",
                    c.name,
                    md.model_name,
                    md.version.as_deref().unwrap_or("?"),
                    md.guid
                )?;
                writeln!(
                    out,
                    "    {:<20} {:<20} {:<8} {:<10} {:<14} {:<14} description",
                    "variable", "causality", "type", "unit", "start", "bound"
                )?;
                for v in &md.model_variables.variables {
                    writeln!(
                        out,
                        "    {:<20} {:<20} {:<8} {:<10} {:<14} {:<14} {}",
                        v.name,
                        v.causality(),
                        v.kind().as_str(),
                        v.unit().unwrap_or(""),
                        v.start().unwrap_or(""),
                        bound(k, v.value_reference).unwrap_or_default(),
                        v.description.as_deref().unwrap_or("")
                    )?;
                }
            }
            writeln!(out, "connections:")?;
            for c in sys.connections() {
                let how = match (c.linear, &c.mapping) {
                    (Some((factor, offset)), _) => format!(" (times {factor}, plus {offset})"),
                    (None, Some(mapping)) => {
                        let entries: Vec<String> = mapping.iter().map(|(s, t)| format!("{s} to {t}")).collect();
                        format!(" (mapped: {}; others pass)", entries.join(", "))
                    }
                    (None, None) => String::new(),
                };
                writeln!(out, "  {} -> {}{how}", c.from, c.to)?;
            }
            writeln!(out, "unconnected inputs: {}", free.join(", "))
        })()
    };
    match written {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::new(format!("cannot write: {e}"))),
        _ => Ok(()),
    }
}

/// Writes `out`: the engine library as binaries/linux64/<id>.so, the system
/// description and the files it names under resources/, and the
/// modelDescription the engine builds from them (the same it builds again
/// at fmi2Instantiate, so the GUIDs agree).
fn pack(system: &Path, variant: Option<&str>, out: &Path, engine: Option<PathBuf>) -> Result<(), Error> {
    let fail = |e: &dyn std::fmt::Display| Error::new(format!("master pack: {e}"));
    let engine = match engine {
        Some(path) => path,
        None => std::env::current_exe().map_err(|e| fail(&e))?.with_file_name("libpacked.so"),
    };
    let binary = std::fs::read(&engine).map_err(|e| {
        Error::new(format!(
            "cannot read the packed-system engine {}: {e} (build it with cargo build --release, or give --engine)",
            engine.display()
        ))
    })?;
    let source = System::load_variant(system, variant, false, master::instance::Echo::stderr(3))?
        .source
        .ok_or_else(|| Error::new(format!("{}: master pack takes an .ssp or an .ssd", system.display())))?;
    // The resources as the packed FMU will have them, staged to build its description.
    let staging = std::env::temp_dir().join(format!("fmimaster-pack-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    let staged = || -> Result<(String, String), Error> {
        std::fs::create_dir_all(&staging).map_err(|e| fail(&e))?;
        std::fs::write(staging.join(packed::SYSTEM_FILE), &source.ssd).map_err(|e| fail(&e))?;
        for file in &source.files {
            let target = staging.join(file);
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(|e| fail(&e))?;
            }
            std::fs::copy(source.dir.join(file), &target)
                .map_err(|e| Error::new(format!("cannot copy {}: {e}", file.display())))?;
        }
        let model = packed::PackedSystem::load(&staging.join(packed::SYSTEM_FILE), false).map_err(Error::new)?;
        let description = fmi2_export::model_description::model_description(&model);
        Ok((fmi2_export::Model::info(&model).identifier.to_string(), description))
    };
    let staged = staged();
    let written = staged.and_then(|(identifier, description)| {
        let file = std::fs::File::create(out).map_err(|e| Error::new(format!("cannot create {}: {e}", out.display())))?;
        let mut zip = zip::ZipWriter::new(file);
        let deflated = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        let mut add = |name: &str, data: &[u8], mode: u32| -> Result<(), Error> {
            zip.start_file(name, deflated.unix_permissions(mode)).map_err(|e| fail(&e))?;
            zip.write_all(data).map_err(|e| fail(&e))
        };
        add("modelDescription.xml", description.as_bytes(), 0o644)?;
        add(&format!("binaries/linux64/{identifier}.so"), &binary, 0o755)?;
        add(&format!("resources/{}", packed::SYSTEM_FILE), source.ssd.as_bytes(), 0o644)?;
        for file in &source.files {
            let data = std::fs::read(source.dir.join(file)).map_err(|e| fail(&e))?;
            add(&format!("resources/{}", file.display()), &data, 0o644)?;
        }
        zip.finish().map_err(|e| fail(&e))?;
        println!("packed {} as {} (modelIdentifier {identifier})", system.display(), out.display());
        Ok(())
    });
    let _ = std::fs::remove_dir_all(&staging);
    written
}

/// Runs `master-validate` beside this program: the schema check links
/// libxml2 (and through it ICU and libstdc++), whose loading would slow
/// every other command's start-up.
fn validate(path: &Path, variant: Option<&str>) -> Result<ExitCode, Error> {
    use std::os::unix::process::CommandExt;
    let program = std::env::current_exe()
        .ok()
        .and_then(|me| Some(me.parent()?.join("master-validate")))
        .filter(|p| p.is_file())
        .ok_or_else(|| Error::new("master-validate is not beside this program; build the workspace (cargo build --release)"))?;
    let mut command = std::process::Command::new(&program);
    command.arg(path);
    if let Some(v) = variant {
        command.args(["--variant", v]);
    }
    let e = command.exec();
    Err(Error::new(format!("cannot run {}: {e}", program.display())))
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Run(args) => run(*args),
        Command::Inspect { system, variant, json } => {
            inspect(&system, variant.as_deref(), json).map(|()| ExitCode::SUCCESS).map_err(Failure::Run)
        }
        Command::Validate { path, variant } => validate(&path, variant.as_deref()).map_err(Failure::Run),
        Command::Study(args) => {
            study::study(args).map(|all| if all { ExitCode::SUCCESS } else { ExitCode::FAILURE }).map_err(Failure::Run)
        }
        Command::Pack { system, variant, out, engine } => {
            pack(&system, variant.as_deref(), &out, engine).map(|()| ExitCode::SUCCESS).map_err(Failure::Run)
        }
    };
    result.unwrap_or_else(|failure| match failure {
        Failure::Usage(message) => {
            eprintln!("master: {message}");
            ExitCode::from(2)
        }
        Failure::Run(e) => {
            eprintln!("master: {e}");
            ExitCode::FAILURE
        }
    })
}
