//! `rig study thesis`: the thesis's matrix on the co-simulated rig, run on
//! the engine. Two variants (rig.ssp, rig-long.ssp: PZ poles fitted per
//! length), P, PD and PZ at one equal gain Kp, sine commands at 0.5, 1.0
//! and 2.5 Hz. Each case runs one period to settle and three measured
//! periods, and yields DESIGN §6's measures through a [`Metric`].

use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use air::{P_ATM, P_SUPPLY, R, T_DEFAULT as T};
use controller::ControllerParams;
use master::observer::{find, Column, Ended, Flow, Metric, Metrics};
use master::run::{Run, Settings};
use master::system::System;
use master::Error;

use crate::variants::{Variant, STEP};

/// Density of air at ANR conditions (20 °C, 101.325 kPa) [kg/m³].
const RHO_ANR: f64 = P_ATM / (R * T);
pub const FREQUENCIES: [f64; 3] = [0.5, 1.0, 2.5];
pub const CONTROLLERS: [(&str, i32); 3] = [("P", 0), ("PD", 1), ("PZ", 2)];

/// What one case measured, over the three periods after the first.
#[derive(Debug, Clone)]
pub struct Measures {
    pub variant: Variant,
    pub controller: &'static str,
    pub frequency: f64,
    pub e_rms: f64,
    pub e_max: f64,
    /// Phase lag of x's fundamental behind r's [deg].
    pub phase_lag: f64,
    pub air_kg: f64,
    pub air_nl: f64,
    pub exergy: f64,
    pub work: f64,
    /// Fluid energy into the chambers, Σ R·T·ṁ_in⁺ [J].
    pub fluid_in: f64,
    pub eta_cylinder: f64,
    pub eta_system: f64,
    /// Air that flowed into the chambers less the rise of their content
    /// (the cylinder's m_a + m_b): about zero with the energy equation; with
    /// the polytropic model not, because charging (α_in) and discharging
    /// (α_out) follow different polytropes at constant temperature [kg].
    pub chamber_residual: f64,
    /// Trace for the plots: (t, r, x) every millisecond.
    pub trace: Vec<(f64, f64, f64)>,
}

/// DESIGN §6's measures, integrated over the communication points after
/// the first period.
struct ThesisMetric {
    frequency: f64,
    period: f64,
    columns: [usize; 11],
    m: Measures,
    sums: [f64; 5],
    n: usize,
    content_start: Option<f64>,
    content_end: f64,
    chamber_inflow: f64,
    calls: usize,
}

impl ThesisMetric {
    /// The chambers' air content at a point: the cylinder's own masses.
    fn content(&self, row: &[f64]) -> f64 {
        let [.., ma, mb] = self.columns;
        row[ma] + row[mb]
    }
}

