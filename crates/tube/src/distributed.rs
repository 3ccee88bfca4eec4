//! Model 0: the line as N lossless TLM segments of length L/N joined by
//! N − 1 lumped laminar resistances (DESIGN §3.2), on an internal time grid
//! finer than the communication step.
//!
//! Layout, with τ_s = τ/N:
//!
//! ```text
//! end a ─(in: history lag Λ │ out: τ_s)─ R₁ ─(τ_s)─ R₂ ─ … ─ R_(N−1) ─(τ_s │ Λ)─ end b
//! ```
//!
//! Each resistor R_j = R_t·(L/(N−1))·R·T/(p_j·A) carries the friction of
//! the line between two segment midpoints (one resistor in the middle for
//! N = 1). Waves entering from an end are read from the history of what
//! the component sent, at least one communication step back, so every read
//! is of something already received. Element delays are whole grid steps,
//! which makes the mass identity exact: the mass in flight is
//! δ/(2Zc)·Σ(W − p0) over the waves still travelling.

use serde::{Deserialize, Serialize};

use crate::history::EndHistories;
use crate::womersley::{AIR_HEAT_TRANSFER_TERMS, FRICTION_TERMS};
use crate::{compensation, End, Friction, TubeParams, P_FLOOR};

/// Most grid steps per communication step.
const MAX_SUBSTEPS: usize = 64;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Distributed {
    zc: f64,
    tau: f64,
    p0: f64,
    n: usize,
    /// R_j·p_j, so that R_j = this / p_j.
    resistance_times_p: f64,
    lag_compensation: bool,
    params: TubeParams,
    grid: Option<Grid>,
    /// Latest arrivals at ends a and b: the outputs c_a, c_b.
    arrivals: [f64; 2],
    ends: EndHistories,
    /// Mass the components delivered that the line has not yet absorbed.
    coupling_mass: f64,
}

/// The internal grid, fixed at the first step. Per-resistor quantities
/// are stored as arrays (and per-term states term-major), so that each
/// grid step is a few loops over the resistors that the compiler vectorizes.
///
/// The waves in flight are kept by the grid step that sent them: row
/// `k & mask` holds what every junction sent at step k, leftward (columns
/// 0..n, from junction j) then rightward (columns n..2n). An element of
/// delay L steps delivers what was sent L steps ago; there are at least as
/// many rows as the longest delay, and a power of two of them.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Grid {
    delta: f64,
    resistors: usize,
    waves: Vec<f64>,
    mask: usize,
    /// Grid steps taken: the row written next is `taken & mask`.
    taken: usize,
    /// Per column, the delay in grid steps of the element its waves
    /// travel: the end elements for columns 0 and 2n − 1, interior element
    /// e (junction e to e + 1) for columns e + 1 and n + e.
    delay: Vec<usize>,
    /// Per resistor, this grid step: arriving waves from the left and the
    /// right, the node pressure, the change of flow.
    c_left: Vec<f64>,
    c_right: Vec<f64>,
    node: Vec<f64>,
    flow_change: Vec<f64>,
    unsteady: Unsteady,
    thermal: Thermal,
}

/// Heat transfer at every resistor node: compliances C_k behind thermal
/// resistances, each relaxing to the node pressure at rate β_k. Over a grid
/// step, with the node's new pressure p held, p_k ← p + (p_k − p)·E_k, so
/// the branch flow is Y·p − J with Y = ΣW_k, J = ΣW_k·p_k, W_k = C_k·(1 − E_k)/δ.
/// Without heat transfer it has no terms, and Y = J = 0.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Thermal {
    capacity: Vec<f64>,
    decay: Vec<f64>,
    weight: Vec<f64>,
    conductance: f64,
    /// Branch pressures, term-major.
    p: Vec<f64>,
    /// J of every node, for the coming grid step.
    source: Vec<f64>,
}

impl Thermal {
    fn none(n: usize) -> Self {
        Thermal { capacity: vec![], decay: vec![], weight: vec![], conductance: 0.0, p: vec![], source: vec![0.0; n] }
    }

