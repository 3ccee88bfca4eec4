//! `rig study thesis`: the thesis's matrix on the co-simulated rig, run on
//! the engine. Two variants (rig.ssp, rig-long.ssp: PZ poles fitted per
//! length), P, PD and PZ at one equal gain Kp, sine commands at 0.5, 1.0
//! and 2.5 Hz. Each case runs one period to settle and three measured
//! periods, and yields DESIGN §6's measures through a [`Metric`].

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::PathBuf;

use air::{P_ATM, P_SUPPLY, R, T_DEFAULT as T};
use master::observer::{find, Column, Ended, Flow, Metric, Metrics};
use master::run::{Run, Settings};
use master::system::System;
use master::Error;

use crate::plant::OperatingPoint;
use crate::variants::{Variant, STEP};

/// Density of air at ANR conditions (20 °C, 101.325 kPa) [kg/m³].
const RHO_ANR: f64 = P_ATM / (R * T);
pub const FREQUENCIES: [f64; 3] = [0.5, 1.0, 2.5];
pub const CONTROLLERS: [(&str, i32); 3] = [("P", 0), ("PD", 1), ("PZ", 2)];

/// Settling: at least this long, and until the period-mean chamber
/// pressures change by less than [`SETTLED_CHANGE`] from one period to the
/// next; at most [`SETTLE_LIMIT`], after which the case is flagged (DESIGN §6).
pub const SETTLE_AT_LEAST: f64 = 3.0;
pub const SETTLED_CHANGE: f64 = 0.005;
pub const SETTLE_LIMIT: f64 = 20.0;
/// Whole periods measured once settled.
pub const MEASURED_PERIODS: f64 = 3.0;
/// Harmonics of the command kept for the harmonic work and the limit-cycle test.
const HARMONICS: usize = 3;
/// A case is a limit cycle when the position's RMS content above 3× the
/// command frequency exceeds this [m].
pub const LIMIT_CYCLE_RMS: f64 = 1e-3;

/// What one case measured, over three whole periods once settled.
#[derive(Debug, Clone)]
pub struct Measures {
    pub variant: Variant,
    /// The tubes' length [m].
    pub length: f64,
    pub controller: &'static str,
    pub frequency: f64,
    pub kp: f64,
    /// When the measured window began [s].
    pub settled_at: f64,
    /// Settling reached SETTLE_LIMIT without meeting its test.
    pub unsettled: bool,
    pub e_rms: f64,
    pub e_max: f64,
    /// Phase lag of x's fundamental behind r's [deg].
    pub phase_lag: f64,
    /// RMS of the position's content above 3× the command frequency [m].
    pub high_frequency_rms: f64,
    pub air_kg: f64,
    pub air_nl: f64,
    pub exergy: f64,
    /// Positive mechanical work ∫max(F·v, 0) dt [J].
    pub work: f64,
    /// The same with F and v reduced to their first three harmonics [J].
    pub harmonic_work: f64,
    /// Fluid energy into the chambers, Σ R·T·ṁ_in⁺ [J].
    pub fluid_in: f64,
    pub eta_cylinder: f64,
    pub eta_system: f64,
    pub eta_cylinder_harmonic: f64,
    pub eta_system_harmonic: f64,
    /// Air that flowed into the chambers less the rise of their content
    /// (the cylinder's m_a + m_b): about zero with the energy equation; with
    /// the polytropic model not, because charging (α_in) and discharging
    /// (α_out) follow different polytropes at constant temperature [kg].
    pub chamber_residual: f64,
    /// The period-mean piston position and chamber pressures of the window.
    pub operating: OperatingPoint,
    /// Trace for the plots: (t, r, x) every millisecond over the whole run.
    pub trace: Vec<(f64, f64, f64)>,
}

/// The columns the measures read, in this order.
const COLUMNS: [&str; 12] = [
    "controller.x_ref",
    "cylinder.x",
    "cylinder.v",
    "cylinder.F_pneumatic",
    "valve_ext.mdot_supply",
    "valve_ret.mdot_supply",
    "cylinder.mdot_a",
    "cylinder.mdot_b",
    "cylinder.p_a",
    "cylinder.p_b",
    "cylinder.m_a",
    "cylinder.m_b",
];

