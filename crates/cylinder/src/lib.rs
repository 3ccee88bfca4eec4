//! A double-acting pneumatic cylinder (DESIGN §3.3, Richer & Hurmuzlu
//! 2000, with an energy equation). Plain physics, usable without FMI;
//! [`fmu`] wraps it.
//!
//! Each chamber sits at a transmission-line port, so its pressure is the
//! port pressure and its inflow is (c − p)/Zc. Two chamber models:
//!
//! - **Energy equation** (the default): each chamber carries its air mass m
//!   and its internal energy U = m·c_v·T. Per sub-step: the volume change
//!   compresses the gas isentropically (p·V^κ constant, work p·dV); wall
//!   heat h·A_wall·(T_wall − T) relaxes T exactly at fixed volume; the port
//!   exchange, with the source temperature held (the supply side's T for
//!   inflow, the chamber's for outflow), makes p linear in the flow, so it
//!   is integrated exactly, p → c + (p − c)·exp(−κ·R·T_src·dt/(V·Zc)), and
//!   the mass and enthalpy it moves are booked from that same solution.
//!   Mass and energy balance hold to round-off ([`Balance`]).
//! - **Polytropic** (Richer & Hurmuzlu): constant temperature, charging
//!   along α_in and discharging along α_out, compression along α.
//!
//! Either exchange is stable for any Zc > 0, from 1 (a near-ideal source)
//! to 1e14 (closed). The piston takes a linearly implicit step, so the stiff
//! Coulomb friction (F_c/v_s = 5000 N·s/m) and the end stops need no tiny
//! steps.

pub mod fmu;

use serde::{Deserialize, Serialize};

/// Positive floor on chamber pressures [Pa].
pub const P_FLOOR: f64 = 1_000.0;
/// Longest internal sub-step [s].
pub const MAX_SUBSTEP: f64 = 5e-5;
/// A backing hard stop: the end-stop spring may yield this far, no further [m].
pub const STOP_YIELD: f64 = 1e-3;

/// How the chambers' air is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ThermalModel {
    /// Richer & Hurmuzlu: constant temperature, polytropic exponents.
    Polytropic,
    /// Mass and temperature states, the energy equation with wall heat.
    Energy,
}

