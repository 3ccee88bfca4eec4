#!/usr/bin/env bash
# The main job: the rig (fmu/rig.ssp: PZ, 0.55 m tubes, 1 Hz sine) in the
# bundled master, 3 s at the SSD's 0.2 ms step, into results/rig.csv and
# results/rig.png.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mkdir -p "$repo/results"
"$repo/target/release/master" run "$repo/fmu/rig.ssp" --output "$repo/results/rig.csv" --plot "$repo/results/rig.png" \
    --plot-vars controller.x_ref,cylinder.x,cylinder.p_a,cylinder.p_b,valve_ext.mdot,valve_ret.mdot
echo "wrote $repo/results/rig.csv and $repo/results/rig.png"
