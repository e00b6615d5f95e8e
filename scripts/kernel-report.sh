#!/usr/bin/env bash
# What the H100's compiler makes of each kernel, without a GPU: registers, stack frame and
# spills (ptxas -v on the PTX the CUDA backend loads, register caps applied), and with
# SASS=name,... the instruction mix of those kernels (local memory, atomics, shuffles,
# global loads). A kernel change is checked here first; the device then measures it.
#
#   bash scripts/kernel-report.sh                          # this checkout's kernels
#   OLD=844be96 bash scripts/kernel-report.sh   # and against another commit (gpu-check --old)
#   SASS=integrate_pre,force_friction_rotation bash scripts/kernel-report.sh
#
# ARCH (default sm_90, the H100) picks the target. The tools (ptxas, cuobjdump, nvdisasm)
# come from NVIDIA's wheels on PyPI into target/cuda-tools, pinned, the first time: this
# machine's Debian sources carry no CUDA toolkit, and the wheels hold just these tools.
# The driver JITs the same PTX on the device with its own ptxas: counts may differ a
# little from these.
set -euo pipefail
cd "$(dirname "$0")/.."
ARCH=${ARCH:-sm_90}
TOOLS=target/cuda-tools
if [ ! -f "$TOOLS/installed" ]; then
  rm -rf "$TOOLS"
  python3 -m venv "$TOOLS"
  "$TOOLS/bin/pip" install -q nvidia-cuda-nvcc==13.5.37 nvidia-cuda-cuobjdump==13.5.76 nvidia-cuda-nvdisasm==13.5.76
  touch "$TOOLS/installed"
fi
BIN=$(dirname "$(find "$TOOLS" -name ptxas -type f | head -1)")
export PATH="$PWD/$BIN:$PATH"  # cuobjdump runs nvdisasm
[ -x "$BIN/ptxas" ] && [ -x "$BIN/cuobjdump" ] || { echo "no ptxas/cuobjdump under $TOOLS" >&2; exit 1; }
[ "${SKIP_BUILD:-}" = 1 ] || cargo build --release -q
W=target/kernel-report
mkdir -p "$W"

# compile NAME [PTX]: NAME.ptxas (ptxas -v) and NAME.cubin from this checkout's kernels or
# from the raw PTX file given, with this checkout's register caps.
compile() {
  target/release/blaze bench kernels --out "$W/$1.ptx" ${2:+--ptx "$2"} >/dev/null
  "$BIN/ptxas" -arch="$ARCH" -v "$W/$1.ptx" -o "$W/$1.cubin" 2> "$W/$1.ptxas"
  if [ -n "${SASS:-}" ]; then
    : > "$W/$1.sass"
    for k in ${SASS//,/ }; do
      "$BIN/cuobjdump" -sass -fun "$k" "$W/$1.cubin" >> "$W/$1.sass"
    done
  fi
}

compile new
logs=("$W/new.ptxas") sass=("$W/new.sass")
if [ -n "${OLD:-}" ]; then
  # The old commit's kernels, which `gpu-check.sh --old` keeps beside its blaze.
  bash scripts/gpu-check.sh --old "$OLD" >/dev/null
  compile old "gpu-old/$(git rev-parse --short "$OLD^{commit}")/kernels.ptx"
  logs+=("$W/old.ptxas") sass+=("$W/old.sass")
fi
echo "ptxas $("$BIN/ptxas" --version | tail -1), $ARCH${OLD:+; a -> b: $OLD -> this checkout}"
if [ -n "${SASS:-}" ]; then
  python3 scripts/kernel_report.py "${logs[@]}" --sass "${sass[@]}"
else
  python3 scripts/kernel_report.py "${logs[@]}"
fi
