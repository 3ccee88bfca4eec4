//! The transmission-line port solve of DESIGN §2: find the port pressure p
//! with p = c + Zc·ṁ(p), where ṁ is the flow into the line. ṁ falls
//! monotonically with p, so f(p) = p − c − Zc·ṁ(p) rises and has one root.
//! It is bracketed from the physics and found by Brent's method, which
//! never leaves the bracket.

/// Positive floor on the port pressure [Pa]: waves may be negative, pressures not.
pub const P_FLOOR: f64 = 1_000.0;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PortFlow {
    pub p: f64,
    /// Net flow into the line.
    pub mdot: f64,
    /// Signed flow from supply to the port.
    pub mdot_supply: f64,
    /// Signed flow from the port to exhaust.
    pub mdot_exhaust: f64,
}

/// Signed (supply→port, port→exhaust) flows at a port pressure.
type Flows = (f64, f64);

impl PortFlow {
    fn at(p: f64, (s, e): Flows) -> PortFlow {
        PortFlow { p, mdot: s - e, mdot_supply: s, mdot_exhaust: e }
    }
}

/// The residual f(p) = p − c − Zc·ṁ(p) of the port equation, with the flows
/// it took, so that a root's flows need not be computed again.
fn port_equation(c: f64, zc: f64, paths: &impl Fn(f64) -> Flows) -> impl Fn(f64) -> (f64, Flows) + '_ {
    move |p| {
        let (s, e) = paths(p);
        (p - c - zc * (s - e), (s, e))
    }
}

/// A bracket end at p: the pressure, its residual and its flows.
fn bracket_end(p: f64, evaluate: &impl Fn(f64) -> (f64, Flows)) -> (f64, f64, Flows) {
    let (f, flows) = evaluate(p);
    (p, f, flows)
}

/// Solves the port for a wave `c` on a line of impedance `zc > 0`.
/// `paths(p)` gives the signed (supply→port, port→exhaust) flows, and
/// `p_low ≤ p_high` are the lowest and highest source pressures, which bound
/// the pressure at which the net flow vanishes.
pub fn solve_port(c: f64, zc: f64, p_low: f64, p_high: f64, paths: impl Fn(f64) -> (f64, f64)) -> PortFlow {
    let evaluate = port_equation(c, zc, &paths);
    let p0 = c.max(P_FLOOR);
    let (f0, flows0) = evaluate(p0);
    if f0 == 0.0 {
        return PortFlow::at(p0, flows0);
    }
    let flow0 = flows0.0 - flows0.1;
    let (lo, hi) = if f0 < 0.0 {
        // Root above p0. Since ṁ falls, f(p) ≥ p − c − Zc·ṁ(p0), so
        // c + Zc·ṁ(p0) bounds it; above every source no air flows in, so
        // p_high bounds it too when c lies below p_high.
        let mut hi = c + zc * flow0;
        if c <= p_high {
            hi = hi.min(p_high.max(p0));
        }
        ((p0, f0, flows0), bracket_end(hi, &evaluate))
    } else {
        if p0 == P_FLOOR {
            // The root lies below the floor: hold the floor.
            return PortFlow::at(P_FLOOR, flows0);
        }
        let mut lo = c + zc * flow0;
        if c >= p_low {
            lo = lo.max(p_low.min(p0));
        }
        // f(lo) ≤ 0 holds but for rounding, or the floor cut the bracket.
        (bracket_end(lo.max(P_FLOOR), &evaluate), (p0, f0, flows0))
    };
    if lo.1 >= 0.0 {
        return PortFlow::at(lo.0, lo.2);
    }
    if hi.1 <= 0.0 {
        // Rounding at a bracket end that is itself the root.
        return PortFlow::at(hi.0, hi.2);
    }
    let (p, flows) = brent(evaluate, lo, hi);
    PortFlow::at(p, flows)
}

/// [`solve_port`] warm-started from `guess`, the last step's pressure: the
/// same root to machine precision in about half the flow evaluations when
/// the port moved little. Since ṁ falls with p, f′ ≥ 1, so the root lies
/// within |f(g)| of any g: the point g − f(g) brackets it with g, and Brent
/// refines that bracket. When it does not bracket (a guess at or below the
/// floor, rounding), the physics-bracketed solve runs as before.
pub fn solve_port_near(c: f64, zc: f64, p_low: f64, p_high: f64, guess: f64, paths: impl Fn(f64) -> (f64, f64)) -> PortFlow {
    let evaluate = port_equation(c, zc, &paths);
    if guess.is_finite() && guess > P_FLOOR {
        let (f_guess, flows_guess) = evaluate(guess);
        if f_guess == 0.0 {
            return PortFlow::at(guess, flows_guess);
        }
        let other = guess - f_guess;
        if other.is_finite() && other > P_FLOOR {
            let (f_other, flows_other) = evaluate(other);
            if f_other == 0.0 {
                return PortFlow::at(other, flows_other);
            }
            if (f_other > 0.0) != (f_guess > 0.0) {
                let (lo, hi) = if f_guess < 0.0 {
                    ((guess, f_guess, flows_guess), (other, f_other, flows_other))
                } else {
                    ((other, f_other, flows_other), (guess, f_guess, flows_guess))
                };
                let (p, flows) = brent(evaluate, lo, hi);
                return PortFlow::at(p, flows);
            }
        }
    }
    solve_port(c, zc, p_low, p_high, &paths)
}

