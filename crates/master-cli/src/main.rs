//! `master`: run FMI 2.0 Co-Simulation FMUs and SSP systems of them.
//!
//! `master run <system.ssp|system.ssd|model.fmu> [--stop-time S] [--step H]
//!   [--param component.variable=value ...] [--input inputs.csv]
//!   [--output results.csv] [--output-interval DT] [--plot plot.png [--plot-vars a,b]]`
//!
//! `master inspect <system>` lists components, variables and unconnected inputs.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use master::observer::{Column, Ended, Flow, Observer};
use master::plot::Plotter;
use master::results::CsvWriter;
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
    /// Simulate a system (.ssp, .ssd) or a single FMU and write a CSV.
    Run {
        system: PathBuf,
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
        /// Results file; default: results/<system name>.csv.
        #[arg(long)]
        output: Option<PathBuf>,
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
        /// Ask the FMUs for debug logging.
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
    },
    /// List the components, their variables and the unconnected inputs.
    Inspect { system: PathBuf },
    /// Pack a system (.ssp or .ssd) of FMI 2.0 CS FMUs into one FMI 2.0 CS FMU.
    Pack {
        system: PathBuf,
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

fn run(cli: RunArgs) -> Result<ExitCode, Error> {
    let system = System::load(&cli.system, cli.debug_logging, 1)?;
    let parameters = cli
        .params
        .iter()
        .map(|p| {
            p.split_once('=')
                .map(|(t, v)| (t.to_string(), v.to_string()))
                .ok_or_else(|| Error::new(format!("--param \"{p}\": expected component.variable=value")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let settings = Settings {
        stop_time: cli.stop_time,
        step: cli.step,
        scheme: cli.gauss_seidel.then_some(Scheme::GaussSeidel),
        threads: cli.threads as usize,
        parameters,
        input: cli.input.clone(),
        allow_nonfinite: cli.allow_nonfinite,
        step_timeout: match cli.step_timeout {
            None => None,
            Some(s) if s.is_finite() && s > 0.0 => Some(std::time::Duration::from_secs_f64(s)),
            Some(s) => return Err(Error::new(format!("--step-timeout {s}: expected a positive number of seconds"))),
        },
    };
    let run = Run::new(&system, &settings)?;
    let every = match cli.output_interval {
        None => 1,
        Some(dt) if dt >= run.step => ((dt / run.step).round() as u64).max(1),
        Some(dt) => return Err(Error::new(format!("--output-interval {dt} is shorter than the step {}", run.step))),
    };
    let output = match &cli.output {
        Some(path) => path.clone(),
        None => {
            std::fs::create_dir_all("results").map_err(|e| Error::new(format!("cannot create results/: {e}")))?;
            PathBuf::from("results").join(format!("{}.csv", system.name))
        }
    };
    let mut csv = CsvWriter::new(&output, every, run.threads <= 1);
    let mut progress =
        Progress { bar: indicatif::ProgressBar::hidden(), steps: run.steps(), began: Instant::now(), shown: false, seen: 0 };
    let mut plotter = cli.plot.as_ref().map(|path| Plotter::new(path, &system.name, cli.plot_vars.clone()));
    let mut observers: Vec<&mut dyn Observer> = vec![&mut csv, &mut progress];
    if let Some(p) = plotter.as_mut() {
        observers.push(p);
    }
    let report = run.execute(&system, &mut observers)?;
    println!(
        "simulated {:.6} s in {:.3} s wall time (real-time factor {:.1}), {} steps of {} instances",
        report.simulated,
        report.wall,
        report.simulated / report.wall.max(1e-9),
        report.steps,
        system.components.len()
    );
    Ok(match report.ended {
        Ended::Completed | Ended::Stopped { .. } => ExitCode::SUCCESS,
        Ended::TerminatedBy { instance, time } => {
            println!("{instance} ended the simulation at t = {time}");
            ExitCode::SUCCESS
        }
        Ended::Failed { time, error } => {
            eprintln!("master: stopped at t = {time}: {error}; the results so far are in {}", output.display());
            ExitCode::FAILURE
        }
    })
}

struct RunArgs {
    system: PathBuf,
    stop_time: Option<f64>,
    step: Option<f64>,
    params: Vec<String>,
    input: Option<PathBuf>,
    output: Option<PathBuf>,
    output_interval: Option<f64>,
    plot: Option<PathBuf>,
    plot_vars: Option<Vec<String>>,
    gauss_seidel: bool,
    threads: u32,
    debug_logging: bool,
    allow_nonfinite: bool,
    step_timeout: Option<f64>,
}

fn inspect(path: &std::path::Path) -> Result<(), Error> {
    let sys = System::load(path, false, 3)?;
    println!("system {} ({} components)", sys.name, sys.components.len());
    for c in &sys.components {
        println!("  {} = {}", c.name, c.instance.fmu.path.display());
        for v in &c.instance.fmu.description.model_variables.variables {
            println!("    {:<20} {:<20} {}", v.name, v.causality(), v.kind().as_str());
        }
    }
    println!("unconnected inputs: {}", sys.free_inputs().join(", "));
    Ok(())
}

/// Writes `out`: the engine library as binaries/linux64/<id>.so, the system
/// description and the files it names under resources/, and the
/// modelDescription the engine builds from them (the same it builds again
/// at fmi2Instantiate, so the GUIDs agree).
fn pack(system: &Path, out: &Path, engine: Option<PathBuf>) -> Result<(), Error> {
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
    let source = System::load(system, false, 3)?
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

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Run {
            system,
            stop_time,
            step,
            params,
            input,
            output,
            output_interval,
            plot,
            plot_vars,
            gauss_seidel,
            threads,
            debug_logging,
            allow_nonfinite,
            step_timeout,
        } => run(RunArgs {
            system,
            stop_time,
            step,
            params,
            input,
            output,
            output_interval,
            plot,
            plot_vars,
            gauss_seidel,
            threads,
            debug_logging,
            allow_nonfinite,
            step_timeout,
        }),
        Command::Inspect { system } => inspect(&system).map(|()| ExitCode::SUCCESS),
        Command::Pack { system, out, engine } => pack(&system, &out, engine).map(|()| ExitCode::SUCCESS),
    };
    result.unwrap_or_else(|e| {
        eprintln!("master: {e}");
        ExitCode::FAILURE
    })
}
