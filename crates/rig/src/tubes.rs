//! `rig study tubes`: the thesis's central claim as one figure. Tube
//! lengths from 0.5 to 5 m, P, PD and PZ at 1 Hz, each at the equal gain
//! and at its own best stable gain (PZ tuned per length at its operating
//! point), RMS and peak tracking error against tube length.

use std::fmt::Write as _;
use std::path::Path;

use cylinder::ThermalModel;
use master::plot::register_bundled_font;
use master::Error;
use plotters::prelude::*;

use crate::studies::{self, add_variable, run_measured};
use crate::study::{gains_of, limit_cycle, Measures, CONTROLLERS};
use crate::tune::tune_length;
use crate::variants::Variant;
use master::study::Study;

pub const LENGTHS: [f64; 6] = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0];

/// One length and controller: at the equal gain, and at its best stable gain.
pub struct Row {
    pub length: f64,
    pub controller: &'static str,
    pub equal: Measures,
    pub best: Option<Measures>,
}

/// Runs the study (studies/tubes.toml, with PZ's poles tuned at each
/// length), `jobs` runs at a time, and writes DIR/tubes.csv, DIR/tubes.md,
/// DIR/tubes.png and the results table DIR/tubes-results.csv.
pub fn run(systems: &Path, out: &Path, kp: f64, jobs: usize) -> Result<Vec<Row>, Error> {
    std::fs::create_dir_all(out).map_err(|e| Error::new(format!("cannot create {}: {e}", out.display())))?;
    let mut study = studies::parse(studies::TUBES, "tubes.toml", systems)?;
    let mut poles = Vec::new();
    for length in LENGTHS {
        poles.push((length.to_string(), tune_length(systems, Variant::Short, length, ThermalModel::Energy, kp)?.poles));
    }
    let at = study.variables.iter().position(|v| v == "tube_a.length").expect("tubes.toml varies tube_a.length");
    let tuned = |study: &Study, k: usize| {
        let length = &study.cases[k][at];
        poles.iter().find(|(l, _)| l == length).map(|(_, p)| *p).expect("every length of tubes.toml is tuned")
    };
    add_variable(&mut study, "controller.omega_p", |s, k| tuned(s, k).omega.to_string());
    add_variable(&mut study, "controller.zeta_p", |s, k| tuned(s, k).zeta.to_string());
    let bar = indicatif::ProgressBar::new(study.cases.len() as u64);
    let measured = run_measured(&study, jobs, None, &out.join("tubes-results.csv"), &bar)?;
    bar.finish_and_clear();
    let gains = gains_of(&measured);
    let mut rows = Vec::new();
    for length in LENGTHS {
        for (name, _) in CONTROLLERS {
            let of = |m: &&Measures| m.length == length && m.controller == name;
            let equal = measured
                .iter()
                .filter(of)
                .find(|m| m.kp == kp)
                .cloned()
                .ok_or_else(|| Error::new(format!("{kp} A/m is not a scanned gain")))?;
            let best = measured
                .iter()
                .filter(of)
                .filter(|m| !limit_cycle(m) && !m.unsettled)
                .min_by(|a, b| a.e_rms.total_cmp(&b.e_rms))
                .cloned();
            rows.push(Row { length, controller: name, equal, best });
        }
    }
    write_table(out, &rows, kp, &gains)?;
    plot(&out.join("tubes.png"), &rows, kp)?;
    Ok(rows)
}

