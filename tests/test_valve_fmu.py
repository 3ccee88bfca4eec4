"""The valve FMU from outside: fmpy's validation and simulation, the FMI
state machine and error handling, FMU state, and the shared library itself."""

import ctypes
import math
import pathlib
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2CoSimulation, fmi2LastSuccessfulTime, fmi2Terminated
from fmpy.validation import validate_fmu

from conftest import REPO, fmu_path
from fmpy_helpers import Slave, start

# Thesis eqs. 2.6-2.11 with its rounded constants, independent of the Rust code.
R, T, KAPPA = 287.058, 293.15, 1.4
C1, C2, CCR = 0.68473, 2.64575, 0.52828
P_SUPPLY, P_ATM, A_MAX = 701325.0, 101325.0, 12e-6


def phi(r):
    return C1 if r <= CCR else C2 * math.sqrt(r ** (2 / KAPPA) - r ** ((KAPPA + 1) / KAPPA))


def orifice(area, p_up, p_down):
    return area * p_up * phi(p_down / p_up) / math.sqrt(R * T)


@pytest.fixture
def valve():
    slave = Slave(fmu_path("valve"))
    yield slave
    slave.close()


def test_fmpy_validation_finds_no_problems():
    assert validate_fmu(str(fmu_path("valve"))) == []


def test_archive_layout():
    with zipfile.ZipFile(fmu_path("valve")) as z:
        names = set(z.namelist())
    assert {"modelDescription.xml", "binaries/linux64/valve.so", "documentation/index.html"} <= names


def test_model_description_in_the_fmu_is_the_reviewed_copy():
    with zipfile.ZipFile(fmu_path("valve")) as z:
        packed = z.read("modelDescription.xml").decode()
    assert packed == (REPO / "xml" / "valve.xml").read_text()


def ramp_input(h):
    """Supply fully open (i = 1) against a near-ideal source whose pressure
    ramps from 1.1 to 7.0 bar, then exhaust fully open (i = 0)."""
    t = np.array([0.0, 0.2, 1.0, 1.0 + h, 1.2, 2.0])
    i = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    c = np.array([110e3, 110e3, 700e3, 700e3, 700e3, 110e3])
    rows = np.zeros(len(t), dtype=[("time", float), ("i", float), ("c", float), ("Zc", float)])
    rows["time"], rows["i"], rows["c"], rows["Zc"] = t, i, c, 1.0
    return rows


@pytest.mark.parametrize("call_logger", [False, True])
def test_simulate_fmu_follows_the_orifice_law(call_logger):
    h = 1e-3
    calls = []
    result = simulate_fmu(
        str(fmu_path("valve")),
        stop_time=2.0,
        step_size=h,
        output_interval=h,
        input=ramp_input(h),
        output=["p", "mdot", "mdot_supply", "mdot_exhaust", "x_spool"],
        fmi_call_logger=calls.append if call_logger else None,
    )
    if call_logger:
        assert any("fmi2DoStep" in c for c in calls)
    inp = ramp_input(h)
    checked = 0
    for row in result:
        t = row["time"]
        if 0.25 <= t <= 0.95 or 1.25 <= t <= 1.95:
            # Outputs after the step from t - h used the input at t - h.
            c_used = np.interp(t - h, inp["time"], inp["c"])
            assert row["p"] == pytest.approx(c_used, rel=1e-6), t
            if t < 1.0:
                expected = orifice(A_MAX, P_SUPPLY, row["p"])
                assert row["mdot_exhaust"] == 0.0
                assert row["mdot_supply"] == pytest.approx(expected, rel=1e-4), t
            else:
                expected = orifice(A_MAX, row["p"], P_ATM)
                assert row["mdot_supply"] == 0.0
                assert row["mdot_exhaust"] == pytest.approx(expected, rel=1e-4), t
            assert row["mdot"] == row["mdot_supply"] - row["mdot_exhaust"]
            checked += 1
    assert checked > 1000
    # Choked at the start (1.1 bar against 7 bar): about 20 g/s.
    assert result["mdot"][100] == pytest.approx(0.019865, rel=1e-3)


