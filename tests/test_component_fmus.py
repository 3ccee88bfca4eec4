"""The tube, cylinder and controller FMUs from outside, through fmpy:
validation, simulation against simple closed-form expectations, refusal of
bad parameters, and different FMUs side by side in one process."""

import ctypes
import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from conftest import fmu_path
from fmpy_helpers import Slave, start

R, T = 287.058, 293.15


@pytest.mark.parametrize("name", ["valve", "tube", "cylinder", "controller"])
def test_fmpy_validation_finds_no_problems(name):
    assert validate_fmu(str(fmu_path(name))) == []


def test_tube_adopts_the_valid_end_pressure_and_integrates_injected_mass():
    h = 2e-4
    rows = np.zeros(2, dtype=[("time", float), ("p_a", float), ("mdot_a", float), ("p_b", float), ("mdot_b", float)])
    rows["time"] = [0.0, 1.0]
    rows["p_a"] = 4e5
    rows["mdot_a"] = 1e-5
    result = simulate_fmu(str(fmu_path("tube")), stop_time=0.2, step_size=h, output_interval=h, input=rows,
                          output=["c_a", "c_b", "m_air", "Zc"])
    volume = math.pi * 0.002 ** 2 * 0.55
    m0 = 4e5 * volume / (R * T)
    assert result["m_air"][0] == pytest.approx(m0, rel=1e-12)
    # Each step adds mdot·h: the inventory closes against the inflow.
    assert result["m_air"][-1] - m0 == pytest.approx(1e-5 * result["time"][-1], rel=1e-9)
    assert result["Zc"][0] == pytest.approx(343.2368 / (math.pi * 0.002 ** 2), rel=1e-5)
    # End b is closed: its pressure (the arriving wave) rises with the charge.
    assert result["c_b"][-1] > 4e5


def test_tube_without_valid_inputs_waits_at_atmospheric_pressure():
    result = simulate_fmu(str(fmu_path("tube")), stop_time=0.01, step_size=1e-3, output=["c_a", "c_b"])
    assert np.all(result["c_a"] == 101325.0) and np.all(result["c_b"] == 101325.0)


def test_cylinder_with_closed_ports_settles_on_its_load():
    # The start load is balanced (DESIGN §3.3), so the load steps up later.
    rows = np.zeros(4, dtype=[("time", float), ("F_load", float)])
    rows["time"] = [0.0, 0.1, 0.1, 10.0]
    rows["F_load"] = [0.0, 0.0, 60.0, 60.0]
    result = simulate_fmu(str(fmu_path("cylinder")), stop_time=6.0, step_size=1e-3, output_interval=1e-2,
                          input=rows, output=["x", "v", "F_pneumatic", "p_a", "mdot_a"])
    assert result["x"][0] == pytest.approx(0.05)
    assert result["x"][-1] < 0.049
    assert result["F_pneumatic"][-1] == pytest.approx(60.0, abs=0.5)
    assert np.all(result["mdot_a"] == 0.0), "closed ports pass no air"


def test_controller_samples_the_sine_reference_exactly():
    result = simulate_fmu(str(fmu_path("controller")), stop_time=0.5, step_size=1e-3, output_interval=1e-3,
                          start_values={"sample_time": 1e-3, "mode": 0, "Kp": 5.0, "i_deadband": 0.0},
                          output=["x_ref", "e", "i_ext", "i_ret"])
    for row in result[1:]:
        # The step ending at t took the sample at t - 1 ms.
        tk = round(row["time"] / 1e-3 - 1) * 1e-3
        expected = 0.05 + 0.02 * math.sin(2 * math.pi * tk)
        assert row["x_ref"] == pytest.approx(expected, abs=1e-15)
        u = 5.0 * (expected - 0.05)
        assert row["i_ext"] == pytest.approx(min(max(0.5 + u, 0.0), 1.0), abs=1e-12)
        assert row["i_ret"] == pytest.approx(min(max(0.5 - u, 0.0), 1.0), abs=1e-12)


BAD_PARAMETERS = [
    ("tube", "length", 0.0, "> 0", "fmi2SetReal"),
    ("tube", "diameter", -0.004, "> 0", "fmi2SetReal"),
    ("tube", "n_segments", -1, "[0, 1000]", "fmi2SetInteger"),
    ("tube", "model", 7, "[0, 2]", "fmi2SetInteger"),
    ("cylinder", "bore", 0.0, "> 0", "fmi2SetReal"),
    ("cylinder", "rod", 0.03, "smaller than", "fmi2ExitInitializationMode"),
    ("cylinder", "x0", 0.2, "stroke", "fmi2ExitInitializationMode"),
    ("controller", "mode", 3, "[0, 2]", "fmi2SetInteger"),
    ("controller", "sample_time", 0.0, "> 0", "fmi2SetReal"),
    ("valve", "n_holes", 0, "[1, 64]", "fmi2SetInteger"),
]


@pytest.mark.parametrize("name,variable,value,words,refused_by", BAD_PARAMETERS)
def test_bad_parameters_are_refused_by_name(name, variable, value, words, refused_by, recorder):
    """A parameter outside its own range is refused by the setter, so that
    the error names the call that caused it; joint checks (a rod that does
    not fit the bore) at fmi2ExitInitializationMode."""
    slave = Slave(fmu_path(name))
    try:
        fmu = slave.instance("bad", recorder)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        with pytest.raises(FMICallException, match=refused_by):
            if isinstance(value, int):
                fmu.setInteger([slave.vr[variable]], [value])
            else:
                fmu.setReal([slave.vr[variable]], [value])
                fmu.exitInitializationMode()
        message = recorder.errors()[-1]
        assert f'"{variable}"' in message and words in message, message
    finally:
        slave.close()


