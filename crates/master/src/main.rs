//! `master`: run FMI 2.0 Co-Simulation FMUs and SSP systems of them.
//!
//! `master run <system.ssp|system.ssd|model.fmu> [--stop-time S] [--step H]
//!   [--param component.variable=value ...] [--input inputs.csv]
//!   [--output results.csv] [--output-interval DT] [--plot plot.png]`
//!
//! `master inspect <system>` lists components, variables and connections.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use master::run::{run, Options};
use master::system::{Ended, Scheme, System};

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
        /// Communication step [s]; default: the SSD's annotation, else the
        /// smallest DefaultExperiment stepSize of the FMUs.
        #[arg(long)]
        step: Option<f64>,
        /// Set a parameter before initialization: component.variable=value.
        #[arg(long = "param", value_name = "COMPONENT.VARIABLE=VALUE")]
        params: Vec<String>,
        /// Feed unconnected inputs from a CSV (time, component.variable...).
        #[arg(long)]
        input: Option<PathBuf>,
        /// Results file.
        #[arg(long, default_value = "results.csv")]
        output: PathBuf,
        /// Time between result rows [s]; default: every step.
        #[arg(long)]
        output_interval: Option<f64>,
        /// Draw the main signals into a PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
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
    },
    /// List the components, their variables and the connections.
    Inspect { system: PathBuf },
    /// Run a study: `thesis` is the thesis's matrix of tubes, controllers and frequencies.
    Experiment {
        /// The study; only `thesis`.
        study: String,
        /// Folder for summary.csv, summary.md and the plots.
        #[arg(long)]
        out: PathBuf,
        /// Folder with rig.ssp and rig-long.ssp.
        #[arg(long, default_value = "fmu")]
        systems: PathBuf,
        /// The equal gain for P, PD and PZ [A/m].
        #[arg(long, default_value_t = controller_equal_gain())]
        kp: f64,
        /// Runs at a time; default: one per core. The results do not depend on it.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
        jobs: Option<u32>,
    },
}

/// The documented equal gain (the controller FMU's default Kp).
fn controller_equal_gain() -> f64 {
    7.5
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { system, stop_time, step, params, input, output, output_interval, plot, gauss_seidel, threads, debug_logging } => {
            if gauss_seidel && threads > 1 {
                eprintln!("master: --threads needs the Jacobi scheme: Gauss-Seidel steps one instance after another");
                return ExitCode::FAILURE;
            }
            let options = Options {
                system,
                stop_time,
                step,
                params,
                input,
                output: output.clone(),
                output_interval,
                plot,
                scheme: if gauss_seidel { Scheme::GaussSeidel } else { Scheme::Jacobi },
                threads: threads as usize,
                logging_on: debug_logging,
                progress: true,
            };
            match run(&options) {
                Err(e) => {
                    eprintln!("master: {e}");
                    ExitCode::FAILURE
                }
                Ok(summary) => {
                    println!("{}", summary.line());
                    match summary.ended {
                        Ended::Completed => ExitCode::SUCCESS,
                        Ended::TerminatedBy { instance, time } => {
                            println!("{instance} ended the simulation at t = {time}");
                            ExitCode::SUCCESS
                        }
                        Ended::Failed { time, error } => {
                            eprintln!("master: stopped at t = {time}: {error}; the results so far are in {}", output.display());
                            ExitCode::FAILURE
                        }
                    }
                }
            }
        }
        Command::Experiment { study, out, systems, kp, jobs } => {
            if study != "thesis" {
                eprintln!("master: unknown study \"{study}\"; the studies are: thesis");
                return ExitCode::FAILURE;
            }
            let jobs = jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
            match master::experiment::thesis(&systems, &out, kp, jobs) {
                Ok(results) => {
                    println!("{} cases; wrote {}/summary.csv, summary.md, tracking.png, errors.png, efficiency.png", results.len(), out.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("master: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Inspect { system } => match System::load(&system, false, 3) {
            Err(e) => {
                eprintln!("master: {e}");
                ExitCode::FAILURE
            }
            Ok(sys) => {
                println!("system {} ({} components)", sys.name, sys.components.len());
                for c in &sys.components {
                    println!("  {} = {}", c.name, c.instance.fmu.path.display());
                    for v in &c.instance.fmu.description.model_variables.variables {
                        println!("    {:<20} {:<20} {:?}", v.name, v.causality(), v.var_type());
                    }
                }
                println!("unconnected inputs: {}", sys.free_inputs().join(", "));
                ExitCode::SUCCESS
            }
        },
    }
}
