//! The thesis study end to end: the matrix and the gain scans on the
//! engine ([`crate::study`]), then the summary files and the plots
//! ([`crate::plots`]).

use std::path::Path;

use cylinder::ThermalModel;
use master::Error;

use crate::plots::thesis_plots;
use crate::study::{
    best_gains, limit_cycle, run_cases, summary_markdown, write_csv, Case, Measures, CONTROLLERS, FREQUENCIES, GAINS,
};
use crate::variants::Variant;

/// Runs each controller's gain scan at 1 Hz, picks the equal gain from it
/// (unless `kp` is given): the largest scanned gain at which P holds without
/// a limit cycle on both tubes (DESIGN §3.4: below P's limit and close to
/// it), runs the matrix at that gain, `jobs` runs at a time, and writes
/// DIR/summary.csv, DIR/summary.md and the plots. Returns the matrix's
/// measures and the equal gain.
pub fn run(systems: &Path, out: &Path, kp: Option<f64>, jobs: usize) -> Result<(Vec<Measures>, f64), Error> {
    run_with(systems, out, kp, jobs, cylinder::CylinderParams::DEFAULT.thermal_model)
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
    let case = |variant: Variant, controller, frequency, gain| {
        let mut case = Case::on(variant, controller, frequency, gain);
        let poles = variant.tuned(model);
        case.extra = vec![
            ("cylinder.thermal_model".into(), (model as i32).to_string()),
            ("controller.omega_p".into(), poles.omega.to_string()),
            ("controller.zeta_p".into(), poles.zeta.to_string()),
        ];
        case
    };
    std::fs::create_dir_all(out).map_err(|e| Error::new(format!("cannot create {}: {e}", out.display())))?;
    let bar = |n: usize, what: &str| {
        let bar = indicatif::ProgressBar::new(n as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} runs ({what})"))
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    };
    let mut scan_cases: Vec<Case> = Vec::new();
    for variant in Variant::ALL {
        for controller in CONTROLLERS {
            for gain in GAINS {
                scan_cases.push(case(variant, controller, 1.0, gain));
            }
        }
    }
    let progress = bar(scan_cases.len(), "each controller's gain scan");
    let scan = run_cases(systems, &scan_cases, jobs, &progress)?;
    progress.finish_and_clear();
    let kp = match kp {
        Some(kp) => kp,
        None => equal_gain(&scan_cases, &scan)
            .ok_or_else(|| Error::new("P limit-cycles at every scanned gain: no equal gain below its limit"))?,
    };
    let mut cases: Vec<Case> = Vec::new();
    for variant in Variant::ALL {
        for controller in CONTROLLERS {
            for frequency in FREQUENCIES {
                cases.push(case(variant, controller, frequency, kp));
            }
        }
    }
    let progress = bar(cases.len(), "the matrix at the equal gain");
    let results = run_cases(systems, &cases, jobs, &progress)?;
    progress.finish_and_clear();
    let best = best_gains(&scan_cases, scan);
    write_csv(&out.join("summary.csv"), &results)?;
    std::fs::write(out.join("summary.md"), summary_markdown(&results, kp, &best))
        .map_err(|e| Error::new(format!("cannot write summary.md: {e}")))?;
    thesis_plots(out, &results)?;
    Ok((results, kp))
}

/// The largest scanned gain at which P neither limit-cycles nor fails to
/// settle on any tube.
pub fn equal_gain(cases: &[Case], scan: &[Measures]) -> Option<f64> {
    GAINS
        .iter()
        .copied()
        .filter(|&gain| {
            cases
                .iter()
                .zip(scan)
                .filter(|(c, _)| c.controller.0 == "P" && c.kp == gain)
                .all(|(_, m)| !limit_cycle(m) && !m.unsettled)
        })
        .fold(None, |best: Option<f64>, g| Some(best.map_or(g, |b| b.max(g))))
}