    fn new(params: &TubeParams, p0: f64, n: usize, delta: f64) -> Self {
        let rho = p0 / (air::R * params.temperature);
        let kappa = params.mu / rho / crate::womersley::PRANDTL;
        let radius2 = (params.diameter / 2.0).powi(2);
        let segment = params.compliance() / n as f64;
        let mut t = Thermal::none(n);
        for &(b_hat, w) in &AIR_HEAT_TRANSFER_TERMS {
            let capacity = w * segment;
            let decay = (-b_hat * kappa / radius2 * delta).exp();
            t.capacity.push(capacity);
            t.decay.push(decay);
            t.weight.push(capacity * (1.0 - decay) / delta);
        }
        t.conductance = t.weight.iter().sum();
        t.p = vec![p0; n * t.capacity.len()];
        t.source = vec![t.conductance * p0; n];
        t
    }

    /// Relaxes every branch to its node's new pressure, and sums the next J.
    #[inline(always)]
    fn update(&mut self, node: &[f64]) {
        let n = node.len();
        if self.decay.is_empty() {
            return;
        }
        let source = &mut self.source[..n];
        source.fill(0.0);
        for (k, p) in self.p.chunks_exact_mut(n).enumerate() {
            relax_branches(p, source, node, self.decay[k], self.weight[k]);
        }
    }

    /// Mass the branches hold above p0.
    fn mass(&self, p0: f64) -> f64 {
        let n = self.source.len();
        self.p.chunks_exact(n).zip(&self.capacity).map(|(p, c)| c * p.iter().map(|p| p - p0).sum::<f64>()).sum()
    }
}

/// Frequency-dependent friction at every resistor: per fitted term i a
/// pressure drop Z_i with Ż_i = −a_i·Z_i + ℓ·g_i·dV/dt, integrated exactly
/// for V linear over a grid step: Z_i ← E_i·Z_i + K_i·Δq, with the mass
/// flow q and K_i = ℓ·G_i/(ρ0·A). The drop ΣZ_i is thus H + R_u·q, with
/// the history H = ΣE_i·Z_i − R_u·q_prev and R_u = ΣK_i. With steady
/// friction it has no terms, and H = R_u = 0.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Unsteady {
    decay: Vec<f64>,
    gain: Vec<f64>,
    resistance: f64,
    /// States, term-major.
    z: Vec<f64>,
    /// ΣE_i·Z_i and the flow q of every resistor, for the coming grid step.
    decayed: Vec<f64>,
    flow: Vec<f64>,
}

impl Unsteady {
    fn none(n: usize) -> Self {
        Unsteady { decay: vec![], gain: vec![], resistance: 0.0, z: vec![], decayed: vec![0.0; n], flow: vec![0.0; n] }
    }

    fn new(params: &TubeParams, p0: f64, n: usize, delta: f64) -> Self {
        let rho = p0 / (air::R * params.temperature);
        let radius2 = (params.diameter / 2.0).powi(2);
        let nu = params.mu / rho;
        let drop_per_velocity_change = params.length / n as f64 / (rho * params.area());
        let mut u = Unsteady::none(n);
        for &(a_hat, m_hat) in &FRICTION_TERMS {
            let a = a_hat * nu / radius2;
            let g = m_hat * params.mu / radius2;
            let e = (-a * delta).exp();
            u.decay.push(e);
            u.gain.push(g * (1.0 - e) / (a * delta) * drop_per_velocity_change);
        }
        u.resistance = u.gain.iter().sum();
        u.z = vec![0.0; n * u.decay.len()];
        u
    }

    /// Advances every resistor's states by its change of flow, and sums
    /// the next ΣE_i·Z_i.
    #[inline(always)]
    fn update(&mut self, flow_change: &[f64]) {
        let n = flow_change.len();
        if self.decay.is_empty() {
            return;
        }
        let decayed = &mut self.decayed[..n];
        decayed.fill(0.0);
        for (i, z) in self.z.chunks_exact_mut(n).enumerate() {
            advance_term(z, decayed, flow_change, self.decay[i], self.gain[i]);
        }
    }
}

// The per-term kernels take their arrays as separate slices, which tells
// the compiler they do not overlap, so that it vectorizes them.

/// One friction term of every resistor: z ← e·z + k·Δq, and Σ += e·z.
#[inline(always)]
fn advance_term(z: &mut [f64], decayed: &mut [f64], flow_change: &[f64], e: f64, k: f64) {
    for ((z, decayed), &dq) in z.iter_mut().zip(decayed).zip(flow_change) {
        *z = e * *z + k * dq;
        *decayed += e * *z;
    }
}

