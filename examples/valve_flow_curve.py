"""The main job until the rig exists: the valve FMU alone in fmpy.

The valve feeds a near-ideal pressure source (Zc = 1 Pa·s/kg) whose pressure
sweeps from exhaust to supply, at several coil currents. The plot shows the
port flow against the pressure ratio p/p_supply, with thesis eq. 2.6-2.11 for
the fully open supply path drawn on top.
"""

import csv
import math
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from fmpy import simulate_fmu

REPO = pathlib.Path(__file__).resolve().parent.parent
P_SUPPLY, P_ATM = 701325.0, 101325.0


def sweep(fmu, current, step=1e-3, settle=0.1, duration=1.0):
    t = np.array([0.0, settle, settle + duration])
    rows = np.zeros(3, dtype=[("time", float), ("i", float), ("c", float), ("Zc", float)])
    rows["time"], rows["i"], rows["Zc"] = t, current, 1.0
    rows["c"] = [P_ATM, P_ATM, P_SUPPLY]
    # fmpy steps a Co-Simulation FMU at the output interval.
    result = simulate_fmu(fmu, stop_time=settle + duration, output_interval=step, input=rows,
                          output=["p", "mdot", "x_spool"])
    return result[result["time"] > settle + step]


def analytic(r):
    c1, c2, ccr, k = 0.68473, 2.64575, 0.52828, 1.4
    phi = c1 if r <= ccr else c2 * math.sqrt(max(r ** (2 / k) - r ** ((k + 1) / k), 0.0))
    return 12e-6 * P_SUPPLY * phi / math.sqrt(287.058 * 293.15)


def main(out_dir):
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = str(REPO / "fmu" / "valve.fmu")
    currents = [1.0, 0.8, 0.6, 0.55, 0.45, 0.4, 0.2, 0.0]
    fig, ax = plt.subplots(figsize=(8, 5))
    with open(out_dir / "valve_flow.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["i", "pressure_ratio", "p", "mdot", "x_spool"])
        for i in currents:
            res = sweep(fmu, i)
            ratio = res["p"] / P_SUPPLY
            for row, r in zip(res, ratio):
                writer.writerow([i, r, row["p"], row["mdot"], row["x_spool"]])
            ax.plot(ratio, res["mdot"] * 1e3, label=f"i = {i:.2f} A")
    r = np.linspace(P_ATM / P_SUPPLY, 1.0, 300)
    ax.plot(r, [analytic(x) * 1e3 for x in r], "k--", lw=1, label="eq. 2.6-2.11, fully open")
    ax.axvline(0.52828, color="grey", lw=0.5)
    ax.set_xlabel("port pressure / supply pressure")
    ax.set_ylabel("mass flow into the tube [g/s]")
    ax.set_title("valve.fmu in fmpy: port flow against a near-ideal pressure source")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "valve_flow.png", dpi=120)
    print(f"wrote {out_dir / 'valve_flow.csv'} and {out_dir / 'valve_flow.png'}")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "results")
