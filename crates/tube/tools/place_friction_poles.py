"""Places the poles of the tube's unsteady-friction fit (FRICTION_POLES in
src/womersley.rs), offline: a minimax search over the dimensionless
frequency w = omega*R^2/nu in [0.1, 3e4] for six high-pass terms
m_i*iw/(iw + a_i) fitted to Womersley's unsteady impedance. Each trial's
weights are the same non-negative least squares as `Fit::new`; Nelder-Mead
moves log10(a_i) to lower the worst relative error of the total impedance.
Seeded, so it prints the same poles every run (a few seconds):

    .venv/bin/python crates/tube/tools/place_friction_poles.py
"""

import numpy as np
import scipy.optimize as so
import scipy.special as sp

TERMS = 6
FIT_BAND = 10 ** np.linspace(-1.0, 4.5, 240)  # Fit::least_squares' frequencies
CHECKED = 10 ** np.linspace(-1.0, 4.5, 400)  # where the worst error is taken


def unsteady(w):
    k = (1j) ** 1.5 * np.sqrt(w)
    total = 1j * w / (1 - 2 * sp.jv(1, k) / (k * sp.jv(0, k)))
    return total - 8 - 1j * w


TARGET = unsteady(FIT_BAND)
SCALE = np.abs(8 + 1j * FIT_BAND + TARGET)


def weights(poles):
    a = np.array([1j * FIT_BAND / (1j * FIT_BAND + p) for p in poles]).T / SCALE[:, None]
    b = TARGET / SCALE
    m, _ = so.nnls(np.vstack([a.real, a.imag]), np.concatenate([b.real, b.imag]))
    return m


def worst(poles):
    m = weights(poles)
    exact = 8 + 1j * CHECKED + unsteady(CHECKED)
    fitted = 8 + 1j * CHECKED + sum(mi * 1j * CHECKED / (1j * CHECKED + p) for p, mi in zip(poles, m))
    return np.max(np.abs(fitted - exact) / np.abs(exact))


best = None
for trial in range(30):
    start = np.sort(np.linspace(0.5, 5.0, TERMS) + np.random.default_rng(trial).normal(0.0, 0.2, TERMS))
    r = so.minimize(lambda x: worst(10**x), start, method="Nelder-Mead",
                    options=dict(maxiter=4000, xatol=1e-4, fatol=1e-7))
    if best is None or r.fun < best.fun:
        best = r
poles = [float(f"{p:.4g}") for p in 10 ** np.sort(best.x)]
print(f"worst relative error {worst(poles):.3e} over w in [0.1, 3e4]")
print("pub const FRICTION_POLES: [f64; %d] = [%s];" % (TERMS, ", ".join(repr(p) for p in poles)))
