#!/usr/bin/env bash
# voltrace `path` against Mitsuba 3 `volpath` on the benchmark scene, same size and
# samples per pixel, one after the other on this machine. Needs `pip install mitsuba
# numpy` (PYTHON names the interpreter) and ../shared/bench. VARIANTS lists the Mitsuba
# variants to run (default scalar_rgb; llvm_ad_rgb needs libLLVM >= 16 and
# DRJIT_LIBLLVM_PATH, see bench/mitsuba_bench.py). Usage:
#   bench/compare_mitsuba.sh [SPP] [SIZE]
set -euo pipefail
cd "$(dirname "$0")/.."
SPP=${1:-64}
SIZE=${2:-256}
PYTHON=${PYTHON:-python3}
VARIANTS=${VARIANTS:-scalar_rgb}
OUT=${OUT:-target/mitsuba-compare}
mkdir -p "$OUT"
cargo build --release -q
V=target/release/voltrace
for case in ss ms; do
    if [ "$case" = ss ]; then depth=1; else depth=-1; fi
    scene=scenes/bench/bench_ms.toml
    # The SS case: albedo 0.9, one scattering event (Mitsuba max_depth 2).
    if [ "$case" = ss ]; then
        sed -e 's/^albedo = 0.99$/albedo = 0.9/' scenes/bench/bench_ms.toml > "$OUT/bench_ss_path.toml"
        sed -i 's|file = "../../../shared/bench/|file = "'"$PWD"'/../shared/bench/|' "$OUT/bench_ss_path.toml"
        scene="$OUT/bench_ss_path.toml"
    fi
    start=$(date +%s.%N)
    $V render "$scene" -o "$OUT/vt_$case.exr" --integrator path --max-depth $depth --spp "$SPP" --width "$SIZE" --height "$SIZE" -q --no-png
    end=$(date +%s.%N)
    echo "voltrace path $case ${SIZE}x${SIZE} $SPP spp: $(echo "$end - $start" | bc) s (including scene load)"
    for variant in $VARIANTS; do
        "$PYTHON" bench/mitsuba_bench.py --case "$case" --spp "$SPP" --size "$SIZE" --variant "$variant" -o "$OUT/mi_${variant}_$case.exr"
        $V compare "$OUT/mi_${variant}_$case.exr" "$OUT/vt_$case.exr" | sed -n '1,2p;4p'
    done
done
