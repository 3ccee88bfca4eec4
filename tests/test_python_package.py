"""The fmimaster Python package (python/) against the master CLI on the
same systems and study, locally and on a two-worker Dask LocalCluster."""

import numpy as np
import pandas as pd
import pytest

import fmimaster
from conftest import REPO, ssp_path
from test_master import master, read_csv

SWEEP = REPO / "examples" / "tube_sweep.toml"


def test_system_run_gives_the_arrays_master_run_writes(tmp_path):
    rig = fmimaster.System(ssp_path("rig"))
    ours = rig.run(params={"controller.Kp": 5.5, "tube_a.length": 1.5}, stop_time=0.2, record=["cylinder.*"])
    out = tmp_path / "r.csv"
    master("run", ssp_path("rig"), "--stop-time", 0.2, "--param", "controller.Kp=5.5", "--param", "tube_a.length=1.5",
           "--record", "cylinder.*", "--output", out)
    theirs = read_csv(out)
    assert ours.dtype.names == tuple(theirs) and ours.dtype.names[0] == "time"
    for name in theirs:
        assert np.array_equal(ours[name], theirs[name]), name
    # A second run starts afresh: the defaults again, not the first run's state.
    again = rig.run(stop_time=0.2)
    master("run", ssp_path("rig"), "--stop-time", 0.2, "--output", out)
    assert np.array_equal(again["cylinder.x"], read_csv(out)["cylinder.x"])


def test_inputs_from_an_array_and_the_variables():
    counter = fmimaster.System(REPO / "target" / "test-fmus" / "counter.fmu")
    feed = np.array([(0.0, 2.0), (1.0, 4.0)], dtype=[("time", "f8"), ("counter.u", "f8")])
    result = counter.run(inputs=feed, stop_time=1.0, step=0.01)
    # y = ∫ (2 + 2t) dt with u held over each step at its start value.
    t = result["time"]
    assert abs(result["counter.y"][-1] - (2 + 1 - 0.01)) < 1e-9 and abs(t[-1] - 1.0) < 1e-12
    names = {v["name"]: v for v in counter.variables()}
    assert names["counter.u"]["causality"] == "input" and names["counter.stop_at"]["type"] == "Real"
    with pytest.raises(RuntimeError, match="no output|no variable|not"):
        counter.run(params={"counter.nothing": 1})
    with pytest.raises(RuntimeError, match="no long.ssd; its system structures are SystemStructure"):
        fmimaster.System(ssp_path("rig"), variant="long")
    assert fmimaster.System(ssp_path("rig"), variant="SystemStructure").variables() == fmimaster.System(ssp_path("rig")).variables()


def expected_table(tmp_path):
    master("study", SWEEP, "--out", tmp_path / "cli", "--jobs", 2)
    return pd.read_csv(tmp_path / "cli" / "results.csv", keep_default_na=False)


def same(ours, theirs):
    assert list(ours.columns) == list(theirs.columns)
    for column in ours.columns:
        if column in ("status", "error"):
            assert list(ours[column]) == list(theirs[column]), column
        else:
            assert np.array_equal(ours[column].to_numpy(float), theirs[column].to_numpy(float)), column


def test_run_study_gives_the_table_master_study_writes(tmp_path):
    theirs = expected_table(tmp_path)
    same(fmimaster.run_study(SWEEP, jobs=2), theirs)
    # The same study as a dict.
    import tomllib

    study = tomllib.loads(SWEEP.read_text())
    study["system"] = str(REPO / "fmu" / "rig.ssp")
    same(fmimaster.run_study(study, jobs=1), theirs)


def test_run_study_on_a_dask_local_cluster_gives_the_same_table(tmp_path):
    from dask.distributed import Client, LocalCluster

    theirs = expected_table(tmp_path)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        same(fmimaster.run_study(SWEEP, client=client), theirs)
        same(fmimaster.run_study(SWEEP, client=client, batches=5), theirs)


def test_the_readme_sweep_script_plots(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "sweep.png"
    done = subprocess.run([sys.executable, str(REPO / "examples" / "tube_sweep.py"), "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "36 cases, 0 failed" in done.stdout and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
