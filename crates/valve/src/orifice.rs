//! Compressible flow through an orifice, thesis eqs. 2.6–2.11
//! (Richer & Hurmuzlu 2000): ṁ = C_d·A·P_u·Φ(r)/sqrt(R·T), r = P_d/P_u.

use serde::{Deserialize, Serialize};

/// Above this pressure ratio Φ is continued linearly to zero at r = 1,
/// because dΦ/dr is infinite there. Flow is then linear in Δp near
/// reversal, continuous and monotone.
pub const R_LINEAR: f64 = 0.999;

/// The flow function Φ(r) of one gas, with its constants from κ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlowFunction {
    /// Φ in choked flow, eq. 2.11.
    pub c1: f64,
    /// Factor of the unchoked branch, eq. 2.11.
    pub c2: f64,
    /// Critical pressure ratio, eq. 2.10.
    pub c_cr: f64,
    inv_kappa: f64,
    /// Φ(R_LINEAR) of the unchoked branch.
    phi_linear: f64,
}

impl FlowFunction {
    pub fn new(kappa: f64) -> Self {
        let c1 = (kappa * (2.0 / (kappa + 1.0)).powf((kappa + 1.0) / (kappa - 1.0))).sqrt();
        let c2 = (2.0 * kappa / (kappa - 1.0)).sqrt();
        let c_cr = (2.0 / (kappa + 1.0)).powf(kappa / (kappa - 1.0));
        let mut f = FlowFunction { c1, c2, c_cr, inv_kappa: 1.0 / kappa, phi_linear: 0.0 };
        f.phi_linear = f.unchoked(R_LINEAR);
        f
    }

    fn unchoked(&self, r: f64) -> f64 {
        // r^(2/κ) − r^((κ+1)/κ) with one powf.
        let a = r.powf(self.inv_kappa);
        self.c2 * (a * a - r * a).max(0.0).sqrt()
    }

    /// Φ(r) for 0 ≤ r ≤ 1, eq. 2.9 with the linear continuation above R_LINEAR.
    pub fn phi(&self, r: f64) -> f64 {
        if r <= self.c_cr {
            self.c1
        } else if r < R_LINEAR {
            self.unchoked(r)
        } else {
            self.phi_linear * (1.0 - r).max(0.0) / (1.0 - R_LINEAR)
        }
    }

    /// Signed mass flow [kg/s] from node 1 to node 2 through effective area
    /// `cd_area` [m²]; negative when p2 > p1. `sqrt_rt` is sqrt(R·T).
    pub fn mass_flow(&self, cd_area: f64, p1: f64, p2: f64, sqrt_rt: f64) -> f64 {
        if cd_area <= 0.0 {
            return 0.0;
        }
        if p1 >= p2 {
            cd_area * p1 * self.phi(p2 / p1) / sqrt_rt
        } else {
            -cd_area * p2 * self.phi(p1 / p2) / sqrt_rt
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AIR: f64 = 1.4;

    #[test]
    fn constants_match_the_thesis() {
        let f = FlowFunction::new(AIR);
        // Thesis, after eq. 2.11: C1 = 0.68473, C2 = 2.64575, Ccr = 0.52828.
        assert!((f.c1 - 0.68473).abs() < 5e-6, "{}", f.c1);
        assert!((f.c2 - 2.64575).abs() < 5e-6, "{}", f.c2);
        assert!((f.c_cr - 0.52828).abs() < 5e-6, "{}", f.c_cr);
    }

    #[test]
    fn phi_is_continuous_at_the_critical_ratio() {
        let f = FlowFunction::new(AIR);
        let below = f.phi(f.c_cr);
        let above = f.phi(f.c_cr * (1.0 + 1e-12));
        assert!((below - above).abs() < 1e-10, "{below} vs {above}");
        // And at the start of the linear continuation.
        let a = f.phi(R_LINEAR * (1.0 - 1e-12));
        let b = f.phi(R_LINEAR);
        assert!((a - b).abs() < 1e-8, "{a} vs {b}");
        assert_eq!(f.phi(1.0), 0.0);
    }

    #[test]
    fn choked_and_unchoked_flow_match_eq_2_6_to_2_11() {
        let f = FlowFunction::new(AIR);
        let (r, t): (f64, f64) = (287.058, 293.15);
        let sqrt_rt = (r * t).sqrt();
        let area = 12e-6;
        // Choked: r = 0.3 < Ccr, ṁ = A·Pu·C1/sqrt(RT) with the thesis's C1.
        let choked = f.mass_flow(area, 701_325.0, 0.3 * 701_325.0, sqrt_rt);
        let expected = area * 701_325.0 * 0.68473 / sqrt_rt;
        assert!((choked / expected - 1.0).abs() < 1e-5, "{choked} vs {expected}");
        assert!((choked - 0.019865).abs() < 1e-5, "about 20 g/s at full opening");
        // Unchoked at r = 0.8, with the thesis's rounded C2.
        let pu = 500_000.0;
        let un = f.mass_flow(area, pu, 0.8 * pu, sqrt_rt);
        let phi = 2.64575 * (0.8f64.powf(2.0 / 1.4) - 0.8f64.powf(2.4 / 1.4)).sqrt();
        let expected = area * pu * phi / sqrt_rt;
        assert!((un / expected - 1.0).abs() < 1e-5, "{un} vs {expected}");
        // Reversed flow is the mirror image.
        assert_eq!(f.mass_flow(area, 0.8 * pu, pu, sqrt_rt), -un);
    }

    #[test]
    fn flow_decreases_monotonically_with_downstream_pressure() {
        let f = FlowFunction::new(AIR);
        let mut last = f64::INFINITY;
        for k in 0..=2000 {
            let p2 = 50_000.0 + k as f64 * 500.0; // through reversal at 400 kPa
            let m = f.mass_flow(1e-6, 400_000.0, p2, 290.0);
            // Constant while choked, strictly falling after.
            let choked = p2 <= f.c_cr * 400_000.0;
            assert!(if choked { m == last || k == 0 } else { m < last }, "not monotone at p2 = {p2}");
            last = m;
        }
    }
}
