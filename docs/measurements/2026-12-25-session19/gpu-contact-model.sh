#!/usr/bin/env bash
# Device call 4: the contact laws split into contact_model/ (PTX register numbering and
# one select changed): parity f32/f64, checkpoints, compare, and the frictional bed
# against 188c762 (short: little device time was left).
set -uo pipefail
tar xJf gpu-pack/bin.txz
here=$(pwd)
for d in /work/main /tmp/gpuwt; do [ -e "$d/scenes" ] || { mkdir -p "$(dirname "$d")"; ln -sfn "$here" "$d"; }; done
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
t() { echo "== $*"; local s=$1; shift; timeout "$s" "$@" 2>&1 | grep -E "^test |test result|panicked" | tail -8; }
t 150 gpu-bin/test-parity --include-ignored
t 120 gpu-bin/test-parity-f64 --include-ignored
t 90 gpu-bin/test-checkpoint --include-ignored
for s in "silo_90 5000" "ball_mill 5000 --allow-large-dt" "box_deposition_cubes 300 --allow-large-dt"; do
  set -- $s; timeout 60 gpu-bin/blaze compare scenes/$1.json --steps $2 ${3:-} 2>&1 | tail -1
done
for r in 1; do for b in gpu-old/188c762/blaze gpu-bin/blaze; do
  echo "-- $b --friction round $r"
  timeout 60 $b bench --device cuda --sizes 4e6 --steps 50 --repeats 5 --out /tmp/bed_$r.json | grep -E "^ +4000000"
done; done
