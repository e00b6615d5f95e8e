#!/usr/bin/env bash
# The whole GPU check in one device call: devices, the test binaries that need a GPU
# (CPU/GPU parity, checkpoint/resume), CPU/GPU comparison on scenes, the paper's box
# deposition on the GPU, and the throughput benchmark.
#
# Here (with Rust):   bash scripts/gpu-check.sh --build   # builds and stages gpu-bin/
# There (the device): bash scripts/gpu-check.sh           # with gpu-bin/ carried along
# Results go to $OUT (or ./gpu-out); the last lines printed are the summary.
set -uo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" = "--build" ]; then
  set -e
  cargo build --release
  rm -rf gpu-bin && mkdir -p gpu-bin
  cp "${CARGO_TARGET_DIR:-target}/release/blaze" gpu-bin/
  for t in parity checkpoint; do
    exe=$(cargo test --release --test "$t" --no-run --message-format=json 2>/dev/null \
      | python3 -c 'import sys,json
for l in sys.stdin:
    m=json.loads(l)
    if m.get("reason")=="compiler-artifact" and m.get("executable"): print(m["executable"])' | tail -1)
    cp "$exe" "gpu-bin/test-$t"
  done
  strip gpu-bin/*
  grep -qx '/gpu-bin/' .git/info/exclude 2>/dev/null || echo '/gpu-bin/' >> .git/info/exclude
  ls -la gpu-bin
  exit 0
fi
BLAZE=${BLAZE:-gpu-bin/blaze}
OUT=${OUT:-gpu-out}
SIZES=${SIZES:-1e5,1e6,4e6}
mkdir -p "$OUT"
# The test binaries look for the repository where they were built.
here=$(pwd)
for d in /work/main /tmp/gpuwt; do
  if [ ! -e "$d/scenes" ]; then mkdir -p "$(dirname "$d")" && ln -sfn "$here" "$d"; fi
done
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
"$BLAZE" devices
echo "== tests that need a GPU"
gpu-bin/test-parity --nocapture 2>&1 | tee "$OUT/test_parity.txt"
gpu-bin/test-checkpoint --nocapture 2>&1 | tee "$OUT/test_checkpoint.txt"
echo "== CPU vs CUDA on scenes"
"$BLAZE" compare scenes/box_deposition_quick.json --steps 2000 | tee "$OUT/parity_quick.txt"
"$BLAZE" compare scenes/box_deposition_polydisperse.json --steps 500 --allow-large-dt | tee "$OUT/parity_poly.txt"
echo "== CPU vs CUDA on polyhedral scenes"
"$BLAZE" compare scenes/two_cube_impact.json --steps 25000 | tail -1 | tee "$OUT/parity_two_cubes.txt"
for s in box_deposition_cubes box_deposition_polyhedra box_deposition_mixed; do
  "$BLAZE" compare scenes/$s.json --steps 300 --allow-large-dt | tail -1 | tee "$OUT/parity_$s.txt"
done
echo "== box deposition (paper benchmark, 32768 spheres, 5 s) on the GPU"
"$BLAZE" run scenes/box_deposition_spheres.json --device cuda --allow-large-dt --out /tmp/box --force --no-snapshots -q \
  && cp /tmp/box/summary.json "$OUT/box_summary.json"
echo "== validation on the GPU"
"$BLAZE" validate --device cuda --out "$OUT" | tail -4
echo "== throughput"
"$BLAZE" bench --device cuda --sizes "$SIZES" --out "$OUT/bench.json"
echo "== polyhedron throughput"
for sh in cube dodecahedron; do
  "$BLAZE" bench --device cuda --shape $sh --sizes "${POLY_SIZES:-1e5,1e6}" --steps 50 --out "$OUT/bench_$sh.json"
done
echo "== polyhedral deposition (paper benchmark, 8192 dodecahedra, 1 s) on the GPU"
"$BLAZE" run scenes/box_deposition_polyhedra.json --device cuda --allow-large-dt --out /tmp/poly --force --no-snapshots -q \
  && cp /tmp/poly/summary.json "$OUT/poly_summary.json"
echo "== stability stress tests on the GPU"
"$BLAZE" stress --device cuda --full --out "$OUT" | tail -3
echo "== work-precision sweep on the GPU"
"$BLAZE" bench accuracy --device cuda --out "$OUT" | tail -6
