//! `rig`: the rig's own tools, on the general engine.
//!
//! - `rig study thesis --out DIR [--systems fmu] [--kp 7.5] [--jobs N]`: the
//!   thesis matrix and each controller's gain scan (crates/rig/studies/);
//!   writes summary.csv, summary.md, the plots and the results tables.
//! - `rig study tubes --out DIR`: tracking error against tube length.
//! - `rig study FILE.toml --out DIR [--series]`: any study file, with the
//!   rig's `thesis` metric kind besides the engine's.
//! - `rig ssd --out DIR`: writes the variants' SSDs (rig.ssd, rig-long.ssd).
//! - `rig reference [--system fmu/rig.ssp] [--stop S] [--delta D] [--csv FILE]`:
//!   the monolithic rig with the system's bound values (PZ at the documented
//!   equal gain, 1 Hz), its wall time and final position, for the benchmark.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use controller::{ControllerParams, Mode};
use rig::variants::{ssd, Variant};

#[derive(Parser)]
#[command(name = "rig", about = "The servo-pneumatic rig: studies, system descriptions and the monolithic reference")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a study: `thesis` is the thesis's matrix of tubes, controllers and
    /// frequencies; `tubes` the tracking error against tube length; a .toml
    /// path is a study file, which may use the rig's `thesis` metric kind.
    Study {
        /// thesis, tubes, or a study file (.toml).
        study: String,
        /// Folder for summary.csv, summary.md and the plots.
        #[arg(long)]
        out: PathBuf,
        /// Folder with rig.ssp and rig-long.ssp.
        #[arg(long, default_value = "fmu")]
        systems: PathBuf,
        /// The equal gain for P, PD and PZ [A/m]; default: chosen by the gain
        /// scan, the largest at which P holds on both tubes.
        #[arg(long)]
        kp: Option<f64>,
        /// Runs at a time; default: one per core. The results do not depend on it.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
        jobs: Option<u32>,
        /// The cylinder's chamber model: 1 energy equation (default), 0 polytropic.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(i32).range(0..=1))]
        thermal_model: i32,
        /// For a study file: also write each case's time series to DIR/cases/<case>.csv.
        #[arg(long)]
        series: bool,
    },
    /// Tune PZ's poles at each variant's operating point (1 Hz, PZ at the
    /// equal gain), for both chamber models; --write updates crates/rig/src/tuned.rs.
    Tune {
        /// Folder with rig.ssp and rig-long.ssp.
        #[arg(long, default_value = "fmu")]
        systems: PathBuf,
        /// The equal gain [A/m]; default: the controller FMU's Kp.
        #[arg(long, default_value_t = ControllerParams::DEFAULT.kp)]
        kp: f64,
        /// Rewrite crates/rig/src/tuned.rs with the result.
        #[arg(long)]
        write: bool,
    },
    /// Write the variants' SSDs into a folder.
    Ssd {
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the monolithic rig and print its wall time and final position.
    Reference {
        /// The built system whose bound values it takes.
        #[arg(long, default_value = "fmu/rig.ssp")]
        system: PathBuf,
        #[arg(long, default_value_t = 10.0)]
        stop: f64,
        /// Internal step [s].
        #[arg(long, default_value_t = 2e-4)]
        delta: f64,
        /// Also write time and piston position every millisecond.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
}

fn tune(systems: &std::path::Path, kp: f64, write: bool) -> Result<(), String> {
    use cylinder::ThermalModel;
    let mut lines = Vec::new();
    for model in [ThermalModel::Energy, ThermalModel::Polytropic] {
        for variant in Variant::ALL {
            let tuned = rig::tune::tune(systems, variant, model, kp).map_err(|e| e.to_string())?;
            for (k, r) in tuned.rounds.iter().enumerate() {
                println!(
                    "{} {model:?} round {k}: ω_p {} rad/s, ζ_p {} → settled at x {:.2} mm, p_a {:.3} bar, p_b {:.3} bar; e_rms {:.2} mm",
                    variant.name(),
                    r.poles.omega,
                    r.poles.zeta,
                    r.operating.x * 1e3,
                    r.operating.p_a * 1e-5,
                    r.operating.p_b * 1e-5,
                    r.e_rms * 1e3
                );
            }
            println!("{} {model:?}: tuned ω_p {} rad/s, ζ_p {}", variant.name(), tuned.poles.omega, tuned.poles.zeta);
            lines.push(format!(
                "    (\"{}\", ThermalModel::{model:?}, {:?}, {:?}),",
                variant.name(),
                tuned.poles.omega,
                tuned.poles.zeta
            ));
        }
    }
    if write {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/tuned.rs");
        let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
        let head = &text[..text.find("pub const TUNED").ok_or("tuned.rs has no TUNED")?];
        let body = format!("pub const TUNED: [(&str, ThermalModel, f64, f64); {}] = [\n{}\n];\n", lines.len(), lines.join("\n"));
        std::fs::write(&path, format!("{head}{body}")).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Study { study, out, systems, kp, jobs, thermal_model, series } => {
            let jobs_or_cores = jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
            if study.ends_with(".toml") {
                rig::studies::run_file(std::path::Path::new(&study), &out, jobs_or_cores, series)
                    .map_err(|e| e.to_string())
                    .and_then(|(ran, failed)| {
                        println!("ran {ran} cases, {failed} failed; wrote {}/results.csv", out.display());
                        if failed == 0 {
                            Ok(())
                        } else {
                            Err(format!("{failed} of {ran} cases failed; see results.csv"))
                        }
                    })
            } else if study == "tubes" {
                let kp = kp.unwrap_or(ControllerParams::DEFAULT.kp);
                rig::tubes::run(&systems, &out, kp, jobs_or_cores)
                    .map_err(|e| e.to_string())
                    .map(|rows| println!("{} rows; wrote {}/tubes.csv, tubes.md, tubes.png", rows.len(), out.display()))
            } else if study != "thesis" {
                Err(format!("unknown study \"{study}\"; the studies are: thesis, tubes, or a study file (.toml)"))
            } else {
                rig::thesis::run_with(&systems, &out, kp, jobs_or_cores, cylinder::ThermalModel::from_index(thermal_model)).map_err(|e| e.to_string()).map(|(results, kp)| {
                    println!(
                        "{} cases at the equal gain {kp} A/m; wrote {}/summary.csv, summary.md, tracking.png, errors.png, efficiency.png",
                        results.len(),
                        out.display()
                    )
                })
            }
        }
        Command::Tune { systems, kp, write } => tune(&systems, kp, write),
        Command::Ssd { out } => Variant::ALL.into_iter().try_for_each(|v| {
            let path = out.join(format!("{}.ssd", v.name()));
            std::fs::write(&path, ssd(v)).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            println!("wrote {}", path.display());
            Ok(())
        }),
        Command::Reference { system, stop, delta, csv } => {
            rig::RigParams::from_system(&system, Mode::PZ, ControllerParams::DEFAULT.kp, 1.0).and_then(|params| {
                let began = std::time::Instant::now();
                let states = rig::reference(&params, stop, delta, 1e-3);
                let wall = began.elapsed().as_secs_f64();
                println!("wall {wall:.4} s, final x {:.6} m, {} samples", states.last().map_or(f64::NAN, |s| s.x), states.len());
                let Some(path) = csv else { return Ok(()) };
                let write = || -> std::io::Result<()> {
                    let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
                    writeln!(out, "time,cylinder.x")?;
                    for s in &states {
                        writeln!(out, "{},{}", s.t, s.x)?;
                    }
                    out.flush()
                };
                write().map_err(|e| format!("cannot write {}: {e}", path.display()))
            })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rig: {e}");
            ExitCode::FAILURE
        }
    }
}
