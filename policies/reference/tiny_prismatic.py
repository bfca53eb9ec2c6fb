#!/usr/bin/env python3
"""Builds a tiny OpenVLA/ECoT checkpoint with the reference libraries and records golden outputs.

Run by hand, never by CI (see policies/reference/README.md):

    python -m venv /tmp/ref && /tmp/ref/bin/pip install -r policies/reference/requirements.txt
    /tmp/ref/bin/python policies/reference/tiny_prismatic.py tests/fixtures/tiny-ecot

The architecture is OpenVLA's `dinosiglip-vit-so-224px` + `llama2-7b-pure` exactly as
Prismatic's HF port (`prismatic/extern/hf/modeling_prismatic.py`) builds it, only narrower:

- vision: timm's own factories for `vit_large_patch14_reg4_dinov2.lvd142m` and
  `vit_so400m_patch14_siglip_224` (num_classes=0, img_size=224) with embed_dim/depth/num_heads
  overridden; features from the second-to-last block (`get_intermediate_layers(n={depth-2})`),
  prefix tokens dropped, no final norm; LayerScale's `gamma` renamed `scale_factor` as the HF
  port does; the two feature sets concatenated per patch.
- projector: the fused GELU MLP (fc1: D -> 4D, GELU, fc2: 4D -> llm, GELU, fc3: llm -> llm).
- language model: transformers' LlamaForCausalLM, vocabulary 32064 (32000 padded to 64),
  projected patches inserted after BOS.
- tokenizer: a Llama-2-shaped tokenizer.json (BPE with byte fallback, `<unk>`/`<s>`/`</s>` at
  0/1/2, the 256 byte tokens at 3..258, `▁` at 29871, `<PAD>` at 32000); its merges are learnt
  from the prompts below and the rest of the 32000 ids are filler CJK characters, as Llama-2's
  last ids are (the action tokens live there).

So that greedy decoding is meaningful (and robust to float noise), the weights are fitted for a
few hundred steps to answer the ECoT prompt with a full reasoning chain and action tokens, and
the OpenVLA prompt with seven action tokens. They are saved in bfloat16 under the checkpoint's
real key names, in two shards with an index; every golden output is then recomputed in float32
from the bfloat16 weights, as the Rust side computes.
"""

import json
import math
import os
import sys
from functools import partial

import numpy as np
import timm
import torch
import torch.nn as nn
from PIL import Image
from safetensors.torch import save_file
from tokenizers import Tokenizer, decoders, models, normalizers, processors, trainers
from transformers import LlamaConfig, LlamaForCausalLM

SEED = 0
SYSTEM_PROMPT = (
    "A chat between a curious user and an artificial intelligence assistant. The assistant gives "
    "helpful, detailed, and polite answers to the user's questions."
)
INSTRUCTION = "put the carrot on the plate"
QUESTION = f"What action should the robot take to {INSTRUCTION}?"
ECOT_PROMPT = f"{SYSTEM_PROMPT} USER: {QUESTION} ASSISTANT: TASK:"
OPENVLA_PROMPT = f"In: {QUESTION}\nOut:"
CHAIN = (
    " put the carrot on the plate. PLAN: move to the carrot, grasp the carrot, move the carrot "
    "to the plate, release the carrot. VISIBLE OBJECTS: a carrot [102, 131, 131, 160], a plate "
    "[150, 140, 200, 190] SUBTASK REASONING: the carrot is not in the gripper yet. SUBTASK: grasp "
    "the carrot MOVE REASONING: the carrot is below and to the left of the gripper. MOVE: move "
    "left down GRIPPER POSITION: [120, 86, 116, 90, 112, 95, 108, 100, 104, 104] ACTION:"
)
# Normalized actions in [-1, 1] the fitted model answers with (gripper last, 1 = open).
ECOT_ACTION = [-0.5, 0.25, -0.75, 0.0, 0.1, -0.2, 1.0]
OPENVLA_ACTION = [0.3, -0.6, 0.5, -0.1, 0.0, 0.4, 0.0]