impl ThermalModel {
    /// The FMU's `thermal_model`: 0 polytropic, 1 energy equation.
    pub fn from_index(k: i32) -> ThermalModel {
        if k == 0 {
            ThermalModel::Polytropic
        } else {
            ThermalModel::Energy
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderParams {
    pub bore: f64,
    pub rod: f64,
    pub stroke: f64,
    pub v_dead_a: f64,
    pub v_dead_b: f64,
    pub mass: f64,
    pub b_viscous: f64,
    pub f_coulomb: f64,
    pub v_stribeck: f64,
    pub k_stop: f64,
    pub b_stop: f64,
    /// Polytropic exponent of compression by the piston.
    pub alpha: f64,
    /// Exponents of charging and discharging through the port.
    pub alpha_in: f64,
    pub alpha_out: f64,
    pub temperature: f64,
    pub p_atm: f64,
    pub x0: f64,
    /// ≤ 0: from the force balance at x0.
    pub p_a0: f64,
    pub p_b0: f64,
    pub thermal_model: ThermalModel,
    /// Wall heat-transfer coefficient [W/(m²·K)]; 0 is adiabatic.
    pub h_wall: f64,
    pub t_wall: f64,
}

impl Default for CylinderParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl CylinderParams {
    /// DESIGN §4.
    pub const DEFAULT: CylinderParams = CylinderParams {
        bore: 0.025,
        rod: 0.010,
        stroke: 0.100,
        v_dead_a: 5e-6,
        v_dead_b: 5e-6,
        mass: 0.5,
        b_viscous: 20.0,
        f_coulomb: 5.0,
        v_stribeck: 1e-3,
        k_stop: 1e6,
        b_stop: 500.0,
        alpha: 1.2,
        alpha_in: 1.4,
        alpha_out: 1.0,
        temperature: air::T_DEFAULT,
        p_atm: air::P_ATM,
        x0: 0.05,
        p_a0: 0.0,
        p_b0: 401_325.0,
        thermal_model: ThermalModel::Energy,
        h_wall: 30.0,
        t_wall: air::T_DEFAULT,
    };

    pub fn area_a(&self) -> f64 {
        std::f64::consts::PI * self.bore * self.bore / 4.0
    }

    pub fn area_rod(&self) -> f64 {
        std::f64::consts::PI * self.rod * self.rod / 4.0
    }

    pub fn area_b(&self) -> f64 {
        self.area_a() - self.area_rod()
    }

    pub fn volume_a(&self, x: f64) -> f64 {
        self.v_dead_a + self.area_a() * x.clamp(0.0, self.stroke)
    }

    pub fn volume_b(&self, x: f64) -> f64 {
        self.v_dead_b + self.area_b() * (self.stroke - x.clamp(0.0, self.stroke))
    }

    /// p_a0, or the pressure that holds the piston at rest against p_b0 and the load.
    pub fn initial_p_a(&self, f_load: f64) -> f64 {
        if self.p_a0 > 0.0 {
            self.p_a0
        } else {
            (self.p_b0 * self.area_b() + self.p_atm * self.area_rod() + f_load) / self.area_a()
        }
    }

    /// The chambers' wall areas as lines in x over the stroke [m², m]: A's
    /// is a[0] + a[1]·x (piston and cap faces, and the barrel over x and
    /// the dead volume as extra length of the bore), B's is b[0] − b[1]·x
    /// (the annular faces, barrel and rod over the rest of the stroke).
    pub fn wall_lines(&self) -> ([f64; 2], [f64; 2]) {
        let pi = std::f64::consts::PI;
        let (a1, b1) = (pi * self.bore, pi * (self.bore + self.rod));
        (
            [2.0 * self.area_a() + a1 * (self.v_dead_a / self.area_a()), a1],
            [2.0 * self.area_b() + b1 * (self.stroke + self.v_dead_b / self.area_b()), b1],
        )
    }

    /// Wall area of chamber A at x [m²] ([`CylinderParams::wall_lines`]).
    pub fn wall_area_a(&self, x: f64) -> f64 {
        let [a0, a1] = self.wall_lines().0;
        a0 + a1 * x.clamp(0.0, self.stroke)
    }

    /// Wall area of chamber B at x [m²] ([`CylinderParams::wall_lines`]).
    pub fn wall_area_b(&self, x: f64) -> f64 {
        let [b0, b1] = self.wall_lines().1;
        b0 - b1 * x.clamp(0.0, self.stroke)
    }

    /// Friction force and its slope: b·v + F_c·tanh(v/v_s). No Stribeck term.
    pub fn friction(&self, v: f64) -> (f64, f64) {
        self.friction_with(v, 1.0 / self.v_stribeck)
    }

    /// [`CylinderParams::friction`] with 1/v_s given.
    fn friction_with(&self, v: f64, inv_v_stribeck: f64) -> (f64, f64) {
        let t = (v * inv_v_stribeck).tanh();
        (self.b_viscous * v + self.f_coulomb * t, self.b_viscous + self.f_coulomb * (1.0 - t * t) * inv_v_stribeck)
    }

    /// End-stop force and its slopes in x and v: a spring-damper that only pushes.
    pub fn stop_force(&self, x: f64, v: f64) -> (f64, f64, f64) {
        if x > self.stroke {
            let f = -self.k_stop * (x - self.stroke) - self.b_stop * v;
            if f < 0.0 {
                return (f, -self.k_stop, -self.b_stop);
            }
        } else if x < 0.0 {
            let f = -self.k_stop * x - self.b_stop * v;
            if f > 0.0 {
                return (f, -self.k_stop, -self.b_stop);
            }
        }
        (0.0, 0.0, 0.0)
    }

    /// Elastic energy in the end-stop spring.
    pub fn stop_energy(&self, x: f64) -> f64 {
        let penetration = if x > self.stroke { x - self.stroke } else { (-x).max(0.0) };
        0.5 * self.k_stop * penetration * penetration
    }
}

/// A chamber's port: incoming wave and line impedance. `zc ≤ 0` is closed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Port {
    pub c: f64,
    pub zc: f64,
}

impl Port {
    pub const CLOSED: Port = Port { c: 0.0, zc: 0.0 };
}

/// Work and losses since the start [J], each as the integral of its force
/// times the step's mean velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Energy {
    pub pneumatic_work: f64,
    pub load_work: f64,
    pub friction_loss: f64,
    /// Work done on the piston by the end stops (spring and damper).
    pub stop_work: f64,
}

/// What crossed each chamber's boundary since the start, booked by the
/// scheme itself (energy model), so that balances close to round-off:
/// m − m0 = mass_in, U − U0 = enthalpy_in − work + heat.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Balance {
    /// Net mass in through the port [kg].
    pub mass_in: [f64; 2],
    /// Net enthalpy in through the port [J].
    pub enthalpy_in: [f64; 2],
    /// Work the gas did on the piston, ∫p·dV [J].
    pub work: [f64; 2],
    /// Heat from the wall [J].
    pub heat: [f64; 2],
    /// Mass the pressure floor added [kg] (0 unless a port drains a chamber).
    pub floor: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    pub params: CylinderParams,
    pub x: f64,
    pub v: f64,
    pub p_a: f64,
    pub p_b: f64,
    /// Chamber temperatures [K] (the parameter T with the polytropic model).
    pub t_a: f64,
    pub t_b: f64,
    /// Chamber air masses [kg].
    pub m_a: f64,
    pub m_b: f64,
    pub energy: Energy,
    pub balance: Balance,
    /// The ports used in the last step, for the reported flows.
    ports: [Port; 2],
}

