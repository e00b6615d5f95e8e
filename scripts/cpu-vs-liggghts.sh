#!/usr/bin/env bash
# CPU throughput against LIGGGHTS 3.8 on the same scene, in one command (issue 6):
# shared/peers/liggghts_box.in (66,560 spheres, 4000 steps) with `mpirun -np 2`, and our
# scenes/liggghts_box.json with the CPU backend. Prints particle-steps/s of both and
# the ratio of the medians over ROUNDS rounds. Installs liggghts from Debian if it is
# missing. BLAZE=path/to/blaze runs another build (say an older commit's) instead of this
# checkout's.
set -euo pipefail
cd "$(dirname "$0")/.."
PEER=${PEER:-../shared/peers/liggghts_box.in}
if ! command -v liggghts >/dev/null; then
  apt-get update -qq && apt-get install -y -qq liggghts openmpi-bin >/dev/null
fi
blaze=${BLAZE:-./target/release/blaze}
[ -n "${SKIP_BUILD:-}${BLAZE:-}" ] || cargo build --release -q
work=$(mktemp -d)
cp "$PEER" "$work/in.box"
n=66560
# ROUNDS (default 4) alternates the two programs, each going first in every other round:
# on a shared machine the speed of either moves by tens of percent within minutes, and
# blaze ran up to 1.3x slower in the half minute after a LIGGGHTS run (session 12). The
# ratio is of the medians.
rounds=${ROUNDS:-4}
lig() { (cd "$work" && mpirun --allow-run-as-root -np 2 liggghts -in in.box -log "log.$1" >/dev/null); }
ours() {
  "$blaze" run scenes/liggghts_box.json --device cpu --allow-large-dt --no-snapshots -q \
    --out "$work/blaze$1" --force > /dev/null
}
for r in $(seq "$rounds"); do
  if [ $((r % 2)) = 1 ]; then lig "$r"; ours "$r"; else ours "$r"; lig "$r"; fi
done
python3 - "$work" "$n" "$rounds" <<'PY'
import json, re, statistics, sys
work, n, rounds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
lig, ours = [], []
for r in range(1, rounds + 1):
    # LIGGGHTS reports "Loop time of T on P procs for S steps with N atoms" per run command.
    loops = [(float(a), int(b)) for a, b in re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with \d+ atoms", open(f"{work}/log.{r}").read())]
    lig.append(n * sum(s for _, s in loops) / sum(t for t, _ in loops))
    ours.append(json.load(open(f"{work}/blaze{r}/summary.json"))["particle_steps_per_s"])
    print(f"round {r}: LIGGGHTS {lig[-1]:.3e}, blaze {ours[-1]:.3e} particle-steps/s (ratio {ours[-1] / lig[-1]:.2f})")
ml, mo = statistics.median(lig), statistics.median(ours)
print(f"LIGGGHTS 3.8 (mpirun -np 2): {ml:.3e} particle-steps/s (median of {rounds})")
print(f"blaze --device cpu:          {mo:.3e} particle-steps/s (median of {rounds})")
print(f"ratio blaze / LIGGGHTS:      {mo / ml:.2f}")
PY
rm -rf "$work"
