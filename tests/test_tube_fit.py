"""The tube's friction poles are what the shipped placement script finds."""

import re
import subprocess
import sys

from conftest import REPO


def test_the_tabulated_friction_poles_are_the_placement_scripts():
    script = REPO / "crates/tube/tools/place_friction_poles.py"
    printed = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, check=True).stdout
    source = (REPO / "crates/tube/src/womersley.rs").read_text()
    declaration = re.compile(r"pub const FRICTION_POLES: \[f64; \d+\] = \[[^\]]*\];")
    found = declaration.search(printed)
    assert found, printed
    assert found.group(0) in source, f"the script prints {found.group(0)}"
    worst = float(re.search(r"worst relative error (\S+)", printed).group(1))
    assert worst < 7e-4
