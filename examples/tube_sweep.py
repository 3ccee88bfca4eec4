"""Tube length × controller on the rig through the fmimaster package: runs
examples/tube_sweep.toml and plots the tracking error against tube length
into results/tube_sweep.png.

    .venv/bin/python examples/tube_sweep.py                    # on the cores here
    .venv/bin/python examples/tube_sweep.py --dask             # on a Dask LocalCluster
    .venv/bin/python examples/tube_sweep.py --dask tcp://host:8786   # on a cluster
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import fmimaster  # noqa: E402

HERE = Path(__file__).resolve().parent
NAMES = {0: "P", 1: "PD", 2: "PZ"}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dask", nargs="?", const="local", help="run on Dask: 'local' or a scheduler address")
    parser.add_argument("--out", default=str(HERE.parent / "results" / "tube_sweep.png"))
    args = parser.parse_args()
    study = HERE / "tube_sweep.toml"
    if args.dask is None:
        table = fmimaster.run_study(study)
    else:
        from dask.distributed import Client, LocalCluster

        if args.dask == "local":
            with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as client:
                table = fmimaster.run_study(study, client=client)
        else:
            with Client(args.dask) as client:
                table = fmimaster.run_study(study, client=client)
    fig, ax = plt.subplots(figsize=(7, 4))
    for mode, rows in table[table.status == "ok"].groupby("controller.mode"):
        ax.plot(rows["tube_a.length"], rows["e_rms"] * 1e3, "o-", label=NAMES.get(mode, mode))
    ax.set_xlabel("tube length [m]")
    ax.set_ylabel("tracking error after 1 s, RMS [mm]")
    ax.set_title("Kp = 6 A/m, 1 Hz sine of 20 mm")
    ax.legend()
    ax.grid(True, alpha=0.3)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120, bbox_inches="tight")
    print(f"{len(table)} cases, {int((table.status != 'ok').sum())} failed; wrote {args.out}")


if __name__ == "__main__":
    main()
