//! Frequency-dependent laminar friction, from Womersley's exact solution for
//! oscillating flow in a pipe of radius R: the pressure gradient per mean
//! velocity is
//!
//!   Z(ω) = iωρ / (1 − 2·J1(k)/(k·J0(k))),  k = i^(3/2)·sqrt(ω·R²/ν).
//!
//! At DC it is the steady 8μ/R² (Hagen–Poiseuille); the rest, the
//! unsteady part, is fitted in dimensionless form (and tabulated),
//!
//!   (Z − 8μ/R² − iωρ)·R²/μ ≈ Σ m_i·iω̂/(iω̂ + a_i),  ω̂ = ω·R²/ν,
//!
//! a sum of six first-order high-pass terms with fixed poles a_i and
//! non-negative m_i (so each term is passive), by least squares over
//! ω̂ ∈ [0.1, 3·10⁴]. Each term becomes one state per resistor, which is
//! Zielke's weighting-function friction with an exponential kernel. It
//! vanishes at DC, so steady flow and the compliance are untouched.
//!
//! Heat transfer to the wall (Bergh & Tijdeman's polytropic factor n) adds
//! compliance: C(ω) = C_isentropic·(1 + ΔC/C) with
//!
//!   ΔC/C = (γ − 1)·2·J1(k)/(k·J0(k)),  k = i^(3/2)·sqrt(ω·R²/κ), κ = ν/Pr,
//!
//! γ − 1 at DC (isothermal) and zero at high frequency (isentropic). It is
//! fitted as Σ w_i/(1 + iω̂/b_i): compliances behind thermal resistances.

use nalgebra::{Complex, DMatrix, DVector};

type C64 = Complex<f64>;

/// J1(k)/J0(k) by its continued fraction, stable for any complex k.
pub fn bessel_ratio_10(k: C64) -> C64 {
    let n = (k.norm() as usize) + 60;
    // J_n/J_(n−1) = 1/(2n/k − J_(n+1)/J_n), run from the top down.
    let mut ratio = C64::new(0.0, 0.0);
    for m in (1..=n).rev() {
        ratio = (C64::new(2.0 * m as f64, 0.0) / k - ratio).inv();
    }
    ratio
}

/// The unsteady part of Womersley's impedance, in units of μ/R².
pub fn unsteady_impedance(omega_hat: f64) -> C64 {
    let i = C64::new(0.0, 1.0);
    let k = i.powf(1.5) * omega_hat.sqrt();
    let total = i * omega_hat / (C64::new(1.0, 0.0) - 2.0 * bessel_ratio_10(k) / k);
    total - 8.0 - i * omega_hat
}

/// Relative extra compliance from heat transfer at dimensionless frequency
/// ω̂ = ω·R²/κ.
pub fn thermal_compliance(omega_hat: f64, gamma: f64) -> C64 {
    let k = C64::new(0.0, 1.0).powf(1.5) * omega_hat.max(1e-12).sqrt();
    (gamma - 1.0) * 2.0 * bessel_ratio_10(k) / k
}

/// Prandtl number of air.
pub const PRANDTL: f64 = 0.71;

/// The friction fit's poles a_i, placed offline by a minimax search over
/// ω̂ ∈ [0.1, 3·10⁴] (Nelder–Mead on log a_i, each trial weighted by
/// [`Fit::new`]'s least squares; `tools/place_friction_poles.py` prints
/// them again): six placed poles fit Womersley's impedance to 0.07 %, where
/// nine log-spaced ones fit it to 0.1 %, and each term costs a pass over the
/// resistors every grid step.
pub const FRICTION_POLES: [f64; 6] = [4.51, 29.57, 139.8, 765.0, 5450.0, 74160.0];

/// The friction fit's terms, (a_i, m_i), as [`Fit::new`] computes them (a
/// test checks it). They are dimensionless, so every tube shares them, and
/// tabulated, so that no tube has to fit them when it loads.
pub const FRICTION_TERMS: [(f64, f64); 6] = [
    (4.51, 0.01708555077264788),
    (29.57, 5.209787511239848),
    (139.8, 11.860634985016963),
    (765.0, 31.945817777944107),
    (5450.0, 99.63613413035647),
    (74160.0, 700.1570003636164),
];

