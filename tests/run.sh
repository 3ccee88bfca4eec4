#!/usr/bin/env bash
# The test command: builds what the tests use (the FMUs included), then runs
# clippy (warnings are errors), the Rust and the Python tests, and fails if
# any fails.
set -uo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
bash tests/venv.sh || exit 1
bash fmu/build.sh || exit 1
# The Python package (python/, outside the Cargo workspace), built in place
# with the pinned maturin.
PATH="$repo/.venv/bin:$PATH" .venv/bin/pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps ./python || exit 1

cargo clippy --workspace --all-targets --quiet -- -D warnings &&
    cargo clippy --manifest-path python/Cargo.toml --quiet -- -D warnings
clippy=$?

cargo test --release --workspace
rust=$?

.venv/bin/python -m pytest tests
python=$?
if [ "$python" -eq 5 ]; then
    echo "pytest collected no tests: tests/ is broken" >&2
fi

if [ "$clippy" -ne 0 ] || [ "$rust" -ne 0 ] || [ "$python" -ne 0 ]; then
    echo "FAILED: clippy exit $clippy, cargo test exit $rust, pytest exit $python" >&2
    exit 1
fi
echo "all Rust and Python tests passed"
