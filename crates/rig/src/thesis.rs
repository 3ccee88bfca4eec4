//! The thesis study end to end: the gain scan and the matrix as study
//! files on the engine's runner ([`crate::studies`]), then the summary
//! files and the plots ([`crate::plots`]).

use std::path::Path;

use cylinder::ThermalModel;
use master::study::Study;
use master::Error;

use crate::plots::thesis_plots;
use crate::studies::{self, add_variable, read_trace, run_measured, variant_of};
use crate::study::{best_gains, gains_of, limit_cycle, summary_markdown, write_csv, Measures};

/// Runs each controller's gain scan at 1 Hz (studies/thesis-scan.toml),
/// picks the equal gain from it (unless `kp` is given): the largest scanned
/// gain at which P holds without a limit cycle on both tubes (DESIGN §3.4:
/// below P's limit and close to it), runs the matrix at that gain
/// (studies/thesis.toml), `jobs` runs at a time, and writes
/// DIR/summary.csv, DIR/summary.md, the plots, and each study's results
/// table (scan-results.csv, results.csv: the columns of `master study`). Returns the matrix's measures
/// and the equal gain.
pub fn run(systems: &Path, out: &Path, kp: Option<f64>, jobs: usize) -> Result<(Vec<Measures>, f64), Error> {
    run_with(systems, out, kp, jobs, cylinder::CylinderParams::DEFAULT.thermal_model)
}

/// The chamber model and PZ's poles tuned for it on each case's tubes.
fn with_model(mut study: Study, model: ThermalModel) -> Result<Study, Error> {
    studies::set(&mut study, "cylinder.thermal_model", (model as i32).to_string());
    let variants = (0..study.cases.len()).map(|k| variant_of(&study, k)).collect::<Result<Vec<_>, _>>()?;
    add_variable(&mut study, "controller.omega_p", |_, k| variants[k].tuned(model).omega.to_string());
    add_variable(&mut study, "controller.zeta_p", |_, k| variants[k].tuned(model).zeta.to_string());
    Ok(study)
}

/// The same with a chamber model of choice; PZ's poles are the ones tuned
/// for it.
pub fn run_with(
    systems: &Path,
    out: &Path,
    kp: Option<f64>,
    jobs: usize,
    model: ThermalModel,
) -> Result<(Vec<Measures>, f64), Error> {
    std::fs::create_dir_all(out).map_err(|e| Error::new(format!("cannot create {}: {e}", out.display())))?;
    let bar = |n: usize, what: &str| {
        let bar = indicatif::ProgressBar::new(n as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} runs ({what})"))
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    };
    let scan_study = with_model(studies::parse(studies::THESIS_SCAN, "thesis-scan.toml", systems)?, model)?;
    let progress = bar(scan_study.cases.len(), "each controller's gain scan");
    let scan = run_measured(&scan_study, jobs, None, &out.join("scan-results.csv"), &progress)?;
    progress.finish_and_clear();
    let kp = match kp {
        Some(kp) => kp,
        None => {
            equal_gain(&scan).ok_or_else(|| Error::new("P limit-cycles at every scanned gain: no equal gain below its limit"))?
        }
    };
    let mut matrix = studies::parse(studies::THESIS, "thesis.toml", systems)?;
    studies::set(&mut matrix, "controller.Kp", kp.to_string());
    let matrix = with_model(matrix, model)?;
    let progress = bar(matrix.cases.len(), "the matrix at the equal gain");
    // The cases' series (reference and position every millisecond) only feed the tracking plot.
    let cases = std::env::temp_dir().join(format!("rig-thesis-{}", std::process::id()));
    let traced = run_measured(&matrix, jobs, Some(&cases), &out.join("results.csv"), &progress).and_then(|mut results| {
        for (k, m) in results.iter_mut().enumerate() {
            m.trace = read_trace(&cases.join(format!("{k}.csv")))?;
        }
        Ok(results)
    });
    let _ = std::fs::remove_dir_all(&cases);
    let results = traced?;
    progress.finish_and_clear();
    let best = best_gains(&scan);
    write_csv(&out.join("summary.csv"), &results)?;
    std::fs::write(out.join("summary.md"), summary_markdown(&results, kp, &gains_of(&scan), &best))
        .map_err(|e| Error::new(format!("cannot write summary.md: {e}")))?;
    thesis_plots(out, &results)?;
    Ok((results, kp))
}

/// The largest scanned gain at which P neither limit-cycles nor fails to
/// settle on any tube.
pub fn equal_gain(scan: &[Measures]) -> Option<f64> {
    gains_of(scan)
        .into_iter()
        .filter(|&gain| scan.iter().filter(|m| m.controller == "P" && m.kp == gain).all(|m| !limit_cycle(m) && !m.unsettled))
        .fold(None, |best: Option<f64>, g| Some(best.map_or(g, |b| b.max(g))))
}