/// The heat-transfer fit's terms for air, (b_i, w_i), as
/// `Fit::thermal(air::KAPPA)` computes them (a test checks it).
pub const AIR_HEAT_TRANSFER_TERMS: [(f64, f64); 8] = [
    (3.1622776601683795, 0.11545784892082513),
    (10.0, 0.20609066219942968),
    (100.0, 0.050973851402757675),
    (316.22776601683796, 0.006561746392202325),
    (1000.0, 0.014336601335270203),
    (3162.2776601683795, 0.0024250465473315864),
    (10000.0, 0.00465165984892882),
    (100000.0, 0.0030411244648435587),
];

/// Fitted terms: (pole, weight), both dimensionless.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub terms: Vec<(f64, f64)>,
}

impl Fit {
    pub fn evaluate(&self, omega_hat: f64) -> C64 {
        let iw = C64::new(0.0, omega_hat);
        self.terms.iter().map(|&(a, m)| m * iw / (iw + a)).sum()
    }

    /// The friction fit: non-negative least squares on [`FRICTION_POLES`],
    /// each frequency weighted by the total impedance, so the fit is relative.
    pub fn new() -> Fit {
        Fit::least_squares(
            &FRICTION_POLES,
            unsteady_impedance,
            |w| (C64::new(8.0, w) + unsteady_impedance(w)).norm(),
            |w, p| C64::new(0.0, w) / C64::new(p, w),
        )
    }

    /// The heat-transfer fit: low-pass terms on log-spaced poles (those
    /// the least squares keeps), relative to the total compliance.
    pub fn thermal(gamma: f64) -> Fit {
        let poles: Vec<f64> = (0..12).map(|k| 10f64.powf(-0.5 + 0.5 * k as f64)).collect();
        Fit::least_squares(
            &poles,
            |w| thermal_compliance(w, gamma),
            |w| (1.0 + thermal_compliance(w, gamma)).norm(),
            |w, p| C64::new(p, 0.0) / C64::new(p, w),
        )
    }

    /// The thermal fit's value: Σ w_i/(1 + iω̂/b_i).
    pub fn evaluate_low_pass(&self, omega_hat: f64) -> C64 {
        self.terms.iter().map(|&(b, w)| w * b / C64::new(b, omega_hat)).sum()
    }

    fn least_squares(
        poles: &[f64],
        target: impl Fn(f64) -> C64,
        scale: impl Fn(f64) -> f64,
        basis: impl Fn(f64, f64) -> C64,
    ) -> Fit {
        let omegas: Vec<f64> = (0..240).map(|k| 10f64.powf(-1.0 + 5.5 * k as f64 / 239.0)).collect();
        let rows = 2 * omegas.len();
        let mut a = DMatrix::zeros(rows, poles.len());
        let mut b = DVector::zeros(rows);
        for (r, &w) in omegas.iter().enumerate() {
            let t = target(w);
            let weight = 1.0 / scale(w);
            for (c, &p) in poles.iter().enumerate() {
                let v = basis(w, p) * weight;
                a[(2 * r, c)] = v.re;
                a[(2 * r + 1, c)] = v.im;
            }
            b[2 * r] = t.re * weight;
            b[2 * r + 1] = t.im * weight;
        }
        let m = nnls(&a, &b);
        Fit { terms: poles.iter().copied().zip(m.iter().copied()).filter(|(_, m)| *m > 0.0).collect() }
    }
}

impl Default for Fit {
    fn default() -> Self {
        Fit::new()
    }
}