impl Cylinder {
    /// At rest at x0, balanced against the start load when p_a0 ≤ 0.
    pub fn new(params: CylinderParams, f_load: f64) -> Self {
        let (p_a, p_b) = (params.initial_p_a(f_load), params.p_b0);
        let rt = air::R * params.temperature;
        Cylinder {
            params,
            x: params.x0,
            v: 0.0,
            p_a,
            p_b,
            t_a: params.temperature,
            t_b: params.temperature,
            m_a: p_a * params.volume_a(params.x0) / rt,
            m_b: p_b * params.volume_b(params.x0) / rt,
            energy: Energy::default(),
            balance: Balance::default(),
            ports: [Port::CLOSED; 2],
        }
    }

    /// The chambers' internal energy m·c_v·T [J].
    pub fn internal_energy(&self) -> [f64; 2] {
        let cv = air::R / (air::KAPPA - 1.0);
        [self.m_a * cv * self.t_a, self.m_b * cv * self.t_b]
    }

    pub fn f_pneumatic(&self) -> f64 {
        let p = &self.params;
        self.p_a * p.area_a() - self.p_b * p.area_b() - p.p_atm * p.area_rod()
    }

    /// Mass flow out of chamber A and B into their tubes, by the port equation.
    pub fn port_flows(&self) -> [f64; 2] {
        let flow = |p: f64, port: Port| if port.zc > 0.0 { (p - port.c) / port.zc } else { 0.0 };
        [flow(self.p_a, self.ports[0]), flow(self.p_b, self.ports[1])]
    }

