#!/usr/bin/env bash
# Device call 1 of issue 29's check: the GPU tests (CPU/GPU parity f32 and f64, checkpoints,
# mesh grids, a decomposition on one GPU), CPU/GPU compare of the shipped scenes, blaze
# validate on the GPU, and the GPU memory check of issue 28. Everything under $OUT/r.tgz.
set -uo pipefail
tar xJf gpu-pack/bin.txz
here=$(pwd)
for d in /work/main /tmp/gpuwt; do [ -e "$d/scenes" ] || { mkdir -p "$(dirname "$d")"; ln -sfn "$here" "$d"; }; done
R=$(mktemp -d); trap 'tar czf $OUT/r.tgz -C $R .' EXIT
exec > >(tee "$R/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
t() { echo "== $*"; local s=$1; shift; timeout "$s" "$@" 2>&1 | grep -E "^test |test result|panicked|bitwise" | tail -12; }
t 150 gpu-bin/test-parity --include-ignored --nocapture
t 120 gpu-bin/test-parity-f64 --include-ignored
t 90 gpu-bin/test-checkpoint --include-ignored
t 90 gpu-bin/test-mesh_grid --include-ignored cpu_and_gpu
t 90 gpu-bin/test-decomposition --include-ignored on_a_gpu
echo "== validate on the GPU"; timeout 90 gpu-bin/blaze validate --device cuda --out $R/val | tail -2
echo "== compare"
for s in "silo_90 5000" "ball_mill 5000 --allow-large-dt" "box_deposition_quick 2000" "box_deposition_cubes 300 --allow-large-dt" "box_deposition_mixed 300 --allow-large-dt" "two_cube_impact 25000" "cubes_on_rims 3000" "hopper_discharge 3000" "pour_into_box 3000"; do
  set -- $s; timeout 60 gpu-bin/blaze compare scenes/$1.json --steps $2 ${3:-} 2>&1 | tail -1
done
echo "== device memory: a cap below the GPU arrays of the 32k box (issue 28)"
BLAZE_MEMORY_AVAILABLE=12M timeout 60 gpu-bin/blaze run scenes/box_deposition_spheres.json --device cuda --steps 10 --out $R/mem 2>&1 | tail -2
echo "exit $?"
