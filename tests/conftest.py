"""Shared fixtures: the built FMUs and an fmpy logger that records messages."""

import ctypes
import pathlib

import pytest
from fmpy import fmi2
from fmpy.logging import addLoggerProxy

REPO = pathlib.Path(__file__).resolve().parent.parent
FMU_DIR = REPO / "fmu"


def fmu_path(name: str, suffix: str = ".fmu") -> pathlib.Path:
    path = FMU_DIR / f"{name}{suffix}"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `bash fmu/build.sh` (tests/run.sh does)")
    return path


def ssp_path(name: str) -> pathlib.Path:
    return fmu_path(name, ".ssp")


# fmpy's logger proxy keeps one global pointer to the last logger given to
# addLoggerProxy, also for its default callbacks: a recorder collected by
# Python would leave it dangling for every later FMU that logs.
_RECORDERS = []


class RecordingLogger:
    """fmi2CallbackFunctions whose logger keeps (instance, status, category, message)."""

    def __init__(self):
        self.messages = []

        def log(env, instance, status, category, message):
            self.messages.append((instance.decode(), status, category.decode(), message.decode()))

        self._log = fmi2.fmi2CallbackLoggerTYPE(log)
        self.callbacks = fmi2.fmi2CallbackFunctions()
        self.callbacks.logger = self._log
        self.callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        self.callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
        # fmpy's C proxy formats the variadic message before it reaches Python.
        addLoggerProxy(ctypes.byref(self.callbacks))
        _RECORDERS.append(self)

    def errors(self):
        return [m for (_, status, _, m) in self.messages if status >= fmi2.fmi2Error]


@pytest.fixture
def recorder():
    return RecordingLogger()
