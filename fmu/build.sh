#!/usr/bin/env bash
# Builds every crate in release mode, packs each FMU crate under fmu/ into
# fmu/<name>.fmu, the test FMUs into target/test-fmus/, and the rig's two
# variants into fmu/rig.ssp and fmu/rig-long.ssp, and each of those as one
# FMU, fmu/rig.fmu and fmu/rig-long.fmu (`master pack`).
# With --update-xml, also rewrites the reviewed copies in xml/ (review the diff).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
update=()
xml_out="$repo/target/ssd"
if [ "${1:-}" = "--update-xml" ]; then
    update=(--update-xml "$repo/xml")
    xml_out="$repo/xml"
fi
cargo build --release --workspace
release="$repo/target/release"
libraries=()
for crate in fmu/*/; do
    name="$(basename "$crate")"
    [ "$name" = packager ] && continue
    libraries+=("$release/lib${name}_fmu.so")
done
"$release/package-fmus" --out "$repo/fmu" "${update[@]}" "${libraries[@]}"
"$release/package-fmus" --out "$repo/target/test-fmus" "$release"/libtest_*_fmu.so
mkdir -p "$xml_out"
"$release/rig" ssd --out "$xml_out"
for variant in rig rig-long; do
    "$release/package-fmus" ssp "$xml_out/$variant.ssd" --fmus "$repo/fmu" --out "$repo/fmu/$variant.ssp"
    # The whole rig as one FMU, packed by the bundled master.
    "$release/master" pack "$repo/fmu/$variant.ssp" --out "$repo/fmu/$variant.fmu"
done
