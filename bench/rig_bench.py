"""The rig on several co-simulation tools, side by side in one run.

Same six instances (fmu/rig.ssp: its FMUs, connections and parameters),
same communication step, 10 s of rig time, results every 1 ms. For each
tool: wall time of the whole process (start-up included; the fastest of a
few runs for the quick ones), real-time factor, ratio to the bundled
master's wall time, peak memory, and the largest piston position error
against the monolithic rig at δ = 10 µs. Every run is bounded in time.

    .venv/bin/python bench/rig_bench.py [--step 2e-4] [--stop 10] [--repeat 5] [--callgrind]

Build first (bash fmu/build.sh). The peer tools get venvs of their own,
pinned, made on first use by bench/venv.sh: fmpy 0.3.27 for its C
FMUContainer (.venv-container, as the tests), fmu-manipulation-toolbox 2.0
(.venv-bench-fmt) and CoFmuPy 1.0.0 (.venv-bench-cofmupy, about 1 GB).
With --callgrind it also counts, under valgrind, the instructions per
communication step of each component and of the master's own stepping.
"""

import argparse
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile

import numpy as np

REPO = pathlib.Path(__file__).resolve().parent.parent
BENCH = REPO / "bench"
MASTER = REPO / "target/release/master"

# Runs a command in a fresh launcher, which reports the command's own peak
# resident memory (RUSAGE_CHILDREN of the launcher holds just that child).
LAUNCHER = (
    "import resource, subprocess, sys, time; t = time.perf_counter(); "
    "r = subprocess.run(sys.argv[1:], capture_output=True, text=True); w = time.perf_counter() - t; "
    "sys.stderr.write(r.stderr); "
    "print(w, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, r.returncode)"
)