def test_different_fmus_in_one_process_do_not_clash():
    valve, tube = Slave(fmu_path("valve")), Slave(fmu_path("tube"))
    try:
        v, t = valve.instance("valve"), tube.instance("tube")
        start(v)
        start(t)
        # Couple them by hand for a few steps: valve port a into the tube.
        vv, tv = valve.vr, tube.vr
        v.setReal([vv["i"]], [1.0])
        time = 0.0
        for _ in range(200):
            c_a, zc = t.getReal([tv["c_a"], tv["Zc"]])
            p, mdot = v.getReal([vv["p"], vv["mdot"]])
            v.setReal([vv["c"], vv["Zc"]], [c_a, zc])
            t.setReal([tv["p_a"], tv["mdot_a"]], [p, mdot])
            v.doStep(time, 2e-4)
            t.doStep(time, 2e-4)
            time += 2e-4
        p_end, m_air = t.getReal([tv["c_b"], tv["m_air"]])
        # The supply charges the closed tube.
        assert p_end > 2e5 and m_air > 101325 * math.pi * 0.002 ** 2 * 0.55 / (R * T)
    finally:
        valve.close()
        tube.close()


ALL = ["valve", "tube", "cylinder", "controller"]
# Inputs that make each FMU do something, as (name, value at step k).
DRIVES = {
    "valve": [("i", lambda k: 0.5 + 0.4 * math.sin(k / 9)), ("c", lambda k: 2e5 + 500 * k), ("Zc", lambda k: 2.7e7)],
    "tube": [("p_a", lambda k: 4e5 + 1e3 * math.sin(k / 5)), ("mdot_a", lambda k: 1e-4 * math.cos(k / 7)),
             ("p_b", lambda k: 4e5), ("mdot_b", lambda k: 0.0)],
    "cylinder": [("c_a", lambda k: 3.6e5 + 2e3 * k), ("Zc_a", lambda k: 2.7e7), ("c_b", lambda k: 4e5),
                 ("Zc_b", lambda k: 2.7e7), ("F_load", lambda k: 10.0)],
    "controller": [("x", lambda k: 0.05 + 1e-4 * k), ("v", lambda k: 1e-3)],
}


def run_steps(fmu, vr, name, k0, n):
    outputs = [v for v, var in vr.items() if var[1] == "output"]
    rows = []
    for k in range(k0, k0 + n):
        names = [d[0] for d in DRIVES[name]]
        fmu.setReal([vr[x][0] for x in names], [d[1](k) for d in DRIVES[name]])
        fmu.doStep(k * 2e-4, 2e-4)
        rows.append(tuple(fmu.getReal([vr[o][0] for o in outputs])))
    return rows


@pytest.mark.parametrize("name", ALL)
def test_fmu_state_and_serialization_continue_bitwise_for_every_fmu(name):
    slave = Slave(fmu_path(name))
    try:
        vr = {v.name: (v.valueReference, v.causality) for v in slave.md.modelVariables}
        fmu = slave.instance("state")
        start(fmu)
        run_steps(fmu, vr, name, 0, 30)
        state = fmu.getFMUstate()
        reference = run_steps(fmu, vr, name, 30, 60)
        fmu.setFMUstate(state)
        assert run_steps(fmu, vr, name, 30, 60) == reference
        other = slave.instance("other")
        other.setFMUstate(other.deSerializeFMUstate(fmu.serializeFMUstate(state)))
        assert run_steps(other, vr, name, 30, 60) == reference
        fmu.freeFMUstate(state)
    finally:
        slave.close()


@pytest.mark.parametrize("name", ALL)
def test_every_library_exports_the_34_fmi2_functions_and_its_description_only(name):
    import subprocess
    from conftest import REPO
    library = REPO / "target" / "release" / f"lib{name}_fmu.so"
    out = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True)
    symbols = {line.split()[-1] for line in out.stdout.splitlines() if line.strip()}
    # The one extra is the modelDescription the packager reads.
    symbols.remove("fmi2_export_model_description")
    assert len(symbols) == 34 and all(s.startswith("fmi2") for s in symbols), sorted(symbols)


@pytest.mark.parametrize("name", ALL)
def test_a_nan_input_is_refused_by_every_fmu(name, recorder):
    slave = Slave(fmu_path(name))
    try:
        fmu = slave.instance("nan", recorder)
        start(fmu)
        first_input = DRIVES[name][0][0]
        with pytest.raises(FMICallException):
            fmu.setReal([slave.vr[first_input]], [float("nan")])
        assert f'"{first_input}"' in recorder.errors()[-1]
    finally:
        slave.close()


@pytest.mark.parametrize("name", ALL)
def test_a_freed_or_made_up_handle_is_refused_and_a_second_free_is_ignored(name, recorder):
    slave = Slave(fmu_path(name))
    try:
        fmu = slave.instance("freed", recorder)
        start(fmu)
        handle = fmu.component
        fmu.fmi2FreeInstance(handle)
        fmu.fmi2FreeInstance(handle)  # a glibc double free before the registry
        logged = len(recorder.messages)
        assert fmu._functions["fmi2DoStep"](handle, 0.0, 1e-3, 1) == 3
        assert fmu._functions["fmi2Terminate"](ctypes.c_void_p(0xdeadbeef)) == 3
        assert len(recorder.messages) == logged, "nothing is logged through an unknown handle"
        other = slave.instance("after", recorder)
        start(other)
        assert other.component != handle, "a new instance never gets a freed handle"
        assert fmu._functions["fmi2DoStep"](handle, 0.0, 1e-3, 1) == 3
        other.doStep(0.0, 1e-3)
    finally:
        slave.instances = [i for i in slave.instances if i is not fmu]
        slave.close()
