#!/usr/bin/env python3
"""The timed part of benches/gpu_check.sh, on a machine with an NVIDIA GPU: one 1920×1080 GTA1 grounding call on
the GTA1-7B shapes (all 28 layers, random bf16 weights), by gta1 (`gta1 serve --device cuda`, load and warm-up
excluded) and by transformers bf16 (sdpa) on the same GPU, plus a second instruction on the same screenshot
(gta1: image and prefix caches); writes one JSON of figures.

    python benches/gpu_check.py --gta1 BIN --checkpoint DIR --out FIGURES.json

Needs torch (CUDA), transformers 5.x, pillow, numpy. Both sides generate 16 new tokens greedily (min_new_tokens
on the transformers side; random weights rarely stop earlier on gta1's).
"""
import argparse
import base64
import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import workload  # noqa: E402  (the same screenshot, prompt and checkpoint maker as the CPU workload)

NEW_TOKENS = workload.NEW_TOKENS


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def post(url, body, timeout=600):
    req = urllib.request.Request(url, json.dumps(body).encode(), {"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=timeout) as r:
        return json.loads(r.read())


def gta1_side(args, image):
    port = free_port()
    log = open(Path(args.out).with_suffix(".gta1.log"), "w")
    cmd = [args.gta1, "serve", "--model", args.checkpoint, "--profile", "gta1-7b", "--device", "cuda",
           "--host", "127.0.0.1", "--port", str(port)]
    t0 = time.perf_counter()
    server = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        health = None
        while time.perf_counter() - t0 < 300:
            if server.poll() is not None:
                sys.exit(f"gta1 serve exited with {server.returncode}; see {log.name}")
            try:
                with urllib.request.urlopen(base + "/health", timeout=5) as r:
                    health = json.loads(r.read())
                    break
            except Exception:
                time.sleep(1)
        if health is None:
            sys.exit("gta1 serve did not become healthy within 300 s")
        load_s = time.perf_counter() - t0
        b64 = base64.b64encode(Path(image).read_bytes()).decode()
        calls = []
        for instruction in [workload.INSTRUCTION, "open the File menu"]:
            t = time.perf_counter()
            r = post(base + "/v1/ground", {"image": "data:image/png;base64," + b64, "instruction": instruction,
                                           "max_new_tokens": NEW_TOKENS})
            wall = time.perf_counter() - t
            res = r["results"][0]
            calls.append({"instruction": instruction, "wall_s": wall, "timings_ms": res["timings_ms"],
                          "raw": res["raw"]})
        return {"health": health, "load_and_warmup_s": load_s, "calls": calls}
    finally:
        server.terminate()
        server.wait(30)


def torch_side(args, image):
    import torch
    from PIL import Image
    from transformers import AutoProcessor, Qwen2_5_VLForConditionalGeneration
    from transformers.models.qwen2_vl.image_processing_qwen2_vl import smart_resize

    model = Qwen2_5_VLForConditionalGeneration.from_pretrained(
        args.checkpoint, dtype=torch.bfloat16, attn_implementation="sdpa").to("cuda").eval()
    proc = AutoProcessor.from_pretrained(args.checkpoint, min_pixels=3136, max_pixels=8847360)

    def call(img, instruction):
        h, w = smart_resize(img.height, img.width, min_pixels=3136, max_pixels=8847360)
        msgs = [
            {"role": "system", "content": [{"type": "text", "text": workload.LOCATOR.format(height=h, width=w)}]},
            {"role": "user", "content": [{"type": "image", "image": img}, {"type": "text", "text": instruction}]},
        ]
        torch.cuda.synchronize()
        t = time.perf_counter()
        inputs = proc.apply_chat_template(msgs, tokenize=True, add_generation_prompt=True, return_dict=True,
                                          return_tensors="pt").to("cuda")
        with torch.no_grad():
            out = model.generate(**inputs, max_new_tokens=NEW_TOKENS, min_new_tokens=NEW_TOKENS, do_sample=False)
        torch.cuda.synchronize()
        return time.perf_counter() - t, int(inputs["input_ids"].shape[1]), int(out.shape[1] - inputs["input_ids"].shape[1])

    img = Image.open(image).convert("RGB")
    call(img.resize((640, 360)), "warm up")  # kernels and cuBLAS handles, as gta1's warm-up does
    calls = []
    for instruction in [workload.INSTRUCTION, "open the File menu"]:
        s, prompt, new = call(img, instruction)
        calls.append({"instruction": instruction, "seconds": s, "prompt_tokens": prompt, "new_tokens": new})
    return {"gpu": torch.cuda.get_device_name(0), "torch": torch.__version__,
            "peak_memory_gib": torch.cuda.max_memory_allocated() / 2**30, "calls": calls}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gta1", required=True)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    image = Path(args.out).with_suffix(".png")
    workload.screenshot(image)
    figures = {"gta1": gta1_side(args, image)}
    Path(args.out).write_text(json.dumps(figures, indent=1))
    figures["transformers"] = torch_side(args, image)
    g = figures["gta1"]["calls"]
    t = figures["transformers"]["calls"]
    figures["summary"] = {
        "gpu": figures["transformers"]["gpu"],
        "gta1_call_s": g[0]["timings_ms"]["total"] / 1e3,
        "gta1_second_instruction_s": g[1]["timings_ms"]["total"] / 1e3,
        "transformers_call_s": t[0]["seconds"],
        "transformers_second_instruction_s": t[1]["seconds"],
        "ratio_call": g[0]["timings_ms"]["total"] / 1e3 / t[0]["seconds"],
    }
    Path(args.out).write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures["summary"], indent=1))


if __name__ == "__main__":
    main()
