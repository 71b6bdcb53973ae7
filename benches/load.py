#!/usr/bin/env python3
"""Bounded loopback load benchmark for `gta1 serve` (stdlib only).

Sends GTA1's agent request (system prompt, text then image_url, max_tokens=100, temperature=0) at 1, 4 and 16
concurrent clients, REQUESTS requests per level, and reports throughput, p50/p95 latency, and the server
overhead per request: client-side latency minus the queue wait and the model time (vision + prefill + decode) the
server reports in `x-queue-time` and `x-model-time`; what remains is HTTP, JSON, base64, image decoding and
preprocessing.

Usage: python benches/load.py http://127.0.0.1:8000 IMAGE.png [--requests 48] [--levels 1,4,16]
Refuses non-loopback targets.
"""
import argparse
import base64
import http.client
import json
import statistics
import threading
import time
import urllib.parse

from PIL import Image  # only for the image size in the system prompt

LOCATOR = ("You are an expert UI element locator. Given a GUI image and a user's element description, provide the "
           "coordinates of the specified element as a single (x,y) point. The image resolution is height {height} "
           "and width {width}. For elements with area, return the center point.\n\nOutput the coordinate pair "
           "exactly:\n(x,y)")


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("base")
    ap.add_argument("image")
    ap.add_argument("--requests", type=int, default=48)
    ap.add_argument("--levels", default="1,4,16")
    ap.add_argument("--max-pixels", type=int, help="per-request pixel budget (gta1 extension)")
    a = ap.parse_args()
    u = urllib.parse.urlparse(a.base)
    if u.hostname not in ("127.0.0.1", "localhost", "::1"):
        raise SystemExit("refusing a non-loopback target")
    img = Image.open(a.image)
    b64 = base64.b64encode(open(a.image, "rb").read()).decode()
    body = {"model": "gta1", "max_tokens": 100, "temperature": 0, "messages": [
        {"role": "system", "content": LOCATOR.format(height=img.height, width=img.width)},
        {"role": "user", "content": [{"type": "text", "text": "the Save button"},
                                     {"type": "image_url", "image_url": {"url": f"data:image/png;base64,{b64}"}}]}]}
    if a.max_pixels:
        body["max_pixels"] = a.max_pixels
    body = json.dumps(body)
    print(f"image {img.width}x{img.height}, body {len(body)} bytes, {a.requests} requests per level")
    print("| clients | throughput (req/s) | p50 latency (ms) | p95 latency (ms) | model time p50 (ms) | overhead p50 (ms) | non-200 |")
    print("|---|---|---|---|---|---|---|")
    for level in [int(x) for x in a.levels.split(",")]:
        lat, comp, bad = [], [], []
        lock = threading.Lock()
        todo = list(range(a.requests))

        def client():
            conn = http.client.HTTPConnection(u.hostname, u.port, timeout=600)
            while True:
                with lock:
                    if not todo:
                        break
                    todo.pop()
                t = time.perf_counter()
                conn.request("POST", "/v1/chat/completions", body, {"content-type": "application/json"})
                r = conn.getresponse()
                r.read()
                dt = (time.perf_counter() - t) * 1e3
                with lock:
                    if r.status == 200:
                        lat.append(dt)
                        model = float(r.getheader("x-model-time", "nan"))
                        queue = float(r.getheader("x-queue-time", "nan"))
                        comp.append((model, queue))
                    else:
                        bad.append(r.status)
            conn.close()

        t0 = time.perf_counter()
        threads = [threading.Thread(target=client) for _ in range(level)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.perf_counter() - t0
        if not lat:
            print(f"| {level} | all {len(bad)} requests failed: {sorted(set(bad))} |")
            continue
        over = [l - m - q for l, (m, q) in zip(lat, comp)]
        comp = [m for m, _ in comp]
        print(f"| {level} | {len(lat) / wall:.1f} | {statistics.median(lat):.1f} | {pct(lat, 95):.1f} | "
              f"{statistics.median(comp):.1f} | {statistics.median(over):.1f} | {len(bad)} |")


if __name__ == "__main__":
    main()