def timed(command, timeout):
    """(wall, note, peak MiB) of one run; wall None when it failed or timed out."""
    # A session of its own, so that a timeout ends the whole process group
    # (a spinning container would otherwise skew every later row).
    child = subprocess.Popen([sys.executable, "-c", LAUNCHER, *map(str, command)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        child.communicate()
        return None, f"timed out after {timeout} s (killed)", None
    wall, peak_kib, code = stdout.split()[-3:]
    if int(code) != 0:
        lines = stderr.strip().splitlines() or ["failed"]
        return None, lines[-1][:160], None
    return float(wall), "", int(peak_kib) / 1024.0


def fastest(command, timeout, repeat):
    runs = [timed(command, timeout) for _ in range(repeat)]
    done = [r for r in runs if r[0] is not None]
    if not done:
        return runs[0]
    return min(done, key=lambda r: r[0])


def positions(csv, column="cylinder.x"):
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    return data["time"], data[column]


def errors_mm(csv, reference, column="cylinder.x"):
    """Largest piston position error over the run, and after the first 0.5 s."""
    t, x = positions(csv, column)
    rt, rx = reference
    keep = t <= rt[-1] + 1e-9
    error = np.abs(x[keep] - np.interp(t[keep], rt, rx)) * 1e3
    return float(error.max()), float(error[t[keep] >= 0.5].max())


def python_simulation(python, fmu, stop, interval, out, column):
    """Code that runs an FMU in fmpy.simulate_fmu and saves time and piston position
    (fmpy records just that variable, for every tool alike). For a
    Co-Simulation FMU fmpy's communication step is the output interval."""
    return [str(python), "-c",
            "import numpy as np; from fmpy import simulate_fmu; "
            f"r = simulate_fmu({str(fmu)!r}, stop_time={stop}, output_interval={interval}, output=[{column!r}]); "
            f"np.savetxt({str(out)!r}, np.c_[r['time'], r[{column!r}]], delimiter=',', header='time,cylinder.x', comments='')"]


def inclusive_costs(path):
    """Inclusive instructions per (object, function) of a callgrind output file:
    each function's own costs plus those of the calls it makes."""
    names = {"ob": {}, "fn": {}}

    def name(kind, rest):
        m = re.match(r"\((\d+)\)(?: (.*))?", rest)
        if not m:
            return rest
        if m.group(2) is not None:
            names[kind][m.group(1)] = m.group(2)
        return names[kind].get(m.group(1), m.group(1))

    inclusive, ob, fn, after_call = {}, None, None, False
    for line in open(path):
        if line.startswith("ob="):
            ob = name("ob", line[3:].strip())
        elif line.startswith("fn="):
            fn = name("fn", line[3:].strip())
        elif line.startswith("cob="):
            name("ob", line[4:].strip())
        elif line.startswith("cfn="):
            name("fn", line[4:].strip())
        elif line.startswith("calls="):
            after_call = True
        elif line[:1].isdigit() or line[:1] in "+-*":
            parts = line.split()
            if len(parts) >= 2:
                key = (pathlib.Path(ob or "?").name, fn)
                inclusive[key] = inclusive.get(key, 0) + int(parts[1])
            after_call = False
    return inclusive


def callgrind_costs(tmp, h):
    """Instructions per communication step under callgrind, 1 s of rig time
    without result rows: each component (its FMI entry points, framework
    included) and the master's own stepping."""
    def run(stop, name):
        out = tmp / name
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(MASTER), "run",
                        str(REPO / "fmu/rig.ssp"), "--stop-time", str(stop), "--step", str(h), "--output-interval",
                        str(stop), "--output", str(tmp / "callgrind.csv")], check=True, capture_output=True)
        return inclusive_costs(out)
    steps = round(1.0 / h)
    costs = run(1.0, "callgrind.out")
    per_object = {}
    for (obj, fn), c in costs.items():
        if fn and re.fullmatch(r"fmi2(DoStep|[GS]et(Real|Integer|Boolean))", fn):
            per_object[obj] = per_object.get(obj, 0) + c
    stepping = max(c for (obj, fn), c in costs.items() if fn == "master::run::Run::steps_with")
    master_own = stepping - sum(per_object.values())
    return {k: v / steps for k, v in per_object.items()}, master_own / steps, stepping / steps


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--step", type=float, default=2e-4)
    parser.add_argument("--stop", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=5, help="runs of each quick tool; the fastest counts")
    parser.add_argument("--callgrind", action="store_true")
    parser.add_argument("--quick", action="store_true", help="only the bundled master, the packed rig and the C container")
    args = parser.parse_args()
    h, stop, repeat = args.step, args.stop, args.repeat
    subprocess.run(["bash", str(BENCH / "venv.sh")], check=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="rig-bench-"))
    venv, container_venv = REPO / ".venv/bin/python", REPO / ".venv-container/bin/python"
    fmt_venv, cofmupy_venv = REPO / ".venv-bench-fmt/bin/python", REPO / ".venv-bench-cofmupy/bin/python"

    print(f"reference: the monolithic rig at δ = 10 µs, {stop:g} s ...", flush=True)
    subprocess.run([REPO / "target/release/rig", "reference", "--stop", str(stop), "--delta", "1e-5", "--csv",
                    tmp / "reference.csv"], check=True, capture_output=True)
    reference = positions(tmp / "reference.csv")
    rows = []

    def row(name, result, csv=None, note="", column="cylinder.x"):
        wall, failure, mem = result
        error = errors_mm(csv, reference, column) if wall is not None and csv else None
        rows.append((name, wall, mem, error, failure or note))
        print(f"  {name}: {wall if wall is None else round(wall, 3)} s {failure or note}", flush=True)

    def master(name, *extra, note=""):
        csv = tmp / f"master{len(rows)}.csv"
        command = [MASTER, "run", REPO / "fmu/rig.ssp", "--stop-time", stop, "--step", h, "--output-interval", "1e-3",
                   "--output", csv, *extra]
        row(name, fastest(command, 120, repeat), csv, note)

    master("bundled master")
    master("bundled master, --threads 2", "--threads", "2")
    master("bundled master, --isolate", "--isolate", note="the FMUs in a child process; rows through shared memory")
    master("bundled master, tubes with n_segments = 20", "--param", "tube_a.n_segments=20", "--param",
           "tube_b.n_segments=20", note="DESIGN's fixed N; the default picks 7 segments for 0.55 m")
    csv = tmp / "monolithic.csv"
    row(f"monolithic rig (no FMI, δ = {h * 1e3:g} ms)",
        fastest([REPO / "target/release/rig", "reference", "--stop", stop, "--delta", h, "--csv", csv], 120, repeat), csv)

    # The 1.2× goal compares two runs of about 0.1 s on a noisy host: here
    # they alternate, so that both see the same stretch of it.
    pair = [[MASTER, "run", REPO / "fmu/rig.ssp", "--stop-time", stop, "--step", h, "--output-interval", "1e-3", "--output",
             tmp / "paired.csv"],
            [REPO / "target/release/rig", "reference", "--stop", stop, "--delta", h, "--csv", tmp / "paired-monolithic.csv"]]
    alternating = [[timed(command, 120)[0] for command in pair] for _ in range(max(3 * repeat, 15))]
    paired = [min((run[k] for run in alternating if run[k] is not None), default=None) for k in range(2)]
    if None not in paired:
        print(f"  alternating, fastest of {len(alternating)} each: the bundled master {paired[0]:.3f} s, the monolithic "
              f"rig {paired[1]:.3f} s: {paired[0] / paired[1]:.2f}×", flush=True)

    # The rig packed as one FMU (`master pack`), run by fmpy; and fmpy's own
    # loop, timed on a trivial FMU (the test gain) at the same interval.
    packed = {}
    for interval in [1e-3, h]:
        csv = tmp / f"packed-{interval}.csv"
        result = fastest(python_simulation(venv, REPO / "fmu/rig.fmu", stop, interval, csv, "cylinder.x"), 120, repeat)
        row(f"fmpy.simulate_fmu of fmu/rig.fmu (packed), output interval {interval * 1e3:g} ms", result, csv,
            f"{max(1, round(interval / h))} inner steps per call")
        loop = fastest(python_simulation(venv, REPO / "target/test-fmus/gain.fmu", stop, interval, tmp / "loop.csv", "y"), 120, repeat)
        packed[interval] = (result[0], loop[0])
        print(f"  fmpy's own loop on a trivial FMU at {interval * 1e3:g} ms: {loop[0]:.3f} s", flush=True)

    for parallel in ([False] if args.quick else [False, True]):
        fmu = tmp / f"c-container-{parallel}.fmu"
        subprocess.run([container_venv, REPO / "tests/make_rig_container.py", REPO / "fmu", fmu] + (["parallel"] if parallel else []),
                       check=True, capture_output=True)
        csv = tmp / f"c-container-{parallel}.csv"
        # It steps its FMUs at fmpy's communication step, so that is h, and
        # fmpy records every step.
        result = fastest(python_simulation(venv, fmu, stop, h, csv, "cylinder.x"), 120, 1 if parallel else 3)
        row(f"fmpy 0.3.27 C FMUContainer, parallelDoStep {'on' if parallel else 'off'}", result, csv,
            "results every step (its step is fmpy's output interval)")

    for parallel in ([] if args.quick else [False, True]):
        fmu = tmp / f"rust-container-{parallel}.fmu"
        subprocess.run([venv, BENCH / "make_rust_container.py", REPO / "fmu", fmu, str(h), "--fix-types"]
                       + (["parallel"] if parallel else []), check=True, capture_output=True)
        csv = tmp / f"rust-container-{parallel}.csv"
        # Steps its FMUs at its fixed internal step h. Its outputs come one
        # value reference late: "cylinder_p_a" holds x.
        result = fastest(python_simulation(venv, fmu, stop, 1e-3, csv, "cylinder_p_a"), 120, 3)
        row(f"fmpy 0.3.32 Rust container_fmu, parallelDoStep {'on' if parallel else 'off'}", result, csv,
            "patched: connection types Float64; outputs read one value reference late")

    for mt in ([] if args.quick else [False, True]):
        built = subprocess.run([fmt_venv, BENCH / "make_fmt_container.py", REPO / "fmu", tmp / "fmt", str(h)]
                               + (["mt"] if mt else []), capture_output=True, text=True)
        if built.returncode != 0:
            rows.append((f"fmu-manipulation-toolbox container{', -mt' if mt else ''}", None, None, None,
                         "build failed: " + (built.stderr.strip().splitlines() or ["?"])[-1][:120]))
            continue
        csv = tmp / f"fmt-{mt}.csv"
        result = fastest(python_simulation(venv, built.stdout.strip(), stop, 1e-3, csv, "cylinder_x"), 120, 3)
        row(f"fmu-manipulation-toolbox 2.0 container{', -mt' if mt else ''}", result, csv,
            "its initialization leaves the loop unsolved: start transient differs")

    # The pure-Python masters run 1 s, and 10 steps to time their start-up
    # (imports, unpacking); the estimate for the full span counts the
    # start-up once and scales the rest.
    short = min(stop, 1.0)

    def scaled(name, command, csv, note):
        wall, failure, mem = timed(command(short, csv), 600)
        start_up, _, _ = timed(command(10 * h, tmp / "start-up.csv"), 600)
        if wall is None or start_up is None or short >= stop:
            row(name, (wall, failure, mem), csv, note)
            return
        row(name, (start_up + (wall - start_up) * stop / short, failure, mem), csv,
            f"ran {short:g} s; start-up ({start_up:.2f} s) once, the rest scaled to {stop:g} s" + (f"; {note}" if note else ""))

    def fmpy_ssp(span, csv):
        return [venv, "-c", "import numpy as np; from fmpy.ssp.simulation import simulate_ssp; "
                f"r = simulate_ssp({str(REPO / 'fmu/rig.ssp')!r}, stop_time={span}, step_size={h}); "
                f"np.savetxt({str(csv)!r}, np.c_[r['time'], r['cylinder.x']], delimiter=',', header='time,cylinder.x', comments='')"]

    if not args.quick:
        scaled("fmpy 0.3.32 fmpy.ssp.simulate_ssp", fmpy_ssp, tmp / "fmpy-ssp.csv", "")
        scaled("CoFmuPy 1.0.0 (Jacobi)", lambda span, csv: [cofmupy_venv, BENCH / "cofmupy_rig.py", REPO / "fmu", span, h, csv],
               tmp / "cofmupy.csv", "records every step; start transient differs")

    walls = {name: wall for name, wall, *_ in rows}
    master_wall = walls["bundled master"]
    container = walls.get("fmpy 0.3.27 C FMUContainer, parallelDoStep off")
    print()
    for interval, (wall, loop) in packed.items():
        if wall is None or loop is None:
            continue
        print(f"packed rig in fmpy at {interval * 1e3:g} ms: {wall:.3f} s, less fmpy's loop ({loop:.3f} s) {wall - loop:.3f} s, "
              f"{(wall - loop) / master_wall:.2f}× the bundled master's {master_wall:.3f} s"
              + (f"; the C container at the same step is {container / wall:.1f}× slower" if container and interval == h else ""))

    machine = subprocess.run(["uname", "-srm"], capture_output=True, text=True).stdout.strip()
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")), "?")
    print()
    print(f"The rig, {stop:g} s at h = {h * 1e3:g} ms, results every 1 ms; {machine}, {os.cpu_count()} cores ({cpu}).")
    print("Wall time of the whole process, fastest of the runs; error: largest |x − x_ref| [mm] against the monolithic")
    print("rig at δ = 10 µs, over the run and after the first 0.5 s.")
    print()
    print("| tool | wall [s] | real-time factor | wall / master's | peak memory [MiB] | error [mm] | error after 0.5 s [mm] | note |")
    print("|---|---|---|---|---|---|---|---|")
    master_wall = rows[0][1]
    for name, wall, mem, error, note in rows:
        if wall is None:
            print(f"| {name} | — | — | — | — | — | — | {note} |")
            continue
        ratio = f"{wall / master_wall:.2f}" if master_wall else "—"
        err = f"{error[0]:.3f} | {error[1]:.3f}" if error is not None else "— | —"
        print(f"| {name} | {wall:.3f} | {stop / wall:.0f} | {ratio} | {mem:.0f} | {err} | {note} |")

    if None not in paired:
        print()
        print(f"The bundled master against the monolithic rig, alternating, fastest of {len(alternating)} each: "
              f"{paired[0]:.3f} s against {paired[1]:.3f} s, {paired[0] / paired[1]:.2f}×.")

    if args.callgrind:
        components, master_own, stepping = callgrind_costs(tmp, h)
        print()
        print("callgrind, instructions per communication step (1 s of rig time, no result rows):")
        instances = {"tube.so": 2, "valve.so": 2}
        for obj, c in sorted(components.items(), key=lambda kv: -kv[1]):
            n = instances.get(obj, 1)
            print(f"  {obj.removesuffix('.so')}: {c / n:,.0f}" + (f" each ({n} instances)" if n > 1 else ""))
        print(f"  the master's own stepping (propagation, sampling, the loop): {master_own:,.0f}")
        print(f"  in all: {stepping:,.0f}")


if __name__ == "__main__":
    sys.exit(main())
