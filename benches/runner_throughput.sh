#!/usr/bin/env bash
# Throughput of `gta1 bench` itself with the scripted tiny model (so the runner, not the model, is measured):
# local vs remote (our server on loopback), and the saving from encoding each screenshot once when several
# instructions share it. Usage: benches/runner_throughput.sh [path/to/gta1] (default target/release/gta1)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/gta1}
IMG=tests/data/screenspot-v2-sample/screenspotv2_image
WORK=$(mktemp -d)
trap 'kill $SERVER 2>/dev/null || true; rm -rf "$WORK"' EXIT
mkdir -p "$WORK/shared" "$WORK/distinct/img"
python3 - "$WORK" "$IMG" <<'PY'
import json, shutil, sys, os
work, img = sys.argv[1], sys.argv[2]
names = sorted(os.listdir(img))
shared, distinct = [], []
for i in range(16):                      # 16 samples: 2 screenshots x 8 instructions ...
    src = names[i % 2]
    rec = {"bbox": [0, 0, 100, 100], "instruction": f"item {i}", "data_type": "text", "data_source": "x"}
    shared.append(dict(rec, img_filename=src))
    copy = f"shot_{i}.png"              # ... or 16 distinct files holding the same pixels
    shutil.copy(os.path.join(img, src), os.path.join(work, "distinct", "img", copy))
    distinct.append(dict(rec, img_filename=copy))
json.dump(shared, open(os.path.join(work, "shared", "screenspot_web_v2.json"), "w"))
json.dump(distinct, open(os.path.join(work, "distinct", "screenspot_web_v2.json"), "w"))
PY
M=tests/fixtures/tiny-scripted
COMMON=(--max-pixels 1003520 --profile gta1-7b)
t() { local s=$(date +%s.%N); "$@" > /dev/null 2>&1; python3 -c "print(f'{16/($(date +%s.%N)-$s):.2f}')"; }
echo "| mode | dataset | samples/s |"
echo "|---|---|---|"
echo "| local | 2 screenshots x 8 instructions (encoded once each) | $(t $BIN bench --dataset $WORK/shared/screenspot_web_v2.json --images $IMG --model $M ${COMMON[@]} --out $WORK/o1) |"
echo "| local | 16 distinct screenshots x 1 instruction | $(t $BIN bench --dataset $WORK/distinct/screenspot_web_v2.json --images $WORK/distinct/img --model $M ${COMMON[@]} --out $WORK/o2) |"
$BIN serve --model $M --profile gta1-7b --host 127.0.0.1 --port 18111 --max-concurrent-requests 64 2>/dev/null &
SERVER=$!
until curl -sf http://127.0.0.1:18111/health > /dev/null; do sleep 0.2; done
echo "| remote (chat, 1 endpoint, concurrency 4) | 2 screenshots x 8 instructions | $(t $BIN bench --dataset $WORK/shared/screenspot_web_v2.json --images $IMG --endpoint http://127.0.0.1:18111 --concurrency 4 ${COMMON[@]} --out $WORK/o3) |"
echo "| remote (ground, 1 endpoint, concurrency 4) | 2 screenshots x 8 instructions | $(t $BIN bench --dataset $WORK/shared/screenspot_web_v2.json --images $IMG --endpoint http://127.0.0.1:18111 --remote-api ground --concurrency 4 ${COMMON[@]} --out $WORK/o4) |"
