#!/usr/bin/env bash
# Creates pinned Python environments. With no arguments, the ones the tests
# and examples use:
#   .venv            fmpy 0.3.32 and the test tools (tests/requirements.txt);
#   .venv-container  fmpy 0.3.27, whose C FMUContainer builds an FMU that
#                    nobody here wrote (tests/requirements-container.txt).
# Otherwise pairs of VENV REQUIREMENTS, both relative to the repository.
# Does nothing for an environment that is current.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

setup() {
    local venv="$repo/$1" requirements="$repo/$2"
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

if [ $# -eq 0 ]; then
    set -- .venv tests/requirements.txt .venv-container tests/requirements-container.txt
fi
while [ $# -ge 2 ]; do
    setup "$1" "$2"
    shift 2
done
