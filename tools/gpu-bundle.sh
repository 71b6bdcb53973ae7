#!/usr/bin/env bash
# Builds what benches/gpu_check.sh runs on a GPU machine (which has no Rust): the CUDA release binary and the
# test executables that cover the GPU (unit, gpu, parity_model, cli), stripped and packed into
# target/gpu-bundle/gpu-bundle.tar.xz (the device tool carries at most 64 MiB). Then, on this machine without a
# GPU, checks the binary against the stub driver: `--device cuda` must say "no CUDA device" (exit 2) and
# `--device cpu` must still ground.
#
#   tools/cuda-toolchain.sh DIR && source DIR/env.sh && tools/gpu-bundle.sh
set -euo pipefail
cd "$(dirname "$0")/.."
: "${CUDA_ROOT:?source the env.sh that tools/cuda-toolchain.sh wrote}"
# A target directory of its own: the CUDA binary needs libcuda.so.1 to start, the everyday one must not.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target/cuda}"
BIN="$CARGO_TARGET_DIR/release/gta1"
OUTDIR=target/gpu-bundle
rm -rf "$OUTDIR" && mkdir -p "$OUTDIR/bin"
cargo build --release --locked --features cuda --bin gta1
cp "$BIN" "$OUTDIR/bin/gta1"
# Test executables: their paths from cargo's JSON messages.
cargo test --release --locked --features cuda --no-run --lib --test gpu --test parity_model --test cli \
  --message-format json 2>/dev/null |
  python3 -c '
import json, sys, shutil
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["kind"] != ["bin"]:
        name = "unit" if m["target"]["kind"] == ["lib"] else m["target"]["name"]
        shutil.copy(m["executable"], sys.argv[1] + "/" + name)
        print("test executable", name)
' "$OUTDIR/bin"
strip "$OUTDIR"/bin/*
tar -cJf "$OUTDIR/gpu-bundle.tar.xz" -C "$OUTDIR/bin" .
du -b "$OUTDIR"/bin/* "$OUTDIR/gpu-bundle.tar.xz"
size=$(stat -c %s "$OUTDIR/gpu-bundle.tar.xz")
if [ "$size" -gt $((60 << 20)) ]; then
  echo "error: the bundle is $((size >> 20)) MiB; the device tool carries at most 64 MiB with the working tree" >&2
  exit 1
fi
rm -rf "$OUTDIR/bin"

echo "== the CUDA binary on this machine, against the stub driver (no GPU)"
LIBS="${GTA1_CUDA_STUB:?}:${GTA1_CUDA_LIBS:?}"
set +e
err=$(LD_LIBRARY_PATH="$LIBS" "$BIN" ground --model tests/fixtures/tiny-scripted \
  --image tests/fixtures/image_a.png --device cuda "the Save button" 2>&1 >/dev/null)
code=$?
set -e
echo "--device cuda: exit $code: $err"
[ "$code" = 2 ] && grep -q "no CUDA device" <<<"$err" || { echo "error: expected exit 2 and 'no CUDA device'" >&2; exit 1; }
LD_LIBRARY_PATH="$LIBS" "$BIN" ground --model tests/fixtures/tiny-scripted \
  --image tests/fixtures/image_a.png --device cpu --json "the Save button" > /dev/null
echo "--device cpu: grounds. Bundle: $OUTDIR/gpu-bundle.tar.xz ($((size >> 20)) MiB)"