def outputs(fmu, vr, n, inputs):
    fmu.setReal([vr["i"], vr["c"], vr["Zc"]], list(inputs))
    t = fmu.getReal([0])[0]
    fmu.doStep(t, 2e-4)
    return fmu.getReal([vr["p"], vr["mdot"], vr["x_spool"]])


def test_two_instances_in_one_process_stay_independent(valve):
    vr = valve.vr
    runs = {"a": (0.8, 2e5, 3e6), "b": (0.1, 5e5, 1e7)}
    solo = {}
    for name, inputs in runs.items():
        fmu = valve.instance(f"solo_{name}")
        start(fmu)
        solo[name] = [outputs(fmu, vr, 1, inputs) for _ in range(300)]
    a, b = valve.instance("a"), valve.instance("b")
    start(a)
    start(b)
    together = {"a": [], "b": []}
    for _ in range(300):
        together["a"].append(outputs(a, vr, 1, runs["a"]))
        together["b"].append(outputs(b, vr, 1, runs["b"]))
    assert together == solo
    assert solo["a"] != solo["b"]


def test_nan_input_is_refused_with_a_message_naming_it(valve, recorder):
    fmu = valve.instance("nan", recorder)
    start(fmu)
    with pytest.raises(FMICallException):
        fmu.setReal([valve.vr["c"]], [float("nan")])
    assert any('"c"' in m and "finite" in m for m in recorder.errors()), recorder.messages


def test_wrong_guid_is_refused_with_a_message(valve, recorder):
    with pytest.raises(Exception, match="Failed to instantiate"):
        valve.instance("wrong", recorder, guid="{00000000-0000-0000-0000-000000000001}")
    assert any("does not match" in m for m in recorder.errors()), recorder.messages


def test_out_of_range_parameters_are_refused_by_the_setter_or_at_exit_initialization(valve, recorder):
    # Outside its own range: the setter refuses it. Against another parameter: the exit does.
    for name, value, words, refused_by in [("A_max", -1.0, "> 0", "fmi2SetReal"),
                                           ("p_exhaust", 8e5, "p_supply", "fmi2ExitInitializationMode"),
                                           ("Cd", 1.5, "exceed", "fmi2ExitInitializationMode")]:
        fmu = valve.instance(f"bad_{name}", recorder)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        with pytest.raises(FMICallException, match=refused_by):
            fmu.setReal([valve.vr[name]], [value])
            fmu.exitInitializationMode()
        assert f'"{name}"' in recorder.errors()[-1] and words in recorder.errors()[-1], recorder.errors()
    # An Integer out of its range is refused at the set already.
    fmu = valve.instance("bad_model", recorder)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setInteger([valve.vr["area_model"]], [5])
    assert '"area_model"' in recorder.errors()[-1] and "[0, 1]" in recorder.errors()[-1]


def test_calls_out_of_sequence_and_read_only_sets_are_errors(valve, recorder):
    fmu = valve.instance("order", recorder)
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 1e-3)
    assert "illegal call sequence" in recorder.errors()[-1]

    fmu = valve.instance("readonly", recorder)
    start(fmu)
    with pytest.raises(FMICallException):
        fmu.setReal([valve.vr["p"]], [1e5])
    assert '"p"' in recorder.errors()[-1] and "cannot be set" in recorder.errors()[-1]

    fmu = valve.instance("unknown", recorder)
    start(fmu)
    with pytest.raises(FMICallException):
        fmu.getReal([999])
    assert "unknown value reference 999" in recorder.errors()[-1]

    fmu = valve.instance("time", recorder)
    start(fmu)
    with pytest.raises(FMICallException):
        fmu.doStep(0.5, 1e-3)
    assert "does not match" in recorder.errors()[-1]


