#!/usr/bin/env bash
# Device call A of issue 27 (tiled polyhedron narrow phase): the GPU tests (parity f32/f64,
# checkpoints), CPU/GPU compare of the polyhedron scenes and of a contact-dense dodecahedron
# impact, then speed against 188c762 (the same narrow phase as the commit before this one)
# alternating: the contact-dense impact and the lattice beds of `blaze bench`.
set -uo pipefail
tar xJf gpu-pack/bin.txz
here=$(pwd)
for d in /work/main /tmp/gpuwt; do [ -e "$d/scenes" ] || { mkdir -p "$(dirname "$d")"; ln -sfn "$here" "$d"; }; done
exec > >(tee "$OUT/log.txt") 2>&1
M=docs/measurements/2026-12-25-session20
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
t() { echo "== $*"; local s=$1; shift; timeout "$s" "$@" 2>&1 | grep -E "^test |test result|panicked|bitwise" | tail -12; }
t 120 gpu-bin/test-parity --include-ignored --nocapture
t 120 gpu-bin/test-parity-f64 --include-ignored
t 60 gpu-bin/test-checkpoint --include-ignored
echo "== compare"
for s in "two_cube_impact 25000" "cubes_on_rims 3000 --allow-large-dt" "box_deposition_cubes 300 --allow-large-dt" "box_deposition_mixed 300 --allow-large-dt"; do
  set -- $s; timeout 60 gpu-bin/blaze compare scenes/$1.json --steps $2 ${3:-} 2>&1 | tail -1
done
timeout 90 gpu-bin/blaze compare $M/dodecahedra_impact.json --steps 3000 --allow-large-dt 2>&1 | tail -1
BLAZE_FULL_PAIRS=1 timeout 90 gpu-bin/blaze compare $M/dodecahedra_impact.json --steps 1500 --allow-large-dt 2>&1 | tail -1
timeout 90 gpu-bin/blaze-f64 compare $M/dodecahedra_impact.json --steps 1500 --allow-large-dt 2>&1 | tail -1
echo "== speed, alternating old (188c762) and new"
for r in 1 2; do for b in gpu-old/188c762/blaze gpu-bin/blaze; do
  echo "-- $b round $r"
  timeout 60 $b run $M/dodecahedra_impact.json --device cuda --steps 6000 --no-snapshots --allow-large-dt -q --out /tmp/imp_$r --force 2>&1 | head -1
  timeout 60 $b bench --device cuda --shape dodecahedron --sizes 1e5 --steps 50 --repeats 3 --warmup 400 --out /tmp/bd.json 2>&1 | grep -E "^ +100000"
  timeout 60 $b bench --device cuda --shape cube --sizes 1e5 --steps 50 --repeats 3 --warmup 400 --out /tmp/bc.json 2>&1 | grep -E "^ +100000"
done; done
cp /tmp/imp_2/summary.json $OUT/impact_summary.json 2>/dev/null
echo "exit"
