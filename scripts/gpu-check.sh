#!/usr/bin/env bash
# The whole GPU check in one device call: devices, the test binaries that need a GPU
# (CPU/GPU parity, checkpoint/resume), CPU/GPU comparison on scenes, the paper's box
# deposition on the GPU, and the throughput benchmark.
#
# Here (with Rust):   bash scripts/gpu-check.sh --build   # builds and stages gpu-bin/
#                     bash scripts/gpu-check.sh --old REV # REV's blaze in gpu-old/REV/
#                     bash scripts/gpu-check.sh --pack    # both in gpu-pack/bin.txz, to carry
# There (the device): bash scripts/gpu-check.sh           # with gpu-bin/ carried along
# Results go to a folder packed into $OUT/gpu-check.tgz (the device returns at most 8
# files), with the whole log beside it as $OUT/gpu-check.log. Each part has its own time
# limit, so one slow part cannot cost the results of the others; STAGES picks parts
# (default: all of tests,f64,parity,spheres,poly,process,stress,accuracy; `profile` adds
# Nsight Compute reports of the force kernels (PROFILE picks them), `tune` the register-
# cap and vertex-count sweeps, `quick` a short check of a change (GPU tests, object and
# polyhedron scenes, throughput), `vertices` the vertex-count sweep alone (also part of
# `tune`), `half` the pair evaluation modes, `small` where a small scene's step goes,
# `skip` the frictionless bed through the specialised and the general kernels, `capacity`
# the settled bed at 1.5e8 spheres with the card's memory in use sampled beside it,
# `rebuild` the phases of a neighbour-list rebuild, each synchronised, `polyab` the
# polyhedron beds alternating with OLD, `sphereab` the sphere beds (frictional and
# frictionless) alternating with OLD, `traffic` bytes per particle-step: the count
# against the stage times and against ncu's DRAM bytes). The f64 part runs the double-precision build
# (gpu-bin/blaze-f64, gpu-bin/test-parity-f64). With OLD=path/to/older/blaze, the process
# part also runs the silo and the mill with that binary, for a before/after on the same
# card. OLD may name several binaries, space-separated, each in its own folder (results
# are named by the folder): quick, polyab and process run each of them.
set -uo pipefail
cd "$(dirname "$0")/.."
# untracked DIR: keep the staging folder DIR out of git's view (this clone only).
untracked() { grep -qx "/$1/" .git/info/exclude 2>/dev/null || echo "/$1/" >> .git/info/exclude; }
if [ "${1:-}" = "--build" ]; then
  set -e
  cargo build --release
  rm -rf gpu-bin && mkdir -p gpu-bin
  cp "${CARGO_TARGET_DIR:-target}/release/blaze" gpu-bin/
  # test_exe NAME CARGO_ARGS...: the path of an integration test binary.
  test_exe() {
    local t=$1; shift
    cargo test --release --test "$t" --no-run --message-format=json "$@" 2>/dev/null | python3 -c 'import sys,json
for l in sys.stdin:
    m=json.loads(l)
    if m.get("reason")=="compiler-artifact" and m.get("executable"): print(m["executable"])' | tail -1
  }
  for t in parity checkpoint mesh_grid decomposition; do
    cp "$(test_exe $t)" "gpu-bin/test-$t"
  done
  bash scripts/blaze-f64 devices >/dev/null
  cp target/f64/release/blaze gpu-bin/blaze-f64
  cp "$(test_exe parity --features f64 --target-dir target/f64)" gpu-bin/test-parity-f64
  strip gpu-bin/*
  untracked gpu-bin
  ls -la gpu-bin
  exit 0
fi
if [ "${1:-}" = "--old" ]; then
  # --old REV: REV's blaze in gpu-old/REV/blaze, for OLD, and its kernels' PTX beside it
  # (scripts/kernel-report.sh); built in a worktree under target/.
  set -e
  rev=$(git rev-parse --short "${2:?usage: --old REV}^{commit}")
  wt=target/old-$rev
  git worktree remove --force "$wt" 2>/dev/null || rm -rf "$wt"
  git worktree add -f --detach "$wt" "$rev" >/dev/null
  mkdir -p "gpu-old/$rev"
  here=$PWD
  out_dir=$(cd "$wt" && CARGO_TARGET_DIR="$here/target/old-target" cargo build --release -q -p blaze-cli --message-format=json \
    | python3 -c 'import sys,json
for l in sys.stdin:
    m=json.loads(l)
    # The PTX: built by blaze-ptx, or by the root crate in revisions before ptx/ existed.
    if m.get("reason")=="build-script-executed" and ("blaze-ptx" in m["package_id"] or "blaze-dem" in m["package_id"]): print(m["out_dir"])' | tail -1)
  git worktree remove --force "$wt"
  cp "$out_dir/kernels.ptx" "gpu-old/$rev/"
  cp target/old-target/release/blaze "gpu-old/$rev/" && strip "gpu-old/$rev/blaze"
  untracked gpu-old
  ls -la "gpu-old/$rev"
  exit 0
fi
if [ "${1:-}" = "--pack" ]; then
  # --pack: gpu-bin/ and gpu-old/ in one file for the device call's carry (64 MiB at most).
  set -e
  mkdir -p gpu-pack
  tar cJf gpu-pack/bin.txz gpu-bin $(ls -d gpu-old 2>/dev/null)
  untracked gpu-pack
  ls -la gpu-pack
  exit 0
fi
# On the device: unpack what --pack carried.
if [ ! -e gpu-bin/blaze ] && [ -f gpu-pack/bin.txz ]; then tar xJf gpu-pack/bin.txz; fi
BLAZE=${BLAZE:-gpu-bin/blaze}
FINAL=${OUT:-gpu-out}
SIZES=${SIZES:-1e5,1e6,4e6}
STAGES=${STAGES:-tests,f64,parity,spheres,poly,process,stress,accuracy}
OUT=$(mktemp -d)
mkdir -p "$FINAL"
pack() { tar czf "$FINAL/gpu-check.tgz" -C "$OUT" .; }
trap pack EXIT
exec > >(tee "$FINAL/gpu-check.log") 2>&1
want() { [[ ",$STAGES," == *",$1,"* ]]; }
# label BINARY: the name of its folder, which names its results.
label() { basename "$(dirname "$1")"; }
# BUDGET (seconds, default 570) bounds the whole check, so it ends inside one device call
# with its results packed; a part that would start too late is skipped and says so.
deadline=$(( $(date +%s) + ${BUDGET:-570} ))
# limit SECONDS COMMAND...: runs the command, stopped after SECONDS or at the deadline.
limit() {
  local t=$1; shift
  local left=$(( deadline - $(date +%s) - 10 ))
  if [ "$left" -lt 5 ]; then echo "(skipped, out of time: $*)"; return; fi
  [ "$t" -gt "$left" ] && t=$left
  timeout --signal=INT --kill-after=5 "$t" "$@" || echo "(exit $? after at most $t s: $*)"
}
# The test binaries look for the repository where they were built.
here=$(pwd)
for d in /work/main /tmp/gpuwt; do
  if [ ! -e "$d/scenes" ]; then mkdir -p "$(dirname "$d")" && ln -sfn "$here" "$d"; fi
done
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
"$BLAZE" devices
if want tests; then
  echo "== tests that need a GPU"
  limit 120 gpu-bin/test-parity --include-ignored --nocapture
  limit 60 gpu-bin/test-checkpoint --include-ignored --nocapture
  limit 90 gpu-bin/test-mesh_grid --include-ignored cpu_and_gpu --nocapture
fi
if want quick; then
  # The short check after a change, for when device time is scarce: the GPU tests, the
  # double-precision parity test, CPU vs CUDA on the scenes with boundary objects and
  # polyhedra, and the sphere throughput (with OLD, alternating with that binary).
  echo "== quick check: tests, f64 parity, object and polyhedron scenes, throughput"
  limit 100 gpu-bin/test-parity --include-ignored
  limit 45 gpu-bin/test-checkpoint --include-ignored
  limit 60 gpu-bin/test-mesh_grid --include-ignored cpu_and_gpu
  limit 60 gpu-bin/test-decomposition --include-ignored on_a_gpu --nocapture
  limit 80 gpu-bin/test-parity-f64
  limit 45 "$BLAZE" compare scenes/silo_90.json --steps 5000
  limit 45 "$BLAZE" compare scenes/ball_mill.json --steps 5000 --allow-large-dt
  limit 45 "$BLAZE" compare scenes/cubes_on_rims.json --steps 5000
  for b in ${OLD:-} "$BLAZE"; do
    echo "-- $b"
    limit 40 "$b" bench --device cuda --sizes "$SIZES" --steps 50 --repeats 5 --out "$OUT/bench_quick_$(label "$b").json" | grep -v "^wrote"
  done
fi
if want polyab; then
  # Polyhedron throughput of this binary against OLD (when given), alternating in one
  # call, so a narrow-phase change is timed on one card: the settled cube bed (400
  # warm-up steps), loose dodecahedra, and the 1e6 cube bed.
  echo "== polyhedron beds, alternating ${OLD:-(no OLD)} and $BLAZE"
  for r in 1 2; do
    for b in ${OLD:-} "$BLAZE"; do
      for case in "cube 1e5 400" "dodecahedron 1e5 400" "cube 1e6 200"; do
        set -- $case
        echo "-- $b $case"
        limit 60 "$b" bench --device cuda --shape $1 --sizes $2 --steps 50 --repeats 3 --warmup $3 --out "$OUT/polyab_$(label "$b")_$1_$2_$r.json" | grep -v "^wrote" | tail -1
      done
    done
  done
fi
if want sphereab; then
  # Sphere throughput of this binary against OLD, alternating in one call (ROUNDS, default
  # 2): the settled frictional bed and the frictionless one, at SPHEREAB_SIZES.
  echo "== sphere beds, alternating ${OLD:-(no OLD)} and $BLAZE"
  for r in $(seq "${ROUNDS:-2}"); do
    for b in ${OLD:-} "$BLAZE"; do
      for fl in "" --frictionless; do
        echo "-- $b ${fl:---friction}"
        limit 40 "$b" bench --device cuda $fl --sizes "${SPHEREAB_SIZES:-4e6}" --steps 50 --repeats 5 --out "$OUT/sphereab_$(label "$b")${fl:+_frictionless}_$r.json" | grep -v "^wrote" | grep -v "^ particles"
      done
    done
  done
fi
if want f64; then
  echo "== double precision (the f64 build): parity, validation, throughput against f32 on the same card"
  limit 120 gpu-bin/test-parity-f64 --include-ignored --nocapture
  limit 60 gpu-bin/blaze-f64 compare scenes/box_deposition_quick.json --steps 2000
  limit 60 gpu-bin/blaze-f64 compare scenes/box_deposition_mixed.json --steps 300 --allow-large-dt
  limit 60 gpu-bin/blaze-f64 validate --device cuda --out "$OUT/f64" | tail -4
  limit 90 gpu-bin/blaze-f64 bench --device cuda --sizes "${F64_SIZES:-1e5,1e6}" --out "$OUT/bench_f64.json"
  limit 90 "$BLAZE" bench --device cuda --sizes "${F64_SIZES:-1e5,1e6}" --out "$OUT/bench_f32.json"
  limit 90 gpu-bin/blaze-f64 bench --device cuda --shape cube --sizes 1e5 --steps 50 --out "$OUT/bench_cube_f64.json"
fi
if want parity; then
  echo "== CPU vs CUDA on scenes"
  limit 60 "$BLAZE" compare scenes/box_deposition_quick.json --steps 2000
  limit 60 "$BLAZE" compare scenes/box_deposition_polydisperse.json --steps 500 --allow-large-dt
  limit 60 "$BLAZE" compare scenes/two_cube_impact.json --steps 25000
  for s in box_deposition_cubes box_deposition_polyhedra box_deposition_mixed; do
    limit 60 "$BLAZE" compare scenes/$s.json --steps 300 --allow-large-dt
  done
fi
if want spheres; then
  echo "== box deposition (paper benchmark, 32768 spheres, 5 s) on the GPU"
  limit 60 "$BLAZE" run scenes/box_deposition_spheres.json --device cuda --allow-large-dt --out "$OUT/box" --no-snapshots -q
  echo "== validation on the GPU"
  limit 60 "$BLAZE" validate --device cuda --out "$OUT" | tail -4
  echo "== throughput"
  limit 90 "$BLAZE" bench --device cuda --sizes "$SIZES" --out "$OUT/bench.json"
fi
if want poly; then
  echo "== polyhedra against object edges (shelf, floor, turning lifters): CPU vs CUDA"
  limit 90 "$BLAZE" compare scenes/cubes_on_edges.json --steps 2000
  echo "== polyhedra against cylinder/cone rims and an attached box lifter: CPU vs CUDA"
  limit 90 "$BLAZE" compare scenes/cubes_on_rims.json --steps 5000
  echo "== polyhedron throughput"
  for sh in cube dodecahedron; do
    limit 90 "$BLAZE" bench --device cuda --shape $sh --sizes "${POLY_SIZES:-1e5,1e6}" --steps 50 --out "$OUT/bench_$sh.json"
  done
  echo "== polyhedral deposition (paper benchmark, 8192 dodecahedra, 1 s) on the GPU"
  limit 120 "$BLAZE" run scenes/box_deposition_polyhedra.json --device cuda --allow-large-dt --out "$OUT/poly" --no-snapshots -q
fi
if want process; then
  echo "== silo and ball mill: CPU vs CUDA, then the full runs on the GPU (steps/s of small scenes)"
  limit 90 "$BLAZE" compare scenes/silo_90.json --steps 5000
  limit 90 "$BLAZE" compare scenes/ball_mill.json --steps 5000 --allow-large-dt
  limit 120 "$BLAZE" run scenes/silo_90.json --device cuda --out "$OUT/silo" --no-snapshots -q
  limit 120 "$BLAZE" run scenes/ball_mill.json --device cuda --allow-large-dt --out "$OUT/mill" --no-snapshots -q
  for b in ${OLD:-}; do
    echo "== the same two runs with $b"
    limit 120 "$b" run scenes/silo_90.json --device cuda --out "$OUT/silo_$(label "$b")" --no-snapshots -q
    limit 120 "$b" run scenes/ball_mill.json --device cuda --allow-large-dt --out "$OUT/mill_$(label "$b")" --no-snapshots -q
  done
fi
if want stress; then
  echo "== stability stress tests on the GPU"
  limit 240 "$BLAZE" stress --device cuda --full --out "$OUT" | tail -3
fi
if want profile; then
  # One launch of each force kernel, after warm-up: where the time goes (stall reasons,
  # occupancy, memory throughput).
  # prof KERNEL WARMUP ARGS...: the launch after WARMUP steps (one launch per step).
  prof() {
    local k=$1 w=$2; shift 2
    limit 150 ncu --clock-control none -k "regex:$k" --launch-skip "$w" --launch-count 1 \
      --section SpeedOfLight --section Occupancy --section LaunchStats --section WarpStateStats \
      --section MemoryWorkloadAnalysis --section SchedulerStats "$BLAZE" bench --device cuda \
      --steps 10 --repeats 1 --warmup "$w" --out /tmp/prof.json "$@" > "$OUT/ncu_${k}_$w.txt" 2>&1
    grep -E "Duration|Throughput|Registers|Local|Occupancy|Warp Cycles|Stall|Eligible|Issued|Block Size|Grid Size" "$OUT/ncu_${k}_$w.txt" | head -40
  }
  # PROFILE picks the beds (default: all three).
  for bed in ${PROFILE:-dodecahedron cube sphere}; do
    case $bed in
      dodecahedron)
        echo "== profile: polyhedron pair kernel (1e5 dodecahedra; polyhedra take the pair-parallel kernels)"
        prof pairs_poly_friction 30 --shape dodecahedron --sizes 1e5 ;;
      cube)
        echo "== profile: polyhedron pair kernel (1e5 cubes after 400 steps: a settled bed)"
        prof pairs_poly_friction 400 --shape cube --sizes 1e5 ;;
      sphere)
        echo "== profile: sphere force kernel (4e6 settled bed)"
        prof force_friction_rotation 30 --sizes 4e6 ;;
    esac
  done
fi
if want traffic; then
  # Bytes per particle-step: the count of `blaze bench` (host/src/traffic.rs) and the
  # stage bandwidths it gives, then what ncu measures the two per-step kernels moving
  # from DRAM in one launch each at 4e6 after 200 steps (the bed settled; one force
  # launch before the first step, then two kernels a step).
  echo "== traffic: compulsory bytes per particle-step against the stage times, and DRAM bytes from ncu"
  for fl in "" --frictionless; do
    limit 60 "$BLAZE" bench --device cuda $fl --sizes "${TRAFFIC_SIZES:-4e6,1.6e7}" --steps 50 --repeats 3 --out "$OUT/traffic${fl:+_frictionless}.json" | grep -v "^wrote"
  done
  limit 150 ncu --clock-control none -k "regex:^(force_friction_rotation|integrate_pre)$" --launch-skip 400 --launch-count 2 \
    --metrics dram__bytes_read.sum,dram__bytes_write.sum,lts__t_bytes.sum,gpu__time_duration.sum --csv --print-units base \
    "$BLAZE" bench --device cuda --sizes 4e6 --steps 10 --repeats 1 --warmup 200 --out "$OUT/traffic_ncu_bench.json" > "$OUT/traffic_ncu.csv" 2> "$OUT/traffic_ncu.err"
  python3 - "$OUT" <<'PY'
import csv, json, sys
out = sys.argv[1]
n = 4e6
model = json.load(open(f"{out}/traffic_ncu_bench.json"))[0]["stage_bytes_per_particle_step"]
rows = [r for r in csv.reader(l for l in open(f"{out}/traffic_ncu.csv") if l.startswith('"'))]
head, rows = rows[0], rows[1:]
col = {k: head.index(k) for k in ("Kernel Name", "Metric Name", "Metric Unit", "Metric Value")}
scale = {"byte": 1, "Kbyte": 1e3, "Mbyte": 1e6, "Gbyte": 1e9, "ns": 1, "us": 1e3, "ms": 1e6, "s": 1e9, "nsecond": 1, "usecond": 1e3, "msecond": 1e6, "second": 1e9}
m = {}
for r in rows:
    v = float(r[col["Metric Value"]].replace(",", "")) * scale[r[col["Metric Unit"]]]
    m.setdefault(r[col["Kernel Name"]], {})[r[col["Metric Name"]]] = v  # bytes, ns
for k, v in m.items():
    dram = v["dram__bytes_read.sum"] + v["dram__bytes_write.sum"]
    t = v["gpu__time_duration.sum"] * 1e-9
    want = model["force" if k.startswith("force") else "integrate"]
    print(f"  {k}: {t * 1e6:.0f} us, DRAM {dram / n:.0f} B per particle ({v['dram__bytes_read.sum'] / n:.0f} read, "
          f"{v['dram__bytes_write.sum'] / n:.0f} written) = {dram / t / 1e12:.2f} TB/s; L2 {v['lts__t_bytes.sum'] / n:.0f} B; "
          f"the count {want:.0f} B ({dram / n / want:.2f}x)")
PY
  # The force kernel's local memory (its register cap's spills) in L1, and what of it L2 sees.
  limit 150 ncu --clock-control none -k "regex:^force_friction_rotation$" --launch-skip 200 --launch-count 1 \
    --metrics l1tex__t_bytes_pipe_lsu_mem_local_op_ld.sum,l1tex__t_bytes_pipe_lsu_mem_local_op_st.sum,lts__t_bytes_srcunit_tex_op_write.sum,lts__t_bytes_srcunit_tex_op_read.sum \
    "$BLAZE" bench --device cuda --sizes 4e6 --steps 10 --repeats 1 --warmup 200 --out /tmp/traffic_local.json > "$OUT/traffic_local.txt" 2>&1
  grep -E "local_op|srcunit" "$OUT/traffic_local.txt"
fi
if want tune || want vertices; then
  # VERTEX_WARMUP steps first (default 200): long enough, and every bed has settled.
  echo "== cost against vertex count (8, 12, 20, 32 vertices), 1e5 particles, ${VERTEX_WARMUP:-200} warm-up steps"
  for sh in cube icosahedron dodecahedron prism:16:1:1; do
    limit 60 "$BLAZE" bench --device cuda --shape $sh --sizes 1e5 --steps 50 --repeats 3 --warmup "${VERTEX_WARMUP:-200}" --out "$OUT/vertices_${sh%%:*}.json" | grep -v "^wrote" | tail -1
  done
fi
if want tune; then
  echo "== sphere force kernels under register caps (BLAZE_FORCE_MAXNREG; 64 by default, none = the compiler's choice)"
  for cap in ${CAPS:-none 64 80 96}; do
    export BLAZE_FORCE_MAXNREG=$cap
    echo "-- spheres, cap $cap"
    limit 60 "$BLAZE" bench --device cuda --sizes 1e5,1e6,4e6 --steps 50 --repeats 3 --out "$OUT/tune_sphere_$cap.json" | grep -v "^wrote" | tail -3
  done
  echo "== polyhedron pair kernels under register caps (80 by default on pairs_poly*/gather_poly*), settled cubes and loose dodecahedra, 1e5"
  for cap in ${POLY_CAPS:-none 128 96 80 64}; do
    for sh in cube dodecahedron; do
      echo "-- $sh, cap $cap"
      BLAZE_FORCE_MAXNREG=$cap limit 40 "$BLAZE" bench --device cuda --shape $sh --sizes 1e5 --steps 50 --repeats 3 --warmup 400 --out "$OUT/tune_${sh}_$cap.json" | grep -v "^wrote" | tail -1
    done
  done
  echo "-- parity with the compiler's register choice"
  (export BLAZE_FORCE_MAXNREG=none; limit 120 gpu-bin/test-parity --include-ignored)
  unset BLAZE_FORCE_MAXNREG
