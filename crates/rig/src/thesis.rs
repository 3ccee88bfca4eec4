//! The thesis study end to end: the matrix and the gain scans on the
//! engine ([`crate::study`]), then the summary files and the plots
//! ([`crate::plots`]).

use std::path::Path;

use master::Error;

use crate::plots::thesis_plots;
use crate::study::{best_gains, run_cases, summary_markdown, write_csv, Case, Measures, CONTROLLERS, FREQUENCIES, GAINS};
use crate::variants::Variant;

/// Runs the whole matrix and each controller's gain scan, `jobs` runs at a
/// time, and writes DIR/summary.csv, DIR/summary.md and the plots.
pub fn run(systems: &Path, out: &Path, kp: f64, jobs: usize) -> Result<Vec<Measures>, Error> {
    std::fs::create_dir_all(out).map_err(|e| Error::new(format!("cannot create {}: {e}", out.display())))?;
    let mut cases: Vec<Case> = Vec::new();
    for variant in Variant::ALL {
        for controller in CONTROLLERS {
            for frequency in FREQUENCIES {
                cases.push((variant, controller, frequency, kp));
            }
        }
    }
    let matrix = cases.len();
    for variant in Variant::ALL {
        for controller in CONTROLLERS {
            for gain in GAINS {
                cases.push((variant, controller, 1.0, gain));
            }
        }
    }
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs (the matrix, then each controller's gain scan)")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut results = run_cases(systems, &cases, jobs, &bar)?;
    bar.finish_and_clear();
    let scan = results.split_off(matrix);
    let best = best_gains(&cases[matrix..], scan);
    write_csv(&out.join("summary.csv"), &results)?;
    std::fs::write(out.join("summary.md"), summary_markdown(&results, kp, &best))
        .map_err(|e| Error::new(format!("cannot write summary.md: {e}")))?;
    thesis_plots(out, &results)?;
    Ok(results)
}
