"""What zoom-in refinement costs: the time of depth 0..3 on a screenshot, from one `gta1 ground` call per step
image of the walk (docs/zoom.md). The random benchmark checkpoint (benches/workload.py make-checkpoint) answers
no point, so its own walk would stop at step 0: the steps are run here on the crops the walk cuts for a point
at the screenshot's centre (ZoomClick's windows: half the view, at least 768 px), each as its own call, with 16
new tokens as in benches/workload.py. The walk's own overhead (cropping and encoding a crop) is measured
separately with the scripted tiny checkpoint (tens of milliseconds).

    python benches/zoom_cost.py --checkpoint /tmp/gta1-7b-2l --screenshot shot.png [--rounds 2] [--threads 2]

Needs Pillow. Prints each step's image, prompt tokens and time (median of the rounds), and each depth's total.
"""

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parent.parent


def windows(w, h, depth, shrink=0.5, min_crop=768):
    """The views of a walk whose every point is its view's centre (boxes in the screenshot's pixels)."""
    views = [(0, 0, w, h)]
    for _ in range(depth):
        x1, y1, x2, y2 = views[-1]
        vw, vh = x2 - x1, y2 - y1
        tw = min(max(round(vw * shrink), min_crop), vw)
        th = min(max(round(vh * shrink), min_crop), vh)
        if (tw, th) == (vw, vh):
            break
        cx, cy = x1 + round(vw / 2), y1 + round(vh / 2)
        nx1, ny1 = cx - round(tw / 2), cy - round(th / 2)
        views.append((nx1, ny1, nx1 + tw, ny1 + th))
    return views


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--screenshot", required=True)
    ap.add_argument("--gta1", default=str(ROOT / "target" / "release" / "gta1"))
    ap.add_argument("--depth", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--work", default="/tmp/gta1-zoom-cost")
    a = ap.parse_args()
    shot = Image.open(a.screenshot).convert("RGB")
    work = Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    views = windows(*shot.size, a.depth)
    paths = []
    for k, box in enumerate(views):
        p = work / f"step{k}.png"
        shot.crop(box).save(p)
        paths.append(p)
    times = {k: [] for k in range(len(views))}
    tokens = {}
    for _ in range(a.rounds):
        for k, p in enumerate(paths):
            out = subprocess.run(
                [a.gta1, "ground", "--model", a.checkpoint, "--profile", "gta1-7b", "--max-new-tokens", "16",
                 "--threads", str(a.threads), "--image", str(p), "--json", "the Save button"],
                capture_output=True, text=True, check=False)
            if out.returncode not in (0, 3):  # 3: no point, which the random checkpoint answers
                sys.exit(out.stderr)
            r = json.loads(out.stdout)
            times[k].append(r["timings_ms"]["total"])
            tokens[k] = r["prompt_tokens"]
    total = 0.0
    print(f"{a.screenshot}: {shot.size[0]}x{shot.size[1]}, {a.rounds} rounds, {a.threads} threads")
    for k, box in enumerate(views):
        t = statistics.median(times[k])
        total += t
        w, h = box[2] - box[0], box[3] - box[1]
        print(f"step {k}: {w}x{h}, {tokens[k]} prompt tokens, {t / 1000:.1f} s; depth {k}: {total / 1000:.1f} s")
    if len(views) <= a.depth:
        print(f"depth {len(views)}..{a.depth}: as depth {len(views) - 1} (the window cannot shrink below 768 px)")


main()