fi
if want half; then
  # The half evaluation (a thread per pair, then a gather per particle) against every pair
  # from both partners (BLAZE_FULL_PAIRS), same binary, same card.
  echo "== pairs evaluated once (default for polyhedra) against from both sides (BLAZE_FULL_PAIRS)"
  limit 90 "$BLAZE" compare scenes/cubes_on_edges.json --steps 2000 | tail -1
  limit 90 "$BLAZE" compare scenes/cubes_on_rims.json --steps 5000 | tail -1
  for mode in half full; do
    if [ $mode = full ]; then export BLAZE_FULL_PAIRS=1; else unset BLAZE_FULL_PAIRS; fi
    echo "-- $mode: settled cube bed (400 warm-up steps), cubes, dodecahedra"
    limit 60 "$BLAZE" bench --device cuda --shape cube --sizes 1e5 --steps 50 --repeats 3 --warmup 400 --out "$OUT/half_${mode}_cube_settled.json" | grep -v "^wrote" | tail -1
    limit 60 "$BLAZE" bench --device cuda --shape cube --sizes 1e5,1e6 --steps 50 --repeats 3 --out "$OUT/half_${mode}_cube.json" | grep -v "^wrote" | tail -2
    limit 60 "$BLAZE" bench --device cuda --shape dodecahedron --sizes 1e5,1e6 --steps 50 --repeats 3 --out "$OUT/half_${mode}_dodeca.json" | grep -v "^wrote" | tail -2
  done
  unset BLAZE_FULL_PAIRS
