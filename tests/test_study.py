"""`master study`: a study file's cases in the bundled master, against
`master run` of the same cases, for any --jobs, resumed, with series."""

import csv
import numpy as np

from conftest import ssp_path
from test_master import master, read_csv

STUDY = """system = "{system}"
stop_time = 0.4
[[grid]]
variable = "tube_a.length"
values = [0.55, 3.0]
[[grid]]
variable = "controller.mode"
values = [0, 2, 7]
[ties]
"tube_b.length" = "tube_a.length"
[set]
"controller.Kp" = 5.5
[[metric]]
name = "e_rms"
kind = "rms"
signal = "controller.x_ref"
minus = "cylinder.x"
after = 0.1
[[metric]]
name = "x_max"
kind = "maxabs"
signal = "cylinder.x"
[[metric]]
name = "p_mean"
kind = "mean"
signal = "cylinder.p_a"
[[metric]]
name = "x_final"
kind = "final"
signal = "cylinder.x"
[[metric]]
name = "e_integral"
kind = "integral"
signal = "controller.e"
"""


def write_study(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(system=ssp_path("rig")))
    return path


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_grid_study_measures_what_master_run_gives_for_the_same_cases(tmp_path):
    study = write_study(tmp_path)
    result = master("study", study, "--out", tmp_path / "one", "--jobs", 1, "--series", check=False)
    assert result.returncode == 1 and "2 failed" in result.stderr, result.stderr
    table = rows(tmp_path / "one" / "results.csv")
    assert [r["case"] for r in table] == [str(k) for k in range(6)]
    assert [(r["tube_a.length"], r["controller.mode"]) for r in table] == [
        ("0.55", "0"), ("0.55", "2"), ("0.55", "7"), ("3", "0"), ("3", "2"), ("3", "7")]
    failed = [r for r in table if r["status"] == "failed"]
    assert [r["controller.mode"] for r in failed] == ["7", "7"] and all("outside [0, 2]" in r["error"] for r in failed)
    for r in table:
        if r["status"] != "ok":
            continue
        out = tmp_path / f"run{r['case']}.csv"
        master("run", ssp_path("rig"), "--stop-time", 0.4, "--param", "controller.Kp=5.5",
               "--param", f"tube_a.length={r['tube_a.length']}", "--param", f"tube_b.length={r['tube_a.length']}",
               "--param", f"controller.mode={r['controller.mode']}", "--output", out)
        run = read_csv(out)
        t, after = run["time"], run["time"] >= 0.1 - 1e-12
        e = run["controller.x_ref"] - run["cylinder.x"]
        assert abs(float(r["e_rms"]) / np.sqrt(np.mean(e[after] ** 2)) - 1) < 1e-12
        assert abs(float(r["x_max"]) - np.max(np.abs(run["cylinder.x"]))) < 1e-15
        assert abs(float(r["p_mean"]) / np.mean(run["cylinder.p_a"]) - 1) < 1e-12
        assert float(r["x_final"]) == run["cylinder.x"][-1]
        assert abs(float(r["e_integral"]) - np.trapezoid(run["controller.e"], t)) < 1e-12
        # --series wrote the same time series as master run.
        assert (tmp_path / "one" / "cases" / f"{r['case']}.csv").read_text() == out.read_text()
    # The long tubes change the results: the ties reached tube_b.
    assert table[0]["e_rms"] != table[3]["e_rms"]


def test_the_table_is_the_same_for_any_jobs_and_after_a_resume(tmp_path):
    study = write_study(tmp_path)
    master("study", study, "--out", tmp_path / "one", "--jobs", 1, check=False)
    master("study", study, "--out", tmp_path / "two", "--jobs", 2, check=False)
    one = (tmp_path / "one" / "results.csv").read_text()
    assert one == (tmp_path / "two" / "results.csv").read_text()
    # A study killed after two rows, mid-way through the third.
    partial = tmp_path / "two" / "results.csv"
    lines = one.splitlines(keepends=True)
    partial.write_text("".join(lines[:3]) + lines[3][:10])
    result = master("study", study, "--out", tmp_path / "two", "--resume", check=False)
    assert "after the 2 already written" in result.stderr and "ran 4 cases" in result.stderr, result.stderr
    assert partial.read_text() == one
    # A results.csv of another study is not resumed.
    other = tmp_path / "other.toml"
    other.write_text(STUDY.format(system=ssp_path("rig")).replace('name = "x_max"', 'name = "x_peak"'))
    refused = master("study", other, "--out", tmp_path / "two", "--resume", check=False)
    assert refused.returncode == 1 and "not this study's" in refused.stderr
    assert partial.read_text() == one, "nothing lost"


