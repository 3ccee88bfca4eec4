//! The thesis study's plots, drawn with plotters and the engine's bundled font.

use std::path::Path;

use master::plot::register_bundled_font;
use master::Error;
use plotters::prelude::*;

use crate::study::{Measures, CONTROLLERS, FREQUENCIES};
use crate::variants::Variant;

/// The thesis matrix's plots: tracking traces at 1 Hz per tube, and bars of
/// the RMS error and the cylinder efficiency per case.
pub fn thesis_plots(dir: &Path, results: &[Measures]) -> Result<(), Error> {
    register_bundled_font()?;
    let fail = |e: &dyn std::fmt::Display| Error::new(format!("cannot draw the thesis plots: {e}"));
    let colors = [BLUE, RED, GREEN];

    let path = dir.join("tracking.png");
    let root = BitMapBackend::new(&path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    for (area, variant) in root.split_evenly((2, 1)).iter().zip(Variant::ALL) {
        let tube = variant.tube_length();
        let cases: Vec<_> = results.iter().filter(|m| m.variant == variant && m.frequency == 1.0).collect();
        let mut chart = ChartBuilder::on(area)
            .caption(format!("tracking at 1 Hz, {tube} m tubes [mm]"), ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..4.0, 25.0..75.0)
            .map_err(|e| fail(&e))?;
        chart.configure_mesh().x_desc("time [s]").label_style(("sans-serif", 12)).draw().map_err(|e| fail(&e))?;
        if let Some(first) = cases.first() {
            chart
                .draw_series(LineSeries::new(first.trace.iter().map(|p| (p.0, p.1 * 1e3)), BLACK))
                .map_err(|e| fail(&e))?
                .label("reference")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        for (m, color) in cases.iter().zip(colors) {
            chart
                .draw_series(LineSeries::new(m.trace.iter().map(|p| (p.0, p.2 * 1e3)), color))
                .map_err(|e| fail(&e))?
                .label(m.controller)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;

    for (file, title, value) in [
        ("errors.png", "RMS tracking error [mm]", (|m: &Measures| m.e_rms * 1e3) as fn(&Measures) -> f64),
        ("efficiency.png", "cylinder efficiency [%]", |m: &Measures| m.eta_cylinder * 100.0),
    ] {
        let path = dir.join(file);
        let root = BitMapBackend::new(&path, (1000, 450)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let top = results.iter().map(value).fold(0.0f64, f64::max) * 1.15 + 1e-9;
        let groups = 6usize;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{title}: groups are tube and frequency; bars P, PD, PZ"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..groups as f64, 0.0..top)
            .map_err(|e| fail(&e))?;
        let labels: Vec<String> =
            Variant::ALL.iter().flat_map(|v| FREQUENCIES.iter().map(move |f| format!("{} m, {f} Hz", v.tube_length()))).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(2 * groups + 1)
            // A label at each group's centre, nothing at the edges.
            .x_label_formatter(&|x| {
                if (x.fract() - 0.5).abs() < 0.01 {
                    labels.get(*x as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| fail(&e))?;
        for (k, (name, _)) in CONTROLLERS.iter().enumerate() {
            let color = colors[k];
            let bars: Vec<_> = results
                .iter()
                .filter(|m| m.controller == *name)
                .map(|m| {
                    let g = if m.variant == Variant::Long { 3 } else { 0 }
                        + FREQUENCIES.iter().position(|f| *f == m.frequency).unwrap_or(0);
                    let x0 = g as f64 + 0.15 + 0.23 * k as f64;
                    Rectangle::new([(x0, 0.0), (x0 + 0.2, value(m))], color.filled())
                })
                .collect();
            chart
                .draw_series(bars)
                .map_err(|e| fail(&e))?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(())
}
