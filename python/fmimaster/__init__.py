"""The bundled co-simulation engine from Python: FMI 2.0 Co-Simulation FMUs
and SSP 1.0 systems, and parameter studies, locally or on Dask.

    import fmimaster
    rig = fmimaster.System("fmu/rig.ssp")
    result = rig.run(params={"controller.Kp": 6}, stop_time=3, record=["cylinder.*"])
    result["time"], result["cylinder.x"]           # a numpy structured array
    table = fmimaster.run_study("examples/tube_sweep.toml", jobs=2)   # a pandas DataFrame
"""

import csv
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from . import _fmimaster

__all__ = ["System", "run_study"]


def _text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


class System:
    """A system loaded once (an .ssp, a bare .ssd, or one .fmu); `variant`
    names one of an .ssp's SSDs (its file name without .ssd). Every `run`
    starts it afresh (fmi2Reset)."""

    def __init__(self, path, variant=None):
        self.path = os.fspath(path)
        self._system = _fmimaster.System(self.path, variant)

    def variables(self):
        """Every variable as a dict of name, causality, type, unit and start."""
        keys = ("name", "causality", "type", "unit", "start")
        return [dict(zip(keys, v)) for v in self._system.variables()]

    def run(self, params=None, inputs=None, stop_time=None, step=None, record=None):
        """Simulates and returns a numpy structured array, `time` first, as
        fmpy's simulate_fmu does. `params` maps component.variable to a
        value; `inputs` is a CSV path or a structured array with `time` and
        component.variable fields; `record` takes the CLI's --record globs."""
        params = [(k, _text(v)) for k, v in (params or {}).items()]
        temporary = None
        if inputs is not None and not isinstance(inputs, (str, os.PathLike)):
            with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False, newline="") as f:
                writer = csv.writer(f)
                writer.writerow(inputs.dtype.names)
                writer.writerows(inputs.tolist())
                temporary = inputs = f.name
        try:
            names, data, rows = self._system.run(params, None if inputs is None else os.fspath(inputs),
                                                 stop_time, step, list(record or []))
        finally:
            if temporary:
                os.unlink(temporary)
        values = np.frombuffer(data, dtype="<f8").reshape(rows, len(names))
        result = np.empty(rows, dtype=[(n, "f8") for n in names])
        for k, n in enumerate(names):
            result[n] = values[:, k]
        return result


def _study_text(study):
    """(text, is_json, base folder) of a study path or dict."""
    if isinstance(study, dict):
        return json.dumps(study), True, os.getcwd()
    path = Path(study)
    return path.read_text(), False, str(path.parent.resolve())


def _frame(header, rows):
    import pandas as pd

    table = pd.DataFrame(rows, columns=header)
    for column in header:
        if column in ("status", "error"):
            continue
        numbers = pd.to_numeric(table[column], errors="coerce")
        if numbers.notna().sum() == (table[column] != "").sum():
            table[column] = numbers
    return table


def _batch(text, is_json, base, first, last):
    return _fmimaster.study_rows(text, is_json, base, first, last, 1)


def run_study(study, jobs=None, client=None, batches=None):
    """Runs a study (a TOML path, or a dict of the same schema) and returns
    a pandas DataFrame with the columns of `master study`'s results.csv.

    Without `client`, on `jobs` threads (default: the cores). With a
    dask.distributed Client, in `batches` (default: one per worker) that
    each load the system once; the system's files must be readable by the
    workers at the same path. The table is the same either way."""
    text, is_json, base = _study_text(study)
    if client is None:
        header, rows = _fmimaster.study_rows(text, is_json, base, None, None, jobs or os.cpu_count() or 1)
        return _frame(header, rows)
    count = _fmimaster.study_size(text, is_json, base)
    n = batches or max(1, len(client.scheduler_info().get("workers", {})))
    bounds = [round(k * count / n) for k in range(n + 1)]
    futures = [client.submit(_batch, text, is_json, base, a, b, pure=False)
               for a, b in zip(bounds, bounds[1:]) if b > a]
    header, rows = None, []
    for header, part in client.gather(futures):
        rows.extend(part)
    if header is None:
        header, _ = _fmimaster.study_rows(text, is_json, base, 0, 0, 1)
    return _frame(header, rows)
