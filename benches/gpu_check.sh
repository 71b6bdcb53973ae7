#!/usr/bin/env bash
# The one prepared GPU check (issue: GPU), for a machine with an NVIDIA GPU, its driver, PyTorch and transformers,
# but no Rust and no network. Run from the repository root, with target/gpu-bundle built here by
# tools/gpu-bundle.sh (the stripped CUDA binary and test executables, carried along with the working tree):
#
#   bash benches/gpu_check.sh            # results under $OUT (default /tmp/gta1-gpu-check): gpu_check.json
#
# Within about 8 minutes: the GPU tests (GTA1_REQUIRE_CUDA=1: a missing GPU fails them), the 7B-shaped random
# checkpoint (28 layers, bf16, made with PyTorch), and one 1080p call by gta1 and by transformers bf16 (sdpa) on
# the same GPU plus a second instruction on the same screenshot (benches/gpu_check.py).
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-/tmp/gta1-gpu-check}"
mkdir -p "$OUT"
BUNDLE="target/gpu-bundle"
PY="${PYTHON:-python3}"
status=0
step() { echo "== $*" | tee -a "$OUT/steps.log"; }

step "bundle"
[ -f "$BUNDLE/gpu-bundle.tar.xz" ] || { echo "no $BUNDLE/gpu-bundle.tar.xz: run tools/gpu-bundle.sh first" >&2; exit 2; }
BIN="$(mktemp -d)"
tar -xJf "$BUNDLE/gpu-bundle.tar.xz" -C "$BIN"
ls -la "$BIN" | tee -a "$OUT/steps.log"

step "GPU and CUDA libraries"
nvidia-smi --query-gpu=name,driver_version,memory.total,memory.used --format=csv | tee "$OUT/nvidia-smi.csv"
# The driver gives libcuda.so.1; PyTorch's wheels the CUDA 13 libraries (cuBLAS, cuRAND, NVRTC, the runtime).
NV="$("$PY" -c 'import nvidia, os; print(os.path.join(list(nvidia.__path__)[0], "cu13", "lib"))' 2>/dev/null || true)"
if [ -z "$NV" ] || [ ! -d "$NV" ]; then
  NV="$(dirname "$(find / -name 'libcublas.so.13*' -print -quit 2>/dev/null)")"
fi
export LD_LIBRARY_PATH="$NV${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
echo "CUDA libraries from $NV" | tee -a "$OUT/steps.log"
ldd "$BIN/gta1" | grep -E 'cuda|cublas|curand|nvrtc' | tee -a "$OUT/steps.log"

step "GPU tests"
export GTA1_REPO="$PWD" GTA1_REQUIRE_CUDA=1 GTA1_BACKEND=candle
for t in unit gpu parity_model cli; do
  filter=()
  [ "$t" = unit ] && filter=(attention device generate)
  [ "$t" = cli ] && filter=(device_requests)
  [ -x "$BIN/$t" ] || { echo "missing test executable $t" | tee -a "$OUT/steps.log"; status=1; continue; }
  # The cli test runs the binary it was built beside: point it at the bundle's.
  if GTA1_BIN="$BIN/gta1" timeout 180 "$BIN/$t" "${filter[@]}" --test-threads 1 > "$OUT/test-$t.log" 2>&1; then
    echo "$t: ok ($(grep -E '^test result' "$OUT/test-$t.log" | tail -1))" | tee -a "$OUT/steps.log"
  else
    echo "$t: FAILED (tail of $OUT/test-$t.log below)" | tee -a "$OUT/steps.log"; tail -30 "$OUT/test-$t.log"; status=1
  fi
done

step "7B-shaped checkpoint (28 layers, random bf16, PyTorch)"
CKPT="${GTA1_GPU_CHECKPOINT:-/tmp/gta1-7b-28l}"
if [ ! -f "$CKPT/config.json" ]; then
  "$PY" benches/workload.py make-checkpoint --layers 28 --device cuda --out "$CKPT" 2>&1 | tail -2
fi

step "one 1080p call: gta1 vs transformers bf16 on the same GPU"
if timeout 300 "$PY" benches/gpu_check.py --gta1 "$BIN/gta1" --checkpoint "$CKPT" --out "$OUT/gpu_check.json"; then
  echo "figures in $OUT/gpu_check.json" | tee -a "$OUT/steps.log"
else
  echo "timed comparison FAILED" | tee -a "$OUT/steps.log"; status=1
  tail -30 "$OUT/gpu_check.gta1.log" 2>/dev/null
fi
exit $status