/// Brent–Dekker root finding on a sign-changing bracket, to machine
/// precision. `f` gives the residual and what the caller wants kept of an
/// evaluation; the root comes back with its own.
fn brent<T: Copy>(f: impl Fn(f64) -> (f64, T), lo: (f64, f64, T), hi: (f64, f64, T)) -> (f64, T) {
    let ((mut a, mut fa, mut ta), (mut b, mut fb, mut tb)) = (lo, hi);
    let (mut c, mut fc, mut tc) = (a, fa, ta);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            (c, fc, tc) = (a, fa, ta);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, b, c) = (b, c, b);
            (fa, fb, fc) = (fb, fc, fb);
            (tb, tc) = (tc, tb);
        }
        let tol = 2.0 * f64::EPSILON * b.abs();
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return (b, tb);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // Inverse quadratic interpolation, or secant when a == c.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = d;
            }
        } else {
            d = m;
            e = d;
        }
        a = b;
        fa = fb;
        ta = tb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        (fb, tb) = f(b);
    }
    (b, tb)
}

#[cfg(test)]
mod tests {
    use crate::{Valve, ValveParams};

    #[test]
    fn a_warm_start_finds_the_cold_solves_root_from_any_guess_and_impedance() {
        let p = ValveParams::default();
        let v = Valve::new(p.clone());
        let mut worst: f64 = 0.0;
        for k in 0..=8 {
            let zc = 10f64.powi(k);
            for x in [0.0, 0.3 * p.x_max(), p.x_center(), 0.7 * p.x_max(), p.x_max()] {
                for c in [-5e5, 0.0, 1e5, 3e5, 6e5, 9e5, 2e6] {
                    let cold = v.connect(x, c, zc);
                    for guess in [0.0, -1.0, f64::NAN, 1.5e3, cold.p, cold.p * (1.0 + 1e-9), cold.p * 0.9, 2e5, 7e5, 1e9] {
                        let warm = v.connect_near(x, c, zc, guess);
                        let residual = (warm.p - c - zc * warm.mdot).abs() / c.abs().max(1e5);
                        assert!(residual < 1e-9 || warm.p == crate::P_FLOOR, "Zc {zc}, x {x}, c {c}, guess {guess}: {warm:?}");
                        worst = worst.max((warm.p - cold.p).abs() / cold.p);
                    }
                }
            }
        }
        assert!(worst < 1e-12, "warm and cold roots differ by {worst:e}");
    }

    #[test]
    fn port_equation_holds_from_exhaust_to_supply_for_any_impedance() {
        let v = Valve::new(ValveParams::default());
        let x_max = v.params.x_max();
        let mut worst: f64 = 0.0;
        for x in [0.0, 0.2 * x_max, 0.45 * x_max, 0.5 * x_max, 0.56 * x_max, 0.8 * x_max, x_max] {
            for k in 0..=40 {
                let c = v.params.p_exhaust + (v.params.p_supply - v.params.p_exhaust) * k as f64 / 40.0;
                for zc in [1.0, 1e2, 1e4, 1e6, 2.7e7, 1e8, 1e9] {
                    let port = v.connect(x, c, zc);
                    let residual = (port.p - c - zc * port.mdot).abs() / port.p;
                    worst = worst.max(residual);
                    assert!(residual < 1e-9, "x = {x}, c = {c}, Zc = {zc}: residual {residual}");
                    assert!(port.p > 0.0);
                    assert_eq!(port.mdot, port.mdot_supply - port.mdot_exhaust);
                    assert_eq!(port.mdot, v.port_flow(x, port.p), "the reported flow is the orifice law's");
                }
            }
        }
        println!("worst relative residual {worst:e}");
    }

    #[test]
    fn strong_waves_below_and_above_the_sources_are_solved_too() {
        let v = Valve::new(ValveParams::default());
        for c in [-5e5, -1e4, 0.0, 2e3, 9e5, 3e6] {
            for zc in [1.0, 2.7e7, 1e9] {
                let port = v.connect(v.params.x_max(), c, zc);
                assert!(port.p >= super::P_FLOOR && port.p.is_finite());
                if port.p > super::P_FLOOR {
                    assert!((port.p - c - zc * port.mdot).abs() <= 1e-9 * port.p, "c = {c}, zc = {zc}");
                }
            }
        }
    }

    #[test]
    fn a_near_ideal_source_sets_the_port_pressure() {
        let v = Valve::new(ValveParams::default());
        let port = v.connect(v.params.x_max(), 400_000.0, 1.0);
        assert!((port.p - 400_000.0).abs() < 0.1, "{}", port.p);
        assert!(port.mdot > 0.01, "supply flows into the line");
    }
}
