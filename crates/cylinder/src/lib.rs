//! A double-acting pneumatic cylinder (DESIGN §3.3, Richer & Hurmuzlu
//! 2000). Plain physics, usable without FMI; [`fmu`] wraps it.
//!
//! Each chamber sits at a transmission-line port, so its pressure is the
//! port pressure and its inflow is (c − p)/Zc. Over a sub-step with c held,
//! that exchange is integrated exactly, p → c + (p − c)·exp(−α·R·T·dt/(V·Zc)),
//! which is stable for any Zc > 0, from 1 (a near-ideal source) to 1e14
//! (closed). Volume changes compress each chamber exactly along p·V^α. The
//! piston takes a linearly implicit step, so the stiff Coulomb friction
//! (F_c/v_s = 5000 N·s/m) and the end stops need no tiny steps.

pub mod fmu;

use serde::{Deserialize, Serialize};

/// Positive floor on chamber pressures [Pa].
pub const P_FLOOR: f64 = 1_000.0;
/// Longest internal sub-step [s].
pub const MAX_SUBSTEP: f64 = 5e-5;
/// A backing hard stop: the end-stop spring may yield this far, no further [m].
pub const STOP_YIELD: f64 = 1e-3;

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

    /// Friction force and its slope: b·v + F_c·tanh(v/v_s). No Stribeck term.
    pub fn friction(&self, v: f64) -> (f64, f64) {
        let t = (v / self.v_stribeck).tanh();
        (self.b_viscous * v + self.f_coulomb * t, self.b_viscous + self.f_coulomb * (1.0 - t * t) / self.v_stribeck)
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    pub params: CylinderParams,
    pub x: f64,
    pub v: f64,
    pub p_a: f64,
    pub p_b: f64,
    pub energy: Energy,
    /// The ports used in the last step, for the reported flows.
    ports: [Port; 2],
}

impl Cylinder {
    /// At rest at x0, balanced against the start load when p_a0 ≤ 0.
    pub fn new(params: CylinderParams, f_load: f64) -> Self {
        Cylinder {
            params,
            x: params.x0,
            v: 0.0,
            p_a: params.initial_p_a(f_load),
            p_b: params.p_b0,
            energy: Energy::default(),
            ports: [Port::CLOSED; 2],
        }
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
        for _ in 0..n as usize {
            self.substep(dt, f_load);
        }
    }

    fn substep(&mut self, dt: f64, f_load: f64) {
        let p = self.params;
        let rt = air::R * p.temperature;
        // 1. The piston, linearly implicit in friction and stops.
        let f_pneumatic = self.f_pneumatic();
        let (friction, friction_slope) = p.friction(self.v);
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

        // 2. Polytropic compression by the volume change.
        self.p_a = (self.p_a * (p.volume_a(self.x) / p.volume_a(x_new)).powf(p.alpha)).max(P_FLOOR);
        self.p_b = (self.p_b * (p.volume_b(self.x) / p.volume_b(x_new)).powf(p.alpha)).max(P_FLOOR);
        self.x = x_new;
        self.v = v_new;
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
    }
}