fi
if want small; then
  # Where a small scene's step goes: the mill as it is, without its lifters, and standing
  # still (no object updates), and the silo; steps/s from the summary.
  echo "== small scenes: mill variants and the silo, 50,000 steps each"
  python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
m = json.load(open("scenes/ball_mill.json"))
still = json.loads(json.dumps(m)); del still["objects"][0]["rotation"]
bare = json.loads(json.dumps(m)); bare["objects"] = bare["objects"][:1]
for name, s in [("mill_still", still), ("mill_no_lifters", bare)]:
    json.dump(s, open(f"{out}/{name}.json", "w"))
PY
  for s in scenes/ball_mill.json "$OUT/mill_still.json" "$OUT/mill_no_lifters.json" scenes/silo_90.json; do
    b=$(basename "$s" .json)
    limit 60 "$BLAZE" run "$s" --device cuda --allow-large-dt --steps 50000 --out "$OUT/small_$b" --no-snapshots -q | grep -o "^.*steps/s" | head -1
  done
fi
if want rebuild; then
  # Each phase of a neighbour-list rebuild, synchronised (BLAZE_TRACE_REBUILD): the forced
  # rebuilds after the timed repeats, at each size.
  echo "== rebuild phases (settled sphere bed)"
  BLAZE_TRACE_REBUILD=1 limit 90 "$BLAZE" bench --device cuda --sizes "${REBUILD_SIZES:-1e5,1e6,4e6}" --steps 50 --repeats 3 --out "$OUT/bench_rebuild.json" 2> "$OUT/rebuild_trace.txt" | grep -v "^wrote"
  python3 - "$OUT/rebuild_trace.txt" <<'PY'