/// DESIGN §6's measures as a metric: it settles, measures three periods,
/// then ends the run.
pub(crate) struct ThesisMetric {
    period: f64,
    columns: [usize; 12],
    m: Measures,
    /// Settling: the current period's pressure sums and count, its index, and
    /// the last period's means.
    period_sums: [f64; 2],
    period_count: usize,
    period_index: i64,
    last_means: Option<[f64; 2]>,
    /// The measured window [start, end), once settled.
    window: Option<(f64, f64)>,
    /// Samples in the window: (t, r, x, F, v).
    samples: Vec<[f64; 5]>,
    /// Sums of x, p_a and p_b over the window.
    operating_sums: [f64; 3],
    content_start: f64,
    content_end: f64,
    chamber_inflow: f64,
    calls: usize,
    /// The measured periods are complete.
    done: bool,
}

impl ThesisMetric {
    pub(crate) fn new(variant: Variant, length: f64, controller: &'static str, frequency: f64, kp: f64) -> Self {
        ThesisMetric {
            period: 1.0 / frequency,
            columns: [0; 12],
            m: Measures {
                variant,
                length,
                controller,
                frequency,
                kp,
                settled_at: 0.0,
                unsettled: false,
                e_rms: 0.0,
                e_max: 0.0,
                phase_lag: 0.0,
                high_frequency_rms: 0.0,
                air_kg: 0.0,
                air_nl: 0.0,
                exergy: 0.0,
                work: 0.0,
                harmonic_work: 0.0,
                fluid_in: 0.0,
                eta_cylinder: 0.0,
                eta_system: 0.0,
                eta_cylinder_harmonic: 0.0,
                eta_system_harmonic: 0.0,
                chamber_residual: 0.0,
                operating: OperatingPoint { x: 0.0, p_a: 0.0, p_b: 0.0 },
                trace: Vec::new(),
            },
            operating_sums: [0.0; 3],
            period_sums: [0.0; 2],
            period_count: 0,
            period_index: 0,
            last_means: None,
            window: None,
            samples: Vec::new(),
            content_start: 0.0,
            content_end: 0.0,
            chamber_inflow: 0.0,
            calls: 0,
            done: false,
        }
    }

    /// Settling, one point at a time: opens the window when settled.
    fn settle(&mut self, t: f64, row: &[f64]) {
        let index = (t / self.period + 1e-9).floor() as i64;
        if index != self.period_index && self.period_count > 0 {
            let means = [self.period_sums[0] / self.period_count as f64, self.period_sums[1] / self.period_count as f64];
            let settled =
                self.last_means.is_some_and(|last| (0..2).all(|k| ((means[k] - last[k]) / last[k]).abs() < SETTLED_CHANGE))
                    && t >= SETTLE_AT_LEAST - 1e-9;
            let limit = t >= SETTLE_LIMIT - 1e-9;
            if settled || limit {
                self.m.unsettled = !settled;
                self.m.settled_at = t;
                self.window = Some((t, t + MEASURED_PERIODS * self.period));
                self.content_start = self.content(row);
            }
            self.last_means = Some(means);
            self.period_sums = [0.0; 2];
            self.period_count = 0;
        }
        self.period_index = index;
        let [.., pa, pb, _, _] = self.columns;
        self.period_sums[0] += row[pa];
        self.period_sums[1] += row[pb];
        self.period_count += 1;
    }

    /// The chambers' air content at a point: the cylinder's own masses.
    fn content(&self, row: &[f64]) -> f64 {
        let [.., ma, mb] = self.columns;
        row[ma] + row[mb]
    }

