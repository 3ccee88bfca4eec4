"""Hostile calls on our FMUs: absurd steps and parameters, corrupted FMU
states. Each is refused with fmi2Error and a message saying the limit; none
aborts, hangs or returns fmi2OK with impossible outputs."""

import random

import pytest
from fmpy.fmi1 import FMICallException

from conftest import fmu_path
from fmpy_helpers import Slave, start

ALL = ["valve", "tube", "cylinder", "controller"]


def refused(fmu, recorder, call, *words):
    with pytest.raises(FMICallException):
        call()
    message = recorder.errors()[-1]
    assert all(w in message for w in words), message
    return message


@pytest.fixture
def slaves():
    opened = {}

    def get(name):
        if name not in opened:
            opened[name] = Slave(fmu_path(name))
        return opened[name]

    yield get
    for s in opened.values():
        s.close()


def initialized_tube(tube, recorder, name, start, **values):
    """A tube instance past initialization, with `p_init` 4 bar and `values` set."""
    fmu = tube.instance(name, recorder)
    fmu.setupExperiment(startTime=start)
    values = {"p_init": 4e5, **values}
    fmu.setReal([tube.vr[n] for n in values], list(values.values()))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu


def test_a_tiny_first_step_or_an_endless_tube_is_refused_by_its_limit(slaves, recorder):
    tube = slaves("tube")
    fmu = initialized_tube(tube, recorder, "tiny", 0.0)
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 1e-12), "samples of end history")
    fmu = initialized_tube(tube, recorder, "long", 0.0, length=1e9)
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 2e-4), "end history", "tube shorter")
    fmu = initialized_tube(tube, recorder, "denormal", 1.0)
    refused(fmu, recorder, lambda: fmu.doStep(1.0, 5e-324), "does not move the time")
    fmu = initialized_tube(tube, recorder, "denormal-at-0", 0.0)
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 5e-324), "below the shortest step", "1e-12")
    # A tube with no pressure yet idles, but is held to the same limits.
    fmu = tube.instance("idle", recorder)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 1e-10), "samples of end history")
    fmu = tube.instance("idle-long", recorder)
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([tube.vr["length"]], [1e9])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 2e-4), "end history", "tube shorter")


def test_a_new_step_size_is_checked_against_the_tubes_limits_mid_run(slaves, recorder):
    # The tube checks its limits once per step size; a longer step after
    # ordinary ones needs more grid steps than its limit and is refused.
    tube = slaves("tube")
    fmu = initialized_tube(tube, recorder, "mid-run", 0.0)
    t = 0.0
    for _ in range(5):
        fmu.doStep(t, 2e-4)
        t += 2e-4
    refused(fmu, recorder, lambda: fmu.doStep(t, 20.0), "grid steps of the line")


def test_draining_a_tube_below_zero_air_is_an_error(slaves, recorder):
    tube = slaves("tube")
    fmu = tube.instance("drain", recorder)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([tube.vr[n] for n in ["p_a", "mdot_a", "p_b", "mdot_b"]], [4e5, -1.0, 4e5, 0.0])
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        t = 0.0
        for _ in range(100):
            fmu.doStep(t, 2e-4)
            t += 2e-4
    assert "went to" in recorder.errors()[-1], recorder.errors()[-1]


@pytest.mark.parametrize("name", ALL)
def test_a_step_below_a_picosecond_is_refused_and_changes_nothing(name, slaves, recorder):
    slave = slaves(name)
    fmu = slave.instance("absurd", recorder)
    start(fmu)
    outputs = [v.valueReference for v in slave.md.modelVariables if v.causality == "output" and v.type == "Real"]
    before = fmu.getReal(outputs)
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 1e-300), "1e-300", "below the shortest step")
    assert fmu.getReal(outputs) == before


@pytest.mark.parametrize("name", ["tube", "cylinder", "controller"])
def test_a_huge_step_is_refused_not_run(name, slaves, recorder):
    slave = slaves(name)
    fmu = slave.instance("huge", recorder)
    fmu.setupExperiment(startTime=0.0)
    if name == "tube":
        fmu.setReal([slave.vr["p_init"]], [4e5])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    # Each refuses it by its limits: the tube's is a million times its delay.
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 1e300), "times the tube's delay" if name == "tube" else "1e300")


def test_the_controller_refuses_samples_it_cannot_count(slaves, recorder):
    ctrl = slaves("controller")
    fmu = ctrl.instance("fast", recorder)
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([ctrl.vr["sample_time"]], [1e-300])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refused(fmu, recorder, lambda: fmu.doStep(0.0, 2e-4), "samples")
    fmu = ctrl.instance("late", recorder)
    fmu.setupExperiment(startTime=1e300)
    fmu.enterInitializationMode()
    refused(fmu, recorder, lambda: fmu.exitInitializationMode(), "start time")


@pytest.mark.parametrize("name", ALL)
def test_random_and_corrupted_states_are_refused_and_change_nothing(name, slaves, recorder):
    slave = slaves(name)
    fmu = slave.instance("state", recorder)
    start(fmu)
    t = 0.0
    for _ in range(20):
        fmu.doStep(t, 2e-4)
        t += 2e-4
    good = fmu.serializeFMUstate(fmu.getFMUstate())
    outputs = [v.valueReference for v in slave.md.modelVariables if v.causality == "output" and v.type == "Real"]
    before = fmu.getReal(outputs)
    rng = random.Random(7)
    buffers = [bytes(rng.randrange(256) for _ in range(rng.choice([0, 1, 20, 64, 1000]))) for _ in range(80)]
    buffers += [good[:cut] for cut in range(0, len(good), max(1, len(good) // 40))]
    for _ in range(200):
        flipped = bytearray(good)
        flipped[rng.randrange(len(good))] ^= 1 << rng.randrange(8)
        buffers.append(bytes(flipped))
    for data in buffers:
        if data == good:
            continue
        with pytest.raises(FMICallException):
            fmu.deSerializeFMUstate(data)
    assert fmu.getReal(outputs) == before, "a refused state changes nothing"
    # Each refusal was an fmi2Error; a good state brings the instance back.
    fmu.setFMUstate(fmu.deSerializeFMUstate(good))
    fmu.doStep(t, 2e-4)
