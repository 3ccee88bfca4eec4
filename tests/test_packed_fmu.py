"""A system packed as one FMU (`master pack`): fmpy validates and runs it,
and it gives the numbers of `master run` on the system it packs."""

import csv
import pathlib
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import REPO, fmu_path, ssp_path
from fmpy_helpers import Slave
from test_master import COUNTER, MASTER, master, read_csv

TEST_FMUS = REPO / "target" / "test-fmus"


@pytest.mark.parametrize("name", ["rig", "rig-long"])
def test_fmpy_validates_the_packed_rig(name):
    assert validate_fmu(str(fmu_path(name))) == []


@pytest.mark.parametrize("name,interval", [("rig", 2e-4), ("rig-long", 2e-4), ("rig", 1e-3), ("rig-long", 1e-3)])
def test_fmpy_on_the_packed_rig_gives_the_masters_numbers(name, interval, tmp_path):
    theirs = simulate_fmu(str(fmu_path(name)), stop_time=3, output_interval=interval)
    out = tmp_path / "master.csv"
    master("run", ssp_path(name), "--stop-time", 3, "--output", out, "--output-interval", interval)
    ours = read_csv(out)
    assert len(theirs) == len(ours["time"])
    np.testing.assert_allclose(theirs["time"], ours["time"], atol=1e-12)
    assert np.max(np.abs(theirs["cylinder.x"] - ours["cylinder.x"])) < 1e-9
    assert np.ptp(theirs["cylinder.x"][theirs["time"] > 1]) > 0.03, "the piston moves"


def test_start_values_act_as_params_do(tmp_path):
    values = {"tube_a.length": 3.0, "tube_b.length": 3.0, "controller.Kp": 5.0}
    theirs = simulate_fmu(str(fmu_path("rig")), stop_time=1, output_interval=2e-4, start_values=values)
    out = tmp_path / "master.csv"
    master("run", ssp_path("rig"), "--stop-time", 1, "--output", out,
           *[a for k, v in values.items() for a in ("--param", f"{k}={v}")])
    ours = read_csv(out)
    assert np.max(np.abs(theirs["cylinder.x"] - ours["cylinder.x"])) < 1e-9
    default = simulate_fmu(str(fmu_path("rig")), stop_time=1, output_interval=2e-4)
    assert np.max(np.abs(default["cylinder.x"] - theirs["cylinder.x"])) > 1e-4, "the start values changed the run"


def test_an_fmu_state_taken_at_one_second_replays_the_next_second_bitwise():
    slave = Slave(fmu_path("rig"))
    try:
        fmu = slave.instance("state")
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        x = slave.vr["cylinder.x"]
        t, h = 0.0, 1e-3
        for _ in range(1000):
            fmu.doStep(t, h)
            t += h
        state = fmu.getFMUstate()
        data = fmu.serializeFMUstate(state)

        def second(t):
            xs = []
            for _ in range(1000):
                fmu.doStep(t, h)
                t += h
                xs.append(fmu.getReal([x])[0])
            return xs

        first = second(t)
        fmu.setFMUstate(state)
        assert second(t) == first
        fmu.setFMUstate(fmu.deSerializeFMUstate(data))
        assert second(t) == first
        fmu.freeFMUstate(state)
    finally:
        slave.close()