def test_random_and_listed_cases(tmp_path):
    path = tmp_path / "random.toml"
    path.write_text(f"""system = "{ssp_path('rig')}"
stop_time = 0.05
[random]
count = 5
seed = 42
[[random.variable]]
variable = "cylinder.mass"
uniform = [0.5, 1.5]
[[metric]]
name = "x_final"
kind = "final"
signal = "cylinder.x"
""")
    master("study", path, "--out", tmp_path / "a")
    master("study", path, "--out", tmp_path / "b", "--jobs", 2)
    table = rows(tmp_path / "a" / "results.csv")
    assert (tmp_path / "a" / "results.csv").read_text() == (tmp_path / "b" / "results.csv").read_text()
    masses = [float(r["cylinder.mass"]) for r in table]
    assert len(set(masses)) == 5 and all(0.5 <= m <= 1.5 for m in masses)
    listed = tmp_path / "listed.toml"
    listed.write_text(f"""system = "{ssp_path('rig')}"
stop_time = 0.05
[[case]]
"cylinder.mass" = 0.7
[[case]]
"cylinder.mass" = 1.2
""")
    master("study", listed, "--out", tmp_path / "c")
    assert [r["cylinder.mass"] for r in rows(tmp_path / "c" / "results.csv")] == ["0.7", "1.2"]


def test_a_broken_study_file_says_what_is_wrong(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(f'system = "{ssp_path("rig")}"\n[[grid]]\nvariable = "a"\n')
    result = master("study", path, "--out", tmp_path / "o", check=False)
    assert result.returncode == 1 and "either values or range" in result.stderr
    path.write_text(f'system = "{ssp_path("rig")}"\nstop_time = 0.01\n[[case]]\n"cylinder.mass" = 1\n'
                    '[[metric]]\nname = "m"\nkind = "rms"\nsignal = "cylinder.nothing"\n')
    result = master("study", path, "--out", tmp_path / "o", check=False)
    table = rows(tmp_path / "o" / "results.csv")
    assert result.returncode == 1 and table[0]["status"] == "failed" and "cylinder.nothing" in table[0]["error"]


def test_the_readme_tube_sweep_runs(tmp_path):
    from conftest import REPO

    master("study", REPO / "examples" / "tube_sweep.toml", "--out", tmp_path)
    table = rows(tmp_path / "results.csv")
    assert len(table) == 36 and all(r["status"] == "ok" for r in table)
    assert float(table[-1]["tube_a.length"]) == 5.0


def test_series_record_and_interval_and_a_system_per_case(tmp_path):
    study = tmp_path / "systems.toml"
    study.write_text(f"""system = "{ssp_path('rig')}"
stop_time = 0.2
[[grid]]
variable = "system"
values = ["{ssp_path('rig')}", "{ssp_path('rig-long')}"]
[series]
record = ["cylinder.x", "controller.*"]
interval = 1e-3
[[metric]]
name = "x_final"
kind = "final"
signal = "cylinder.x"
""")
    master("study", study, "--out", tmp_path / "out", "--series")
    table = rows(tmp_path / "out" / "results.csv")
    assert [r["system"] for r in table] == [str(ssp_path("rig")), str(ssp_path("rig-long"))]
    for r, system in zip(table, ["rig", "rig-long"]):
        series = read_csv(tmp_path / "out" / "cases" / f"{r['case']}.csv")
        assert list(series)[0] == "time" and {"controller.x_ref", "cylinder.x"} <= set(series) and "cylinder.p_a" not in series
        assert len(series["time"]) == 201 and abs(series["time"][1] - 1e-3) < 1e-15, "a row every millisecond"
        out = tmp_path / f"{system}.csv"
        master("run", ssp_path(system), "--stop-time", 0.2, "--output", out, "--record", "cylinder.x")
        assert float(r["x_final"]) == read_csv(out)["cylinder.x"][-1], "each case ran its own system"
    assert table[0]["x_final"] != table[1]["x_final"]