    /// Remembers the ports without stepping, so the flows can be reported.
    pub fn connect(&mut self, a: Port, b: Port) {
        self.ports = [a, b];
    }

    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.params.mass * self.v * self.v
    }

    /// Advances by h with the ports and the load held.
    pub fn step(&mut self, h: f64, a: Port, b: Port, f_load: f64) {
        self.ports = [a, b];
        let n = (h / MAX_SUBSTEP).ceil().max(1.0);
        let dt = h / n;
        let fixed = Fixed::new(&self.params, &self.ports);
        for _ in 0..n as usize {
            self.substep(dt, f_load, &fixed);
        }
    }

    fn substep(&mut self, dt: f64, f_load: f64, fixed: &Fixed) {
        let p = self.params;
        let rt = air::R * p.temperature;
        // 1. The piston, linearly implicit in friction and stops.
        let f_pneumatic = self.f_pneumatic();
        let (friction, friction_slope) = p.friction_with(self.v, fixed.inv_v_stribeck);
        let (stop, stop_dx, stop_dv) = p.stop_force(self.x, self.v);
        let force = f_pneumatic - f_load - friction + stop;
        let jv = -friction_slope + stop_dv;
        let v_new = (p.mass * self.v + dt * (force - jv * self.v)) / (p.mass - dt * jv - dt * dt * stop_dx);
        let mut x_new = self.x + dt * v_new;
        let mut v_new = v_new;
        if x_new > p.stroke + STOP_YIELD {
            x_new = p.stroke + STOP_YIELD;
            v_new = v_new.min(0.0);
        } else if x_new < -STOP_YIELD {
            x_new = -STOP_YIELD;
            v_new = v_new.max(0.0);
        }
        let v_mid = 0.5 * (self.v + v_new);
        let dv = v_new - self.v;
        self.energy.pneumatic_work += f_pneumatic * v_mid * dt;
        self.energy.load_work += f_load * v_mid * dt;
        self.energy.friction_loss += (friction + friction_slope * dv) * v_mid * dt;
        self.energy.stop_work += (stop + stop_dv * dv + stop_dx * dt * v_new) * v_mid * dt;

        let x_old = self.x;
        self.x = x_new;
        self.v = v_new;
        match p.thermal_model {
            ThermalModel::Polytropic => self.chambers_polytropic(x_old, dt, rt),
            ThermalModel::Energy => self.chambers_energy(x_old, dt, fixed),
        }
    }

    fn chambers_polytropic(&mut self, x_old: f64, dt: f64, rt: f64) {
        let p = self.params;
        // 2. Polytropic compression by the volume change.
        self.p_a = (self.p_a * ratio_power(p.volume_a(x_old) / p.volume_a(self.x), p.alpha)).max(P_FLOOR);
        self.p_b = (self.p_b * ratio_power(p.volume_b(x_old) / p.volume_b(self.x), p.alpha)).max(P_FLOOR);
        // 3. Exchange through the ports, exactly, at the new volumes; last, so
        //    that the reported pressure is the port's.
        let exchange = |pressure: f64, port: Port, volume: f64| {
            if port.zc <= 0.0 {
                return pressure;
            }
            let alpha = if port.c > pressure { p.alpha_in } else { p.alpha_out };
            let rate = alpha * rt / (volume * port.zc);
            (port.c + (pressure - port.c) * (-rate * dt).exp()).max(P_FLOOR)
        };
        self.p_a = exchange(self.p_a, self.ports[0], p.volume_a(self.x));
        self.p_b = exchange(self.p_b, self.ports[1], p.volume_b(self.x));
        self.t_a = p.temperature;
        self.t_b = p.temperature;
        self.m_a = self.p_a * p.volume_a(self.x) / rt;
        self.m_b = self.p_b * p.volume_b(self.x) / rt;
    }

    fn chambers_energy(&mut self, x_old: f64, dt: f64, fixed: &Fixed) {
        let p = self.params;
        let x = self.x.clamp(0.0, p.stroke);
        let volumes = [
            (p.volume_a(x_old), p.volume_a(self.x), fixed.wall_a[0] + fixed.wall_a[1] * x),
            (p.volume_b(x_old), p.volume_b(self.x), fixed.wall_b[0] - fixed.wall_b[1] * x),
        ];
        for (k, (v0, v1, wall)) in volumes.into_iter().enumerate() {
            let (pressure, mass, temperature) =
                if k == 0 { (self.p_a, self.m_a, self.t_a) } else { (self.p_b, self.m_b, self.t_b) };
            let chamber = Chamber { p: pressure, m: mass, t: temperature };
            let chamber = chamber.step(&p, v0, v1, wall, self.ports[k], fixed.inv_zc[k], dt, &mut self.balance, k);
            if k == 0 {
                (self.p_a, self.m_a, self.t_a) = (chamber.p, chamber.m, chamber.t);
            } else {
                (self.p_b, self.m_b, self.t_b) = (chamber.p, chamber.m, chamber.t);
            }
        }
    }
}

/// What a step's sub-steps share: reciprocals and the walls' affine areas,
/// so that a sub-step divides 10 times instead of 21 (divisions are what
/// its time waits on).
struct Fixed {
    inv_v_stribeck: f64,
    /// 1/Zc of each port (0 for a closed one, which is never used).
    inv_zc: [f64; 2],
    /// The walls' lines ([`CylinderParams::wall_lines`]).
    wall_a: [f64; 2],
    wall_b: [f64; 2],
}

impl Fixed {
    fn new(p: &CylinderParams, ports: &[Port; 2]) -> Fixed {
        let inv = |zc: f64| if zc > 0.0 { 1.0 / zc } else { 0.0 };
        let (wall_a, wall_b) = p.wall_lines();
        Fixed { inv_v_stribeck: 1.0 / p.v_stribeck, inv_zc: [inv(ports[0].zc), inv(ports[1].zc)], wall_a, wall_b }
    }
}

/// r^n for a volume ratio r. A sub-step changes a volume by far less than
/// 0.1 %, where the binomial series to the fifth power (the next term is
/// below 1e-17 relative) agrees with powf to 2 ulps (tested) at a tenth of
/// its cost; powf takes the rest.
pub fn ratio_power(r: f64, n: f64) -> f64 {
    // Exact: r lies within [0.5, 2] here (Sterbenz).
    let d = r - 1.0;
    if d.abs() >= 1e-3 {
        return r.powf(n);
    }
    // The binomial coefficients C(n, k), constants once inlined with n = κ,
    // summed in Estrin's order so that the multiplications overlap.
    let c1 = n;
    let c2 = c1 * (n - 1.0) * 0.5;
    let c3 = c2 * (n - 2.0) * (1.0 / 3.0);
    let c4 = c3 * (n - 3.0) * 0.25;
    let c5 = c4 * (n - 4.0) * 0.2;
    let d2 = d * d;
    (1.0 + c1 * d) + d2 * ((c2 + c3 * d) + d2 * (c4 + c5 * d))
}

