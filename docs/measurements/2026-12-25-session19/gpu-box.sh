#!/usr/bin/env bash
# Device call 3: the paper's 32k box run whole (5 s, 50,000 steps, no snapshots), this
# commit against 188c762 alternating, 3 rounds (the run needs --allow-large-dt: its dt is
# the paper's, above t_c/10).
set -uo pipefail
tar xJf gpu-pack/bin.txz
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
for r in 1 2 3; do for b in gpu-old/188c762/blaze gpu-bin/blaze; do
  echo "-- $b round $r"
  timeout 60 $b run scenes/box_deposition_spheres.json --device cuda --allow-large-dt --no-snapshots --quiet --out /tmp/box_$r --force 2>&1 | grep -E "particles,"
done; done