    fn measure(&mut self, t: f64, row: &[f64]) {
        let [r_c, x_c, v_c, f_c, se_c, sr_c, ma_c, mb_c, ..] = self.columns;
        let m = &mut self.m;
        // Over whole periods: the rectangle rule on the step's end values.
        let e = row[r_c] - row[x_c];
        m.e_max = m.e_max.max(e.abs());
        let supply = row[se_c] + row[sr_c];
        m.air_kg += supply * STEP;
        m.exergy += supply * R * T * (P_SUPPLY / P_ATM).ln() * STEP;
        m.work += (row[f_c] * row[v_c]).max(0.0) * STEP;
        // Chamber inflow is the negative of the flow into the tubes.
        m.fluid_in += R * T * ((-row[ma_c]).max(0.0) + (-row[mb_c]).max(0.0)) * STEP;
        self.chamber_inflow += -(row[ma_c] + row[mb_c]) * STEP;
        self.content_end = self.content(row);
        self.samples.push([t, row[r_c], row[x_c], row[f_c], row[v_c]]);
        let [.., pa, pb, _, _] = self.columns;
        for (sum, value) in self.operating_sums.iter_mut().zip([row[x_c], row[pa], row[pb]]) {
            *sum += value;
        }
    }
}

impl Metric for ThesisMetric {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        for (slot, name) in self.columns.iter_mut().zip(COLUMNS) {
            *slot = find(columns, name)?;
        }
        Ok(())
    }

    fn observe(&mut self, t: f64, row: &[f64]) -> Flow {
        if self.calls.is_multiple_of(5) {
            self.m.trace.push((t, row[self.columns[0]], row[self.columns[1]]));
        }
        self.calls += 1;
        match self.window {
            None => {
                self.settle(t, row);
                Flow::Continue
            }
            Some((start, end)) => {
                if t > start + 1e-9 {
                    self.measure(t, row);
                }
                if t >= end - 1e-9 {
                    self.done = true;
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            }
        }
    }

    fn results(&self) -> Vec<(String, f64)> {
        PARTS.iter().map(|p| p.to_string()).zip(self.measures().parts()).collect()
    }

    fn failure(&self) -> Option<String> {
        (!self.done).then(|| "the run ended before the measured periods did".to_string())
    }
}

/// The values of the `thesis` metric kind in study files, in column order.
pub const PARTS: [&str; 20] = [
    "settled_at",
    "unsettled",
    "e_rms",
    "e_max",
    "phase_lag",
    "high_frequency_rms",
    "air_kg",
    "air_nl",
    "exergy",
    "work",
    "harmonic_work",
    "fluid_in",
    "eta_cylinder",
    "eta_system",
    "eta_cylinder_harmonic",
    "eta_system_harmonic",
    "chamber_residual",
    "x_mean",
    "p_a_mean",
    "p_b_mean",
];

impl Measures {
    /// The values of [`PARTS`].
    pub fn parts(&self) -> [f64; 20] {
        [
            self.settled_at,
            self.unsettled as u8 as f64,
            self.e_rms,
            self.e_max,
            self.phase_lag,
            self.high_frequency_rms,
            self.air_kg,
            self.air_nl,
            self.exergy,
            self.work,
            self.harmonic_work,
            self.fluid_in,
            self.eta_cylinder,
            self.eta_system,
            self.eta_cylinder_harmonic,
            self.eta_system_harmonic,
            self.chamber_residual,
            self.operating.x,
            self.operating.p_a,
            self.operating.p_b,
        ]
    }

    /// Measures of a case from the values of [`PARTS`] and its labels; no trace.
    pub fn from_parts(
        v: &[f64; 20],
        variant: Variant,
        length: f64,
        controller: &'static str,
        frequency: f64,
        kp: f64,
    ) -> Measures {
        Measures {
            variant,
            length,
            controller,
            frequency,
            kp,
            settled_at: v[0],
            unsettled: v[1] != 0.0,
            e_rms: v[2],
            e_max: v[3],
            phase_lag: v[4],
            high_frequency_rms: v[5],
            air_kg: v[6],
            air_nl: v[7],
            exergy: v[8],
            work: v[9],
            harmonic_work: v[10],
            fluid_in: v[11],
            eta_cylinder: v[12],
            eta_system: v[13],
            eta_cylinder_harmonic: v[14],
            eta_system_harmonic: v[15],
            chamber_residual: v[16],
            operating: OperatingPoint { x: v[17], p_a: v[18], p_b: v[19] },
            trace: Vec::new(),
        }
    }
}

