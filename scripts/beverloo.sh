#!/usr/bin/env bash
# Beverloo check (tests/beverloo.rs, ignored by default: minutes of CPU): runs the test on
# the CPU backend and prints the table (orifice, W, rho_b, fitted C and k, R^2, wall time,
# CPU). The log and the table go to DIR (default: runs/beverloo).
#
#   scripts/beverloo.sh [DIR]
#   scripts/beverloo.sh --table LOG     (only the table, from the log of an earlier run)
#
# Environment: RAYON_NUM_THREADS (default 1), BEVERLOO_RATIOS (orifices in bead diameters,
# default 5,6,7,8), BEVERLOO_DT (default 4e-5 s), BEVERLOO_SILO_R, BEVERLOO_N (see the test). The test's own exit status is passed on
# (it fails when a physical check fails; the table is printed either way).
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
cpu=$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')
table() { # LOG
    awk -F'|' '
        function val(s,   i) { i = index(s, "="); return substr(s, i + 1) }
        $2 == "settle" { rho = val($3); bed = val($4); sw = val($6) }
        /^solid fraction in/ { prof = $0 }
        $2 == "orifice" {
            n++; row[n] = sprintf("| %s | %s | %s | %s-%s | %s | %s / %s | %s | %s |",
                val($3), val($4), val($5), val($6), val($7), val($9), val($10), val($11), val($12), val($13))
        }
        $2 == "fit" { c = val($3); k = val($4); r2 = val($5); tw = val($7) }
        END {
            printf "\nsettled bed: rho_b = %s kg/m^3, bed height %s m, settling %s s wall\n%s\n\n", rho, bed, sw, prof
            print "| D/d | D (m) | W (kg/s) | fit window (s) | R^2 m(t) | W 1st / 2nd half | bed at end (m) | wall (s) |"
            print "|---|---|---|---|---|---|---|---|"
            for (i = 1; i <= n; i++) print row[i]
            printf "\nfit of W^(2/5) against D: C = %s, k = %s, R^2 = %s; test wall time %s s\n", c, k, r2, tw
        }' "$1"
}
if [ "${1:-}" = "--table" ]; then
    table "$2"
    exit 0
fi
out=${1:-$root/runs/beverloo}
mkdir -p "$out"
start=$(date +%s)
cargo test --release --no-default-features --manifest-path "$root/Cargo.toml" --test beverloo \
    -- --ignored --nocapture 2>&1 | tee "$out/beverloo.log"
rc=${PIPESTATUS[0]}
wall=$(( $(date +%s) - start ))
{
    echo "# Beverloo check, $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?')"
    echo "# CPU: $cpu ($(nproc) cores), RAYON_NUM_THREADS=$RAYON_NUM_THREADS, CPU backend; script wall time ${wall} s (build included); test exit status $rc"
    table "$out/beverloo.log"
} | tee "$out/table.md"
exit "$rc"
