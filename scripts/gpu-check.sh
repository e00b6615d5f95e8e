#!/usr/bin/env bash
# The whole GPU check in one device call: devices, CPU/GPU parity, the paper's box
# deposition on the GPU, and the throughput benchmark. Run from the repository root on
# the GPU machine with the release binary carried along (target/release/blaze).
# Results go to $OUT (or ./gpu-out) and the last lines printed are the summary table.
set -uo pipefail
BLAZE=${BLAZE:-target/release/blaze}
OUT=${OUT:-gpu-out}
SIZES=${SIZES:-1e5,1e6,4e6}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
"$BLAZE" devices
echo "== parity: quick box, CPU vs CUDA"
"$BLAZE" compare scenes/box_deposition_quick.json --steps 2000 | tee "$OUT/parity_quick.txt"
"$BLAZE" compare scenes/box_deposition_polydisperse.json --steps 500 --allow-large-dt | tee "$OUT/parity_poly.txt"
echo "== box deposition (paper benchmark, 32768 spheres, 5 s) on the GPU"
"$BLAZE" run scenes/box_deposition_spheres.json --device cuda --allow-large-dt --out /tmp/box --force --no-snapshots -q \
  && cp /tmp/box/summary.json "$OUT/box_summary.json"
echo "== throughput"
"$BLAZE" bench --device cuda --sizes "$SIZES" --out "$OUT/bench.json"