/// Lawson–Hanson non-negative least squares: min |A·x − b|, x ≥ 0.
fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    let n = a.ncols();
    let mut x = DVector::zeros(n);
    let mut passive = vec![false; n];
    for _ in 0..3 * n {
        let w = a.transpose() * (b - a * &x);
        let Some((j, wj)) = (0..n).filter(|&j| !passive[j]).map(|j| (j, w[j])).max_by(|p, q| p.1.total_cmp(&q.1)) else {
            break;
        };
        if wj <= 1e-12 {
            break;
        }
        passive[j] = true;
        loop {
            let idx: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
            let sub = a.select_columns(&idx);
            let z_sub = sub.clone().svd(true, true).solve(b, 1e-14).expect("svd");
            if z_sub.iter().all(|&z| z > 0.0) {
                x.fill(0.0);
                for (k, &j) in idx.iter().enumerate() {
                    x[j] = z_sub[k];
                }
                break;
            }
            // Step back to the boundary and drop what reached zero.
            let mut alpha = f64::INFINITY;
            for (k, &j) in idx.iter().enumerate() {
                if z_sub[k] <= 0.0 {
                    alpha = alpha.min(x[j] / (x[j] - z_sub[k]));
                }
            }
            for (k, &j) in idx.iter().enumerate() {
                x[j] += alpha * (z_sub[k] - x[j]);
                if x[j] <= 1e-15 {
                    x[j] = 0.0;
                    passive[j] = false;
                }
            }
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn womersley_limits() {
        // Low frequency: the parabolic profile's extra inertia ρ/3, so the
        // unsteady part is i·ω̂/3; high frequency: the boundary layer's
        // (1 + i)·sqrt(2·ω̂)... in units of μ/R², i.e. √2·(1+i)·√ω̂ to leading order.
        let low = unsteady_impedance(1e-3);
        assert!((low.im / (1e-3 / 3.0) - 1.0).abs() < 1e-3, "{low}");
        let w: f64 = 1e6;
        let high = unsteady_impedance(w);
        let leading = (2.0 * w).sqrt();
        assert!((high.re / leading - 1.0).abs() < 0.01 && (high.im / leading - 1.0).abs() < 0.01, "{high}");
    }

    #[test]
    fn the_fit_is_passive_and_accurate_over_the_band() {
        let fit = Fit::new();
        assert!(fit.terms.iter().all(|&(a, m)| a > 0.0 && m > 0.0));
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let w = 10f64.powf(-0.5 + 4.5 * k as f64 / 199.0);
            let exact = C64::new(8.0, w) + unsteady_impedance(w);
            let fitted = C64::new(8.0, w) + fit.evaluate(w);
            worst = worst.max((fitted - exact).norm() / exact.norm());
        }
        println!("{} terms, worst relative impedance error {worst:.2e}", fit.terms.len());
        // Nine log-spaced poles gave 9.8e-4; the six placed ones must do better.
        assert!(fit.terms.len() == FRICTION_POLES.len() && worst < 7e-4, "{worst}");
    }

    #[test]
    fn the_tables_are_the_fits() {
        for (table, fit) in [(&FRICTION_TERMS[..], Fit::new()), (&AIR_HEAT_TRANSFER_TERMS[..], Fit::thermal(air::KAPPA))] {
            assert_eq!(table.len(), fit.terms.len());
            for (&(a, m), &(b, w)) in table.iter().zip(&fit.terms) {
                assert!((a / b - 1.0).abs() < 1e-12 && (m / w - 1.0).abs() < 1e-9, "{:?} vs {:?}", (a, m), (b, w));
            }
        }
    }

    #[test]
    fn heat_transfer_goes_from_isothermal_to_isentropic_and_fits() {
        let gamma = 1.4;
        assert!((thermal_compliance(1e-4, gamma).re - 0.4).abs() < 1e-3);
        assert!(thermal_compliance(1e7, gamma).norm() < 1e-2);
        let fit = Fit::thermal(gamma);
        assert!(fit.terms.iter().all(|&(b, w)| b > 0.0 && w > 0.0));
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let w = 10f64.powf(-0.5 + 4.5 * k as f64 / 199.0);
            let exact = 1.0 + thermal_compliance(w, gamma);
            let fitted = 1.0 + fit.evaluate_low_pass(w);
            worst = worst.max((fitted - exact).norm() / exact.norm());
        }
        println!("{} thermal terms, worst relative compliance error {worst:.2e}", fit.terms.len());
        assert!(worst < 0.01);
    }
}