/// e^x for the wall's heat exchange over a sub-step, where |x| is of the
/// order of 1e-5: below 1e-3 the series to x⁵ (the next term is below
/// 2e-21), in Estrin's order, agrees with exp to 1 ulp (tested) at a fifth
/// of its cost; exp takes the rest.
pub fn exp_small(x: f64) -> f64 {
    if x.abs() >= 1e-3 {
        return x.exp();
    }
    let x2 = x * x;
    (1.0 + x) + x2 * ((0.5 + x * (1.0 / 6.0)) + x2 * ((1.0 / 24.0) + x * (1.0 / 120.0)))
}

/// e^x − 1 for a port's exchange over a sub-step, where |x| is about
/// 1e-2: below 0.05, the series to x⁹ (the next term is below 3e-21 of
/// |x|), evaluated in Estrin's order so that its multiplications overlap.
/// It agrees with expm1 to 2 ulps (tested) at half its time; expm1 takes the rest.
pub fn exp_m1_small(x: f64) -> f64 {
    if x.abs() >= 0.05 {
        return x.exp_m1();
    }
    const C: [f64; 9] =
        [1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0, 1.0 / 5040.0, 1.0 / 40320.0, 1.0 / 362880.0];
    let x2 = x * x;
    let x4 = x2 * x2;
    let low = (C[0] + C[1] * x) + x2 * (C[2] + C[3] * x);
    let high = (C[4] + C[5] * x) + x2 * (C[6] + C[7] * x);
    x * (low + x4 * (high + x4 * C[8]))
}

/// One chamber of the energy model: pressure, mass and temperature, kept
/// consistent (p·V = m·R·T) after every part of a sub-step.
#[derive(Debug, Clone, Copy)]
struct Chamber {
    p: f64,
    m: f64,
    t: f64,
}

impl Chamber {
    /// Compression from V0 to V1, wall heat at V1, then the port exchange;
    /// what crosses the boundary is booked in `balance[k]`.
    #[allow(clippy::too_many_arguments)]
    fn step(
        self,
        params: &CylinderParams,
        v0: f64,
        v1: f64,
        wall: f64,
        port: Port,
        inv_zc: f64,
        dt: f64,
        balance: &mut Balance,
        k: usize,
    ) -> Chamber {
        const KAPPA: f64 = air::KAPPA;
        const R: f64 = air::R;
        const CV: f64 = R / (KAPPA - 1.0);
        let Chamber { mut p, m, mut t } = self;
        let (inv_v1, inv_m) = (1.0 / v1, 1.0 / m);
        // Isentropic compression: p·V^κ constant; the gas does (p0·V0 − p1·V1)/(κ − 1) of work.
        if v1 != v0 {
            let p1 = p * ratio_power(v0 * inv_v1, KAPPA);
            balance.work[k] += (p * v0 - p1 * v1) * (1.0 / (KAPPA - 1.0));
            p = p1;
            t = p * v1 * inv_m * (1.0 / R);
        }
        // Wall heat at fixed volume, exactly: T → T_wall + (T − T_wall)·exp(−h·A·dt/(m·c_v)).
        if params.h_wall > 0.0 {
            let t1 = params.t_wall + (t - params.t_wall) * exp_small(-params.h_wall * wall * dt * inv_m * (1.0 / CV));
            balance.heat[k] += m * CV * (t1 - t);
            t = t1;
            p = m * R * t * inv_v1;
        }
        let mut m = m;
        if port.zc > 0.0 {
            // With the source temperature held, dp/dt = κ·R·T_src·(c − p)/(V·Zc): exact.
            let t_source = if port.c > p { params.temperature } else { t };
            let rate = KAPPA * R * t_source * inv_v1 * inv_zc;
            let dp = (port.c - p) * -exp_m1_small(-rate * dt);
            let dm = v1 * dp / (KAPPA * R * t_source);
            let u = m * CV * t + CV * KAPPA * t_source * dm;
            balance.mass_in[k] += dm;
            balance.enthalpy_in[k] += CV * KAPPA * t_source * dm;
            m += dm;
            p += dp;
            t = u / (m * CV);
        }
        if p < P_FLOOR {
            // A port that drains the chamber below the floor: refill at the chamber's temperature, booked.
            let added = (P_FLOOR - p) * v1 / (R * t);
            balance.floor[k] += added;
            m += added;
            p = P_FLOOR;
        }
        Chamber { p, m, t }
    }
}