/// One heat-transfer branch of every node: p ← node + (p − node)·e, and J += w·p.
#[inline(always)]
fn relax_branches(p: &mut [f64], source: &mut [f64], node: &[f64], e: f64, w: f64) {
    for ((p, source), &node) in p.iter_mut().zip(source).zip(node) {
        *p = node + (*p - node) * e;
        *source += w * *p;
    }
}

impl Grid {
    /// Where the row sent `delay` grid steps ago begins.
    fn row(&self, delay: usize) -> usize {
        (self.taken.wrapping_sub(delay) & self.mask) * 2 * self.resistors
    }

    /// The waves arriving at ends a and b this grid step.
    fn arrivals(&self) -> [f64; 2] {
        let row = self.row(self.delay[0]);
        [self.waves[row], self.waves[row + 2 * self.resistors - 1]]
    }

    /// One grid step of the resistors, with the waves entering the ends.
    /// On x86-64 with AVX the same code is compiled for 4-wide vectors.
    /// Without FMA every operation rounds as in the baseline build, so the
    /// results are bitwise the same (tested).
    fn step(&mut self, entering: [f64; 2], zc: f64, resistance_times_p: f64) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has just been found to support AVX.
            return unsafe { self.step_avx(entering, zc, resistance_times_p) };
        }
        self.step_portable(entering, zc, resistance_times_p)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn step_avx(&mut self, entering: [f64; 2], zc: f64, resistance_times_p: f64) {
        self.step_portable(entering, zc, resistance_times_p)
    }

    /// Every element delivers what was sent its delay ago: all reads come
    /// before this step's row is written.
    #[inline(always)]
    fn step_portable(&mut self, entering: [f64; 2], zc: f64, resistance_times_p: f64) {
        let n = self.resistors;
        self.c_left[0] = entering[0];
        self.c_right[n - 1] = entering[1];
        for e in 0..n - 1 {
            // Element e: rightward from junction e, leftward from junction e + 1.
            let row = self.row(self.delay[n + e]);
            self.c_left[e + 1] = self.waves[row + n + e];
            self.c_right[e] = self.waves[row + e + 1];
        }
        // Node j at resistor j's left side, with its heat-transfer branches
        // (Y, J), then the resistor R_j + R_u with history H. Multiplied
        // through by S = (Zc + R_j + R_u)·p, one division solves it; the
        // flow then follows from the left segment, q_left = (c_l − node)/Zc.
        let (y, r_u, inv_zc) = (self.thermal.conductance, self.unsteady.resistance, 1.0 / zc);
        let (c_left, c_right) = (&self.c_left[..n], &self.c_right[..n]);
        let (source, decayed, flow) = (&self.thermal.source[..n], &self.unsteady.decayed[..n], &mut self.unsteady.flow[..n]);
        let (node, flow_change) = (&mut self.node[..n], &mut self.flow_change[..n]);
        let row = (self.taken & self.mask) * 2 * n;
        let (to_left, to_right) = self.waves[row..row + 2 * n].split_at_mut(n);
        for j in 0..n {
            let (cl, cr) = (c_left[j], c_right[j]);
            let p = (0.5 * (cl + cr)).max(P_FLOOR);
            let history = decayed[j] - r_u * flow[j];
            let s = (zc + r_u) * p + resistance_times_p;
            let pressure = (cl * s + zc * (source[j] * s + (cr + history) * p)) / (s * (1.0 + zc * y) + zc * p);
            let q = (cl - pressure) * inv_zc + source[j] - y * pressure;
            node[j] = pressure;
            flow_change[j] = q - flow[j];
            flow[j] = q;
            to_left[j] = 2.0 * pressure - cl;
            to_right[j] = cr + 2.0 * zc * q;
        }
        self.unsteady.update(&self.flow_change);
        self.thermal.update(&self.node);
        self.taken = self.taken.wrapping_add(1);
    }
}

/// The grid a first step of some h asks for.
struct GridPlan {
    delta: f64,
    n_sub: usize,
    /// Each element's delay in grid steps.
    delay: Vec<usize>,
    lag: f64,
    comp: f64,
    warning: Option<String>,
}

