#!/usr/bin/env bash
# Device call B of issue 27: a tile of lanes against a thread per pair (BLAZE_POLY_LANES;
# the same bits) and against 188c762 on contact-dense impacts of cubes and dodecahedra and
# on the lattice beds; CPU/GPU parity of the cube impact; then the paper's polyhedral
# deposition (8,192 dodecahedra, dt 1e-5 s, 80,000 steps = 0.8 s) with this build and the
# original Blaze-DEMGPU on the same card (gpu-peer/, a copy of ../shared/peers/blaze-original).
# Snapshots at 0, 0.4 and 0.8 s for the packing fraction; the time series has the contacts.
set -uo pipefail
tar xJf gpu-pack/bin.txz
R=$(mktemp -d); trap 'tar czf $OUT/b.tgz -C $R .' EXIT
exec > >(tee "$R/log.txt") 2>&1
M=docs/measurements/2026-12-25-session20
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
for s in cubes_impact dodecahedra_impact; do
  timeout 60 gpu-bin/blaze compare $M/$s.json --steps 3000 --allow-large-dt 2>&1 | tail -1
done
timeout 60 gpu-bin/blaze-f64 compare $M/cubes_impact.json --steps 1500 --allow-large-dt 2>&1 | tail -1
BLAZE_POLY_LANES=thread timeout 60 gpu-bin/blaze compare $M/dodecahedra_impact.json --steps 1500 --allow-large-dt 2>&1 | tail -1
echo "== lanes: 6000 steps of each impact, then the lattice beds (1e5)"
for r in 1 2; do for v in old tile thread; do
  b=gpu-bin/blaze; [ $v = old ] && b=gpu-old/188c762/blaze
  for s in cubes_impact dodecahedra_impact; do
    echo "-- $v $s round $r: $(BLAZE_POLY_LANES=${v/old/tile} timeout 60 $b run $M/$s.json --device cuda --steps 6000 --no-snapshots --allow-large-dt -q --out /tmp/imp --force 2>&1 | head -1 | grep -o 'in [0-9.]* s')"
  done
  [ $r = 1 ] && for sh in cube dodecahedron; do
    echo "-- $v $sh lattice: $(BLAZE_POLY_LANES=${v/old/tile} timeout 60 $b bench --device cuda --shape $sh --sizes 1e5 --steps 50 --repeats 3 --warmup 400 --out /tmp/bd.json 2>&1 | grep -E '^ +100000')"
  done
done; done
python3 - <<'PY'
import json
s = json.load(open('scenes/box_deposition_polyhedra.json'))
s['output_interval'] = 0.4
json.dump(s, open('/tmp/dep.json', 'w'))
PY
echo "== blaze, 80,000 steps"
timeout 280 gpu-bin/blaze run /tmp/dep.json --device cuda --allow-large-dt --steps 80000 -q --out $R/dep 2>&1 | tail -3
rm -f $R/dep/snapshots/polyhedra_*.vtp $R/dep/plots/*.png
echo "== original, dodeca_box_8k"
SEED_BUDGET_S=290 OUT=$R/original bash gpu-peer/blaze-original/run.sh dodeca_box_8k 2>&1 | tail -3
grep -v "^#" $R/original/original.log | tail -3
