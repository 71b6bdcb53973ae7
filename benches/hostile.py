#!/usr/bin/env python3
"""Hostile-client figures for `gta1 serve` (issue #12), against the tiny test checkpoints on loopback:
a stream that is never read, a pixel budget above the ceiling, unauthenticated 31 MB uploads, images over the
context, and bursts of mixed requests (statuses, gauges, RSS). The pass/fail bounds live in
tests/hostile_clients.rs; this prints the measured values.

Usage (from the repository root, after `cargo build --release`): python benches/hostile.py
Needs Pillow (for the test images).
"""
import base64, json, socket, subprocess, sys, threading, time, urllib.request, io, os
from pathlib import Path
ROOT = Path(__file__).resolve().parent.parent
BIN = str(ROOT / "target/release/gta1"); FX = str(ROOT / "tests/fixtures")
def start(model, *extra, port=8191, env=None):
    p = subprocess.Popen([BIN, "serve", "--model", f"{FX}/{model}", "--profile", "gta1-7b", "--host", "127.0.0.1", "--port", str(port), *extra],
                         stderr=subprocess.DEVNULL, env={**os.environ, **(env or {})})
    for _ in range(200):
        if p.poll() is not None:
            raise SystemExit(f"gta1 serve exited ({p.returncode}): is port {port} taken?")
        try:
            if urllib.request.urlopen(f"http://127.0.0.1:{port}/health").status == 200 and p.poll() is None: return p
        except Exception: time.sleep(0.05)
    raise SystemExit("no server")
def rss(p): return int([l for l in open(f"/proc/{p.pid}/status") if l.startswith("VmRSS")][0].split()[1])
def post(port, path, body, headers={}):
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=json.dumps(body).encode() if not isinstance(body, bytes) else body,
                                 headers={"content-type": "application/json", **headers})
    try:
        r = urllib.request.urlopen(req, timeout=120); return r.status, r.read()
    except urllib.error.HTTPError as e: return e.code, e.read()
img = "data:image/png;base64," + base64.b64encode(open(f"{FX}/image_a.png", "rb").read()).decode()
def chat(n=1, max_tokens=8, **kw):
    return {"messages": [{"role": "user", "content": [{"type": "text", "text": "Save"}, {"type": "image_url", "image_url": {"url": img}}]}],
            "n": n, "max_tokens": max_tokens, **kw}
# 1. never-reading stream, at the default write timeout and at 2 s
for wt in ("30", "2"):
    p = start("tiny-f32", "--max-new-tokens-limit", "4000", "--write-timeout", wt)
    body = json.dumps(chat(n=8, max_tokens=3900, stream=True, ignore_eos=True)).encode()
    s = socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096); s.connect(("127.0.0.1", 8191))
    s.sendall(b"POST /v1/chat/completions HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\ncontent-length: %d\r\n\r\n" % len(body) + body)
    time.sleep(0.5); t = time.time(); st, _ = post(8191, "/v1/chat/completions", {"messages": [{"role": "user", "content": "hi"}], "max_tokens": 2})
    m = urllib.request.urlopen("http://127.0.0.1:8191/metrics").read().decode()
    toks = [l.split()[1] for l in m.splitlines() if l.startswith("gta1_generated_tokens_sum")]
    print(f"1. never-read stream (n=8 x 3900 tokens), --write-timeout {wt}: second request {st} after {time.time()-t:.2f} s; "
          f"tokens generated in all {toks} of 31,202")
    s.close(); p.kill(); p.wait()
# 2-3. max_pixels ceiling, unauthenticated uploads
p = start("tiny-scripted", "--api-key", "k")
t = time.time(); st, b = post(8191, "/v1/chat/completions", chat(max_pixels=100_000_000), {"authorization": "Bearer k"})
print(f"2. max_pixels=1e8: {st} in {1e3*(time.time()-t):.1f} ms: {json.loads(b)['error']['message']}")
before = rss(p); big = b" " * (31 << 20); codes = []
def upload():
    try: codes.append(post(8191, "/v1/chat/completions", big, {"authorization": "Bearer nope"})[0])
    except Exception as e: codes.append(type(e).__name__)
ths = [threading.Thread(target=upload) for _ in range(20)]
t = time.time(); [x.start() for x in ths]; [x.join() for x in ths]
print(f"3. 20 unauthenticated 31 MB uploads: {sorted(set(map(str, codes)))} in {time.time()-t:.2f} s, RSS {before} -> {rss(p)} KiB")
p.kill(); p.wait()
# 4. 10 x 1000^2 images
p = start("tiny-scripted", "--max-images-per-request", "16")
from PIL import Image
buf = io.BytesIO(); Image.new("RGB", (1000, 1000), (200, 30, 60)).save(buf, "PNG")
u = "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()
parts = [{"type": "text", "text": "Save"}] + [{"type": "image_url", "image_url": {"url": u}}] * 10
t = time.time(); st, b = post(8191, "/v1/chat/completions", {"messages": [{"role": "user", "content": parts}], "max_tokens": 8, "max_pixels": 1_000_000})
m = urllib.request.urlopen("http://127.0.0.1:8191/metrics").read().decode()
vis = [l for l in m.splitlines() if l.startswith("gta1_vision_duration_seconds_count")]
print(f"4. 10 x 1000x1000 images over the context: {st} in {1e3*(time.time()-t):.1f} ms, {vis}")
p.kill(); p.wait()
# 5. burst
p = start("tiny-scripted", "--max-concurrent-requests", "4", env={"MALLOC_ARENA_MAX": "2"})
shot = io.BytesIO(); Image.frombytes("RGB", (256, 256), os.urandom(256 * 256 * 3)).save(shot, "PNG")
su = "data:image/png;base64," + base64.b64encode(shot.getvalue()).decode()
def burst():
    codes = []
    def one(i):
        if i % 3 == 1: codes.append(post(8191, "/v1/ground", {"image": su, "instructions": ["Save", "Open"]})[0])
        else: codes.append(post(8191, "/v1/chat/completions", {**chat(), "messages": [{"role": "user", "content": [{"type": "image_url", "image_url": {"url": su}}, {"type": "text", "text": "Save"}]}], "stream": i % 3 == 2})[0])
    ths = [threading.Thread(target=one, args=(i,)) for i in range(64)]; [x.start() for x in ths]; [x.join() for x in ths]
    return codes
burst(); time.sleep(3); idle = rss(p); allc = []
for _ in range(5): allc += burst()
time.sleep(3)
m = urllib.request.urlopen("http://127.0.0.1:8191/metrics").read().decode()
g = {l.split()[0]: l.split()[1] for l in m.splitlines() if l.startswith(("gta1_admitted_requests", "gta1_in_flight", "gta1_queue_size", "gta1_open_connections"))}
print(f"5. burst 5x64 mixed: statuses {sorted(set(allc))} ({allc.count(200)} x 200, {allc.count(429)} x 429), gauges {g}, RSS idle {idle} -> {rss(p)} KiB")
p.kill(); p.wait()
