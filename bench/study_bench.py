"""A 200-case rig study (2 s each) on the study runners, side by side in
one run: `master study` on 1 and 2 jobs, and fmimaster.run_study locally
and on dask.distributed LocalClusters of 1 and 2 workers. Prints cases per
second and the ratios the studies issue asks for, then estimates a
10,000-case study on a 32-core cluster from them.

    .venv/bin/python bench/study_bench.py [--cases 200] [--stop 2] [--repeat 3]

Build first (bash fmu/build.sh; bash tests/run.sh installs fmimaster into
.venv). Every figure is the fastest of --repeat runs; the clusters are
started before the clock runs.
"""

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parent.parent
MASTER = REPO / "target/release/master"


def study_text(cases, stop):
    return f"""system = "{REPO / 'fmu/rig.ssp'}"
stop_time = {stop}
[random]
count = {cases}
seed = 7
[[random.variable]]
variable = "tube_a.length"
uniform = [0.5, 5.0]
[[random.variable]]
variable = "controller.Kp"
uniform = [3.0, 7.0]
[ties]
"tube_b.length" = "tube_a.length"
[[metric]]
name = "e_rms"
kind = "rms"
signal = "controller.x_ref"
minus = "cylinder.x"
after = 0.5
"""


def fastest(run, repeat):
    best = None
    for _ in range(repeat):
        began = time.perf_counter()
        run()
        wall = time.perf_counter() - began
        best = wall if best is None else min(best, wall)
    return best


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--cases", type=int, default=200)
    parser.add_argument("--stop", type=float, default=2.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    import fmimaster
    from dask.distributed import Client, LocalCluster

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="study-bench-"))
    study = tmp / "study.toml"
    study.write_text(study_text(args.cases, args.stop))
    n = args.cases
    walls = {}

    def cli(jobs):
        subprocess.run([MASTER, "study", study, "--out", tmp / f"cli{jobs}", "--jobs", str(jobs)], check=True,
                       capture_output=True)

    walls["master study --jobs 1"] = fastest(lambda: cli(1), args.repeat)
    walls["master study --jobs 2"] = fastest(lambda: cli(2), args.repeat)
    tables = {}

    def local(jobs):
        tables[f"local{jobs}"] = fmimaster.run_study(study, jobs=jobs)

    walls["run_study, jobs=1"] = fastest(lambda: local(1), args.repeat)
    walls["run_study, jobs=2"] = fastest(lambda: local(2), args.repeat)
    for workers in [1, 2]:
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            def on_dask():
                tables[f"dask{workers}"] = fmimaster.run_study(study, client=client)
            walls[f"run_study on a LocalCluster of {workers} worker{'s' if workers > 1 else ''}"] = \
                fastest(on_dask, args.repeat)
    same = all(t.equals(tables["local1"]) for t in tables.values())

    print(f"\n{n} rig cases of {args.stop:g} s each (random tube lengths 0.5-5 m and Kp 3-7), "
          f"{os.cpu_count()} cores; fastest of {args.repeat} runs\n")
    print("| runner | wall [s] | cases per second |")
    print("|---|---|---|")
    for name, wall in walls.items():
        print(f"| {name} | {wall:.2f} | {n / wall:.1f} |")
    cli1, cli2 = walls["master study --jobs 1"], walls["master study --jobs 2"]
    dask1 = walls["run_study on a LocalCluster of 1 worker"]
    dask2 = walls["run_study on a LocalCluster of 2 workers"]
    local2 = walls["run_study, jobs=2"]
    overhead = (dask2 - local2) / n
    print(f"\n- master study: --jobs 2 is {cli1 / cli2:.2f}x --jobs 1 (goal >= 1.8x)")
    print(f"- LocalCluster: 2 workers are {dask1 / dask2:.2f}x 1 worker (goal >= 1.7x)")
    print(f"- Dask's overhead: {overhead * 1e3:.2f} ms per case against the local runner on the same 2 cores, "
          f"{100 * (dask2 / local2 - 1):.1f} % (goal <= 10 %)")
    print(f"- every table is the same: {same}")
    per_case_core = cli1 / n
    estimate = 10_000 * per_case_core / 32 * dask2 / local2
    print(f"- a 10,000-case study of these cases on 32 cores: about {estimate:.0f} s "
          f"({per_case_core * 1e3:.0f} ms per case per core, Dask's overhead as measured here)")
    if not same:
        sys.exit("the tables differ")


if __name__ == "__main__":
    main()
