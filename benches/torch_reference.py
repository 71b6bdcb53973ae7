#!/usr/bin/env python3
"""The transformers side of the benchmark table: the same shapes as benches/inference.rs and
benches/model_shapes.rs, in torch f32 with sdpa attention, on the same number of threads (default 2).

Run: python benches/torch_reference.py [--threads 2]
Needs: torch, transformers (5.x), pillow, numpy. Uses the real 7B config in tests/data/configs (random weights).
"""
import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np
import torch
from PIL import Image
from transformers import Qwen2_5_VLConfig
from transformers.models.qwen2_5_vl import modeling_qwen2_5_vl as m
from transformers.models.qwen2_vl.image_processing_pil_qwen2_vl import Qwen2VLImageProcessorPil

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "tests" / "data" / "configs" / "qwen2.5-vl-7b" / "config.json"


def best(fn, runs):
    t = float("inf")
    for _ in range(runs):
        s = time.perf_counter()
        with torch.no_grad():
            fn()
        t = min(t, time.perf_counter() - s)
    return t


def screenshot(w, h):
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:h, 0:w]
    panel = (((x // 240 + y // 135) % 3) * 60 + 40).astype(np.uint8)
    stripe = np.where(((y // 6) % 4 == 0) & ((x // 3) % 5 != 0), 120, 0).astype(np.uint8)
    v = panel + stripe + rng.integers(0, 8, (h, w), dtype=np.uint8)
    return Image.fromarray(np.stack([v, v + 17, v * 3], -1).astype(np.uint8))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    cfg = Qwen2_5_VLConfig(**json.loads(CONFIG.read_text()))
    cfg._attn_implementation = "sdpa"
    vc = cfg.vision_config
    vc._attn_implementation = "sdpa"
    tc = cfg.text_config
    tc._attn_implementation = "sdpa"
    out = {"threads": args.threads, "torch": torch.__version__}

    ip = Qwen2VLImageProcessorPil(min_pixels=3136, max_pixels=12845056)
    ip.size = {"shortest_edge": 3136, "longest_edge": 12845056}
    for w, h in [(1920, 1080), (3840, 2160)]:
        img = screenshot(w, h)
        out[f"preprocess {w}x{h} (s)"] = best(lambda: ip(images=[img], return_tensors="pt"), 3)

    grid = torch.tensor([[1, 78, 138]])
    tower = m.Qwen2_5_VisionTransformerPretrainedModel._from_config(vc).eval().float()
    pixels = torch.randn(78 * 138, 1176)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["vision tower 10764 patches (s)"] = best(lambda: tower(pixels, grid_thw=grid), args.runs)
    out["vision peak RSS MiB (before, after)"] = [rss0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024]

    # One block, window and full attention, through the tower's own plumbing for positions/windows.
    from transformers.vision_utils import get_vision_window_index
    blk = tower.blocks[0]
    x = torch.randn(78 * 138, vc.hidden_size)
    widx, cu_win = get_vision_window_index(grid, spatial_merge_size=2, window_size=112, patch_size=14)
    cu_win = torch.as_tensor(cu_win, dtype=torch.int32).unique_consecutive()
    cu_full = torch.tensor([0, 78 * 138], dtype=torch.int32)
    ang = torch.randn(78 * 138, 40)
    emb = torch.cat([ang, ang], -1)
    pe = (emb.cos(), emb.sin())
    for name, cu in [("window", cu_win), ("full", cu_full)]:
        mx = int((cu[1:] - cu[:-1]).max())
        out[f"vision block {name} (s)"] = best(
            lambda: blk(x, cu_seqlens=cu, max_seqlen=mx, position_embeddings=pe), args.runs)
    del tower, blk

    layer = m.Qwen2_5_VLDecoderLayer(tc, 0).eval().float()
    rot = m.Qwen2_5_VLRotaryEmbedding(tc)
    for p in layer.parameters():
        p.data.normal_(0, 0.02)
    hs = torch.randn(1, 2800, tc.hidden_size)
    pos = torch.arange(2800)[None, None].expand(3, 1, 2800)
    pe = rot(hs, pos)
    mask = torch.full((2800, 2800), float("-inf")).triu(1)[None, None]
    out["decoder layer prefill 2800 (s)"] = best(
        lambda: layer(hs, attention_mask=mask, position_embeddings=pe), args.runs)
    # Decode step over a 2,800-token cache.
    from transformers import DynamicCache
    cache = DynamicCache(config=tc)
    with torch.no_grad():
        layer(hs, attention_mask=mask, position_embeddings=pe, past_key_values=cache, use_cache=True)
    one = torch.randn(1, 1, tc.hidden_size)
    pe1 = rot(one, torch.full((3, 1, 1), 2800))

    def step():
        c = DynamicCache(config=tc)
        k, v = cache.layers[0].keys, cache.layers[0].values
        c.update(k.clone(), v.clone(), 0)
        s = time.perf_counter()
        layer(one, attention_mask=None, position_embeddings=pe1, past_key_values=c, use_cache=True)
        return time.perf_counter() - s
    with torch.no_grad():
        out["decoder layer decode step ctx2800 (ms)"] = min(step() for _ in range(10)) * 1e3
    head = torch.nn.Linear(tc.hidden_size, tc.vocab_size, bias=False)
    h1 = torch.randn(1, tc.hidden_size)
    out["LM head one token (ms)"] = best(lambda: head(h1), 3) * 1e3
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
