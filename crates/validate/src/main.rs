//! `master-validate`, which `master validate` runs: prints what was
//! checked, the notes and every problem; exit 1 on a problem or an
//! unreadable input, 2 on a usage error.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Check an FMU (.fmu) or a system (.ssp, .ssd) against the FMI 2.0 and SSP
/// 1.0 schemas and the rules fmpy.validation checks.
#[derive(Parser)]
#[command(name = "master validate", version)]
struct Args {
    path: PathBuf,
    /// Which SSD of an .ssp (its file name without .ssd); default: all of them.
    #[arg(long)]
    variant: Option<String>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let report = match validate::validate(&args.path, args.variant.as_deref()) {
        Ok(report) => report,
        Err(e) => {
            eprintln!("master: {e}");
            return ExitCode::FAILURE;
        }
    };
    for line in &report.checked {
        println!("checked {line}");
    }
    for note in &report.notes {
        println!("note: {note}");
    }
    let path = args.path.display();
    if report.is_valid() {
        println!("{path}: valid");
        return ExitCode::SUCCESS;
    }
    let n = report.problems.len();
    println!("{path}: {n} problem{}", if n == 1 { "" } else { "s" });
    for problem in &report.problems {
        println!("  {problem}");
    }
    ExitCode::FAILURE
}
