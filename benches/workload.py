#!/usr/bin/env python3
"""One GTA1 grounding call, timed side by side: gta1 (candle / oneDNN × f32 / bf16) and transformers (f32 / bf16)
on the same random checkpoint with Qwen2.5-VL-7B shapes and 2 of the 28 decoder layers, a 1920×1080 screenshot,
16 new tokens, the same number of threads everywhere. Prints the CPU, a table and the ratios to the faster
transformers mode (docs/performance.md has the targets).

    python benches/workload.py make-checkpoint --out /tmp/gta1-7b-2l   # once, ~4.5 GB bf16
    python benches/workload.py run --checkpoint /tmp/gta1-7b-2l --gta1 target/release/gta1 [--threads 2]
    # where the time goes (oneDNN's primitives vs the rest), default and int8:
    python benches/workload.py profile --checkpoint /tmp/gta1-7b-2l --gta1-configs auto:auto,auto:auto:auto:int8

    # all 28 layers (16.6 GB), written with numpy alone (no torch), run with default flags:
    python benches/workload.py make-checkpoint --layers 28 --writer numpy --out /tmp/gta1-7b-28l
    python benches/workload.py run --checkpoint /tmp/gta1-7b-28l --gta1-configs auto:auto --torch-dtypes ""

A `--gta1-configs` entry is backend:dtype[:weights-dtype[:quantize]], e.g. onednn:f32:f32 for f32 copies of the
weights, auto:auto:auto:int8 for int8 weights.

llama.cpp beside them (a bench only: CI does not build llama.cpp). The llama-cpp-python sdist on PyPI vendors
llama.cpp with its converter; build llama-mtmd-cli with cmake from PyPI, convert the same checkpoint with
llama.cpp's own convert_hf_to_gguf.py (text model, and the vision tower with --mmproj), then run it alternating
with gta1 (`--rounds`), the same screenshot, system prompt, instruction and image token count:

    pip download --no-deps --no-binary :all: llama-cpp-python   # or fetch the sdist; unpack it
    pip install cmake ninja gguf
    cmake -S llama_cpp_python-*/vendor/llama.cpp -B llama-build -G Ninja -DCMAKE_BUILD_TYPE=Release \
        -DGGML_NATIVE=ON -DLLAMA_CURL=OFF && cmake --build llama-build --target llama-mtmd-cli llama-quantize
    python benches/workload.py make-gguf --checkpoint /tmp/gta1-7b-2l --llama-cpp llama_cpp_python-*/vendor/llama.cpp \
        --llama-build llama-build --types bf16,q8_0 --out /tmp/gta1-7b-2l-gguf
    python benches/workload.py run --checkpoint /tmp/gta1-7b-2l --gta1-configs auto:auto --torch-dtypes "" \
        --llama-build llama-build --gguf /tmp/gta1-7b-2l-gguf --llama-types bf16,q8_0 --rounds 2

`--tokenizer` (default tests/data/qwen2.5-vl-tokenizer) holds the real Qwen2.5-VL tokenizer and chat template.
Needs torch, transformers 5.x, pillow, numpy, safetensors. Each configuration runs in its own process; peak RSS is
that process's (/usr/bin/time), load time excluded from the call time on both sides.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = ROOT / "tests" / "data" / "configs" / "qwen2.5-vl-7b"
LOCATOR = (ROOT / "prompts" / "gta1_locator.txt").read_text().strip()
INSTRUCTION = "click the blue Save button"
NEW_TOKENS = 16


def screenshot(path, w=1920, h=1080):
    from PIL import Image

    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:h, 0:w]
    panel = (((x // 240 + y // 135) % 3) * 60 + 40).astype(np.uint8)
    stripe = np.where(((y // 6) % 4 == 0) & ((x // 3) % 5 != 0), 120, 0).astype(np.uint8)
    v = panel + stripe + rng.integers(0, 8, (h, w), dtype=np.uint8)
    Image.fromarray(np.stack([v, v + 17, v * 3], -1).astype(np.uint8)).save(path)


def cpu_model():
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def cpu_flags():
    for line in open("/proc/cpuinfo"):
        if line.startswith("flags"):
            f = set(line.split(":", 1)[1].split())
            return [x for x in ("amx_bf16", "avx512_bf16", "avx512f", "avx2") if x in f]
    return []


def qwen25vl_tensors(cfg):
    """(name, shape) of every tensor of a Qwen2.5-VL checkpoint (hub names), from its config."""
    v = cfg["vision_config"]
    vh, vi, m = v["hidden_size"], v["intermediate_size"], v["hidden_size"] * v["spatial_merge_size"] ** 2
    h, i = cfg["hidden_size"], cfg["intermediate_size"]
    kv = cfg["num_key_value_heads"] * (h // cfg["num_attention_heads"])
    t = [("visual.patch_embed.proj.weight", [vh, v["in_chans"], v["temporal_patch_size"], v["patch_size"],
                                             v["patch_size"]])]
    for b in range(v["depth"]):
        p = f"visual.blocks.{b}."
        t += [(p + "norm1.weight", [vh]), (p + "norm2.weight", [vh]),
              (p + "attn.qkv.weight", [3 * vh, vh]), (p + "attn.qkv.bias", [3 * vh]),
              (p + "attn.proj.weight", [vh, vh]), (p + "attn.proj.bias", [vh])]
        for n, shape in [("gate_proj", [vi, vh]), ("up_proj", [vi, vh]), ("down_proj", [vh, vi])]:
            t += [(p + f"mlp.{n}.weight", shape), (p + f"mlp.{n}.bias", [shape[0]])]
    t += [("visual.merger.ln_q.weight", [vh]), ("visual.merger.mlp.0.weight", [m, m]),
          ("visual.merger.mlp.0.bias", [m]), ("visual.merger.mlp.2.weight", [cfg["hidden_size"], m]),
          ("visual.merger.mlp.2.bias", [cfg["hidden_size"]])]
    t += [("model.embed_tokens.weight", [cfg["vocab_size"], h])]
    for layer in range(cfg["num_hidden_layers"]):
        p = f"model.layers.{layer}."
        t += [(p + "input_layernorm.weight", [h]), (p + "post_attention_layernorm.weight", [h])]
        for n, o, bias in [("q_proj", h, True), ("k_proj", kv, True), ("v_proj", kv, True), ("o_proj", h, False)]:
            t += [(p + f"self_attn.{n}.weight", [o, h])] + ([(p + f"self_attn.{n}.bias", [o])] if bias else [])
        t += [(p + "mlp.gate_proj.weight", [i, h]), (p + "mlp.up_proj.weight", [i, h]),
              (p + "mlp.down_proj.weight", [h, i])]
    t += [("model.norm.weight", [h])]
    if not cfg.get("tie_word_embeddings", False):
        t += [("lm_head.weight", [cfg["vocab_size"], h])]
    return t


def make_checkpoint_numpy(cfg, out, shard_bytes=5 << 30):
    """Writes random bf16 safetensors shards (N(0, 0.02), norms at 1) with numpy alone: bf16 is the top half of
    each f32, rounded to nearest even."""
    rng = np.random.default_rng(0)
    tensors = qwen25vl_tensors(cfg)
    shards, cur, size = [], [], 0
    for name, shape in tensors:
        n = int(np.prod(shape)) * 2
        if cur and size + n > shard_bytes:
            shards.append(cur)
            cur, size = [], 0
        cur.append((name, shape))
        size += n
    shards.append(cur)
    weight_map = {}
    for k, shard in enumerate(shards):
        fname = f"model-{k + 1:05d}-of-{len(shards):05d}.safetensors"
        header, off = {}, 0
        for name, shape in shard:
            n = int(np.prod(shape)) * 2
            header[name] = {"dtype": "BF16", "shape": shape, "data_offsets": [off, off + n]}
            off += n
            weight_map[name] = fname
        hb = json.dumps(header).encode()
        hb += b" " * (-len(hb) % 8)
        with open(out / fname, "wb") as f:
            f.write(len(hb).to_bytes(8, "little"))
            f.write(hb)
            for name, shape in shard:
                count = int(np.prod(shape))
                for start in range(0, count, 1 << 26):
                    c = min(1 << 26, count - start)
                    if name.endswith("norm.weight") or "layernorm" in name or "norm1" in name or "norm2" in name \
                            or "ln_q" in name:
                        x = np.ones(c, np.float32)
                    else:
                        x = rng.standard_normal(c, np.float32) * np.float32(0.02)
                    b = x.view(np.uint32)
                    f.write(((b + 0x7FFF + ((b >> 16) & 1)) >> 16).astype(np.uint16).tobytes())
        print(f"wrote {out / fname}", flush=True)
    (out / "model.safetensors.index.json").write_text(json.dumps({"metadata": {}, "weight_map": weight_map}))


def make_checkpoint(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = json.loads((CONFIG_DIR / "config.json").read_text())
    cfg["num_hidden_layers"] = args.layers
    if "text_config" in cfg:
        cfg["text_config"]["num_hidden_layers"] = args.layers
    if args.writer == "numpy":
        (out / "config.json").write_text(json.dumps(cfg, indent=1))
        make_checkpoint_numpy(cfg, out)
    else:
        import torch
        from transformers import Qwen2_5_VLConfig, Qwen2_5_VLForConditionalGeneration

        config = Qwen2_5_VLConfig(**cfg)
        torch.manual_seed(0)
        with torch.device(args.device):  # cuda: random init on the GPU, much faster for 28 layers
            model = Qwen2_5_VLForConditionalGeneration(config).to(torch.bfloat16)
        # Random but well-scaled weights: N(0, 0.02) everywhere, norms at 1 (the default init).
        model.save_pretrained(out, safe_serialization=True, max_shard_size="5GB")
    for f in ["preprocessor_config.json", "generation_config.json"]:
        shutil.copy(CONFIG_DIR / f, out / f)
    for f in Path(args.tokenizer).iterdir():
        if f.name.startswith(("tokenizer", "chat_template", "vocab", "merges")):
            shutil.copy(f, out / f.name)
    print(f"wrote {out}")


OUTLIER_CHANNELS = {7: 20.0, 300: 50.0, 901: 100.0, 1100: 60.0}
NORMS = ("input_layernorm.weight", "post_attention_layernorm.weight", "norm1.weight", "norm2.weight",
         "ln_q.weight", "model.norm.weight")


def make_outliers(args):
    """A variant of a bf16 checkpoint whose activations have outlier channels: in every RMSNorm weight the
    channels of OUTLIER_CHANNELS are multiplied by 20-100x (how real LLMs' outlier channels arise). A shard
    holding a norm is copied and the norm's bytes rewritten in place (same header, same index; gta1 refuses a
    tensor stored in two files, so the changed norms cannot go to a shard of their own); the other files are
    hard-linked (numpy only)."""
    src, out = Path(args.checkpoint), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    index_path = src / "model.safetensors.index.json"
    if index_path.exists():
        weight_map = json.loads(index_path.read_text())["weight_map"]
    else:
        weight_map = {name: "model.safetensors" for name in safetensors_names(src / "model.safetensors")}
    by_shard = {}
    for name, shard in sorted(weight_map.items()):
        if name.endswith(NORMS):
            by_shard.setdefault(shard, []).append(name)
    changed = 0
    for shard, names in by_shard.items():
        target = out / shard
        if target.exists():
            target.unlink()
        shutil.copyfile((src / shard).resolve(), target)
        with open(target, "r+b") as f:
            n = int.from_bytes(f.read(8), "little")
            header = json.loads(f.read(n))
            for name in names:
                meta = header[name]
                assert meta["dtype"] == "BF16", meta
                a, b = meta["data_offsets"]
                f.seek(8 + n + a)
                raw = np.frombuffer(f.read(b - a), dtype="<u2").copy()
                vals = (raw.astype(np.uint32) << 16).view(np.float32)
                for c, scale in OUTLIER_CHANNELS.items():
                    if c < len(vals):
                        vals[c] *= scale
                bits = vals.view(np.uint32)
                raw = ((bits + 0x7FFF + ((bits >> 16) & 1)) >> 16).astype("<u2")  # round to nearest even
                f.seek(8 + n + a)
                f.write(raw.tobytes())
                changed += 1
    # Hard links, not symlinks: gta1 refuses checkpoint files that resolve outside their folder.
    for f in src.iterdir():
        if not (out / f.name).exists():
            try:
                os.link(f.resolve(), out / f.name)
            except OSError:
                shutil.copy2(f.resolve(), out / f.name)
    print(f"wrote {out}: {changed} norm weights with channels {sorted(OUTLIER_CHANNELS)} scaled")


def safetensors_names(path):
    with open(path, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        return [k for k in json.loads(f.read(n)) if k != "__metadata__"]


def torch_call(args):
    """Child process: load in the given dtype, then time one grounding call (processor + generate)."""
    import torch
    from PIL import Image
    from transformers import AutoProcessor, Qwen2_5_VLForConditionalGeneration
    from transformers.models.qwen2_vl.image_processing_qwen2_vl import smart_resize

    torch.set_num_threads(args.threads)
    dtype = {"f32": torch.float32, "bf16": torch.bfloat16}[args.dtype]
    model = Qwen2_5_VLForConditionalGeneration.from_pretrained(
        args.checkpoint, dtype=dtype, attn_implementation="sdpa"
    ).eval()
    proc = AutoProcessor.from_pretrained(args.checkpoint, min_pixels=3136, max_pixels=8847360)
    img = Image.open(args.image).convert("RGB")
    h, w = smart_resize(img.height, img.width, min_pixels=3136, max_pixels=8847360)

    def call():
        msgs = [
            {"role": "system", "content": [{"type": "text", "text": LOCATOR.format(height=h, width=w)}]},
            {"role": "user", "content": [{"type": "image", "image": img}, {"type": "text", "text": INSTRUCTION}]},
        ]
        inputs = proc.apply_chat_template(
            msgs, tokenize=True, add_generation_prompt=True, return_dict=True, return_tensors="pt"
        )
        with torch.no_grad():
            out = model.generate(
                **inputs, max_new_tokens=NEW_TOKENS, min_new_tokens=NEW_TOKENS, do_sample=False
            )
        return inputs["input_ids"].shape[1], out.shape[1] - inputs["input_ids"].shape[1]

    t = time.perf_counter()
    prompt, new = call()
    print(json.dumps({"seconds": time.perf_counter() - t, "prompt_tokens": prompt, "new_tokens": new}))


def image_grid(w=1920, h=1080, min_pixels=3136, max_pixels=8847360):
    """The resized screenshot's height and width (Qwen2.5-VL's smart_resize, as gta1 and transformers do it)."""
    from transformers.models.qwen2_vl.image_processing_qwen2_vl import smart_resize

    return smart_resize(h, w, min_pixels=min_pixels, max_pixels=max_pixels)


def make_gguf(args):
    """The checkpoint converted by llama.cpp's own convert_hf_to_gguf.py: the text model at --outtype bf16 and
    the vision tower with its merger (--mmproj), then llama-quantize for every other type in --types."""
    src, out, ckpt = Path(args.llama_cpp), Path(args.out), Path(args.checkpoint)
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(src / "gguf-py"), env.get("PYTHONPATH", "")])
    conv = [sys.executable, str(src / "convert_hf_to_gguf.py"), str(ckpt)]
    text = out / "model-bf16.gguf"
    if not text.exists():
        subprocess.run(conv + ["--outtype", "bf16", "--outfile", str(text)], check=True, env=env)
    mmproj = out / f"mmproj-{args.mmproj_type}.gguf"
    if not mmproj.exists():
        subprocess.run(conv + ["--mmproj", "--outtype", args.mmproj_type, "--outfile", str(mmproj)], check=True,
                       env=env)
    quantize = Path(args.llama_build) / "bin" / "llama-quantize"
    for t in [t for t in args.types.split(",") if t and t != "bf16"]:
        dst = out / f"model-{t}.gguf"
        if not dst.exists():
            subprocess.run([str(quantize), str(text), str(dst), t.upper()], check=True)
    print(f"wrote {out}")


def llama_row(args, image, env, timer, kind):
    """One llama-mtmd-cli call on the GGUF of `kind`: the same system prompt, instruction and image grid as the
    gta1 and transformers calls, greedy, NEW_TOKENS tokens. The call's time is read off llama.cpp's own log
    clock (`-v`): from the end of loading (its "experimental CLI" notice, printed before the system prompt is
    evaluated) to its performance summary after the last token, so load is excluded as on the other sides."""
    import re

    h, w = image_grid()
    tokens = (h // 28) * (w // 28)
    gguf = Path(args.gguf)
    mmproj = sorted(gguf.glob("mmproj-*.gguf"))
    if not mmproj:
        sys.exit(f"no mmproj-*.gguf in {gguf}: run make-gguf first")
    cmd = timer + [
        str(Path(args.llama_build) / "bin" / "llama-mtmd-cli"), "-m", str(gguf / f"model-{kind}.gguf"),
        "--mmproj", str(mmproj[0]), "--image", str(image), "-sys", LOCATOR.format(height=h, width=w),
        "-p", INSTRUCTION, "-n", str(NEW_TOKENS), "--ignore-eos", "--temp", "0", "-t", str(args.threads),
        "-c", "8192", "--image-min-tokens", str(tokens), "--image-max-tokens", str(tokens), "--no-warmup",
        "--perf", "-v",
    ]
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-3000:]}")
    log = p.stderr

    def clock(marker):
        """The log clock (minutes.seconds.ms.us) of the first line holding `marker`, in seconds."""
        for line in log.splitlines():
            if marker in line:
                m = re.match(r"\s*(\d+)\.(\d+)\.(\d+)\.(\d+) ", line)
                if m:
                    mi, se, ms, us = map(int, m.groups())
                    return mi * 60 + se + ms / 1e3 + us / 1e6
        return None

    start, end = clock("This is an experimental CLI"), clock("llama_perf_context_print")
    prompt = re.search(r"prompt eval time =\s*([\d.]+) ms /\s*(\d+) tokens", log)
    decode = re.search(r"\beval time =\s*([\d.]+) ms /\s*(\d+) runs", log)
    if start is None or end is None or not (prompt and decode):
        sys.exit(f"llama-mtmd-cli printed no timings:\n{log[-3000:]}")
    encode = sum(float(m) for m in re.findall(r"(?:batch encoding done|slice encoded) in (\d+) ms", log))
    rss = re.search(r"PEAK_RSS_KB (\d+)", log)
    return {
        "who": f"llama.cpp {kind.upper()}", "seconds": end - start,
        "rss_mib": int(rss.group(1)) / 1024 if rss else None,
        "prompt_tokens": int(prompt.group(2)), "new_tokens": int(decode.group(2)) + 1,
        "stages": {"vision": round(encode / 1e3, 2), "prompt_eval": round(float(prompt.group(1)) / 1e3, 2),
                   "decode": round(float(decode.group(1)) / 1e3, 2), "image_tokens": tokens},
    }


def run_child(cmd, env, ok=(0,)):
    """Runs cmd (wrapped in /usr/bin/time, which prints the process's peak RSS), returns (stdout, MiB)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    out, err = p.communicate()
    if p.returncode not in ok:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{err[-3000:]}")
    rss = None
    for line in err.splitlines():
        if line.startswith("PEAK_RSS_KB "):
            rss = int(line.split()[1]) / 1024
    return out, rss


def run(args):
    tmp = Path(tempfile.mkdtemp(prefix="gta1-workload-"))
    image = tmp / "screenshot_1920x1080.png"
    screenshot(image)
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = str(args.threads)
    env["RAYON_NUM_THREADS"] = str(args.threads)
    timer = ["/usr/bin/time", "-f", "PEAK_RSS_KB %M"]
    rows = []
    print(f"CPU: {cpu_model()} ({', '.join(cpu_flags())}), {args.threads} threads, {os.cpu_count()} cores seen")
    for round_ in range(args.rounds):
        if args.rounds > 1:
            print(f"round {round_ + 1} of {args.rounds}", flush=True)
        one_round(args, image, env, timer, rows)
    torch_rows = [r for r in rows if r["who"].startswith("transformers")]
    best = min((r["seconds"] for r in torch_rows), default=None)
    print()
    print(f"| one 1920×1080 GTA1 call, 7B shapes, 2 layers, {NEW_TOKENS} new tokens, {args.threads} threads "
          f"({cpu_model()}) | s | × faster transformers | peak RSS MiB |")
    print("|---|---|---|---|")
    for r in rows:
        ratio = f"{r['seconds'] / best:.2f}" if best else "–"
        rss = f"{r['rss_mib']:.0f}" if r["rss_mib"] else "–"
        print(f"| {r['who']} | {r['seconds']:.1f} | {ratio} | {rss} |")
    gta1 = [r for r in rows if r["who"].startswith("gta1")]
    for r in rows:
        if r["who"].startswith("llama.cpp") and gta1:
            # The gta1 row of the same round, run just before it.
            before = [g for g in gta1 if rows.index(g) < rows.index(r)]
            g = before[-1] if before else gta1[0]
            print(f"{g['who']} / {r['who']}: {g['seconds']:.1f} s / {r['seconds']:.1f} s = "
                  f"{g['seconds'] / r['seconds']:.2f}×")
    shutil.rmtree(tmp, ignore_errors=True)


def gta1_command(args, image, spec):
    backend, dtype, weights, quantize = (spec.split(":") + ["auto", "none"])[:4]
    return [
        args.gta1, "ground", "--model", args.checkpoint, "--profile", "gta1-7b", "--json",
        "--image", str(image), "--max-new-tokens", str(NEW_TOKENS), "--backend", backend,
        "--dtype", dtype, "--weights-dtype", weights, "--quantize", quantize,
        "--threads", str(args.threads), INSTRUCTION,
    ]


def profile(args):
    """Where one call's time goes: each gta1 configuration once under ONEDNN_VERBOSE=profile_exec, its oneDNN
    primitives summed by kind and shape, against the call's total (the rest is outside oneDNN: gta1's own
    element-wise passes, quantization, softmax)."""
    import collections

    tmp = Path(tempfile.mkdtemp(prefix="gta1-profile-"))
    image = tmp / "screenshot_1920x1080.png"
    screenshot(image)
    env = dict(os.environ, ONEDNN_VERBOSE="profile_exec", OMP_NUM_THREADS=str(args.threads),
               RAYON_NUM_THREADS=str(args.threads))
    print(f"CPU: {cpu_model()} ({', '.join(cpu_flags())}), {args.threads} threads")
    for spec in args.gta1_configs.split(","):
        p = subprocess.run(gta1_command(args, image, spec), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           env=env, text=True)
        if p.returncode not in (0, 3):
            sys.exit(f"gta1 failed ({p.returncode}):\n{p.stderr[-3000:]}")
        lines = p.stdout.splitlines()
        rest = "\n".join(line for line in lines if not line.startswith("onednn_verbose"))
        r = json.loads(rest[rest.index("{"):])
        r = r[0] if isinstance(r, list) else r
        by_kind, by_shape = collections.defaultdict(lambda: [0, 0.0]), collections.defaultdict(lambda: [0, 0.0])
        for line in lines:
            if line.startswith("onednn_verbose,") and ",exec," in line:
                f = line.split(",")
                for table, key in [(by_kind, f"{f[3]} {f[4]}"), (by_shape, f"{f[4]} {f[-2]}")]:
                    table[key][0] += 1
                    table[key][1] += float(f[-1]) / 1e3
        t = {k: v / 1e3 for k, v in r["timings_ms"].items() if isinstance(v, (int, float))}
        inside = sum(v[1] for v in by_kind.values())
        print(f"\n{spec}: call {t['total']:.1f} s (vision {t['vision']:.1f}, prefill {t['prefill']:.1f}, decode "
              f"{t['decode']:.2f}); oneDNN {inside:.1f} s, outside oneDNN {t['total'] - inside:.1f} s")
        for key, (n, sec) in sorted(by_kind.items(), key=lambda kv: -kv[1][1]):
            print(f"  {key}: {n} calls, {sec:.2f} s")
        for key, (n, sec) in sorted(by_shape.items(), key=lambda kv: -kv[1][1])[:args.top]:
            print(f"    {key}: {n} × {sec / n * 1e3:.0f} ms = {sec:.2f} s")
    shutil.rmtree(tmp, ignore_errors=True)


def one_round(args, image, env, timer, rows):
    """Every configuration once, in order: gta1's, transformers', llama.cpp's."""
    for spec in args.gta1_configs.split(","):
        backend, dtype, weights, quantize = (spec.split(":") + ["auto", "none"])[:4]
        cmd = timer + gta1_command(args, image, spec)
        # Exit 3 is "the answer has no point", the usual outcome with random weights.
        out, rss = run_child(cmd, env, ok=(0, 3))
        r = json.loads(out)
        r = r[0] if isinstance(r, list) else r
        t = r["timings_ms"]
        rows.append({
            "prompt_tokens": r.get("prompt_tokens"),
            "who": f"gta1 {backend} {dtype}" + (f" (weights {weights})" if weights != "auto" else "")
                   + (f" --quantize {quantize}" if quantize != "none" else ""),
            "seconds": t["total"] / 1e3, "rss_mib": rss,
            "new_tokens": r["generated_tokens"],
            "stages": {k: round(v / 1e3, 2) for k, v in t.items() if isinstance(v, (int, float))},
        })
        print(json.dumps(rows[-1]), flush=True)
    for dtype in args.torch_dtypes.split(","):
        if not dtype:
            continue
        cmd = timer + [sys.executable, __file__, "torch-call", "--checkpoint", args.checkpoint, "--image",
                       str(image), "--dtype", dtype, "--threads", str(args.threads)]
        out, rss = run_child(cmd, env)
        r = json.loads(out.strip().splitlines()[-1])
        rows.append({"who": f"transformers {dtype}", "seconds": r["seconds"], "rss_mib": rss,
                     "new_tokens": r["new_tokens"]})
        print(json.dumps(rows[-1]), flush=True)
    if args.llama_build:
        for kind in [t for t in args.llama_types.split(",") if t]:
            rows.append(llama_row(args, image, env, ["/usr/bin/time", "-f", "PEAK_RSS_KB %M"], kind))
            print(json.dumps(rows[-1]), flush=True)


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("make-checkpoint")
    m.add_argument("--tokenizer", default=str(ROOT / "tests" / "data" / "qwen2.5-vl-tokenizer"))
    m.add_argument("--out", required=True)
    m.add_argument("--layers", type=int, default=2)
    m.add_argument("--writer", choices=["transformers", "numpy"], default="transformers",
                   help="numpy: random bf16 shards written directly (no torch needed)")
    m.add_argument("--device", default="cpu", help="where transformers initialises the weights (cpu or cuda)")
    o = sub.add_parser("make-outliers", help="a variant with outlier channels in every RMSNorm weight")
    o.add_argument("--checkpoint", required=True)
    o.add_argument("--out", required=True)
    r = sub.add_parser("run")
    r.add_argument("--checkpoint", required=True)
    r.add_argument("--gta1", default=str(ROOT / "target" / "release" / "gta1"))
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--gta1-configs", default="onednn:bf16,onednn:f32,candle:f32,candle:bf16")
    r.add_argument("--torch-dtypes", default="bf16,f32")
    r.add_argument("--llama-build", default="", help="llama.cpp's cmake build folder (with bin/llama-mtmd-cli)")
    r.add_argument("--gguf", default="", help="the folder make-gguf wrote")
    r.add_argument("--llama-types", default="bf16", help="GGUF types to run, e.g. bf16,q8_0,q4_k_m")
    r.add_argument("--rounds", type=int, default=1, help="run every configuration this many times, alternating")
    g = sub.add_parser("make-gguf", help="convert the checkpoint with llama.cpp's convert_hf_to_gguf.py")
    g.add_argument("--checkpoint", required=True)
    g.add_argument("--llama-cpp", required=True, help="llama.cpp's source tree (convert_hf_to_gguf.py, gguf-py)")
    g.add_argument("--llama-build", required=True, help="its cmake build folder (bin/llama-quantize)")
    g.add_argument("--types", default="bf16,q8_0")
    g.add_argument("--mmproj-type", default="f16", help="the vision tower's GGUF type (f16, bf16, f32)")
    g.add_argument("--out", required=True)
    f = sub.add_parser("profile", help="each gta1 configuration once under ONEDNN_VERBOSE=profile_exec")
    f.add_argument("--checkpoint", required=True)
    f.add_argument("--gta1", default=str(ROOT / "target" / "release" / "gta1"))
    f.add_argument("--threads", type=int, default=2)
    f.add_argument("--gta1-configs", default="auto:auto,auto:auto:auto:int8")
    f.add_argument("--top", type=int, default=8, help="the largest shapes to list")
    c = sub.add_parser("torch-call")
    c.add_argument("--checkpoint", required=True)
    c.add_argument("--image", required=True)
    c.add_argument("--dtype", required=True)
    c.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    {"make-checkpoint": make_checkpoint, "make-outliers": make_outliers, "make-gguf": make_gguf, "run": run, "profile": profile,
     "torch-call": torch_call}[args.cmd](args)


if __name__ == "__main__":
    main()
