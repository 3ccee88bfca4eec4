"""Builds the rig (six instances, the SSD's connections and parameter
bindings) as one FMU with fmu-manipulation-toolbox's FMUContainer, for
bench/rig_bench.py. Run with the bench venv's Python:

    make_fmt_container.py FMU_DIR OUT_DIR STEP [mt]

writes OUT_DIR/rig-fmt.fmu (or rig-fmt-mt.fmu, multi-threaded)."""

import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from rig_table import COMPONENTS, CONNECTIONS, EXPOSED  # noqa: E402

fmu_dir, out_dir, step = Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3])
mt = len(sys.argv) > 4 and sys.argv[4] == "mt"
name = "rig-fmt-mt" if mt else "rig-fmt"
out_dir.mkdir(parents=True, exist_ok=True)
# One file per instance: the container names embedded FMUs by file.
for instance, fmu in COMPONENTS:
    shutil.copy(fmu_dir / f"{fmu}.fmu", out_dir / f"{instance}.fmu")

ssd = ET.parse(Path(__file__).resolve().parent.parent / "xml" / "rig.ssd").getroot()
ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
start = []
for component in ssd.iterfind(".//ssd:Component", ns):
    for parameter in component.iterfind(".//ssv:Parameter", ns):
        for value in parameter:
            start.append([f"{component.get('name')}.fmu", parameter.get("name"), value.get("value")])

description = {
    "name": f"{name}.fmu",
    "mt": mt,
    "step_size": step,
    "auto_link": False, "auto_input": False, "auto_output": False, "auto_parameter": False, "auto_local": False,
    "fmu": [f"{instance}.fmu" for instance, _ in COMPONENTS],
    "link": [[f"{a}.fmu", ac, f"{b}.fmu", bc] for a, ac, b, bc in CONNECTIONS],
    # Named component_variable: the container keeps "component.variable" for its own locals.
    "output": [[f"{c}.fmu", v, f"{c}_{v}"] for c, v in EXPOSED],
    "start": start,
}
(out_dir / f"{name}.json").write_text(json.dumps(description, indent=1))
fmucontainer = Path(sys.executable).parent / "fmucontainer"
subprocess.run([str(fmucontainer), "-container", f"{name}.json", "-fmu-directory", str(out_dir)], check=True,
               capture_output=True)
print(out_dir / f"{name}.fmu")
