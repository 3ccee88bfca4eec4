//! A 3-way proportional flow valve (SMC VEF 3121 type), DESIGN §3.1 and
//! thesis §2.1. Plain physics, usable without FMI; [`fmu`] wraps it.
//!
//! The spool opens port A to exhaust R at x_s = 0, closes it at
//! x_c = x_max/2 and opens it to supply P at x_max. An overlap x_ov on each
//! side of x_c is the dead band ("lower boundary for input control").

pub mod fmu;
pub mod orifice;
mod port;
pub mod spool;

use serde::{Deserialize, Serialize};

pub use orifice::FlowFunction;
pub use port::{solve_port, solve_port_near, PortFlow, P_FLOOR};
pub use spool::{Spool, SpoolParams};

/// How the opening maps to an effective area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AreaModel {
    /// Circular segments of radial holes, eq. 2.14.
    CircularSegment,
    /// Rectangular approximation, eqs. 2.15–2.16.
    Linear,
}

impl AreaModel {
    /// The FMU's `area_model`: 0 circular segments, 1 linear.
    pub fn from_index(k: i32) -> AreaModel {
        if k == 1 {
            AreaModel::Linear
        } else {
            AreaModel::CircularSegment
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValveParams {
    pub p_supply: f64,
    pub p_exhaust: f64,
    pub temperature: f64,
    pub cd: f64,
    /// Maximum effective area of each path [m²].
    pub a_max: f64,
    pub n_holes: u32,
    pub x_overlap: f64,
    pub m_spool: f64,
    pub k_spring: f64,
    pub b_spool: f64,
    pub i_max: f64,
    pub area_model: AreaModel,
}

impl Default for ValveParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ValveParams {
    /// DESIGN §4: 12 mm², 4 holes, 0.1 mm overlap, a 60 Hz spool with
    /// ζ = 0.7: k_s = m_s·(2π·60)², b_s = 2ζ·sqrt(k_s·m_s).
    pub const DEFAULT: ValveParams = ValveParams {
        p_supply: air::P_SUPPLY,
        p_exhaust: air::P_ATM,
        temperature: air::T_DEFAULT,
        cd: 1.0,
        a_max: 12e-6,
        n_holes: 4,
        x_overlap: 1e-4,
        m_spool: 0.02,
        k_spring: 2842.4460675137343,
        b_spool: 10.555751316061704,
        i_max: 1.0,
        area_model: AreaModel::CircularSegment,
    };

    /// Radius of one hole, R_h = sqrt(A_max/(N_h·π)).
    pub fn r_hole(&self) -> f64 {
        (self.a_max / (self.n_holes as f64 * std::f64::consts::PI)).sqrt()
    }

    /// Full stroke, so that both paths open fully at the ends.
    pub fn x_max(&self) -> f64 {
        2.0 * (self.x_overlap + 2.0 * self.r_hole())
    }

    /// Force per ampere, so that i_max drives the spool to x_max.
    pub fn k_force(&self) -> f64 {
        self.k_spring * self.x_max() / self.i_max
    }

    pub fn x_center(&self) -> f64 {
        self.x_max() / 2.0
    }

    pub fn spool(&self) -> SpoolParams {
        SpoolParams {
            mass: self.m_spool,
            stiffness: self.k_spring,
            damping: self.b_spool,
            force_gain: self.k_force(),
            x_max: self.x_max(),
        }
    }

    /// Effective area of one path at opening `s` [m].
    pub fn area(&self, s: f64) -> f64 {
        let r = self.r_hole();
        if s <= 0.0 {
            return 0.0;
        }
        if s >= 2.0 * r {
            return self.a_max;
        }
        match self.area_model {
            AreaModel::CircularSegment => {
                let segment = r * r * (1.0 - s / r).acos() - (r - s) * (s * (2.0 * r - s)).sqrt();
                self.n_holes as f64 * segment
            }
            AreaModel::Linear => self.a_max * s / (2.0 * r),
        }
    }

    /// Areas (supply P→A, exhaust A→R) at spool position `x_s`.
    pub fn openings(&self, x_s: f64) -> (f64, f64) {
        let xc = self.x_center();
        (self.area(x_s - (xc + self.x_overlap)), self.area((xc - self.x_overlap) - x_s))
    }
}

/// The valve's physics with the gas constants it needs, precomputed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Valve {
    pub params: ValveParams,
    pub flow: FlowFunction,
    pub sqrt_rt: f64,
}

impl Valve {
    pub fn new(params: ValveParams) -> Self {
        let sqrt_rt = (air::R * params.temperature).sqrt();
        Valve { params, flow: FlowFunction::new(air::KAPPA), sqrt_rt }
    }

    /// Signed flows (P→A, A→R) [kg/s] with port A at pressure `p`.
    pub fn path_flows(&self, x_s: f64, p: f64) -> (f64, f64) {
        self.flows_through(self.params.openings(x_s), p)
    }

    /// Signed flows through the given (supply, exhaust) openings [m²].
    fn flows_through(&self, (a_in, a_ex): (f64, f64), p: f64) -> (f64, f64) {
        let cd = self.params.cd;
        (
            self.flow.mass_flow(cd * a_in, self.params.p_supply, p, self.sqrt_rt),
            self.flow.mass_flow(cd * a_ex, p, self.params.p_exhaust, self.sqrt_rt),
        )
    }

    /// Net flow out of port A into the tube [kg/s].
    pub fn port_flow(&self, x_s: f64, p: f64) -> f64 {
        let (supply, exhaust) = self.path_flows(x_s, p);
        supply - exhaust
    }

    /// Port pressure and flows against a line with incoming wave `c` and
    /// impedance `zc` (DESIGN §2); `zc <= 0` is an unconnected, closed port.
    pub fn connect(&self, x_s: f64, c: f64, zc: f64) -> PortFlow {
        if zc <= 0.0 {
            return PortFlow { p: c, mdot: 0.0, mdot_supply: 0.0, mdot_exhaust: 0.0 };
        }
        // The spool stands still during the solve: its openings (two acos)
        // are computed once, not at every residual.
        let openings = self.params.openings(x_s);
        solve_port(c, zc, self.params.p_exhaust.min(self.params.p_supply), self.params.p_supply.max(self.params.p_exhaust), |p| {
            self.flows_through(openings, p)
        })
    }

    /// [`Valve::connect`] warm-started from `guess`, the last step's port
    /// pressure ([`solve_port_near`]): the same root, fewer flow evaluations.
    pub fn connect_near(&self, x_s: f64, c: f64, zc: f64, guess: f64) -> PortFlow {
        if zc <= 0.0 {
            return self.connect(x_s, c, zc);
        }
        let openings = self.params.openings(x_s);
        let (low, high) = (self.params.p_exhaust.min(self.params.p_supply), self.params.p_supply.max(self.params.p_exhaust));
        solve_port_near(c, zc, low, high, guess, |p| self.flows_through(openings, p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_spool_is_60_hz_with_damping_ratio_0_7() {
        let p = ValveParams::DEFAULT;
        let wn = (p.k_spring / p.m_spool).sqrt();
        assert!((wn / (2.0 * std::f64::consts::PI * 60.0) - 1.0).abs() < 1e-12);
        assert!((p.b_spool / (2.0 * (p.k_spring * p.m_spool).sqrt()) - 0.7).abs() < 1e-12);
    }

    #[test]
    fn derived_geometry_matches_design() {
        let p = ValveParams::default();
        assert!((p.r_hole() - 0.977e-3).abs() < 1e-6, "{}", p.r_hole());
        assert!((p.x_max() - 4.11e-3).abs() < 1e-5, "{}", p.x_max());
        // Both paths are fully open at the ends of the stroke.
        assert_eq!(p.openings(p.x_max()).0, p.a_max);
        assert_eq!(p.openings(0.0).1, p.a_max);
        // Dead band: i_deadband = x_ov·i_max/x_max is 24.3 mA.
        assert!((p.x_overlap * p.i_max / p.x_max() - 0.0243).abs() < 1e-4);
    }

    #[test]
    fn area_models_agree_at_the_ends_and_segment_is_exact_at_half() {
        for model in [AreaModel::CircularSegment, AreaModel::Linear] {
            let p = ValveParams { area_model: model, ..Default::default() };
            let r = p.r_hole();
            assert_eq!(p.area(0.0), 0.0);
            assert_eq!(p.area(2.0 * r), p.a_max);
            // At s = R_h a hole is half open in both models.
            assert!((p.area(r) / (p.a_max / 2.0) - 1.0).abs() < 1e-12, "{model:?}");
        }
    }

    #[test]
    fn no_flow_in_the_closed_centre() {
        let v = Valve::new(ValveParams::default());
        let xc = v.params.x_center();
        for x in [xc - 0.99 * v.params.x_overlap, xc, xc + 0.99 * v.params.x_overlap] {
            for p in [air::P_ATM, 300_000.0, air::P_SUPPLY] {
                assert_eq!(v.path_flows(x, p), (0.0, 0.0));
            }
        }
    }

    #[test]
    fn port_flow_is_monotone_in_port_pressure() {
        let v = Valve::new(ValveParams::default());
        let x_max = v.params.x_max();
        for x in [0.0, 0.3 * x_max, 0.7 * x_max, x_max] {
            let mut last = f64::INFINITY;
            for k in 0..=1000 {
                let p = 20_000.0 + 900.0 * k as f64;
                let m = v.port_flow(x, p);
                assert!(m <= last, "x = {x}, p = {p}");
                last = m;
            }
        }
    }
}
