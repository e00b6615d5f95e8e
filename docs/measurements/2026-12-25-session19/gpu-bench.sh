#!/usr/bin/env bash
# Device call 2 of issue 29's check: this commit against 188c762 (before the move), in
# the same call, alternating: the settled frictional and frictionless sphere beds at 4e6,
# the polyhedron beds (cubes, dodecahedra, 1e5), and the paper's 32k box run whole
# (5 s, no snapshots). Everything under $OUT/r.tgz.
set -uo pipefail
tar xJf gpu-pack/bin.txz
here=$(pwd)
for d in /work/main /tmp/gpuwt; do [ -e "$d/scenes" ] || { mkdir -p "$(dirname "$d")"; ln -sfn "$here" "$d"; }; done
R=$(mktemp -d); trap 'tar czf $OUT/r.tgz -C $R .' EXIT
exec > >(tee "$R/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
BINS=${BINS:-gpu-old/188c762/blaze gpu-bin/blaze}
for r in 1 2; do for b in $BINS; do for fl in "" --frictionless; do
  echo "-- $b ${fl:---friction} round $r"
  timeout 60 $b bench --device cuda $fl --sizes 4e6 --steps 50 --repeats 5 --out $R/bed_$(basename $(dirname $b))${fl}_$r.json | grep -E "^ +4000000"
done; done; done
for r in 1 2; do for b in $BINS; do for shape in cube dodecahedron; do
  echo "-- $b $shape 1e5 round $r"
  timeout 60 $b bench --device cuda --shape $shape --sizes 1e5 --steps 50 --repeats 3 --warmup 400 --out $R/poly_$(basename $(dirname $b))_${shape}_$r.json | grep -E "^ +1000"
done; done; done
for r in 1 2; do for b in $BINS; do
  echo "-- $b box_deposition_spheres (32768, 5 s) round $r"
  timeout 60 $b run scenes/box_deposition_spheres.json --device cuda --allow-large-dt --no-snapshots --quiet --out $R/box_$(basename $(dirname $b))_$r --force 2>&1 | grep -E "particles,"
done; done
echo "== validate on the GPU, 188c762 and this commit (the e = 0 case)"
for b in $BINS; do timeout 90 $b validate --device cuda --out $R/val_$(basename $(dirname $b)) | tail -1; grep -o '"name": "chung_ooi_test3_alumina_e0.0_restitution"[^}]*' $R/val_$(basename $(dirname $b))/validation.json; done
echo "== device memory: a cap below the GPU arrays of the 32k box (issue 28)"
BLAZE_MEMORY_AVAILABLE=12M timeout 60 gpu-bin/blaze run scenes/box_deposition_spheres.json --device cuda --allow-large-dt --steps 10 --out $R/mem 2>&1 | tail -2
