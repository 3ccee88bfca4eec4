"""The README's recipes, run as written: every Python block, and the
study file block (the benchmark and the two top-level commands aside)."""

import csv
import re
import subprocess
import sys

import pytest

from conftest import REPO

MASTER = REPO / "target" / "release" / "master"


def blocks(language):
    text = (REPO / "README.md").read_text()
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.S | re.M)


@pytest.mark.parametrize("code", blocks("python"), ids=lambda c: c.splitlines()[1][:40])
def test_every_python_block_runs(code):
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr


def test_the_study_file_block_runs(tmp_path):
    (study,) = blocks("toml")
    folder = tmp_path / "examples"
    folder.mkdir()
    (tmp_path / "fmu").symlink_to(REPO / "fmu")
    (folder / "study.toml").write_text(study)
    done = subprocess.run([str(MASTER), "study", str(folder / "study.toml"), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "out" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 9 and all(r["status"] == "ok" for r in rows)


def test_there_are_recipes_to_run():
    assert len(blocks("python")) >= 3 and len(blocks("toml")) == 1
