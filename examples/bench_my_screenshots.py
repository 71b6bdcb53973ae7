"""Score a model on your own screenshots: write a ScreenSpot-v2-format file from a CSV of
image,instruction,x1,y1,x2,y2 (the target's box in the screenshot's pixels), then run `gta1 bench` on it.

    python examples/bench_my_screenshots.py targets.csv runs/mine -- --model HelloKKMe/GTA1-7B
    python examples/bench_my_screenshots.py targets.csv runs/mine -- --endpoint http://127.0.0.1:8000

Image paths in the CSV are relative to the CSV's folder. Everything after `--` goes to `gta1 bench` (GTA1 is
the `gta1` on PATH, or $GTA1). The report is OUT/report.md and OUT/report.html.
"""
import csv
import json
import os
import subprocess
import sys


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    table, out = sys.argv[1], sys.argv[2]
    extra = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    folder = os.path.dirname(os.path.abspath(table))
    samples = []
    with open(table, newline="") as f:
        for row in csv.DictReader(f):
            x1, y1, x2, y2 = (float(row[k]) for k in ("x1", "y1", "x2", "y2"))
            samples.append({"img_filename": row["image"], "instruction": row["instruction"],
                            # ScreenSpot-v2 boxes are x, y, width, height.
                            "bbox": [x1, y1, x2 - x1, y2 - y1], "data_type": "text", "data_source": "mine"})
    os.makedirs(out, exist_ok=True)
    dataset = os.path.join(out, "screenspot_mine_v2.json")
    with open(dataset, "w") as f:
        json.dump(samples, f, indent=1)
    cmd = [os.environ.get("GTA1", "gta1"), "bench", "--dataset", dataset, "--format", "screenspot-v2",
           "--images", folder, "--out", out, *extra]
    print(" ".join(cmd), flush=True)
    return subprocess.call(cmd)


if __name__ == "__main__":
    sys.exit(main())
