#!/usr/bin/env bash
# One device call for issue 26: GPU tests (parity f32/f64, checkpoint), CPU/GPU compare of
# scenes, blaze validate on the GPU, and the settled beds alternating with the previous
# commit (and a variant). Everything under $OUT/r, packed into one file.
set -uo pipefail
tar xJf gpu-pack/bin.txz
here=$(pwd)
for d in /work/main /tmp/gpuwt; do [ -e "$d/scenes" ] || { mkdir -p "$(dirname "$d")"; ln -sfn "$here" "$d"; }; done
R=$(mktemp -d); trap 'tar czf $OUT/r.tgz -C $R .' EXIT
exec > >(tee "$R/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
echo "== parity f32"; timeout 150 gpu-bin/test-parity 2>&1 | grep -E "^test |test result"
echo "== parity f64"; timeout 120 gpu-bin/test-parity-f64 2>&1 | grep -E "^test |test result"
echo "== checkpoint"; timeout 90 gpu-bin/test-checkpoint --nocapture 2>&1 | grep -vE "^ +[0-9]+: |^ +at " | tail -30
echo "== validate on the GPU"; timeout 90 gpu-bin/blaze validate --device cuda --out $R/val | tail -2
echo "== validate f64 on the GPU"; timeout 90 gpu-bin/blaze-f64 validate --device cuda --out $R/val64 | tail -2
echo "== compare"
for s in "silo_90 5000" "ball_mill 5000 --allow-large-dt" "box_deposition_quick 2000" "box_deposition_cubes 300 --allow-large-dt" "box_deposition_mixed 300 --allow-large-dt" "two_cube_impact 25000" "cubes_on_rims 3000" "hopper_discharge 3000"; do
  set -- $s; timeout 60 gpu-bin/blaze compare scenes/$1.json --steps $2 ${3:-} 2>&1 | tail -1
done
echo "== settled beds, alternating"
for r in 1 2 3; do for b in ${BINS:-gpu-old/61df7ff/blaze gpu-bin/blaze gpu-old/varB/blaze}; do for fl in "" --frictionless; do
  echo "-- $b ${fl:---friction} round $r"
  timeout 60 $b bench --device cuda $fl --sizes 4e6 --steps 50 --repeats 5 --out $R/bed_$(basename $(dirname $b))${fl}_$r.json | grep -E "^ +4000000"
done; done; done
