#!/usr/bin/env python3
"""Times PyTorch on the tiny fixture checkpoint, for the README's side-by-side with
`cargo bench -p sinkbench-policies --bench tiny_vla` (run by hand; see README.md here).

    /tmp/ref/bin/python policies/reference/time_tiny.py tests/fixtures/tiny-ecot
"""

import json
import os
import sys
import time

import torch
from PIL import Image
from safetensors.torch import load_file
from transformers import LlamaConfig

sys.path.insert(0, os.path.dirname(__file__))
from tiny_prismatic import (ECOT_PROMPT, OPENVLA_PROMPT, TinyVla, greedy,  # noqa: E402
                            pixel_values_of)


def main(d):
    torch.set_num_threads(int(os.environ.get("THREADS", "2")))
    cfg = json.load(open(os.path.join(d, "config.json")))
    model = TinyVla(LlamaConfig(**cfg["text_config"])).float().eval()
    state = {}
    for name in sorted(f for f in os.listdir(d) if f.startswith("model-")):
        state.update({k: v.float() for k, v in load_file(os.path.join(d, name)).items()})
    model.load_state_dict(state)
    golden = json.load(open(os.path.join(d, "golden.json")))
    image = Image.open(os.path.join(d, "image.png")).convert("RGB")
    for preset, max_new in [("ecot", 1024), ("openvla", 7)]:
        ids = torch.tensor([golden["presets"][preset]["prompt_ids"]])
        times = []
        for _ in range(20):
            t = time.perf_counter()
            px = pixel_values_of(image.resize((224, 224), Image.BICUBIC))
            tokens, _, _ = greedy(model, px, ids, max_new, 2)
            times.append(time.perf_counter() - t)
        assert tokens == golden["presets"][preset]["tokens"]
        times.sort()
        print(f"{preset}: {len(tokens)} tokens, median {1000 * times[len(times) // 2]:.1f} ms per step")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/fixtures/tiny-ecot")
