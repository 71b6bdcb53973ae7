"""The cost of MCP over `/v1/ground`: the same grounding call, same screenshot and instruction, sent N times
each way (alternating) to a running `gta1 serve`, with the standard library only.

    python3 benches/mcp_overhead.py http://127.0.0.1:8000 SCREENSHOT [N [MAX_PIXELS]]

Prints the median wall time of each and their difference (docs/mcp.md).
"""

import base64
import json
import statistics
import sys
import time
import urllib.request


def post(url, body, headers):
    req = urllib.request.Request(url, data=json.dumps(body).encode(), headers=headers)
    t = time.perf_counter()
    with urllib.request.urlopen(req) as r:
        data = json.load(r)
    return time.perf_counter() - t, data


def main():
    base, shot = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 30
    max_pixels = int(sys.argv[4]) if len(sys.argv) > 4 else None
    with open(shot, "rb") as f:
        image = "data:image/png;base64," + base64.b64encode(f.read()).decode()
    instruction = "the Save button"
    headers = {"content-type": "application/json", "accept": "application/json, text/event-stream"}
    ground = {"image": image, "instruction": instruction}
    if max_pixels:
        ground["max_pixels"] = max_pixels
    call = {"jsonrpc": "2.0", "id": 1, "method": "tools/call",
            "params": {"name": "ground", "arguments": ground}}
    direct, mcp = [], []
    for i in range(n + 2):
        t1, a = post(base + "/v1/ground", ground, headers)
        t2, b = post(base + "/mcp", call, headers)
        assert b["result"]["structuredContent"]["results"][0]["x"] == a["results"][0]["x"], (a, b)
        if i >= 2:  # the first calls warm the caches
            direct.append(t1 * 1000)
            mcp.append(t2 * 1000)
    d, m = statistics.median(direct), statistics.median(mcp)
    print(f"/v1/ground median {d:.2f} ms, /mcp tools/call median {m:.2f} ms, "
          f"difference {m - d:+.2f} ms over {n} calls each")


main()