CHAIN = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="loop">
  <ssd:System name="loop">
    <ssd:Elements>
      <ssd:Component name="amplifier" source="gain.fmu"/>
      <ssd:Component name="first" source="lag.fmu"/>
      <ssd:Component name="second" source="lag.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="amplifier" startConnector="y" endElement="first" endConnector="u"/>
      <ssd:Connection startElement="first" startConnector="y" endElement="second" endConnector="u"/>
      <ssd:Connection startElement="second" startConnector="y" endElement="amplifier" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="2">
    <ssd:Annotations><ssc:Annotation type="org.fmimaster.run">
      <fmimaster:Run xmlns:fmimaster="urn:fmimaster" step="0.01"/>
    </ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def test_a_packed_loop_of_other_fmus_runs_in_fmpy_as_in_the_master(tmp_path):
    for name in ["gain", "lag"]:
        shutil.copy(TEST_FMUS / f"{name}.fmu", tmp_path / f"{name}.fmu")
    (tmp_path / "loop.ssd").write_text(CHAIN)
    packed = tmp_path / "loop.fmu"
    master("pack", tmp_path / "loop.ssd", "--out", packed)
    assert validate_fmu(str(packed)) == []
    md = read_model_description(str(packed))
    names = {v.name: v.causality for v in md.modelVariables}
    assert names["amplifier.r"] == "input" and "amplifier.u" not in names and names["second.y"] == "output"
    assert names["first.tau"] == "parameter" and names["master.step"] == "parameter"
    # A reference step to 1.5 at t = 0.5, as fmpy and the master both interpolate.
    times = np.array([0.0, 0.5, 0.5, 2.0])
    signal = np.array([1.0, 1.0, 1.5, 1.5])
    rows = np.zeros(4, dtype=[("time", float), ("amplifier.r", float)])
    rows["time"], rows["amplifier.r"] = times, signal
    theirs = simulate_fmu(str(packed), stop_time=2, output_interval=0.01, input=rows, start_values={"first.tau": 0.2})
    inputs = tmp_path / "r.csv"
    with open(inputs, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "amplifier.r"])
        w.writerows(zip(times, signal))
    out = tmp_path / "loop.csv"
    master("run", tmp_path / "loop.ssd", "--input", inputs, "--param", "first.tau=0.2", "--output", out)
    ours = read_csv(out)
    for column in ["amplifier.y", "first.y", "second.y"]:
        np.testing.assert_allclose(theirs[column], ours[column], rtol=0, atol=1e-12, err_msg=column)
    # The loop settles at k·r/(1 + k) = 2·1.5/3.
    assert abs(theirs["second.y"][-1] - 1.0) < 0.05


def test_an_inner_failure_is_the_outer_steps_error_with_its_message(tmp_path, recorder):
    shutil.copy(COUNTER, tmp_path / "counter.fmu")
    (tmp_path / "one.ssd").write_text(CHAIN.replace("loop", "one").split("<ssd:Elements>")[0] + """<ssd:Elements>
      <ssd:Component name="count" source="counter.fmu"/></ssd:Elements></ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/></ssd:SystemStructureDescription>""")
    packed = tmp_path / "one.fmu"
    master("pack", tmp_path / "one.ssd", "--out", packed)
    slave = Slave(packed)
    try:
        fmu = slave.instance("outer", recorder)
        fmu.setupExperiment(startTime=0.0)
        fmu.setReal([slave.vr["count.fail_at"]], [0.05])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        with pytest.raises(FMICallException):
            t = 0.0
            for _ in range(10):
                fmu.doStep(t, 0.01)
                t += 0.01
        message = recorder.errors()[-1]
        assert "count" in message and "told to fail" in message, message
    finally:
        slave.close()


def test_a_component_named_master_is_refused(tmp_path):
    shutil.copy(COUNTER, tmp_path / "counter.fmu")
    (tmp_path / "m.ssd").write_text(CHAIN.split("<ssd:Elements>")[0] + """<ssd:Elements>
      <ssd:Component name="master" source="counter.fmu"/></ssd:Elements></ssd:System></ssd:SystemStructureDescription>""")
    result = master("pack", tmp_path / "m.ssd", "--out", tmp_path / "m.fmu", check=False)
    assert result.returncode != 0 and 'named "master"' in result.stderr


def test_the_packed_fmu_loads_and_unloads_a_hundred_times_without_a_leak(tmp_path):
    exe = tmp_path / "load_packed"
    subprocess.run(["cc", "-O1", "-o", str(exe), str(REPO / "tests" / "c" / "load_packed.c"), "-ldl"], check=True)
    with zipfile.ZipFile(fmu_path("rig")) as z:
        z.extractall(tmp_path / "rig")
    md = read_model_description(str(fmu_path("rig")))
    so = tmp_path / "rig" / "binaries" / "linux64" / "rig.so"
    uri = (tmp_path / "rig" / "resources").as_uri()
    out = subprocess.run([str(exe), str(so), md.guid, uri, "100"], capture_output=True, text=True, timeout=300,
                         env={"XDG_CACHE_HOME": str(tmp_path / "cache"), "HOME": str(tmp_path)})
    assert out.returncode == 0, out.stderr
    first, last = map(int, out.stdout.split())
    print(f"resident after 1 cycle {first} KiB, after 100 {last} KiB")
    assert last - first < 8 * 1024, "99 more load-run-free-unload cycles grow memory by under 8 MiB"