/// The mean and the first `HARMONICS` harmonics of ω in `values` sampled at
/// `times` over whole periods: [mean, (a_k, b_k)...] with value ≈ mean + Σ a_k·cos + b_k·sin.
fn harmonics(times: &[f64], values: &[f64], w: f64) -> (f64, [(f64, f64); HARMONICS]) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let mut out = [(0.0, 0.0); HARMONICS];
    for (k, (a, b)) in out.iter_mut().enumerate() {
        let kw = (k + 1) as f64 * w;
        for (&t, &v) in times.iter().zip(values) {
            *a += 2.0 / n * (v - mean) * (kw * t).cos();
            *b += 2.0 / n * (v - mean) * (kw * t).sin();
        }
    }
    (mean, out)
}

fn synthesis(t: f64, w: f64, (mean, parts): &(f64, [(f64, f64); HARMONICS])) -> f64 {
    mean + parts
        .iter()
        .enumerate()
        .map(|(k, (a, b))| a * ((k + 1) as f64 * w * t).cos() + b * ((k + 1) as f64 * w * t).sin())
        .sum::<f64>()
}

impl ThesisMetric {
    fn measures(&self) -> Measures {
        let mut m = self.m.clone();
        let w = 2.0 * PI * m.frequency;
        let column = |k: usize| self.samples.iter().map(|s| s[k]).collect::<Vec<f64>>();
        let (times, r, x, f, v) = (column(0), column(1), column(2), column(3), column(4));
        let n = times.len().max(1) as f64;
        m.e_rms = (r.iter().zip(&x).map(|(r, x)| (r - x) * (r - x)).sum::<f64>() / n).sqrt();
        let (hr, hx, hf, hv) =
            (harmonics(&times, &r, w), harmonics(&times, &x, w), harmonics(&times, &f, w), harmonics(&times, &v, w));
        // Phase of each fundamental; the lag is r's phase minus x's.
        let lag = (hr.1[0].0.atan2(hr.1[0].1) - hx.1[0].0.atan2(hx.1[0].1)).to_degrees();
        m.phase_lag = ((lag + 180.0).rem_euclid(360.0) - 180.0).abs();
        m.high_frequency_rms = (times.iter().zip(&x).map(|(&t, &x)| (x - synthesis(t, w, &hx)).powi(2)).sum::<f64>() / n).sqrt();
        m.harmonic_work = times.iter().map(|&t| (synthesis(t, w, &hf) * synthesis(t, w, &hv)).max(0.0) * STEP).sum();
        m.chamber_residual = self.chamber_inflow - (self.content_end - self.content_start);
        let [sx, sa, sb] = self.operating_sums;
        m.operating = OperatingPoint { x: sx / n, p_a: sa / n, p_b: sb / n };
        m.air_nl = m.air_kg / RHO_ANR * 1000.0;
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        m.eta_cylinder = ratio(m.work, m.fluid_in);
        m.eta_system = ratio(m.work, m.exergy);
        m.eta_cylinder_harmonic = ratio(m.harmonic_work, m.fluid_in);
        m.eta_system_harmonic = ratio(m.harmonic_work, m.exergy);
        m
    }
}

/// Runs one case on a loaded rig, just instantiated or reset: settles,
/// measures three periods. `extra` sets further parameters (`component.variable`, value).
pub fn run_case(system: &System, case: &Case) -> Result<Measures, Error> {
    let period = 1.0 / case.frequency;
    let mut parameters = vec![
        ("controller.mode".to_string(), case.controller.1.to_string()),
        ("controller.Kp".to_string(), case.kp.to_string()),
        ("controller.ref_frequency".to_string(), case.frequency.to_string()),
    ];
    parameters.extend(case.extra.iter().cloned());
    let settings = Settings {
        // Room for settling to its limit and the measured periods; the metric stops the run.
        stop_time: Some(SETTLE_LIMIT + (MEASURED_PERIODS + 2.0) * period),
        step: Some(STEP),
        parameters,
        ..Default::default()
    };
    let run = Run::new(system, &settings)?;
    let mut metric = ThesisMetric::new(case.variant, case.length, case.controller.0, case.frequency, case.kp);
    let report = run.execute(system, &mut [&mut Metrics(vec![&mut metric])])?;
    match report.ended {
        Ended::Stopped { .. } => Ok(metric.measures()),
        Ended::Completed => Err(Error::new("the run ended before the measured periods did")),
        Ended::TerminatedBy { instance, time } => Err(Error::new(format!("{instance} ended the simulation early at {time}"))),
        Ended::Failed { time, error } => Err(Error::new(format!("at t = {time}: {error}"))),
        Ended::Crashed { time, cause } => Err(Error::new(format!("at t = {time}: {cause}"))),
    }
}