fn write_table(out: &Path, rows: &[Row], kp: f64, gains: &[f64]) -> Result<(), Error> {
    let mut csv = String::from("tube_m,controller,kp,e_rms_m,e_max_m,limit_cycle,unsettled,best_kp,best_e_rms_m,best_e_max_m\n");
    let mut md = String::new();
    let _ = writeln!(md, "# Tracking error against tube length (1 Hz)\n");
    let _ = writeln!(
        md,
        "P, PD and PZ at the equal gain {kp} A/m and at each one's best stable gain of the scan {gains:?} A/m (lowest RMS \
         error without a limit cycle); PZ's poles tuned at each length's operating point. Settled measures of DESIGN §6.\n"
    );
    let _ =
        writeln!(md, "| tube [m] | controller | e_rms at {kp} A/m [mm] | e_max [mm] | best Kp [A/m] | e_rms [mm] | e_max [mm] |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for r in rows {
        let lc = if limit_cycle(&r.equal) {
            " (limit cycle)"
        } else if r.equal.unsettled {
            " (unsettled)"
        } else {
            ""
        };
        let (bk, br, bm) = match &r.best {
            Some(b) => (b.kp.to_string(), format!("{:.2}", b.e_rms * 1e3), format!("{:.2}", b.e_max * 1e3)),
            None => ("none stable".into(), "—".into(), "—".into()),
        };
        let _ = writeln!(
            md,
            "| {} | {}{lc} | {:.2} | {:.2} | {bk} | {br} | {bm} |",
            r.length,
            r.controller,
            r.equal.e_rms * 1e3,
            r.equal.e_max * 1e3
        );
        let _ = writeln!(
            csv,
            "{},{},{kp},{:e},{:e},{},{},{},{},{}",
            r.length,
            r.controller,
            r.equal.e_rms,
            r.equal.e_max,
            limit_cycle(&r.equal),
            r.equal.unsettled,
            r.best.as_ref().map_or(String::new(), |b| b.kp.to_string()),
            r.best.as_ref().map_or(String::new(), |b| format!("{:e}", b.e_rms)),
            r.best.as_ref().map_or(String::new(), |b| format!("{:e}", b.e_max)),
        );
    }
    std::fs::write(out.join("tubes.csv"), csv).map_err(|e| Error::new(e.to_string()))?;
    std::fs::write(out.join("tubes.md"), md).map_err(|e| Error::new(e.to_string()))
}

/// RMS and peak error against length, at the equal gain and at the best
/// gains; limit cycles are drawn as crosses at the top, with their value.
fn plot(path: &Path, rows: &[Row], kp: f64) -> Result<(), Error> {
    register_bundled_font()?;
    let fail = |e: &dyn std::fmt::Display| Error::new(format!("cannot draw {}: {e}", path.display()));
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let root = root.titled("Tracking error against tube length, 1 Hz sine of 20 mm", ("sans-serif", 20)).map_err(|e| fail(&e))?;
    let colors = [BLUE, RED, GREEN];
    let panels = [
        (format!("RMS error at the equal gain {kp} A/m [mm]"), true, false),
        (format!("peak error at the equal gain {kp} A/m [mm]"), false, false),
        ("RMS error at each one's best stable gain [mm]".to_string(), true, true),
        ("peak error at each one's best stable gain [mm]".to_string(), false, true),
    ];
    for (area, (title, rms, best)) in root.split_evenly((2, 2)).iter().zip(panels) {
        let value = |m: &Measures| 1e3 * if rms { m.e_rms } else { m.e_max };
        let pick = |r: &Row| if best { r.best.clone() } else { Some(r.equal.clone()) };
        let tracked = rows.iter().filter_map(pick).filter(|m| !limit_cycle(m)).map(|m| value(&m)).fold(0.0f64, f64::max);
        let top = tracked * 1.3 + 0.1;
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..5.5, 0.0..top)
            .map_err(|e| fail(&e))?;
        chart.configure_mesh().x_desc("tube length [m]").label_style(("sans-serif", 12)).draw().map_err(|e| fail(&e))?;
        for (k, (name, _)) in CONTROLLERS.iter().enumerate() {
            let color = colors[k];
            let points: Vec<(f64, Measures)> =
                rows.iter().filter(|r| r.controller == *name).filter_map(|r| pick(r).map(|m| (r.length, m))).collect();
            let steady: Vec<(f64, f64)> = points.iter().filter(|(_, m)| !limit_cycle(m)).map(|(l, m)| (*l, value(m))).collect();
            chart
                .draw_series(LineSeries::new(steady.clone(), color.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            chart.draw_series(steady.iter().map(|&p| Circle::new(p, 4, color.filled()))).map_err(|e| fail(&e))?;
            for (l, m) in points.iter().filter(|(_, m)| limit_cycle(m)) {
                let y = top * (0.93 - 0.05 * k as f64);
                chart.draw_series([Cross::new((*l, y), 6, color.stroke_width(2))]).map_err(|e| fail(&e))?;
                chart
                    .draw_series([Text::new(format!("{name} limit cycle {:.0}", value(m)), (*l + 0.06, y), ("sans-serif", 10))])
                    .map_err(|e| fail(&e))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))
}