impl Metric for ThesisMetric {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        let names = [
            "controller.x_ref",
            "cylinder.v",
            "cylinder.F_pneumatic",
            "valve_ext.mdot_supply",
            "valve_ret.mdot_supply",
            "cylinder.mdot_a",
            "cylinder.mdot_b",
            "cylinder.x",
            "cylinder.x",
            "cylinder.m_a",
            "cylinder.m_b",
        ];
        for (slot, name) in self.columns.iter_mut().zip(names) {
            *slot = find(columns, name)?;
        }
        Ok(())
    }

    fn observe(&mut self, t: f64, row: &[f64]) -> Flow {
        let [r_c, v_c, f_c, se_c, sr_c, ma_c, mb_c, x_c, ..] = self.columns;
        let m = &mut self.m;
        if self.calls.is_multiple_of(5) {
            m.trace.push((t, row[r_c], row[x_c]));
        }
        self.calls += 1;
        let w = 2.0 * PI * self.frequency;
        if t > self.period + 1e-9 {
            // Measures over whole periods: rectangle rule on the step's end values.
            let e = row[r_c] - row[x_c];
            let [se, xr, xi, rr, ri] = &mut self.sums;
            *se += e * e;
            self.n += 1;
            m.e_max = m.e_max.max(e.abs());
            *xr += (row[x_c]) * (w * t).cos();
            *xi += (row[x_c]) * (w * t).sin();
            *rr += row[r_c] * (w * t).cos();
            *ri += row[r_c] * (w * t).sin();
            let supply = row[se_c] + row[sr_c];
            m.air_kg += supply * STEP;
            m.exergy += supply * R * T * (P_SUPPLY / P_ATM).ln() * STEP;
            m.work += (row[f_c] * row[v_c]).max(0.0) * STEP;
            // Chamber inflow is the negative of the flow into the tubes.
            m.fluid_in += R * T * ((-row[ma_c]).max(0.0) + (-row[mb_c]).max(0.0)) * STEP;
            self.chamber_inflow += -(row[ma_c] + row[mb_c]) * STEP;
            self.content_end = self.content(row);
        } else {
            self.content_start = Some(self.content(row));
        }
        Flow::Continue
    }

    fn results(&self) -> Vec<(String, f64)> {
        let m = self.measures();
        vec![("e_rms".into(), m.e_rms), ("e_max".into(), m.e_max), ("eta_cylinder".into(), m.eta_cylinder)]
    }
}

impl ThesisMetric {
    fn measures(&self) -> Measures {
        let mut m = self.m.clone();
        let [se, xr, xi, rr, ri] = self.sums;
        m.e_rms = (se / self.n.max(1) as f64).sqrt();
        m.chamber_residual = self.chamber_inflow - (self.content_end - self.content_start.unwrap_or(self.content_end));
        // Phase of each fundamental; the lag is r's phase minus x's.
        let lag = (ri.atan2(rr) - xi.atan2(xr)).to_degrees();
        m.phase_lag = -((lag + 180.0).rem_euclid(360.0) - 180.0);
        m.air_nl = m.air_kg / RHO_ANR * 1000.0;
        m.eta_cylinder = if m.fluid_in > 0.0 { m.work / m.fluid_in } else { 0.0 };
        m.eta_system = if m.exergy > 0.0 { m.work / m.exergy } else { 0.0 };
        m
    }
}

/// Runs one case on a loaded rig, just instantiated or reset.
pub fn run_case(
    system: &System,
    variant: Variant,
    controller: (&'static str, i32),
    frequency: f64,
    kp: f64,
) -> Result<Measures, Error> {
    let period = 1.0 / frequency;
    let settings = Settings {
        stop_time: Some(4.0 * period),
        step: Some(STEP),
        parameters: vec![
            ("controller.mode".into(), controller.1.to_string()),
            ("controller.Kp".into(), kp.to_string()),
            ("controller.ref_frequency".into(), frequency.to_string()),
        ],
        ..Default::default()
    };
    let run = Run::new(system, &settings)?;
    let mut metric = ThesisMetric {
        frequency,
        period,
        columns: [0; 11],
        m: Measures {
            variant,
            controller: controller.0,
            frequency,
            e_rms: 0.0,
            e_max: 0.0,
            phase_lag: 0.0,
            air_kg: 0.0,
            air_nl: 0.0,
            exergy: 0.0,
            work: 0.0,
            fluid_in: 0.0,
            eta_cylinder: 0.0,
            eta_system: 0.0,
            chamber_residual: 0.0,
            trace: Vec::new(),
        },
        sums: [0.0; 5],
        n: 0,
        content_start: None,
        content_end: 0.0,
        chamber_inflow: 0.0,
        calls: 0,
    };
    let report = run.execute(system, &mut [&mut Metrics(vec![&mut metric])])?;
    match report.ended {
        Ended::Completed => Ok(metric.measures()),
        Ended::Stopped { time } => Err(Error::new(format!("the run stopped early at {time}"))),
        Ended::TerminatedBy { instance, time } => Err(Error::new(format!("{instance} ended the simulation early at {time}"))),
        Ended::Failed { time, error } => Err(Error::new(format!("at t = {time}: {error}"))),
    }
}

/// One run of a study: variant, controller, frequency [Hz] and gain [A/m].
pub type Case = (Variant, (&'static str, i32), f64, f64);

/// Runs every case, `jobs` at a time, and gives the measures in the cases'
/// order: the same for any `jobs`.
pub fn run_cases(systems: &Path, cases: &[Case], jobs: usize, bar: &indicatif::ProgressBar) -> Result<Vec<Measures>, Error> {
    let next = AtomicUsize::new(0);
    let results: Vec<Mutex<Option<Result<Measures, Error>>>> = cases.iter().map(|_| Default::default()).collect();
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, cases.len().max(1)) {
            scope.spawn(|| take_cases(systems, cases, &next, &results, bar));
        }
    });
    let done: Vec<Result<Measures, Error>> =
        results.into_iter().map_while(|r| r.into_inner().unwrap_or_else(|e| e.into_inner())).collect();
    let measured = done.into_iter().collect::<Result<Vec<_>, _>>()?;
    if measured.len() < cases.len() {
        return Err(Error::new("a case of the study did not run"));
    }
    Ok(measured)
}