/// One run of a study.
#[derive(Debug, Clone)]
pub struct Case {
    pub variant: Variant,
    /// The tubes' length [m], for the tables.
    pub length: f64,
    pub controller: (&'static str, i32),
    pub frequency: f64,
    pub kp: f64,
    /// Further parameters set for this case.
    pub extra: Vec<(String, String)>,
}

impl Case {
    /// A case on a variant as it is built.
    pub fn on(variant: Variant, controller: (&'static str, i32), frequency: f64, kp: f64) -> Case {
        Case { variant, length: variant.tube_length(), controller, frequency, kp, extra: vec![] }
    }

    /// This case with both tubes `length` long and PZ's poles set.
    pub fn with_tubes(mut self, length: f64, poles: crate::plant::PlantPoles) -> Case {
        self.length = length;
        self.extra = vec![
            ("tube_a.length".into(), length.to_string()),
            ("tube_b.length".into(), length.to_string()),
            ("controller.omega_p".into(), poles.omega.to_string()),
            ("controller.zeta_p".into(), poles.zeta.to_string()),
        ];
        self
    }
}

pub fn write_csv(path: &PathBuf, results: &[Measures]) -> Result<(), Error> {
    let mut w = csv::Writer::from_path(path).map_err(|e| Error::new(format!("cannot write {}: {e}", path.display())))?;
    let header = [
        "tube_m",
        "controller",
        "frequency_hz",
        "kp",
        "settled_at_s",
        "unsettled",
        "e_rms_m",
        "e_max_m",
        "phase_lag_deg",
        "high_frequency_rms_m",
        "limit_cycle",
        "air_kg",
        "air_nl",
        "exergy_j",
        "work_j",
        "harmonic_work_j",
        "fluid_energy_in_j",
        "eta_cylinder",
        "eta_system",
        "eta_cylinder_harmonic",
        "eta_system_harmonic",
        "chamber_mass_residual_kg",
    ];
    w.write_record(header).map_err(|e| Error::new(e.to_string()))?;
    for m in results {
        let fields = [
            m.length.to_string(),
            m.controller.to_string(),
            m.frequency.to_string(),
            m.kp.to_string(),
            format!("{:.4}", m.settled_at),
            m.unsettled.to_string(),
            format!("{:e}", m.e_rms),
            format!("{:e}", m.e_max),
            format!("{:.3}", m.phase_lag),
            format!("{:e}", m.high_frequency_rms),
            limit_cycle(m).to_string(),
            format!("{:e}", m.air_kg),
            format!("{:.4}", m.air_nl),
            format!("{:.5}", m.exergy),
            format!("{:.5}", m.work),
            format!("{:.5}", m.harmonic_work),
            format!("{:.5}", m.fluid_in),
            format!("{:.5}", m.eta_cylinder),
            format!("{:.5}", m.eta_system),
            format!("{:.5}", m.eta_cylinder_harmonic),
            format!("{:.5}", m.eta_system_harmonic),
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

/// DESIGN §6: the position's RMS content above 3× the command frequency exceeds 1 mm.
pub fn limit_cycle(m: &Measures) -> bool {
    m.high_frequency_rms > LIMIT_CYCLE_RMS
}

/// For each tube and controller at 1 Hz: the gain with the lowest RMS error
/// among the scan's runs that do not limit-cycle.
pub fn best_gains(scan: &[Measures]) -> Vec<(Variant, &'static str, f64, Measures)> {
    let mut best: Vec<(Variant, &'static str, f64, Measures)> = Vec::new();
    for m in scan {
        if limit_cycle(m) || m.unsettled {
            continue;
        }
        match best.iter_mut().find(|b| b.0 == m.variant && b.1 == m.controller) {
            Some(b) if m.e_rms < b.3.e_rms => *b = (m.variant, m.controller, m.kp, m.clone()),
            Some(_) => {}
            None => best.push((m.variant, m.controller, m.kp, m.clone())),
        }
    }
    best
}

/// The gains of a scan, in the order they first appear.
pub fn gains_of(scan: &[Measures]) -> Vec<f64> {
    let mut gains: Vec<f64> = Vec::new();
    for m in scan {
        if !gains.contains(&m.kp) {
            gains.push(m.kp);
        }
    }
    gains
}

pub fn summary_markdown(results: &[Measures], kp: f64, gains: &[f64], best: &[(Variant, &str, f64, Measures)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The thesis matrix on the co-simulated rig\n");
    let _ = writeln!(
        s,
        "Equal gain Kp = {kp} A/m for P, PD and PZ; sine of 20 mm about 50 mm; communication step {} ms, Jacobi. \
         Each case settles for at least {SETTLE_AT_LEAST} s and until the period-mean chamber pressures change by \
         less than {} % from one period to the next (at most {SETTLE_LIMIT} s: a case still unsettled then is \
         marked *unsettled*), then three periods are measured (DESIGN §6). Efficiencies: cylinder = W / Σ R·T·ṁ_in⁺, \
         system = W / exergy drawn; W counts positive mechanical power only, W₃ the same with force and velocity \
         reduced to their first three harmonics of the command (so that ringing is not useful work). A limit cycle \
         is a position with more than 1 mm RMS above 3× the command frequency. The chamber residual is the air \
         that flowed into the chambers (the rectangle rule on the reported port flows) less the rise of their \
         content m_a + m_b: about zero with the cylinder's energy equation (DESIGN §3.3), the default.\n",
        STEP * 1e3,
        SETTLED_CHANGE * 100.0
    );
    let _ = writeln!(
        s,
        "| tube | controller | f [Hz] | settled at [s] | e_rms [mm] | e_max [mm] | lag [deg] | above 3f [mm] | air [NL] | exergy [J] | W [J] | W₃ [J] | η_cyl [%] | η_cyl,3 [%] | η_sys [%] | η_sys,3 [%] | chamber residual [% of air] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for m in results {
        let _ = writeln!(
            s,
            "| {} m | {}{} | {} | {:.1}{} | {:.2} | {:.2} | {:.1} | {:.2} | {:.3} | {:.2} | {:.3} | {:.3} | {:.1} | {:.1} | {:.2} | {:.2} | {:.1} |",
            m.length,
            m.controller,
            if limit_cycle(m) { " (limit cycle)" } else { "" },
            m.frequency,
            m.settled_at,
            if m.unsettled { " *unsettled*" } else { "" },
            m.e_rms * 1e3,
            m.e_max * 1e3,
            m.phase_lag,
            m.high_frequency_rms * 1e3,
            m.air_nl,
            m.exergy,
            m.work,
            m.harmonic_work,
            100.0 * m.eta_cylinder,
            100.0 * m.eta_cylinder_harmonic,
            100.0 * m.eta_system,
            100.0 * m.eta_system_harmonic,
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
        for (label, eta) in [
            ("positive work", (|m: &Measures| m.eta_cylinder) as fn(&Measures) -> f64),
            ("work of the first three harmonics", |m: &Measures| m.eta_cylinder_harmonic),
        ] {
            let (vs_p, vs_pd) = (change(eta(pz), eta(p)), change(eta(pz), eta(pd)));
            let _ = writeln!(
                s,
                "- **Cylinder efficiency at 2.5 Hz, {tube} m, from the {label}** (thesis: PZ about +36 % against P and \
                 +54 % against PD): PZ {vs_p:+.1} % ({:+.2} points) against P, {vs_pd:+.1} % ({:+.2} points) against PD. {}.",
                100.0 * (eta(pz) - eta(p)),
                100.0 * (eta(pz) - eta(pd)),
                verdict(vs_p > 0.0 && vs_pd > 0.0)
            );
        }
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
    let _ = writeln!(s, "Gains scanned: {gains:?} A/m; best = lowest RMS error without a limit cycle.\n");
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
