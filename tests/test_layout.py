"""The code's shape, checked: no two source files of a crate import each
other, every `unsafe` block or impl says why it is sound, and the engine
knows no rig."""

import pathlib
import re
import subprocess

from conftest import REPO

CRATE_DIRS = [p.parent for p in REPO.glob("crates/*/Cargo.toml")] + [p.parent for p in REPO.glob("fmu/*/Cargo.toml")] + \
    [p.parent for p in REPO.glob("tests/fmus/*/Cargo.toml")]


def modules(src: pathlib.Path):
    """Each source file of a crate by its module path (lib.rs/main.rs are the root)."""
    found = {}
    for path in src.rglob("*.rs"):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] in ("lib", "main", "mod"):
            parts = parts[:-1]
        if parts and parts[0] == "bin":
            continue
        found["::".join(parts)] = path
    return found


def test_no_two_source_files_import_each_other():
    for crate in CRATE_DIRS:
        mods = modules(crate / "src")
        imports = {}
        for name, path in mods.items():
            text = path.read_text()
            used = set()
            for m in re.finditer(r"\bcrate::([a-z_][a-z0-9_]*(?:::[a-z_][a-z0-9_]*)*)", text):
                segments = m.group(1).split("::")
                for k in range(len(segments), 0, -1):
                    candidate = "::".join(segments[:k])
                    if candidate in mods and candidate != name:
                        used.add(candidate)
                        break
            imports[name] = used
        for a, used in imports.items():
            for b in used:
                assert a not in imports.get(b, set()), f"{crate.name}: {a} and {b} import each other"


def test_every_unsafe_block_says_why_it_is_sound():
    missing = []
    for path in REPO.glob("**/*.rs"):
        if "target" in path.parts or ".venv" in path.parts[0]:
            continue
        lines = path.read_text().splitlines()
        for k, line in enumerate(lines):
            code = line.split("//")[0]
            if re.search(r"\bunsafe\s*(\{|impl\b)", code):
                # The comment block right above (or the line itself) must say SAFETY.
                start = k
                while start > 0 and lines[start - 1].strip().startswith(("//", "#[")):
                    start -= 1
                window = "\n".join(lines[max(0, start - 1):k + 1])
                if "SAFETY" not in window:
                    missing.append(f"{path.relative_to(REPO)}:{k + 1}")
    assert not missing, "unsafe without a SAFETY comment: " + ", ".join(missing)


def test_the_engine_depends_on_no_component_or_rig_crate_and_names_no_rig_variable():
    tree = subprocess.run(["cargo", "tree", "-p", "master", "--edges", "normal", "--prefix", "none"], cwd=REPO,
                          capture_output=True, text=True, check=True).stdout
    crates = {line.split()[0] for line in tree.splitlines() if line.strip()}
    assert not crates & {"air", "valve", "tube", "cylinder", "controller", "rig"}, crates
    source = "\n".join(p.read_text() for p in (REPO / "crates" / "master" / "src").rglob("*.rs"))
    for word in ["valve_ext", "cylinder", "rig-long", "0.55"]:
        assert word not in source, word
