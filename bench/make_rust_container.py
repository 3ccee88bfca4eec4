"""Builds the rig (six instances, the SSD's connections) with fmpy 0.3.32's
Rust container FMU (fmpy.container_fmu), for bench/rig_bench.py. Run with
the test venv's Python:

    make_rust_container.py FMU_DIR OUTPUT_FMU STEP [parallel] [--fix-types]

fmpy writes each connection's type as the FMI 2 name ("Real"), which its
own runtime does not accept; with --fix-types the container.json is
rewritten with "Float64", the name the runtime reads (as fmpy already does
for the exposed variables)."""

import json
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from rig_table import COMPONENTS, CONNECTIONS, EXPOSED  # noqa: E402

fmu_dir, output, step = Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3])
parallel = "parallel" in sys.argv[4:]
fix_types = "--fix-types" in sys.argv[4:]
work = Path(tempfile.mkdtemp(prefix="rust-container-"))
components, descriptions = {}, {}
for name, fmu in COMPONENTS:
    # One file per instance: the container unpacks each under its file stem.
    path = work / f"{name}.fmu"
    shutil.copy(fmu_dir / f"{fmu}.fmu", path)
    descriptions[name] = read_model_description(path)
    components[name] = Component(name=name, filename=path, modelDescription=descriptions[name])


def variable(component, name):
    return next(v for v in descriptions[component].modelVariables if v.name == name)


exposed = [ModelVariable(name=f"{c}_{v}", type="Real", causality="output", variability="continuous") for c, v in EXPOSED]
description = ModelDescription(
    fmiVersion="2.0", modelName="rig", instantiationToken="{6b1ff2c6-rig-rust-container}",
    defaultExperiment=DefaultExperiment(startTime="0", stopTime="10", stepSize=str(step)),
    coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=step), modelVariables=exposed)
configuration = Configuration(
    parallelDoStep=parallel,
    modelDescription=description,
    components=list(components.values()),
    connections=[Connection(components[a], [variable(a, av)], components[b], [variable(b, bv)]) for a, av, b, bv in CONNECTIONS],
    variableMappings={v: [(components[c], variable(c, n))] for v, (c, n) in zip(exposed, EXPOSED)},
)
unzipdir = work / "unzipped"
unzipdir.mkdir()
create_container_fmu(configuration, unzipdir, output)
if fix_types:
    with zipfile.ZipFile(output) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    config = json.loads(entries["resources/container.json"])
    for c in config["connections"]:
        c["variableType"] = {"Real": "Float64", "Integer": "Int32"}.get(c["variableType"], c["variableType"])
    entries["resources/container.json"] = json.dumps(config, indent=4).encode()
    with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in entries.items():
            z.writestr(n, data)
print(output)