def test_step_status_and_reset(valve):
    fmu = valve.instance("status")
    start(fmu)
    t = 0.0
    for _ in range(7):
        fmu.doStep(t, 1e-3)
        t += 1e-3
    time = ctypes.c_double()
    assert fmu.fmi2GetRealStatus(fmu.component, fmi2LastSuccessfulTime, ctypes.byref(time)) == 0
    assert time.value == pytest.approx(7e-3, rel=1e-12)
    terminated = ctypes.c_int(7)
    assert fmu.fmi2GetBooleanStatus(fmu.component, fmi2Terminated, ctypes.byref(terminated)) == 0
    assert terminated.value == 0
    fmu.reset()
    start(fmu)
    assert fmu.getReal([0])[0] == 0.0


def run_steps(fmu, vr, n, t0):
    out = []
    t = t0
    for k in range(n):
        fmu.setReal([vr["i"], vr["c"]], [0.5 + 0.4 * math.sin(k / 7), 2e5 + 1e4 * k])
        fmu.doStep(t, 2e-4)
        t += 2e-4
        out.append(tuple(fmu.getReal([vr["p"], vr["mdot"], vr["x_spool"]])))
    return out


def test_fmu_state_get_set_and_serialization_round_trip_exactly(valve, recorder):
    vr = valve.vr
    fmu = valve.instance("state", recorder)
    start(fmu)
    run_steps(fmu, vr, 20, 0.0)
    t = fmu.getReal([0])[0]
    state = fmu.getFMUstate()
    reference = run_steps(fmu, vr, 50, t)

    fmu.setFMUstate(state)
    assert run_steps(fmu, vr, 50, t) == reference

    data = fmu.serializeFMUstate(state)
    restored = fmu.deSerializeFMUstate(data)
    fmu.setFMUstate(restored)
    assert run_steps(fmu, vr, 50, t) == reference

    # Another instance continues from the serialized state just the same.
    other = valve.instance("other")
    other.setFMUstate(other.deSerializeFMUstate(data))
    assert run_steps(other, vr, 50, t) == reference

    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    with pytest.raises(FMICallException):
        fmu.deSerializeFMUstate(data[:-5])
    assert "bytes of payload but holds" in recorder.errors()[-1], recorder.errors()[-1]


def library_path():
    return REPO / "target" / "release" / "libvalve_fmu.so"


def test_model_exchange_and_null_pointers_are_refused(recorder):
    md = read_model_description(str(fmu_path("valve")))
    lib = ctypes.CDLL(str(library_path()))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    callbacks = ctypes.cast(ctypes.byref(recorder.callbacks), ctypes.c_void_p)
    assert lib.fmi2Instantiate(b"me", 0, md.guid.encode(), None, callbacks, 0, 0) is None
    assert "Co-Simulation FMU only" in recorder.errors()[-1]
    assert lib.fmi2Instantiate(b"nocallbacks", fmi2CoSimulation, md.guid.encode(), None, None, 0, 0) is None

    c = lib.fmi2Instantiate(b"ok", fmi2CoSimulation, md.guid.encode(), b"file:/tmp/r%20s", callbacks, 0, 0)
    assert c
    lib.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    lib.fmi2EnterInitializationMode.argtypes = [ctypes.c_void_p]
    assert lib.fmi2EnterInitializationMode(c) == 0
    assert lib.fmi2GetReal(c, None, 2, None) == 3
    assert "null pointer" in recorder.errors()[-1]
    assert lib.fmi2GetReal(None, None, 0, None) == 3
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi2FreeInstance(c)


def test_library_loads_unloads_and_reloads_in_a_plain_c_process(tmp_path):
    exe = tmp_path / "load_unload"
    source = pathlib.Path(__file__).parent / "c" / "load_unload.c"
    subprocess.run(["cc", "-O1", "-o", str(exe), str(source), "-ldl", "-lpthread", "-lm"], check=True)
    md = read_model_description(str(fmu_path("valve")))
    # Load the packed binary, as an importer would.
    with zipfile.ZipFile(fmu_path("valve")) as z:
        z.extract("binaries/linux64/valve.so", tmp_path)
    so = tmp_path / "binaries" / "linux64" / "valve.so"
    out = subprocess.run([str(exe), str(so), md.guid, "4"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().endswith("ok")
    assert len(out.stdout.splitlines()) == 5
