#!/usr/bin/env python3
"""One training step of sinkbench's `small` model in PyTorch (eager, CPU), to time against
candle's (`cargo bench -p sinkbench-bench --bench train_small -- train_step`).

The same model and batch as the candle bench: two ViTs on 112x112 images with 14-pixel
patches (64 patches; width 96, 3 blocks of which the first 2 run, 4 heads, MLP 192; the first
with a class token, 4 registers and LayerScale, as DINOv2; the second without, as SigLIP),
their features concatenated per patch, the fused GELU projector (192 -> 768 -> 192 -> 192), and
a Llama decoder (width 192, 3 layers, 4 heads, SwiGLU 512, RMSNorm, rotate-half RoPE, vocabulary
894 + 64) over BOS, the 64 patches and 169 more text ids; cross-entropy on every text position
after BOS; AdamW. 16 frames per batch, random images and ids, float32.

    python3 -m venv .venv-torch && .venv-torch/bin/pip install torch==2.2.2 'numpy<2'
    .venv-torch/bin/python policies/reference/train_speed_torch.py [--threads 2] [--steps 8]
"""

import argparse
import math
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

IMAGE, PATCH = 112, 14
VIT = dict(dim=96, depth=3, heads=4, mlp=192)
LLM = dict(dim=192, layers=3, heads=4, mlp=512)
VOCAB = 894 + 64
TEXT, BATCH = 170, 16


class VitBlock(nn.Module):
    def __init__(self, d, heads, mlp, layer_scale):
        super().__init__()
        self.heads = heads
        self.norm1, self.norm2 = nn.LayerNorm(d, eps=1e-6), nn.LayerNorm(d, eps=1e-6)
        self.qkv, self.proj = nn.Linear(d, 3 * d), nn.Linear(d, d)
        self.fc1, self.fc2 = nn.Linear(d, mlp), nn.Linear(mlp, d)
        self.ls1 = nn.Parameter(torch.full((d,), 0.1)) if layer_scale else None
        self.ls2 = nn.Parameter(torch.full((d,), 0.1)) if layer_scale else None

    def forward(self, x):
        b, n, d = x.shape
        h = self.qkv(self.norm1(x)).reshape(b, n, 3, self.heads, d // self.heads)
        q, k, v = h.permute(2, 0, 3, 1, 4)
        a = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(d // self.heads), -1) @ v
        a = self.proj(a.transpose(1, 2).reshape(b, n, d))
        x = x + (a * self.ls1 if self.ls1 is not None else a)
        m = self.fc2(F.gelu(self.fc1(self.norm2(x))))
        return x + (m * self.ls2 if self.ls2 is not None else m)


class Vit(nn.Module):
    def __init__(self, dino):
        super().__init__()
        d = VIT["dim"]
        self.patch = nn.Linear(3 * PATCH * PATCH, d)
        self.prefix = nn.Parameter(torch.randn(1, 5 if dino else 0, d) * 0.02)
        self.pos = nn.Parameter(torch.randn(1, (IMAGE // PATCH) ** 2, d) * 0.02)
        self.blocks = nn.ModuleList(
            [VitBlock(d, VIT["heads"], VIT["mlp"], dino) for _ in range(VIT["depth"] - 1)]
        )

    def forward(self, px):
        b, g = px.shape[0], IMAGE // PATCH
        p = px.reshape(b, 3, g, PATCH, g, PATCH).permute(0, 2, 4, 1, 3, 5).reshape(b, g * g, -1)
        x = torch.cat([self.prefix.expand(b, -1, -1), self.patch(p) + self.pos], 1)
        for blk in self.blocks:
            x = blk(x)
        return x[:, self.prefix.shape[1]:]


def rope(x, cos, sin):
    half = x.shape[-1] // 2
    rotated = torch.cat([-x[..., half:], x[..., :half]], -1)
    return x * cos + rotated * sin


class LlamaLayer(nn.Module):
    def __init__(self, d, heads, mlp):
        super().__init__()
        self.heads = heads
        self.n1, self.n2 = RMS(d), RMS(d)
        self.q, self.k, self.v, self.o = (nn.Linear(d, d, bias=False) for _ in range(4))
        self.gate, self.up = nn.Linear(d, mlp, bias=False), nn.Linear(d, mlp, bias=False)
        self.down = nn.Linear(mlp, d, bias=False)

    def forward(self, x, cos, sin, mask):
        b, t, d = x.shape
        hd = d // self.heads
        h = self.n1(x)
        split = lambda y: y.reshape(b, t, self.heads, hd).transpose(1, 2)
        q, k, v = rope(split(self.q(h)), cos, sin), rope(split(self.k(h)), cos, sin), split(self.v(h))
        a = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(hd) + mask, -1) @ v
        x = x + self.o(a.transpose(1, 2).reshape(b, t, d))
        h = self.n2(x)
        return x + self.down(F.silu(self.gate(h)) * self.up(h))


class RMS(nn.Module):
    def __init__(self, d):
        super().__init__()
        self.w = nn.Parameter(torch.ones(d))

    def forward(self, x):
        return x * torch.rsqrt(x.pow(2).mean(-1, keepdim=True) + 1e-6) * self.w


class Model(nn.Module):
    def __init__(self):
        super().__init__()
        d, vd = LLM["dim"], 2 * VIT["dim"]
        self.vits = nn.ModuleList([Vit(True), Vit(False)])
        self.proj = nn.Sequential(nn.Linear(vd, 4 * vd), nn.GELU(), nn.Linear(4 * vd, d), nn.GELU(), nn.Linear(d, d))
        self.embed = nn.Embedding(VOCAB, d)
        self.layers = nn.ModuleList([LlamaLayer(d, LLM["heads"], LLM["mlp"]) for _ in range(LLM["layers"])])
        self.norm, self.head = RMS(d), nn.Linear(d, VOCAB, bias=False)

    def forward(self, px, ids):
        patches = self.proj(torch.cat([v(px) for v in self.vits], -1))
        text = self.embed(ids)
        x = torch.cat([text[:, :1], patches, text[:, 1:]], 1)
        t, hd = x.shape[1], LLM["dim"] // LLM["heads"]
        inv = 1.0 / (10000 ** (torch.arange(0, hd, 2).float() / hd))
        f = torch.outer(torch.arange(t).float(), inv)
        cos, sin = torch.cat([f.cos()] * 2, -1), torch.cat([f.sin()] * 2, -1)
        mask = torch.full((t, t), float("-inf")).triu(1)
        for layer in self.layers:
            x = layer(x, cos, sin, mask)
        return self.head(self.norm(x))[:, patches.shape[1]:-1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=8)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    model = Model()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4, betas=(0.9, 0.95), weight_decay=0.01)
    px = torch.randn(BATCH, 3, IMAGE, IMAGE)
    ids = torch.randint(3, VOCAB - 64, (BATCH, TEXT))
    params = sum(p.numel() for p in model.parameters())

    def step():
        logits = model(px, ids)
        loss = F.cross_entropy(logits.reshape(-1, VOCAB), ids[:, 1:].reshape(-1))
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()

    step()  # warm-up
    times = []
    for _ in range(a.steps):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    times.sort()
    median = times[len(times) // 2]
    print(f"torch {torch.__version__}, {a.threads} threads, {params / 1e6:.2f} M parameters: "
          f"{median:.3f} s a step (median of {a.steps}), {BATCH / median:.1f} samples/s")


if __name__ == "__main__":
    main()