VOCAB = 32000
PAD_TO = 64
SPACE_ID = 29871  # Llama-2's "▁"
DINO = dict(embed_dim=32, depth=3, num_heads=2)
SIGLIP = dict(embed_dim=48, depth=3, num_heads=3)
LLAMA = dict(hidden_size=32, intermediate_size=86, num_hidden_layers=2, num_attention_heads=4)
TIMM_IDS = ["vit_large_patch14_reg4_dinov2.lvd142m", "vit_so400m_patch14_siglip_224"]

# bridge_orig statistics (OpenVLA's dataset_statistics.json for the Bridge checkpoints).
BRIDGE_ORIG = {
    "action": {
        "q01": [-0.02872725307941437, -0.04170349963009357, -0.026093858778476715,
                -0.08092105075716972, -0.09288699507713317, -0.20718276381492615, 0.0],
        "q99": [0.028309678435325586, 0.040855254605412394, 0.040161586627364146,
                0.08192047759890528, 0.07792850524187081, 0.20382574498653397, 1.0],
        "mean": [0.0002334194869035855, 0.00013004911306779832, -0.00012762474943883717,
                 -0.0001556558854645118, -0.0004039328487124294, 0.00023557482927571982,
                 0.5764579176902771],
        "std": [0.009765930473804474, 0.013689135201275349, 0.012667362578213215,
                0.028534092009067535, 0.030637972056865692, 0.07691419124603271,
                0.4973701536655426],
        "max": [0.41691166162490845, 0.25864794850349426, 0.21218234300613403,
                3.122201919555664, 1.8618112802505493, 6.280478477478027, 1.0],
        "min": [-0.4007510244846344, -0.13874775171279907, -0.22553899884223938,
                -3.2010786533355713, -1.8618112802505493, -6.279075622558594, 0.0],
        "mask": [True, True, True, True, True, True, False],
    },
}


# --- tokenizer -------------------------------------------------------------------------------
def build_tokenizer():
    corpus = [ECOT_PROMPT + CHAIN, OPENVLA_PROMPT, SYSTEM_PROMPT, CHAIN] * 4
    tok = Tokenizer(models.BPE(unk_token="<unk>", byte_fallback=True, fuse_unk=True))
    tok.normalizer = normalizers.Sequence([normalizers.Prepend("▁"), normalizers.Replace(" ", "▁")])
    trainer = trainers.BpeTrainer(vocab_size=600, special_tokens=["<unk>", "<s>", "</s>"],
                                  initial_alphabet=["▁"], max_token_length=6,
                                  show_progress=False)
    tok.train_from_iterator(corpus, trainer)
    learnt = json.loads(tok.to_str())["model"]
    # Lay the vocabulary out as Llama-2 does.
    vocab = {"<unk>": 0, "<s>": 1, "</s>": 2}
    for b in range(256):
        vocab[f"<0x{b:02X}>"] = 3 + b
    ordered = sorted(learnt["vocab"].items(), key=lambda kv: kv[1])
    next_id = 259
    for piece, _ in ordered:
        if piece in vocab:
            continue
        if piece == "▁":
            vocab[piece] = SPACE_ID
            continue
        vocab[piece] = next_id
        next_id += 1
    assert next_id < SPACE_ID
    cjk = 0x4E00
    for i in range(VOCAB):
        if i in vocab.values():
            continue
        while chr(cjk) in vocab:
            cjk += 1
        vocab[chr(cjk)] = i
        cjk += 1
    assert sorted(vocab.values()) == list(range(VOCAB))
    merges = [tuple(m.split(" ")) if isinstance(m, str) else tuple(m) for m in learnt["merges"]]
    llama = Tokenizer(models.BPE(vocab=vocab, merges=merges, unk_token="<unk>",
                                 byte_fallback=True, fuse_unk=True))
    llama.normalizer = normalizers.Sequence([normalizers.Prepend("▁"), normalizers.Replace(" ", "▁")])
    llama.decoder = decoders.Sequence([decoders.Replace("▁", " "), decoders.ByteFallback(),
                                       decoders.Fuse(), decoders.Strip(" ", 1, 0)])
    llama.add_special_tokens(["<unk>", "<s>", "</s>"])
    llama.post_processor = processors.TemplateProcessing(single="<s> $A", pair="<s> $A <s> $B",
                                                         special_tokens=[("<s>", 1)])
    llama.add_special_tokens(["<PAD>"])
    assert llama.token_to_id("<PAD>") == VOCAB
    return llama


