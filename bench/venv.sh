#!/usr/bin/env bash
# The pinned environments of the benchmark's peer tools, made on first use
# (nothing for one that is current):
#   .venv-container      fmpy 0.3.27's C FMUContainer (tests/venv.sh);
#   .venv-bench-fmt      fmu-manipulation-toolbox 2.0 (bench/requirements-fmt.txt);
#   .venv-bench-cofmupy  CoFmuPy 1.0.0 and its fmpy 0.3.20 (bench/requirements-cofmupy.txt).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$repo/tests/venv.sh"

setup() {
    local venv="$repo/$1" requirements="$repo/bench/$2"
    local stamp="$venv/.requirements.sha256"
    local wanted
    wanted="$(sha256sum "$requirements" | cut -d' ' -f1)"
    if [ -x "$venv/bin/python" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$wanted" ]; then
        return 0
    fi
    echo "setting up $venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$requirements"
    echo "$wanted" > "$stamp"
}

setup .venv-bench-fmt requirements-fmt.txt
setup .venv-bench-cofmupy requirements-cofmupy.txt
