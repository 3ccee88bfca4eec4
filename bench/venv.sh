#!/usr/bin/env bash
# The pinned environments of the benchmark's peer tools, made on first use
# (nothing for one that is current): the tests' (.venv, .venv-container with
# fmpy 0.3.27's C FMUContainer), then
#   .venv-bench-fmt      fmu-manipulation-toolbox 2.0;
#   .venv-bench-cofmupy  CoFmuPy 1.0.0 and its fmpy 0.3.20 (about 1 GB).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$repo/tests/venv.sh"
bash "$repo/tests/venv.sh" .venv-bench-fmt bench/requirements-fmt.txt .venv-bench-cofmupy bench/requirements-cofmupy.txt