# --- model -----------------------------------------------------------------------------------
def ls_apply_patch(module):
    module.scale_factor = nn.Parameter(module.gamma.clone())
    module.forward = (lambda self, x: x * self.scale_factor).__get__(module)
    del module.gamma


class VisionBackbone(nn.Module):
    def __init__(self, dino=None, siglip=None):
        super().__init__()
        dino = DINO if dino is None else dino
        siglip = SIGLIP if siglip is None else siglip
        self.featurizer = timm.create_model(TIMM_IDS[0], pretrained=False, num_classes=0,
                                            img_size=224, **dino)
        self.fused_featurizer = timm.create_model(TIMM_IDS[1], pretrained=False, num_classes=0,
                                                  img_size=224, **siglip)
        for vit in (self.featurizer, self.fused_featurizer):
            n = len(vit.blocks) - 2
            vit.forward = (lambda v, n: (lambda x: v.get_intermediate_layers(x, n={n})[0]))(vit, n)
            for m in vit.modules():
                if isinstance(m, timm.models.vision_transformer.LayerScale):
                    with torch.no_grad():
                        m.gamma.uniform_(0.5, 1.5)
                    ls_apply_patch(m)

    def forward(self, pixel_values):
        img, img_fused = torch.split(pixel_values, [3, 3], dim=1)
        return torch.cat([self.featurizer(img), self.fused_featurizer(img_fused)], dim=2)


class Projector(nn.Module):
    def __init__(self, vision_dim, llm_dim):
        super().__init__()
        self.fc1 = nn.Linear(vision_dim, 4 * vision_dim)
        self.fc2 = nn.Linear(4 * vision_dim, llm_dim)
        self.fc3 = nn.Linear(llm_dim, llm_dim)
        self.act_fn1, self.act_fn2 = nn.GELU(), nn.GELU()

    def forward(self, x):
        return self.fc3(self.act_fn2(self.fc2(self.act_fn1(self.fc1(x)))))


class TinyVla(nn.Module):
    """OpenVLA's composition; `dino`/`siglip` override timm's sizes (the tiny ones by default,
    `{}` for the real ones)."""

    def __init__(self, text_config, dino=None, siglip=None):
        super().__init__()
        self.vision_backbone = VisionBackbone(dino, siglip)
        vision_dim = (self.vision_backbone.featurizer.embed_dim
                      + self.vision_backbone.fused_featurizer.embed_dim)
        self.projector = Projector(vision_dim, text_config.hidden_size)
        self.language_model = LlamaForCausalLM(text_config)

    def multimodal_embeds(self, pixel_values, input_ids):
        patches = self.projector(self.vision_backbone(pixel_values))
        embeds = self.language_model.get_input_embeddings()(input_ids)
        return torch.cat([embeds[:, :1], patches, embeds[:, 1:]], dim=1), patches


def pixel_values_of(img224):
    """Prismatic's dinosiglip transform after the resize: ImageNet then SigLIP normalization."""
    x = torch.from_numpy(np.asarray(img224, dtype=np.float32) / 255.0).permute(2, 0, 1)
    mean, std = torch.tensor([0.485, 0.456, 0.406]), torch.tensor([0.229, 0.224, 0.225])
    dino = (x - mean[:, None, None]) / std[:, None, None]
    siglip = (x - 0.5) / 0.5
    return torch.cat([dino, siglip], dim=0)[None]


def action_tokens(values):
    bins = np.linspace(-1, 1, 256)
    return [int(VOCAB - np.digitize(np.clip(v, -1, 1), bins)) for v in values]


def test_image():
    """A deterministic 256x256 scene: a counter, a 'carrot' and a 'plate'."""
    rng = np.random.default_rng(SEED)
    y, x = np.mgrid[0:256, 0:256]
    img = np.stack([90 + 0.3 * x, 80 + 0.2 * y, 70 + 0.1 * (x + y)], axis=-1)
    img[(x - 175) ** 2 + (y - 165) ** 2 < 25 ** 2] = [225, 225, 230]
    img[(102 <= x) & (x <= 131) & (131 <= y) & (y <= 160) & (np.abs((x - 102) - (y - 131)) < 6)] = [
        240, 120, 30]
    img = img + rng.normal(0, 4, img.shape)
    return Image.fromarray(np.clip(img, 0, 255).astype(np.uint8))


