"""Runs the rig (six instances, the SSD's connections and parameter
bindings) in CoFmuPy's Jacobi master, for bench/rig_bench.py. Run with the
CoFmuPy venv's Python:

    cofmupy_rig.py FMU_DIR STOP STEP OUT_CSV

CoFmuPy records every output at every step; OUT_CSV gets time and the
piston position."""

import json
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from cofmupy import Coordinator

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from rig_table import COMPONENTS, CONNECTIONS  # noqa: E402

fmu_dir, stop, step, out = Path(sys.argv[1]).resolve(), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
ssd = ET.parse(Path(__file__).resolve().parent.parent / "xml" / "rig.ssd").getroot()
bindings = {c.get("name"): {p.get("name"): float(p[0].get("value")) for p in c.iterfind(".//ssv:Parameter", ns)}
            for c in ssd.iterfind(".//ssd:Component", ns)}
config = {
    "root": str(fmu_dir),
    "cosim_method": "jacobi",
    "fmus": [{"id": name, "path": str(fmu_dir / f"{fmu}.fmu"), "initialization": bindings.get(name, {})}
             for name, fmu in COMPONENTS],
    "connections": [{"source": {"id": a, "variable": av, "type": "fmu"}, "target": [{"id": b, "variable": bv, "type": "fmu"}]}
                    for a, av, b, bv in CONNECTIONS],
}
with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
    json.dump(config, f)
coordinator = Coordinator()
coordinator.start(conf_path=f.name)
coordinator.run_simulation(step_size=step, end_time=stop - 0.5 * step)
results = coordinator.get_results()
with open(out, "w") as f:
    f.write("time,cylinder.x\n")
    for t, x in zip(results["time"], results[("cylinder", "x")]):
        f.write(f"{t!r},{x!r}\n")
