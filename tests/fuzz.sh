#!/usr/bin/env bash
# Longer fuzzing campaigns of the parsers, the unpacker and FMU-state
# reading than CI's bounded runs: PROPTEST_CASES cases each (default 100000).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
export PROPTEST_CASES="${PROPTEST_CASES:-100000}"
cargo test --release -p master --test fuzz
cargo test --release -p fmi2-export --lib properties
