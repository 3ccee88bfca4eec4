//! The thesis study's plots, drawn with plotters and the engine's bundled font.

use std::path::Path;

use master::plot::register_bundled_font;
use master::Error;
use plotters::prelude::*;

use crate::study::{limit_cycle, Measures, CONTROLLERS, FREQUENCIES};
use crate::variants::Variant;

/// The thesis matrix's plots: tracking traces over the measured periods at
/// every tube and frequency, and bars of the RMS error and the cylinder
/// efficiencies per case; a limit cycle's bar is drawn hollow, and a bar
/// past the scale is clipped with its value written.
pub fn thesis_plots(dir: &Path, results: &[Measures]) -> Result<(), Error> {
    register_bundled_font()?;
    let fail = |e: &dyn std::fmt::Display| Error::new(format!("cannot draw the thesis plots: {e}"));
    let colors = [BLUE, RED, GREEN];

    let path = dir.join("tracking.png");
    let root = BitMapBackend::new(&path, (1400, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let root = root
        .titled("Tracking over the measured periods (PZ, PD, P at the equal gain)", ("sans-serif", 20))
        .map_err(|e| fail(&e))?;
    let panels: Vec<(Variant, f64)> = Variant::ALL.iter().flat_map(|&v| FREQUENCIES.iter().map(move |&f| (v, f))).collect();
    for (area, (variant, frequency)) in root.split_evenly((2, 3)).iter().zip(panels) {
        let cases: Vec<_> = results.iter().filter(|m| m.variant == variant && m.frequency == frequency).collect();
        let Some(first) = cases.first() else { continue };
        let (t0, t1) = (first.settled_at, first.settled_at + 3.0 / frequency);
        let window = |m: &Measures| {
            m.trace.iter().filter(|p| p.0 >= t0 - 1e-9 && p.0 <= t1 + 1e-9).map(|p| (p.0, p.1, p.2)).collect::<Vec<_>>()
        };
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{} m tubes, {frequency} Hz [mm]", variant.tube_length()), ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(t0..t1, 20.0..80.0)
            .map_err(|e| fail(&e))?;
        chart.configure_mesh().x_desc("time [s]").label_style(("sans-serif", 11)).draw().map_err(|e| fail(&e))?;
        chart
            .draw_series(LineSeries::new(window(first).into_iter().map(|p| (p.0, p.1 * 1e3)), BLACK))
            .map_err(|e| fail(&e))?
            .label("reference")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        for (m, color) in cases.iter().zip(colors) {
            let label = format!("{}{}", m.controller, if limit_cycle(m) { " (limit cycle)" } else { "" });
            chart
                .draw_series(LineSeries::new(window(m).into_iter().map(|p| (p.0, (p.2 * 1e3).clamp(20.0, 80.0))), color))
                .map_err(|e| fail(&e))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 11))
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;

    for (file, title, value) in [
        ("errors.png", "RMS tracking error [mm]", (|m: &Measures| m.e_rms * 1e3) as fn(&Measures) -> f64),
        ("efficiency.png", "cylinder efficiency, positive work [%]", |m: &Measures| m.eta_cylinder * 100.0),
        ("efficiency_harmonic.png", "cylinder efficiency, work of 3 harmonics [%]", |m: &Measures| {
            m.eta_cylinder_harmonic * 100.0
        }),
    ] {
        let path = dir.join(file);
        let root = BitMapBackend::new(&path, (1000, 450)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        // The scale fits the cases that track; a limit cycle's larger bar is clipped.
        let tracked = results.iter().filter(|m| !limit_cycle(m)).map(value).fold(0.0f64, f64::max);
        let top = if tracked > 0.0 { tracked * 1.3 } else { results.iter().map(value).fold(0.0f64, f64::max) * 1.15 + 1e-9 };
        let groups = 6usize;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{title}: groups are tube and frequency; bars P, PD, PZ; hollow: limit cycle"), ("sans-serif", 18))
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
            let mut clipped = Vec::new();
            let bars: Vec<_> = results
                .iter()
                .filter(|m| m.controller == *name)
                .map(|m| {
                    let g = if m.variant == Variant::Long { 3 } else { 0 }
                        + FREQUENCIES.iter().position(|f| *f == m.frequency).unwrap_or(0);
                    let x0 = g as f64 + 0.15 + 0.23 * k as f64;
                    let v = value(m);
                    if v > top {
                        clipped.push((x0, v));
                    }
                    let style = if limit_cycle(m) { color.stroke_width(2) } else { color.filled() };
                    Rectangle::new([(x0, 0.0), (x0 + 0.2, v.min(top * 0.97))], style)
                })
                .collect();
            chart
                .draw_series(bars)
                .map_err(|e| fail(&e))?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled()));
            chart
                .draw_series(
                    clipped.into_iter().map(|(x0, v)| Text::new(format!("{v:.0}↑"), (x0, top * 0.99), ("sans-serif", 11))),
                )
                .map_err(|e| fail(&e))?;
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