import re, statistics, sys
t = {}
for l in open(sys.argv[1]):
    m = re.match(r"rebuild trace, n = (\d+): (.*) ([\d.]+) us", l)
    if m:
        t.setdefault((int(m[1]), m[2]), []).append(float(m[3]))
for (n, what), v in sorted(t.items()):
    print(f"n = {n:>9}  {what:<28} median {statistics.median(v):>9.1f} us over {len(v)}")
PY
fi
if want skip; then
  # The frictionless bed through its specialised kernels and through the general ones
  # (--general-kernels), alternating, on the same card: what skipping unneeded stages saves.
  echo "== frictionless bed: specialised against general kernels, ${SKIP_SIZES:-4e6}"
  for r in 1 2; do
    for path in specialised general; do
      echo "-- $path"
      k=; [ $path = general ] && k=--general-kernels
      limit 40 "$BLAZE" bench --device cuda --frictionless $k --sizes "${SKIP_SIZES:-4e6}" --steps 50 --repeats 5 --out "$OUT/skip_${path}_$r.json" | grep -v "^wrote" | tail -1
    done
  done
fi
if want capacity; then
  echo "== capacity: settled bed of ${CAPACITY_SIZES:-1.5e8} spheres (B/part is the model, sim::bytes_per_particle)"
  nvidia-smi --query-gpu=memory.used,memory.total --format=csv,noheader,nounits --loop-ms=1000 > "$OUT/capacity_memory.csv" &
  smi=$!
  limit ${CAPACITY_LIMIT:-480} "$BLAZE" bench --device cuda --sizes "${CAPACITY_SIZES:-1.5e8}" --steps 50 --repeats 3 --warmup 100 --out "$OUT/bench_capacity.json"
  kill $smi
  echo "largest memory.used (MiB), memory.total (MiB): $(sort -t, -k1 -n "$OUT/capacity_memory.csv" | tail -1)"
fi
if want accuracy; then
  echo "== work-precision sweep on the GPU"
  limit 150 "$BLAZE" bench accuracy --device cuda --out "$OUT" | tail -6
fi
