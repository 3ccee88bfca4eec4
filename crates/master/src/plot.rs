//! The plotter: an observer that keeps the variables it is given and draws
//! them into a PNG at the end, one panel per unit, with a bundled font
//! (DejaVu Sans) so that it works on a machine without fonts.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::observer::{find, Column, Ended, Flow, Observer};
use crate::Error;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Plots use the bundled font so they draw the same without system fonts.
pub fn register_bundled_font() -> Result<(), Error> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| Error::new("cannot load the bundled font"))
}

pub struct Plotter {
    path: PathBuf,
    title: String,
    /// The variables to draw; `None`: every output.
    names: Option<Vec<String>>,
    columns: Vec<(usize, Column)>,
    rows: Vec<Vec<f64>>,
}

impl Plotter {
    pub fn new(path: &Path, title: &str, names: Option<Vec<String>>) -> Self {
        Plotter { path: path.to_path_buf(), title: title.to_string(), names, columns: vec![], rows: vec![] }
    }

    fn draw(&self) -> Result<(), Error> {
        let fail = |e: &dyn std::fmt::Display| Error::new(format!("cannot draw {}: {e}", self.path.display()));
        register_bundled_font()?;
        if self.rows.is_empty() {
            return Err(Error::new("nothing to plot: no rows were recorded"));
        }
        // One panel per unit, in the order the units first appear.
        let mut panels: Vec<(Option<String>, Vec<usize>)> = Vec::new();
        for (k, (_, column)) in self.columns.iter().enumerate() {
            match panels.iter_mut().find(|(unit, _)| *unit == column.unit) {
                Some((_, members)) => members.push(k),
                None => panels.push((column.unit.clone(), vec![k])),
            }
        }
        let height = 300 * panels.len() as u32 + 60;
        let root = BitMapBackend::new(&self.path, (1100, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(|e| fail(&e))?;
        let areas = root.split_evenly((panels.len(), 1));
        let t0 = self.rows[0][0];
        let t1 = self.rows[self.rows.len() - 1][0].max(t0 + 1e-12);
        for (area, (unit, members)) in areas.iter().zip(&panels) {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for r in &self.rows {
                for &m in members {
                    let v = r[m + 1];
                    if v.is_finite() {
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                }
            }
            if !lo.is_finite() {
                continue;
            }
            // A constant still gets a readable range: ±0.1 % of its size.
            let pad = ((hi - lo) * 0.05).max(hi.abs().max(lo.abs()) * 1e-3).max(1e-12);
            let (span, size) = (hi - lo + 2.0 * pad, hi.abs().max(lo.abs()));
            let label = unit.as_deref().unwrap_or("1");
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(80)
                .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
                .map_err(|e| fail(&e))?;
            chart
                .configure_mesh()
                .x_desc("time [s]")
                .y_desc(format!("[{label}]"))
                .y_label_formatter(&|v| tick_label(*v, span, size))
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| fail(&e))?;
            for (n, &m) in members.iter().enumerate() {
                let color = Palette99::pick(n).to_rgba();
                chart
                    .draw_series(LineSeries::new(self.rows.iter().map(|r| (r[0], r[m + 1])), color))
                    .map_err(|e| fail(&e))?
                    .label(self.columns[m].1.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))
    }
}

/// A tick label with the digits the axis' span needs: scientific for
/// large or small magnitudes, else fixed.
fn tick_label(v: f64, span: f64, size: f64) -> String {
    if !(1e-3..1e5).contains(&size) {
        let digits = ((size / span).log10().ceil() as usize + 1).clamp(1, 8);
        format!("{v:.digits$e}")
    } else {
        let decimals = (1.0 - span.log10().floor()).clamp(0.0, 8.0) as usize;
        format!("{v:.decimals$}")
    }
}

impl Observer for Plotter {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        self.columns = match &self.names {
            None => columns.iter().cloned().enumerate().collect(),
            Some(names) => names.iter().map(|n| find(columns, n).map(|k| (k, columns[k].clone()))).collect::<Result<_, _>>()?,
        };
        Ok(())
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        let mut row = Vec::with_capacity(self.columns.len() + 1);
        row.push(t);
        row.extend(self.columns.iter().map(|(k, _)| values[*k]));
        self.rows.push(row);
        Ok(Flow::Continue)
    }

    fn finish(&mut self, _: &Ended) -> Result<(), Error> {
        self.draw()
    }
}