/// One thread of [`run_cases`]: takes the next case until none is left,
/// or one failed. It loads a rig once and resets it (fmi2Reset) for its
/// next case on the same rig; after a failed case it loads it anew.
fn take_cases(
    systems: &Path,
    cases: &[Case],
    next: &AtomicUsize,
    results: &[Mutex<Option<Result<Measures, Error>>>],
    bar: &indicatif::ProgressBar,
) {
    let mut loaded: HashMap<&str, System> = HashMap::new();
    loop {
        let k = next.fetch_add(1, Ordering::Relaxed);
        let Some(&(variant, controller, frequency, kp)) = cases.get(k) else { return };
        let system = match loaded.remove(variant.name()) {
            Some(system) if system.reset().is_ok() => Ok(system),
            _ => System::load(&systems.join(format!("{}.ssp", variant.name())), false, 3),
        };
        let measured = system.and_then(|system| {
            let measured = run_case(&system, variant, controller, frequency, kp);
            if measured.is_ok() {
                loaded.insert(variant.name(), system);
            }
            measured
        });
        let failed = measured.is_err();
        *results[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(measured);
        bar.inc(1);
        if failed {
            // No new cases: the first failure is the answer.
            next.store(cases.len(), Ordering::Relaxed);
        }
    }
}

pub fn write_csv(path: &PathBuf, results: &[Measures]) -> Result<(), Error> {
    let mut w = csv::Writer::from_path(path).map_err(|e| Error::new(format!("cannot write {}: {e}", path.display())))?;
    let header = [
        "tube_m",
        "controller",
        "frequency_hz",
        "e_rms_m",
        "e_max_m",
        "phase_lag_deg",
        "air_kg",
        "air_nl",
        "exergy_j",
        "work_j",
        "fluid_energy_in_j",
        "eta_cylinder",
        "eta_system",
        "chamber_mass_residual_kg",
    ];
    w.write_record(header).map_err(|e| Error::new(e.to_string()))?;
    for m in results {
        let fields = [
            m.variant.tube_length().to_string(),
            m.controller.to_string(),
            m.frequency.to_string(),
            format!("{:e}", m.e_rms),
            format!("{:e}", m.e_max),
            format!("{:.3}", m.phase_lag),
            format!("{:e}", m.air_kg),
            format!("{:.4}", m.air_nl),
            format!("{:.5}", m.exergy),
            format!("{:.5}", m.work),
            format!("{:.5}", m.fluid_in),
            format!("{:.5}", m.eta_cylinder),
            format!("{:.5}", m.eta_system),
            format!("{:e}", m.chamber_residual),
        ];
        w.write_record(&fields).map_err(|e| Error::new(e.to_string()))?;
    }
    w.flush().map_err(|e| Error::new(e.to_string()))
}

fn case<'a>(results: &'a [Measures], variant: Variant, controller: &str, f: f64) -> &'a Measures {
    results
        .iter()
        .find(|m| m.variant == variant && m.controller == controller && m.frequency == f)
        .expect("every case of the matrix runs")
}

