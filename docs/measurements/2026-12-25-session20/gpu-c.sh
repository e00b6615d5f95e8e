#!/usr/bin/env bash
# Device call C of issue 27, the final tree: GPU tests (parity f32/f64), CPU/GPU compare of
# the polyhedron scenes (mixed spheres and polyhedra included), a register-cap sweep of the
# tiled pair kernel (BLAZE_FORCE_MAXNREG) on the contact-dense impacts, the paper's
# polyhedral deposition (80,000 steps) at the default cap and at the sweep's best, and the
# original Blaze-DEMGPU's deposition in the same call. Everything in $OUT/c.tgz.
set -uo pipefail
tar xJf gpu-pack/bin.txz
here=$(pwd)
for d in /work/main /tmp/gpuwt; do [ -e "$d/scenes" ] || { mkdir -p "$(dirname "$d")"; ln -sfn "$here" "$d"; }; done
R=$(mktemp -d); trap 'tar czf $OUT/c.tgz -C $R .' EXIT
exec > >(tee "$R/log.txt") 2>&1
M=docs/measurements/2026-12-25-session20
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
t() { echo "== $*"; local s=$1; shift; timeout "$s" "$@" 2>&1 | grep -E "^test |test result|panicked" | tail -6; }
t 100 gpu-bin/test-parity --include-ignored
t 100 gpu-bin/test-parity-f64 --include-ignored
echo "== compare"
for s in "scenes/box_deposition_mixed 600 --allow-large-dt" "scenes/two_cube_impact 25000" "$M/cubes_impact 3000 --allow-large-dt" "$M/dodecahedra_impact 3000 --allow-large-dt"; do
  set -- $s; timeout 60 gpu-bin/blaze compare $1.json --steps $2 ${3:-} 2>&1 | tail -1
done
timeout 60 gpu-bin/blaze-f64 compare $M/dodecahedra_impact.json --steps 1500 --allow-large-dt 2>&1 | tail -1
echo "== register caps: 6000 steps of each impact"
best=80; best_t=1e9
for cap in 80 64 96 128 none; do
  for s in cubes_impact dodecahedra_impact; do
    BLAZE_FORCE_MAXNREG=$cap timeout 60 gpu-bin/blaze run $M/$s.json --device cuda --steps 200 --no-snapshots --allow-large-dt -q --out /tmp/w --force >/dev/null 2>&1
    x=$(BLAZE_FORCE_MAXNREG=$cap timeout 60 gpu-bin/blaze run $M/$s.json --device cuda --steps 6000 --no-snapshots --allow-large-dt -q --out /tmp/imp --force 2>&1 | head -1 | grep -o 'in [0-9.]* s' | grep -o '[0-9.]*')
    echo "-- cap $cap $s: $x s"
    [ $s = dodecahedra_impact ] && awk -v a="$x" -v b="$best_t" 'BEGIN{exit !(a<b)}' && { best=$cap; best_t=$x; }
  done
done
echo "best cap on the dodecahedron impact: $best ($best_t s)"
python3 - <<'PY'
import json
s = json.load(open('scenes/box_deposition_polyhedra.json'))
s['output_interval'] = 0.4
json.dump(s, open('/tmp/dep.json', 'w'))
PY
for cap in default $best; do
  [ $cap = 80 ] && continue
  echo "== blaze deposition, 80,000 steps, cap $cap"
  if [ $cap = default ]; then env -u BLAZE_FORCE_MAXNREG timeout 200 gpu-bin/blaze run /tmp/dep.json --device cuda --allow-large-dt --steps 80000 -q --out $R/dep 2>&1 | head -1
  else BLAZE_FORCE_MAXNREG=$cap timeout 200 gpu-bin/blaze run /tmp/dep.json --device cuda --allow-large-dt --steps 80000 -q --no-snapshots --out /tmp/dep_$cap 2>&1 | head -1; fi
done
rm -f $R/dep/snapshots/polyhedra_*.vtp $R/dep/plots/*.png
echo "== original, dodeca_box_8k"
SEED_BUDGET_S=250 OUT=$R/original bash gpu-peer/blaze-original/run.sh dodeca_box_8k 2>&1 | tail -1
grep -v "^#" $R/original/original.log | tail -2
echo "== ncu: the polyhedron kernels at step 3000 of the dodecahedron impact, 188c762 and this build"
for b in gpu-old/188c762/blaze gpu-bin/blaze; do
  tag=$(basename $(dirname $b))
  timeout 100 ncu --clock-control none -k "regex:(screen|pairs|gather)_poly_friction" --launch-skip 9000 --launch-count 3 \
    --section SpeedOfLight --section Occupancy --section LaunchStats --section WarpStateStats \
    $b run $M/dodecahedra_impact.json --device cuda --steps 3010 --no-snapshots --allow-large-dt -q --out /tmp/ncu_run --force > $R/ncu_$tag.txt 2>&1
  echo "-- $tag"; grep -E "^  [a-z_]+_poly_friction|Duration|Registers Per|Achieved Occupancy|Compute \(SM\) Throughput|Memory Throughput|Local|Warp Cycles Per Issued|Theoretical Occupancy" $R/ncu_$tag.txt | head -40
done
