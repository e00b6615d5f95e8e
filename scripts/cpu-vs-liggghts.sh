#!/usr/bin/env bash
# CPU throughput against LIGGGHTS 3.8 on the same scene, in one command (issue 6):
# shared/peers/liggghts_box.in (66,560 spheres, 4000 steps) with `mpirun -np 2`, and our
# scenes/liggghts_box.json with the CPU backend. Prints particle-steps/s of both and
# the ratio. Installs liggghts from Debian if it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
PEER=${PEER:-../shared/peers/liggghts_box.in}
if ! command -v liggghts >/dev/null; then
  apt-get update -qq && apt-get install -y -qq liggghts openmpi-bin >/dev/null
fi
[ -n "${SKIP_BUILD:-}" ] || cargo build --release -q
work=$(mktemp -d)
cp "$PEER" "$work/in.box"
n=66560
steps=4000
t0=$(date +%s.%N)
(cd "$work" && mpirun --allow-run-as-root -np 2 liggghts -in in.box -log log.liggghts >/dev/null)
t1=$(date +%s.%N)
./target/release/blaze run scenes/liggghts_box.json --device cpu --allow-large-dt --no-snapshots -q \
  --out "$work/blaze" --force > "$work/blaze.txt"
ours=$(python3 -c "import json;print(json.load(open('$work/blaze/summary.json'))['particle_steps_per_s'])")
python3 - "$work/log.liggghts" "$t0" "$t1" "$ours" "$n" "$steps" <<'PY'
import re, sys
log, t0, t1, ours, n, steps = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6])
# LIGGGHTS reports "Loop time of T on P procs for S steps with N atoms" per run command.
loops = [(float(a), int(b), int(c)) for a, b, c in re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", open(log).read())]
loop_t = sum(t for t, _, _ in loops); loop_steps = sum(s for _, s, _ in loops)
lig = n * loop_steps / loop_t
print(f"LIGGGHTS 3.8 (mpirun -np 2): {lig:.3e} particle-steps/s ({loop_steps} steps in {loop_t:.2f} s loop time; whole command {t1 - t0:.2f} s)")
print(f"blaze --device cpu:          {ours:.3e} particle-steps/s")
print(f"ratio blaze / LIGGGHTS:      {ours / lig:.2f}")
PY
rm -rf "$work"