@torch.no_grad()
def greedy(model, pixel_values, ids, max_new, eos):
    embeds, _ = model.multimodal_embeds(pixel_values, ids)
    out = model.language_model(inputs_embeds=embeds, use_cache=True)
    first_logits = out.logits[0, -1].clone()
    tokens, margins = [], []
    logits, past = out.logits[0, -1], out.past_key_values
    for _ in range(max_new):
        top2 = torch.topk(logits, 2).values
        margins.append(float(top2[0] - top2[1]))
        nxt = int(torch.argmax(logits))
        tokens.append(nxt)
        if nxt == eos:
            break
        out = model.language_model(input_ids=torch.tensor([[nxt]]), past_key_values=past,
                                   use_cache=True)
        logits, past = out.logits[0, -1], out.past_key_values
    return tokens, first_logits, min(margins)


def main(out_dir):
    torch.manual_seed(SEED)
    os.makedirs(out_dir, exist_ok=True)
    tok = build_tokenizer()

    text_config = LlamaConfig(vocab_size=VOCAB + PAD_TO, max_position_embeddings=2048,
                              rms_norm_eps=1e-5, rope_theta=10000.0, pad_token_id=VOCAB,
                              bos_token_id=1, eos_token_id=2, tie_word_embeddings=False,
                              num_key_value_heads=LLAMA["num_attention_heads"],
                              torch_dtype="bfloat16", **LLAMA)
    model = TinyVla(text_config).float()

    image = test_image()
    img224 = image.resize((224, 224), Image.BICUBIC)  # Prismatic's resize-naive (bicubic)
    pixel_values = pixel_values_of(img224)

    def prompt_ids(prompt):
        ids = tok.encode(prompt).ids
        if ids[-1] != SPACE_ID:  # predict_action's rule
            ids = ids + [SPACE_ID]
        return ids

    ecot_ids = prompt_ids(ECOT_PROMPT)
    openvla_ids = prompt_ids(OPENVLA_PROMPT)
    chain_ids = tok.encode(CHAIN, add_special_tokens=False).ids
    ecot_target = chain_ids + action_tokens(ECOT_ACTION) + [2]
    openvla_target = action_tokens(OPENVLA_ACTION) + [2]

    # Fit the weights to the two answers (teacher forcing, cross-entropy on the answer only).
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    samples = [(ecot_ids, ecot_target), (openvla_ids, openvla_target)]
    for step in range(400):
        total = 0.0
        for prompt, target in samples:
            ids = torch.tensor([prompt + target[:-1]])
            embeds, _ = model.multimodal_embeds(pixel_values, ids)
            logits = model.language_model(inputs_embeds=embeds).logits[0]
            start = embeds.shape[1] - len(target)
            loss = nn.functional.cross_entropy(logits[start:], torch.tensor(target))
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss)
        if step % 50 == 0 or total < 1e-3:
            print(f"step {step}: loss {total:.5f}")
        if total < 1e-3:
            break

    # Round to bfloat16 (the checkpoints' dtype) and compute every golden output from that.
    state = {k: v.detach().to(torch.bfloat16).contiguous() for k, v in model.state_dict().items()}
    model.load_state_dict({k: v.float() for k, v in state.items()})
    model.eval()

    shard_a = {k: v for k, v in state.items() if not k.startswith("language_model.")}
    shard_b = {k: v for k, v in state.items() if k.startswith("language_model.")}
    names = ["model-00001-of-00002.safetensors", "model-00002-of-00002.safetensors"]
    for name, shard in zip(names, [shard_a, shard_b]):
        save_file(shard, os.path.join(out_dir, name), metadata={"format": "pt"})
    weight_map = {k: names[0] for k in shard_a} | {k: names[1] for k in shard_b}
    total_size = sum(v.numel() * 2 for v in state.values())
    with open(os.path.join(out_dir, "model.safetensors.index.json"), "w") as f:
        json.dump({"metadata": {"total_size": total_size}, "weight_map": weight_map}, f, indent=2)

    config = {
        "architectures": ["OpenVLAForActionPrediction"],
        "model_type": "openvla",
        "vision_backbone_id": "dinosiglip-vit-so-224px",
        "llm_backbone_id": "llama2-7b-pure",
        "arch_specifier": "no-align+fused-gelu-mlp",
        "use_fused_vision_backbone": True,
        "image_resize_strategy": "resize-naive",
        "image_sizes": [224, 224],
        "timm_model_ids": TIMM_IDS,
        "timm_override_act_layers": [None, None],
        # sinkbench's one addition: head counts cannot be read off tensor shapes, and these
        # tiny backbones are not the sizes their timm ids name.
        "sinkbench_timm_num_heads": [DINO["num_heads"], SIGLIP["num_heads"]],
        "llm_max_length": 2048,
        "pad_token_id": VOCAB,
        "pad_to_multiple_of": PAD_TO,
        "n_action_bins": 256,
        "norm_stats": {"bridge_orig": BRIDGE_ORIG},
        "output_projector_states": False,
        "text_config": text_config.to_diff_dict() | {"model_type": "llama"},
        "torch_dtype": "bfloat16",
    }
    with open(os.path.join(out_dir, "config.json"), "w") as f:
        json.dump(config, f, indent=2)
    with open(os.path.join(out_dir, "dataset_statistics.json"), "w") as f:
        json.dump({"bridge_orig": BRIDGE_ORIG}, f, indent=2)
    tok.save(os.path.join(out_dir, "tokenizer.json"))
    with open(os.path.join(out_dir, "tokenizer_config.json"), "w") as f:
        json.dump({"add_bos_token": True, "add_eos_token": False, "bos_token": "<s>",
                   "eos_token": "</s>", "pad_token": "<PAD>", "unk_token": "<unk>",
                   "model_max_length": 2048, "tokenizer_class": "LlamaTokenizer"}, f, indent=2)
    image.save(os.path.join(out_dir, "image.png"))
    img224.save(os.path.join(out_dir, "image_224.png"))

    with torch.no_grad():
        dino = model.vision_backbone.featurizer(pixel_values[:, :3])
        siglip = model.vision_backbone.fused_featurizer(pixel_values[:, 3:])
        projected = model.projector(torch.cat([dino, siglip], dim=2))
    golden = {"dino_features": dino[0], "siglip_features": siglip[0], "projector": projected[0]}
    record = {"instruction": INSTRUCTION, "presets": {}}
    for preset, prompt, ids, max_new in [("ecot", ECOT_PROMPT, ecot_ids, 1024),
                                         ("openvla", OPENVLA_PROMPT, openvla_ids, 7)]:
        tokens, first_logits, margin = greedy(model, pixel_values, torch.tensor([ids]), max_new, 2)
        assert margin > 0.05, f"{preset}: greedy margin {margin} too small for a golden test"
        golden[f"{preset}_first_logits"] = first_logits
        body = tokens[:-1] if tokens[-1] == 2 else tokens
        act = body[-7:]
        norm = [float(np.linspace(-1, 1, 256)[:-1][np.clip(VOCAB - t - 1, 0, 254)]
                      + 1 / 255) for t in act]
        q01 = np.array(BRIDGE_ORIG["action"]["q01"])
        q99 = np.array(BRIDGE_ORIG["action"]["q99"])
        mask = np.array(BRIDGE_ORIG["action"]["mask"])
        unnorm = np.where(mask, 0.5 * (np.array(norm) + 1) * (q99 - q01) + q01, norm)
        record["presets"][preset] = {
            "prompt": prompt,
            "prompt_ids": ids,
            "tokens": tokens,
            "text": tok.decode(tokens, skip_special_tokens=True),
            "action_normalized": norm,
            "action": unnorm.tolist(),
            "min_greedy_margin": margin,
        }
        print(preset, record["presets"][preset]["text"][:120], unnorm.round(4).tolist())
    save_file({k: v.contiguous() for k, v in golden.items()}, os.path.join(out_dir, "golden.safetensors"))
    with open(os.path.join(out_dir, "golden.json"), "w") as f:
        json.dump(record, f, indent=2, ensure_ascii=False)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/fixtures/tiny-ecot")