impl Distributed {
    pub fn new(params: &TubeParams, p0: f64) -> Self {
        // Resistors: one between each two segments, or one in the middle.
        let n = params.segments().saturating_sub(1).max(1);
        Distributed {
            zc: params.zc(),
            tau: params.delay(),
            p0,
            n,
            resistance_times_p: params.resistance(1.0) / n as f64,
            lag_compensation: params.lag_compensation,
            params: *params,
            grid: None,
            arrivals: [p0; 2],
            ends: EndHistories::default(),
            coupling_mass: 0.0,
        }
    }

    pub fn waves(&self) -> [f64; 2] {
        self.arrivals
    }

    /// Mass above ρ0·V: the stored waves' plus what is still in the coupling.
    pub fn mass_change(&self) -> f64 {
        self.stored_mass() + self.coupling_mass
    }

    /// Splits the delay budget over the history lag, the end elements and
    /// the interior, and sizes the grid, for communication step h: pure
    /// arithmetic, so that the work can be checked before anything is built.
    fn plan(&self, h: f64) -> GridPlan {
        let n = self.n;
        let segments = self.params.segments().max(1);
        // End elements: whole segments, or half the line for N = 1.
        let tau_end = if segments >= 2 { self.tau / segments as f64 } else { self.tau / 2.0 };
        // Budget a→b: Λ + interior + τ_e = τ − (compensated lag).
        let (comp, mut warning) = compensation(self.tau, h, self.lag_compensation, 2.0 * h);
        let total = self.tau - comp;
        let lag = (tau_end - comp).max(h);
        // Interior plus one end element; a line shorter than the history
        // lag allows gets the least the grid can hold, and a warning.
        let least = h * n as f64 / MAX_SUBSTEPS as f64;
        let rest = if total - lag < least {
            warning.get_or_insert_with(|| {
                format!("the tube's delay {:.3e} s is below what a step of {h:.3e} s can resolve; it acts longer", self.tau)
            });
            least
        } else {
            total - lag
        };
        let (d_end, interior) = if n == 1 {
            (rest, 0.0)
        } else {
            let d_end = tau_end.min(rest / n as f64);
            (d_end, rest - d_end)
        };
        // Grid: fine enough to resolve the shortest element.
        let shortest = if n > 1 { d_end.min(interior / (n - 1) as f64) } else { d_end };
        let n_sub = ((h / shortest).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let delta = h / n_sub as f64;
        // Whole steps, rounded down; the remainder goes to the (continuous)
        // history lag, so the total delay is exact and the lag stays ≥ h.
        // (Saturating casts: an absurd step gives absurd counts, which
        // `Tube::check_step` refuses before they are used.)
        let d_end_steps = ((d_end / delta).floor() as usize).max(1);
        let interior_steps = if n > 1 { ((interior / delta).floor() as usize).max(n - 1) } else { 0 };
        let lag = (total - delta * d_end_steps.saturating_add(interior_steps) as f64).max(0.0);
        // Spread the interior steps over the elements as evenly as whole steps allow.
        let interior: Vec<usize> = (0..n.saturating_sub(1))
            .map(|e| {
                let share = |k: usize| ((interior_steps as u128 * k as u128) / (n - 1) as u128) as usize;
                share(e + 1) - share(e)
            })
            .collect();
        let delay: Vec<usize> = std::iter::once(d_end_steps)
            .chain(interior.iter().copied())
            .chain(interior.iter().copied())
            .chain([d_end_steps])
            .collect();
        GridPlan { delta, n_sub, delay, lag, comp, warning }
    }

    /// What a doStep of h would take: end-history samples and grid cells to
    /// allocate (on the first step), and grid steps to take.
    pub fn work(&self, h: f64) -> crate::Work {
        match &self.grid {
            Some(grid) => crate::Work { history: 0, cells: 0, substeps: (h / grid.delta).round() as usize },
            None => {
                let plan = self.plan(h);
                let rows = plan.delay.iter().copied().max().unwrap_or(1).checked_next_power_of_two();
                crate::Work {
                    history: crate::history_samples(plan.lag + plan.comp, h),
                    cells: rows.and_then(|r| r.checked_mul(2 * self.n)).unwrap_or(usize::MAX),
                    substeps: plan.n_sub,
                }
            }
        }
    }

    fn build_grid(&mut self, t: f64, h: f64) -> Option<String> {
        let n = self.n;
        let GridPlan { delta, delay, lag, comp, warning, .. } = self.plan(h);
        let rows = delay.iter().copied().max().unwrap_or(1).next_power_of_two();
        self.ends = EndHistories::new(t, h, self.p0, lag, lag + comp);
        self.grid = Some(Grid {
            delta,
            resistors: n,
            waves: vec![self.p0; rows * 2 * n],
            mask: rows - 1,
            taken: 0,
            delay,
            c_left: vec![0.0; n],
            c_right: vec![0.0; n],
            node: vec![0.0; n],
            flow_change: vec![0.0; n],
            unsteady: if self.params.friction == Friction::FrequencyDependent {
                Unsteady::new(&self.params, self.p0, n, delta)
            } else {
                Unsteady::none(n)
            },
            thermal: if self.params.heat_transfer { Thermal::new(&self.params, self.p0, n, delta) } else { Thermal::none(n) },
        });
        warning
    }

    pub fn step(&mut self, t: f64, h: f64, a: End, b: End) -> Option<String> {
        let warning = if self.grid.is_none() { self.build_grid(t, h) } else { None };
        let zc = self.zc;
        self.coupling_mass += self.ends.record(t, h, [a, b], self.arrivals, zc);

        let grid = self.grid.as_mut().unwrap();
        let n = self.n;
        let n_sub = ((h / grid.delta).round() as usize).max(1);
        let delta = h / n_sub as f64;
        let weight = delta / (2.0 * zc);
        for i in 1..=n_sub {
            let s = t + i as f64 * delta;
            let arrivals = grid.arrivals();
            grid.step([self.ends.entering(0, s), self.ends.entering(1, s)], zc, self.resistance_times_p);
            let absorbed = weight * ((grid.c_left[0] - arrivals[0]) + (grid.c_right[n - 1] - arrivals[1]));
            self.coupling_mass -= absorbed;
            self.arrivals = arrivals;
        }
        warning
    }

    /// The mass of the stored waves above ρ0·V, from the state alone.
    pub fn stored_mass(&self) -> f64 {
        match &self.grid {
            None => 0.0,
            Some(g) => {
                // In flight: what each column sent over its element's last
                // L steps, that is, every row no older than its delay.
                let mut sum = 0.0;
                for (r, row) in g.waves.chunks_exact(2 * g.resistors).enumerate() {
                    let age = (g.taken.wrapping_sub(1).wrapping_sub(r) & g.mask) + 1;
                    for (w, &delay) in row.iter().zip(&g.delay) {
                        sum += if age <= delay { w - self.p0 } else { 0.0 };
                    }
                }
                sum * g.delta / (2.0 * self.zc) + g.thermal.mass(self.p0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX build of the grid step rounds exactly as the portable one,
    /// with friction and heat transfer on (a contracted FMA would break this).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_grid_step_is_bitwise_the_portable_one() {
        if !std::is_x86_feature_detected!("avx") {
            return;
        }
        let params = TubeParams { heat_transfer: true, ..TubeParams::DEFAULT };
        let mut line = Distributed::new(&params, 400_000.0);
        line.step(0.0, 2e-4, End { p: 400_000.0, mdot: 0.0 }, End { p: 400_000.0, mdot: 0.0 });
        let mut portable = line.grid.clone().unwrap();
        let mut avx = portable.clone();
        let resistance_times_p = line.resistance_times_p;
        for k in 0..2000 {
            let entering = [400_000.0 + 150_000.0 * (k as f64 * 0.05).sin(), 380_000.0 + 1e4 * (k as f64 * 0.3).cos()];
            portable.step_portable(entering, line.zc, resistance_times_p);
            // SAFETY: AVX was detected above.
            unsafe { avx.step_avx(entering, line.zc, resistance_times_p) };
        }
        let bits = |g: &Grid| {
            let mut all = g.waves.clone();
            all.extend(&g.unsteady.z);
            all.extend(&g.thermal.p);
            all.into_iter().map(f64::to_bits).collect::<Vec<_>>()
        };
        assert_ne!(portable.waves[0], 400_000.0, "the waves moved");
        assert_eq!(bits(&portable), bits(&avx));
    }
}
