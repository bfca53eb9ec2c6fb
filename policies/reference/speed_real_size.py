#!/usr/bin/env python3
"""The real-size OpenVLA architecture (DINOv2 ViT-L/14-reg4 + SigLIP SO400M/14 + Llama-2-7B,
7.5 B parameters) with random bfloat16 weights: writes it as a checkpoint folder sinkbench
loads, and times PyTorch's greedy decoding on it, for the README's side-by-side with
`sinkbench vla --device cuda`. Run by hand on a GPU machine (about 16 GB of GPU memory and
15 GB of disk):

    pip install -r policies/reference/requirements.txt
    python policies/reference/speed_real_size.py /tmp/real-size --tokens 64
    cargo build --release --features sinkbench-bench/cuda
    target/release/sinkbench vla --checkpoint /tmp/real-size --device cuda --preset openvla \\
        --image tests/fixtures/tiny-ecot/image.png --instruction "put the carrot on the plate" \\
        --max-new-tokens 64

`--small` builds a 2-layer, narrow version instead, to check the script itself on a CPU.
The tokenizer is the tiny fixture's (Llama-2-shaped, the same 32000 + <PAD> ids).
"""

import argparse
import json
import os
import shutil
import sys
import time

import torch
from PIL import Image
from safetensors.torch import save_file
from transformers import LlamaConfig

sys.path.insert(0, os.path.dirname(__file__))
from tiny_prismatic import (BRIDGE_ORIG, OPENVLA_PROMPT, PAD_TO, TIMM_IDS, VOCAB,  # noqa: E402
                            TinyVla, pixel_values_of)

FIXTURE = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "fixtures", "tiny-ecot")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--tokens", type=int, default=64)
    ap.add_argument("--small", action="store_true")
    args = ap.parse_args()
    device = "cuda" if torch.cuda.is_available() else "cpu"
    torch.manual_seed(0)
    if args.small:
        llama = dict(hidden_size=256, intermediate_size=688, num_hidden_layers=2,
                     num_attention_heads=4)
        dino, siglip = dict(embed_dim=64, depth=3, num_heads=2), dict(embed_dim=72, depth=3, num_heads=2)
    else:
        llama, dino, siglip = {}, {}, {}  # LlamaConfig's and timm's defaults: the 7B sizes
    text_config = LlamaConfig(vocab_size=VOCAB + PAD_TO, pad_token_id=VOCAB, **llama)
    with torch.device(device):
        model = TinyVla(text_config, dino, siglip).to(torch.bfloat16).eval()
    n = sum(p.numel() for p in model.parameters())
    print(f"{n / 1e9:.2f} B parameters on {device}")

    os.makedirs(args.out, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    save_file(state, os.path.join(args.out, "model.safetensors"), metadata={"format": "pt"})
    config = json.load(open(os.path.join(FIXTURE, "config.json")))
    config["text_config"] = text_config.to_diff_dict() | {"model_type": "llama"}
    config["timm_model_ids"] = TIMM_IDS
    if args.small:
        config["sinkbench_timm_num_heads"] = [dino["num_heads"], siglip["num_heads"]]
    else:
        config.pop("sinkbench_timm_num_heads", None)
    config["norm_stats"] = {"bridge_orig": BRIDGE_ORIG}
    json.dump(config, open(os.path.join(args.out, "config.json"), "w"), indent=2)
    shutil.copy(os.path.join(FIXTURE, "tokenizer.json"), args.out)

    image = Image.open(os.path.join(FIXTURE, "image.png")).convert("RGB")
    ids = json.load(open(os.path.join(FIXTURE, "golden.json")))["presets"]["openvla"]["prompt_ids"]
    ids = torch.tensor([ids], device=device)
    with torch.no_grad():
        for run in range(3):
            if device == "cuda":
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            px = pixel_values_of(image.resize((224, 224), Image.BICUBIC)).to(device, torch.bfloat16)
            embeds, _ = model.multimodal_embeds(px, ids)
            out = model.language_model(inputs_embeds=embeds, use_cache=True)
            tokens = []
            logits, past = out.logits[0, -1], out.past_key_values
            for _ in range(args.tokens):
                nxt = int(torch.argmax(logits))
                tokens.append(nxt)
                out = model.language_model(input_ids=torch.tensor([[nxt]], device=device),
                                           past_key_values=past, use_cache=True)
                logits, past = out.logits[0, -1], out.past_key_values
            if device == "cuda":
                torch.cuda.synchronize()
            dt = time.perf_counter() - t0
            print(f"run {run}: {len(tokens)} tokens in {dt:.2f} s, {len(tokens) / dt:.1f} tokens/s "
                  f"(PyTorch {torch.__version__}, bf16, eager)")


if __name__ == "__main__":
    main()