/// Relative change of `new` against `old` in %.
fn change(new: f64, old: f64) -> f64 {
    100.0 * (new - old) / old
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "Agrees in direction"
    } else {
        "Does not agree"
    }
}

/// A case whose peak error exceeds half the command's amplitude is in a limit cycle.
pub fn limit_cycle(m: &Measures) -> bool {
    m.e_max > 0.5 * ControllerParams::DEFAULT.ref_amplitude
}

/// Gains scanned for each controller's own best stable gain.
pub const GAINS: [f64; 7] = [5.0, 7.5, 10.0, 12.5, 15.0, 20.0, 25.0];

/// For each tube and controller at 1 Hz: the gain with the lowest RMS error
/// among the runs that do not limit-cycle, from the scan's cases and measures.
pub fn best_gains(cases: &[Case], scan: Vec<Measures>) -> Vec<(Variant, &'static str, f64, Measures)> {
    let mut best: Vec<(Variant, &'static str, f64, Measures)> = Vec::new();
    for (&(variant, controller, _, kp), m) in cases.iter().zip(scan) {
        if limit_cycle(&m) {
            continue;
        }
        match best.iter_mut().find(|b| b.0 == variant && b.1 == controller.0) {
            Some(b) if m.e_rms < b.3.e_rms => *b = (variant, controller.0, kp, m),
            Some(_) => {}
            None => best.push((variant, controller.0, kp, m)),
        }
    }
    best
}

pub fn summary_markdown(results: &[Measures], kp: f64, best: &[(Variant, &str, f64, Measures)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The thesis matrix on the co-simulated rig\n");
    let _ = writeln!(
        s,
        "Equal gain Kp = {kp} A/m for P, PD and PZ; sine of 20 mm about 50 mm; one period to settle, three measured; \
         communication step {} ms, Jacobi. Efficiencies: cylinder = W / Σ R·T·ṁ_in⁺, system = W / exergy drawn; \
         W counts positive mechanical power only. The chamber residual is the air that flowed into the chambers \
         (the rectangle rule on the reported port flows) less the rise of their content m_a + m_b: about zero with \
         the cylinder's energy equation (DESIGN §3.3), the default.\n",
        STEP * 1e3
    );
    let _ = writeln!(
        s,
        "| tube | controller | f [Hz] | e_rms [mm] | e_max [mm] | lag [deg] | air [NL] | exergy [J] | W [J] | η_cyl [%] | η_sys [%] | chamber residual [% of air] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for m in results {
        let _ = writeln!(
            s,
            "| {} m | {}{} | {} | {:.2} | {:.2} | {:.1} | {:.3} | {:.2} | {:.3} | {:.1} | {:.2} | {:.1} |",
            m.variant.tube_length(),
            m.controller,
            if limit_cycle(m) { " (limit cycle)" } else { "" },
            m.frequency,
            m.e_rms * 1e3,
            m.e_max * 1e3,
            m.phase_lag,
            m.air_nl,
            m.exergy,
            m.work,
            100.0 * m.eta_cylinder,
            100.0 * m.eta_system,
            100.0 * m.chamber_residual / m.air_kg.abs().max(1e-30)
        );
    }
    let _ = writeln!(s, "\n## Against the thesis's claims\n");
    for variant in Variant::ALL {
        let tube = variant.tube_length();
        let (p, pd, pz) =
            (case(results, variant, "P", 1.0), case(results, variant, "PD", 1.0), case(results, variant, "PZ", 1.0));
        let (vs_p, vs_pd) = (change(pz.e_rms, p.e_rms), change(pz.e_rms, pd.e_rms));
        let _ = writeln!(
            s,
            "- **Tracking at 1.0 Hz, {tube} m** (thesis: PZ about −30 % against P and −23 % against PD): \
             PZ {vs_p:+.1} % against P, {vs_pd:+.1} % against PD (RMS); peak error {:+.1} % and {:+.1} %. {}.",
            change(pz.e_max, p.e_max),
            change(pz.e_max, pd.e_max),
            verdict(vs_p < 0.0 && vs_pd < 0.0)
        );
    }
    for variant in Variant::ALL {
        let tube = variant.tube_length();
        let (p, pd, pz) =
            (case(results, variant, "P", 2.5), case(results, variant, "PD", 2.5), case(results, variant, "PZ", 2.5));
        let unstable: Vec<&str> = [p, pd, pz].iter().filter(|m| limit_cycle(m)).map(|m| m.controller).collect();
        if !unstable.is_empty() {
            let _ = writeln!(
                s,
                "- **Cylinder efficiency at 2.5 Hz, {tube} m** (thesis: PZ about +36 % against P and +54 % against PD): \
                 not comparable here: {} limit-cycle at this gain (RMS error {}), so their large mechanical work is \
                 oscillation, not tracking; PZ tracks at {:.2} mm with η_cyl {:.1} %.",
                unstable.join(" and "),
                [p, pd, pz]
                    .iter()
                    .filter(|m| limit_cycle(m))
                    .map(|m| format!("{:.1} mm", m.e_rms * 1e3))
                    .collect::<Vec<_>>()
                    .join(", "),
                pz.e_rms * 1e3,
                100.0 * pz.eta_cylinder
            );
            continue;
        }
        let (vs_p, vs_pd) = (change(pz.eta_cylinder, p.eta_cylinder), change(pz.eta_cylinder, pd.eta_cylinder));
        let _ = writeln!(
            s,
            "- **Cylinder efficiency at 2.5 Hz, {tube} m** (thesis: PZ about +36 % against P and +54 % against PD): \
             PZ {vs_p:+.1} % ({:+.2} points) against P, {vs_pd:+.1} % ({:+.2} points) against PD. {}.",
            100.0 * (pz.eta_cylinder - p.eta_cylinder),
            100.0 * (pz.eta_cylinder - pd.eta_cylinder),
            verdict(vs_p > 0.0 && vs_pd > 0.0)
        );
    }
    for f in FREQUENCIES {
        let (short, long) = (case(results, Variant::Short, "PZ", f), case(results, Variant::Long, "PZ", f));
        let others: Vec<String> = ["P", "PD"]
            .iter()
            .map(|c| {
                let (a, b) = (case(results, Variant::Long, c, f), case(results, Variant::Short, c, f));
                format!("{c} {:.2} against {:.2} mm", a.e_rms * 1e3, b.e_rms * 1e3)
            })
            .collect();
        let _ = writeln!(
            s,
            "- **PZ, 3.0 m against 0.55 m at {f} Hz** (thesis: similar performance): e_rms {:.2} mm against {:.2} mm \
             ({:+.1} %); η_cyl {:.1} % against {:.1} %. For comparison: {}.",
            long.e_rms * 1e3,
            short.e_rms * 1e3,
            change(long.e_rms, short.e_rms),
            100.0 * long.eta_cylinder,
            100.0 * short.eta_cylinder,
            others.join("; ")
        );
    }
    let _ = writeln!(s, "\n## Each controller at its own best stable gain (1.0 Hz)\n");
    let _ = writeln!(s, "Gains scanned: {:?} A/m; best = lowest RMS error without a limit cycle.\n", GAINS);
    let _ = writeln!(s, "| tube | controller | best Kp [A/m] | e_rms [mm] | e_max [mm] | η_cyl [%] |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for (variant, controller, kp, m) in best {
        let _ = writeln!(
            s,
            "| {} m | {controller} | {kp} | {:.2} | {:.2} | {:.1} |",
            variant.tube_length(),
            m.e_rms * 1e3,
            m.e_max * 1e3,
            100.0 * m.eta_cylinder
        );
    }
    s
}
