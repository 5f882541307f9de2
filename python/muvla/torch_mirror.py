"""muvla's model in plain PyTorch (eager), written from the C++ one (src/model/vla.cc) line by
line: the reference that the C++ model is checked against and raced.

It needs only `torch` (Debian's python3-torch), not the `_muvla` extension:

    from muvla.torch_mirror import load_run
    model = load_run("models/recall/rc5-k2-ft")          # a run or checkpoint directory
    out = model(images, proprio, text, text_len, memory)  # a dict of the VlaOutput tensors

The module's parameter names are the C++ module's, so a checkpoint's model.safetensors loads
with `load_state_dict(strict=True)`. The objective (`objective`) and the TBPTT window
(`window_loss`) mirror src/train/loss_terms.cc and Trainer::TrainStep. test_torch_mirror.py
checks both against the C++ model to 1e-4 (forward) and 1e-3 (gradients); bench/race_pytorch.py
times them against it.
"""
import json
import math
import os
import struct

import torch
import torch.nn as nn
import torch.nn.functional as F

PAD, BOS, STOP, UNK = 0, 1, 2, 3  # model::Tokenizer's special ids

# ModelConfig's defaults (src/model/config.h): a checkpoint written before a field existed
# lacks it, and ModelConfig::FromJson fills it from these (test_torch_mirror.py checks them
# against the C++ defaults).
DEFAULT_CONFIG = {
    "action_dim": 7,
    "action_queries": True,
    "chunk": 8,
    "cue_classes": 0,
    "device": "cpu",
    "dtype": "float32",
    "compute": "float32",
    "first_frame": False,
    "goal_head": False,
    "goal_pointer": False,
    "goal_reads_memory": False,
    "goal_to_action": False,
    "head_blocks": 2,
    "heads": 4,
    "image_size": 32,
    "keypoint_channels": 32,
    "keypoint_features": False,
    "keypoint_presence": False,
    "keypoint_stride": 2,
    "keypoint_temperature": 1.0,
    "keypoints": 0,
    "layers": 4,
    "lora_alpha": 16.0,
    "lora_rank": 0,
    "mask_mode": "custom",
    "max_text_tokens": 48,
    "memory_init_std": 0.02,
    "memory_tokens": 8,
    "memory_write_scale": 1.0,
    "mlp_hidden": 344,
    "norm_eps": 1e-5,
    "num_cameras": 2,
    "object_slots": 0,
    "object_tied_keypoints": False,
    "patch_size": 8,
    "proprio_dim": 7,
    "readout_norm": "layer",
    "rope_theta": 10000.0,
    "vision_norm": False,
    "vit_heads": 4,
    "vit_layers": 2,
    "vit_mlp": 128,
    "vit_stem": "patch",
    "vit_width": 64,
    "vocab_size": 256,
    "width": 128,
}

_DTYPES = {"F32": torch.float32, "F64": torch.float64, "BF16": torch.bfloat16, "F16": torch.float16,
           "I64": torch.int64, "I32": torch.int32, "I16": torch.int16, "I8": torch.int8,
           "U8": torch.uint8, "BOOL": torch.bool}


def read_safetensors(path):
    """(tensors by name, metadata) of a safetensors file (docs/FORMATS.md; the format muvla
    writes). Checks the header's offsets against the file; raises ValueError naming the file."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 8:
        raise ValueError(f"{path}: too short for a safetensors header")
    (n,) = struct.unpack("<Q", data[:8])
    if n > len(data) - 8:
        raise ValueError(f"{path}: header length {n} exceeds the file ({len(data)} bytes)")
    header = json.loads(data[8:8 + n].decode("utf-8"))
    base = 8 + n
    meta = header.pop("__metadata__", {}) or {}
    tensors = {}
    for name, info in header.items():
        dtype = _DTYPES.get(info["dtype"])
        if dtype is None:
            raise ValueError(f"{path}: tensor '{name}' has dtype {info['dtype']}, not one of "
                             f"{sorted(_DTYPES)}")
        begin, end = info["data_offsets"]
        shape = [int(s) for s in info["shape"]]
        count = math.prod(shape)
        size = torch.empty((), dtype=dtype).element_size()
        if not (0 <= begin <= end <= len(data) - base) or end - begin != count * size:
            raise ValueError(f"{path}: tensor '{name}' has offsets [{begin}, {end}) that do not "
                             f"hold {shape} {info['dtype']} in {len(data) - base} bytes")
        raw = bytearray(data[base + begin:base + end])
        t = torch.frombuffer(raw, dtype=dtype) if count else torch.empty(0, dtype=dtype)
        tensors[name] = t.reshape(shape).clone()
    return tensors, meta


_COMPUTE = {"float32": torch.float32, "bfloat16": torch.bfloat16}


def matmul_in(a, b, compute):
    """a · b with both rounded to `compute`, the result in a's dtype (model::MatmulIn);
    float32 rounds nothing."""
    if compute == torch.float32 or a.dtype == compute:
        return torch.matmul(a, b)
    return torch.matmul(a.to(compute), b.to(compute)).to(a.dtype)


def conv2d_in(conv, x, compute):
    """A zero-padded nn.Conv2d computed in `compute` (model::Conv2dIn); float32 rounds nothing."""
    if compute == torch.float32 or x.dtype == compute:
        return conv(x)
    bias = None if conv.bias is None else conv.bias.to(compute)
    return F.conv2d(x.to(compute), conv.weight.to(compute), bias, conv.stride, conv.padding,
                    conv.dilation, conv.groups).to(x.dtype)


def cell_centres(n, dtype=torch.float32):
    """The centres of n equal cells spanning [-1, 1] (model::CellCentres)."""
    return (torch.arange(n, dtype=dtype) + 0.5) / n * 2.0 - 1.0


class LoraLinear(nn.Module):
    """y = x Wᵀ + b (+ (alpha / r) · (x Aᵀ) Bᵀ with rank r > 0), as model::LoraLinear."""

    def __init__(self, fan_in, fan_out, bias=True, rank=0, alpha=16.0):
        super().__init__()
        bound = 1.0 / math.sqrt(fan_in)
        self.weight = nn.Parameter(torch.empty(fan_out, fan_in).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(fan_out).uniform_(-bound, bound)) if bias else None
        self.rank, self.scaling = rank, (alpha / rank if rank > 0 else 0.0)
        self.compute = torch.float32
        if rank > 0:
            self.lora_a = nn.Parameter(torch.randn(rank, fan_in) / rank)
            self.lora_b = nn.Parameter(torch.zeros(fan_out, rank))

    def forward(self, x):
        c = self.compute
        rounds = c != torch.float32 and x.dtype != c
        cast = (lambda t: t.to(c)) if rounds else (lambda t: t)
        xc = cast(x)
        y = F.linear(xc, cast(self.weight), None if self.bias is None else cast(self.bias))
        if self.rank > 0:
            y = y + torch.matmul(torch.matmul(xc, cast(self.lora_a).t()), cast(self.lora_b).t()) \
                * self.scaling
        return y.to(x.dtype)


class RmsNorm(nn.Module):
    def __init__(self, width, eps):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(width))
        self.eps = eps

    def forward(self, x):
        low = x.dtype in (torch.bfloat16, torch.float16)
        xf = x.float() if low else x
        y = xf * torch.rsqrt(xf.pow(2).mean(-1, keepdim=True) + self.eps)
        return y.to(x.dtype) * self.weight


def apply_rope(x, theta):
    """Llama's rotate-half RoPE on x (B, h, L, dh) at positions 0..L-1 (model::ApplyRope)."""
    L, dh = x.shape[2], x.shape[3]
    half = dh // 2
    inv = torch.pow(theta, -torch.arange(0, half, dtype=torch.float32) * 2.0 / dh)
    ang = torch.outer(torch.arange(0, L, dtype=torch.float32), inv)
    cos = torch.cat([ang.cos(), ang.cos()], -1).to(x.dtype)
    sin = torch.cat([ang.sin(), ang.sin()], -1).to(x.dtype)
    rotated = torch.cat([-x[..., half:], x[..., :half]], -1)
    return x * cos + rotated * sin


class Block(nn.Module):
    """Pre-norm transformer block; llama: RMSNorm, RoPE, SwiGLU, no biases; else LayerNorm, GELU
    MLP, biases (the ViT)."""

    def __init__(self, width, heads, mlp, rank, alpha, llama, eps, theta):
        super().__init__()
        self.heads, self.llama, self.theta = heads, llama, theta
        bias = not llama
        if llama:
            self.norm1, self.norm2 = RmsNorm(width, eps), RmsNorm(width, eps)
        else:
            self.norm1, self.norm2 = nn.LayerNorm(width, eps=eps), nn.LayerNorm(width, eps=eps)
        lin = lambda i, o, b: LoraLinear(i, o, b, rank, alpha)
        self.q, self.k, self.v, self.o = (lin(width, width, bias) for _ in range(4))
        if llama:
            self.gate = lin(width, mlp, False)
        self.up = lin(width, mlp, bias)
        self.down = lin(mlp, width, bias)
        self.keep_attention, self.last_attention = False, None
        self.compute = torch.float32

    def forward(self, x, mask=None):
        B, L, C = x.shape
        h = self.heads
        dh = C // h
        n = self.norm1(x)
        split = lambda t: t.view(B, L, h, dh).transpose(1, 2)
        q, k, v = split(self.q(n)), split(self.k(n)), split(self.v(n))
        if self.llama:
            q, k = apply_rope(q, self.theta), apply_rope(k, self.theta)
        scores = matmul_in(q, k.transpose(-2, -1), self.compute) / math.sqrt(dh)
        if mask is not None:
            scores = scores + mask
        p = torch.softmax(scores, -1)
        if self.keep_attention:
            self.last_attention = p.detach()
        att = matmul_in(p, v, self.compute)
        y = x + self.o(att.transpose(1, 2).reshape(B, L, C))
        n2 = self.norm2(y)
        hidden = F.silu(self.gate(n2)) * self.up(n2) if self.llama else F.gelu(self.up(n2))
        return y + self.down(hidden)


def conv_stem_channels(c):
    n = 0
    while (1 << (n + 1)) <= c["patch_size"]:
        n += 1
    return [max(16, c["vit_width"] >> (n - 1 - i)) for i in range(n)]


class Vla(nn.Module):
    """model::Vla. `config` is the ModelConfig JSON object (a checkpoint's config.json "model")."""

    def __init__(self, config):
        super().__init__()
        unknown = sorted(set(config) - set(DEFAULT_CONFIG))
        if unknown:
            raise ValueError(f"torch_mirror: unknown model config field(s) {unknown}")
        c = self.c = {**DEFAULT_CONFIG, **config}
        if c.get("dtype", "float32") != "float32":
            raise ValueError(f"torch_mirror: dtype {c['dtype']} (only float32 is mirrored)")
        r, a, D, W = c["lora_rank"], c["lora_alpha"], c["width"], c["vit_width"]
        lin = lambda i, o, rank=r, bias=True: LoraLinear(i, o, bias, rank, a)
        self.num_images = c["num_cameras"] + (1 if c["first_frame"] else 0)
        g = c["image_size"] // c["patch_size"]
        self.patches = g * g
        self.hard_goal = False
        if c["vit_stem"] == "conv":
            self.vit_stem = nn.ModuleList()
            cin = 3
            for cout in conv_stem_channels(c):
                self.vit_stem.append(nn.Conv2d(cin, cout, 3, stride=2, padding=1))
                cin = cout
            self.vit_stem.append(nn.Conv2d(cin, W, 1))
        else:
            self.vit_stem = None
            self.vit_patch_embed = lin(3 * c["patch_size"] ** 2, W)
        self.vit_pos = nn.Parameter(torch.randn(self.patches, W) * 0.02)
        self.vit_blocks = nn.ModuleList(
            Block(W, c["vit_heads"], c["vit_mlp"], r, a, False, 1e-6, 0.0)
            for _ in range(c["vit_layers"]))
        self.vit_norm = nn.LayerNorm(W)
        self.proj1, self.proj2, self.proj3 = lin(W, 4 * W), lin(4 * W, D), lin(D, D)
        C = c["keypoints"]
        self.kp_inputs = 2 + (1 if c["keypoint_presence"] else 0) + \
            (c["keypoint_channels"] if c["keypoint_features"] else 0)
        if C > 0:
            ch = c["keypoint_channels"]
            self.kp_conv1 = nn.Conv2d(3, ch, 5, stride=c["keypoint_stride"], padding=2)
            self.kp_conv2 = nn.Conv2d(ch, ch, 3, padding=1)
            self.kp_conv3 = nn.Conv2d(ch, C, 3, padding=1)
            self.kp_tok1, self.kp_tok2 = lin(self.kp_inputs, D, 0), lin(D, D, 0)
            self.kp_id = nn.Parameter(torch.randn(c["num_cameras"] * C, D) * 0.02)
            if c["first_frame"]:
                self.kp_first_id = nn.Parameter(torch.zeros(1, D))
            self.kp_log_temp = nn.Parameter(torch.full((C,), math.log(c["keypoint_temperature"])))
            self.kp_norm = RmsNorm(D, c["norm_eps"])
        self.proprio1, self.proprio2 = lin(c["proprio_dim"], D, 0), lin(D, D, 0)
        self.embed = nn.Embedding(c["vocab_size"], D)
        nn.init.normal_(self.embed.weight, 0.0, 0.02)
        m = c["memory_tokens"]
        self.memory_init = nn.Parameter(torch.randn(m, D) * c["memory_init_std"])
        HA = c["chunk"] * c["action_dim"]
        self.action_query = nn.Parameter(torch.randn(HA, D) * 0.02) if c["action_queries"] else None
        self.blocks = nn.ModuleList(
            Block(D, c["heads"], c["mlp_hidden"], r, a, True, c["norm_eps"], c["rope_theta"])
            for _ in range(c["layers"]))
        self.final_norm = RmsNorm(D, c["norm_eps"])
        if c["vision_norm"]:
            self.vision_norm = RmsNorm(D, c["norm_eps"])
        A = c["action_dim"]
        batch_norm = c["readout_norm"] == "batch"
        norm = lambda w: nn.BatchNorm1d(w) if batch_norm else nn.LayerNorm(w)
        self.head_in_norm = norm(A * D)
        self.head_in = lin(A * D, D, 0)
        self.head_norms = nn.ModuleList(nn.LayerNorm(D) for _ in range(c["head_blocks"]))
        self.head_fcs = nn.ModuleList(lin(D, D, 0) for _ in range(c["head_blocks"]))
        self.head_out_norm = nn.LayerNorm(D)
        self.head_out = lin(D, A, 0)
        K = c["object_slots"]
        if c["goal_head"]:
            self.head_goal_norm = norm(D)
            self.head_goal1 = lin(D, D, 0)
            self.head_goal2 = lin(D, K if c["goal_pointer"] else 3, 0)
        self.obj_untied_keypoints = K > 0 and C > 0 and not c["object_tied_keypoints"]
        if K > 0:
            if self.obj_untied_keypoints:
                self.head_obj1 = lin(2 * c["num_cameras"] * C + D, D, 0)
                self.head_obj2 = lin(D, 3 * K, 0)
            else:
                if not c["object_tied_keypoints"]:
                    self.head_obj_norm = nn.LayerNorm(D)
                    self.head_obj_score = lin(D, K, 0)
                    centre = cell_centres(g)
                    u, v = centre.view(1, g).expand(g, g), centre.view(g, 1).expand(g, g)
                    self.register_buffer("grid_uv", torch.stack([u.reshape(-1), v.reshape(-1)], 1),
                                         persistent=False)
                self.head_obj1 = lin(2 * c["num_cameras"] + D, D, 0)
                self.head_obj2 = lin(D, 3, 0)
        if c["goal_to_action"]:
            self.head_goal_in = lin(3 + c["proprio_dim"], A * D, 0)
        if c["cue_classes"] > 0:
            self.head_cue_norm = nn.LayerNorm(D)
            self.head_cue1 = lin(D, D, 0)
            self.head_cue2 = lin(D, c["cue_classes"], 0)
        if c["goal_reads_memory"]:
            self.head_goal_mem_norm = nn.LayerNorm(D)
            self.head_goal_mem = lin(m * D, D, 0)
            nn.init.zeros_(self.head_goal_mem.weight)
            nn.init.zeros_(self.head_goal_mem.bias)
        self.set_compute(c["compute"])

    def set_compute(self, compute):
        """ModelConfig::compute: the dtype of every product ("float32" | "bfloat16")."""
        if compute not in _COMPUTE:
            raise ValueError(f"torch_mirror: compute must be one of {sorted(_COMPUTE)}, got {compute!r}")
        self.c["compute"] = compute
        self.compute = _COMPUTE[compute]
        for module in self.modules():
            if isinstance(module, (LoraLinear, Block)):
                module.compute = self.compute

    # -- layout -----------------------------------------------------------------------------------
    def prefix_tokens(self):
        return 1 + self.num_images * self.patches + self.num_images * self.c["keypoints"] + 1

    def initial_memory(self, batch):
        return self.memory_init.unsqueeze(0).expand(batch, -1, -1)

    def build_mask(self, text_len, text_tokens):
        c = self.c
        B = text_len.shape[0]
        HA = c["chunk"] * c["action_dim"]
        before_text = self.prefix_tokens() + c["memory_tokens"]
        L = before_text + text_tokens + HA + 1
        ctx = (text_len.long() + before_text).view(B, 1, 1)
        valid = ctx + HA + 1
        rows = torch.arange(L).view(1, L, 1)
        cols = rows.view(1, 1, L)
        blocked = cols >= valid
        if c["mask_mode"] == "custom":
            blocked = blocked | ((rows < ctx) & (cols >= ctx))
        mask = torch.zeros(B, L, L).masked_fill(blocked, float("-inf"))
        return mask.unsqueeze(1)

    # -- parts ------------------------------------------------------------------------------------
    def encode_images(self, images):
        c = self.c
        B, N, S, p = images.shape[0], images.shape[1], c["image_size"], c["patch_size"]
        g = S // p
        x = (images.reshape(B * N, 3, S, S) - 0.5) / 0.5
        if self.vit_stem is not None:
            for i, conv in enumerate(self.vit_stem):
                x = conv2d_in(conv, x, self.compute)
                if i + 1 < len(self.vit_stem):
                    x = F.gelu(x)
            x = x.flatten(2).transpose(1, 2)
        else:
            x = x.reshape(B * N, 3, g, p, g, p).permute(0, 2, 4, 1, 3, 5).reshape(B * N, g * g, 3 * p * p)
            x = self.vit_patch_embed(x)
        x = x + self.vit_pos
        for blk in self.vit_blocks:
            x = blk(x)
        x = self.vit_norm(x)
        x = self.proj3(F.gelu(self.proj2(F.gelu(self.proj1(x)))))
        return x.reshape(B, N * g * g, c["width"])

    def keypoint_inputs(self, images):
        c = self.c
        B, N, S, C = images.shape[0], images.shape[1], c["image_size"], c["keypoints"]
        x = (images.reshape(B * N, 3, S, S) - 0.5) / 0.5
        hid = F.relu(conv2d_in(self.kp_conv2, F.relu(conv2d_in(self.kp_conv1, x, self.compute)),
                               self.compute))
        x = conv2d_in(self.kp_conv3, hid, self.compute)
        h, w = x.shape[2], x.shape[3]
        x = x * self.kp_log_temp.exp().view(1, C, 1, 1)
        p = torch.softmax(x.flatten(2), 2).view(B * N, C, h, w)
        log_probs = torch.log_softmax(x.flatten(2), 2).view(B, N, C, h, w)
        out = [(p.sum(2) * cell_centres(w)).sum(-1).unsqueeze(-1),
               (p.sum(3) * cell_centres(h)).sum(-1).unsqueeze(-1)]
        if c["keypoint_presence"]:
            log_hw = math.log(h * w)
            out.append(((torch.log(p.flatten(2).max(2)[0]) + log_hw) / log_hw).unsqueeze(-1))
        if c["keypoint_features"]:
            out.append(torch.matmul(p.flatten(2), hid.flatten(2).transpose(1, 2)))
        return torch.cat(out, -1).view(B, N, C, self.kp_inputs), log_probs

    def readout_norm(self, norm, x):
        if isinstance(norm, nn.LayerNorm):
            return norm(x)
        return norm(x.reshape(-1, x.shape[-1])).view(x.shape)

    def head(self, x):
        h = F.relu(self.head_in(self.readout_norm(self.head_in_norm, x)))
        for norm, fc in zip(self.head_norms, self.head_fcs):
            h = h + F.relu(fc(norm(h)))
        return self.head_out(self.head_out_norm(h))

    # -- forward ----------------------------------------------------------------------------------
    def forward(self, images, proprio, text, text_len, memory):
        """images (B, N_img, 3, S, S) in [0, 1]; proprio (B, P); text (B, T) int64 right-padded;
        text_len (B); memory (B, m, D). Returns the VlaOutput fields as a dict."""
        c = self.c
        B, D, m = images.shape[0], c["width"], c["memory_tokens"]
        HA = c["chunk"] * c["action_dim"]
        T = text.shape[1]
        bos = self.embed.weight[BOS].view(1, 1, D).expand(B, 1, D)
        vision = self.encode_images(images)
        if c["vision_norm"]:
            vision = self.vision_norm(vision)
        prop = self.proprio2(F.gelu(self.proprio1(proprio))).unsqueeze(1)
        out = {}
        keypoints = None
        if c["keypoints"] > 0:
            features, out["keypoint_log_probs"] = self.keypoint_inputs(images)
            kp = self.kp_tok2(F.gelu(self.kp_tok1(features))).reshape(B, self.num_images * c["keypoints"], D)
            ids = self.kp_id
            if c["first_frame"]:
                ids = torch.cat([self.kp_id, self.kp_id[:c["keypoints"]] + self.kp_first_id], 0)
            kp = self.kp_norm(kp + ids)
            keypoints = features[..., 0:2]
            if c["keypoint_presence"]:
                out["keypoint_presence"] = features[..., 2]
            vision = torch.cat([vision, kp], 1)

        Ls = T + HA + 1
        j = torch.arange(Ls).view(1, Ls)
        n = text_len.long().view(B, 1)
        ids = F.pad(text.long(), (0, HA + 1), value=PAD)
        text_mask = (j < n).unsqueeze(-1).float()
        stop_mask = (j == n + HA).unsqueeze(-1).float()
        suffix = self.embed(ids) * text_mask + self.embed.weight[STOP].view(1, 1, D) * stop_mask
        action_pos = n + torch.arange(HA).view(1, HA)
        if self.action_query is not None:
            suffix = suffix.scatter(1, action_pos.unsqueeze(-1).expand(B, HA, D),
                                    self.action_query.unsqueeze(0).expand(B, HA, D))
        x = torch.cat([bos, vision, prop, memory, suffix], 1)
        out["inputs"] = x
        mask = self.build_mask(text_len, T)
        for blk in self.blocks:
            x = blk(x, mask)
        hidden = self.final_norm(x)

        P = self.prefix_tokens()
        before_text = P + m
        out["memory"] = hidden[:, P:before_text] * c["memory_write_scale"]
        read_idx = (action_pos + before_text - 1).unsqueeze(-1).expand(B, HA, D)
        feats = hidden.gather(1, read_idx).reshape(B, c["chunk"], c["action_dim"] * D)
        K, nc = c["object_slots"], c["num_cameras"]
        if K > 0 and self.obj_untied_keypoints:
            live = keypoints[:, :nc]
            f = torch.cat([live.reshape(B, -1), hidden[:, P - 1]], -1)
            out["objects"] = self.head_obj2(F.gelu(self.head_obj1(f))).view(B, K, 3)
        elif K > 0:
            if c["object_tied_keypoints"]:
                uv = keypoints[:, :, :K].permute(0, 2, 1, 3)
            else:
                N = self.num_images
                vis = hidden[:, 1:1 + N * self.patches].reshape(B, N, self.patches, D)
                weights = torch.softmax(self.head_obj_score(self.head_obj_norm(vis)), 2)
                uv = torch.matmul(weights.transpose(2, 3), self.grid_uv).permute(0, 2, 1, 3)
            out["object_keypoints"] = uv
            self_state = hidden[:, P - 1].unsqueeze(1).expand(B, K, D)
            live = uv[:, :, :nc]
            f = torch.cat([live.reshape(B, K, 2 * nc), self_state], -1)
            out["objects"] = self.head_obj2(F.gelu(self.head_obj1(f)))
        pooled = None
        if c["goal_head"] or c["cue_classes"] > 0:
            act_idx = (action_pos + before_text).unsqueeze(-1).expand(B, HA, D)
            pooled = hidden.gather(1, act_idx).mean(1)
        if c["goal_head"]:
            read = pooled
            if c["goal_reads_memory"]:
                read = read + self.head_goal_mem(self.head_goal_mem_norm(memory).reshape(B, -1))
            z = self.readout_norm(self.head_goal_norm, read)
            goal = self.head_goal2(F.gelu(self.head_goal1(z)))
            if c["goal_pointer"]:
                out["cue_logits"] = goal
                w = out["goal_weights"] = torch.softmax(goal, 1)
                places = out["objects"].detach()
                if self.hard_goal:
                    k = w.argmax(1).view(B, 1, 1).expand(B, 1, 3)
                    goal = places.gather(1, k).squeeze(1)
                else:
                    goal = (w.unsqueeze(-1) * places).sum(1)
            out["goal"] = goal
        if c["cue_classes"] > 0:
            out["cue_logits"] = self.head_cue2(F.gelu(self.head_cue1(self.head_cue_norm(pooled))))
        if c["goal_to_action"]:
            feats = feats + self.head_goal_in(torch.cat([out["goal"], proprio], 1)).unsqueeze(1)
        out["actions"] = self.head(feats)
        if keypoints is not None:
            out["keypoints"] = keypoints
        out["hidden"] = hidden
        out["context_length"] = n.view(B) + before_text
        return out


def apply_reset(memory, is_first, memory_init_batch):
    """Slot b gets M_init where is_first[b], else memory[b] (model::ApplyReset)."""
    return torch.where(is_first.bool().view(-1, 1, 1), memory_init_batch, memory)


# -- the objective (src/train/loss_terms.cc) ---------------------------------------------------------
def masked_action_loss(pred, target, mask, squared=False, dims=None):
    err = (pred - target).pow(2) if squared else (pred - target).abs()
    A = torch.tensor(float(pred.shape[2]))
    if dims is not None:
        w = dims.to(err.dtype)
        err = err * w.view(1, 1, -1)
        A = w.sum().clamp_min(1)
    e = err.sum(-1) * mask
    return e.sum() / (mask.sum().clamp_min(1) * A)


def _point_l1(pred, place, mask):
    err = (pred - 10.0 * place).abs().sum(-1) * mask
    return err.sum() / (mask.sum().clamp_min(1) * 3.0)


def heatmap_loss(log_probs, uv, mask, sigma):
    K, N = uv.shape[1], uv.shape[2]
    h, w = log_probs.shape[3], log_probs.shape[4]
    lp = log_probs[:, :N, :K].transpose(1, 2).flatten(3)
    dx = cell_centres(w).view(1, 1, 1, 1, w) - uv[..., 0].unsqueeze(-1).unsqueeze(-1)
    dy = cell_centres(h).view(1, 1, 1, h, 1) - uv[..., 1].unsqueeze(-1).unsqueeze(-1)
    log_q = torch.log_softmax((-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).flatten(3), 3)
    kl = (log_q.exp() * (log_q - lp)).sum(3) * mask
    return kl.sum() / mask.sum().clamp_min(1)


def cue_loss(logits, cue, mask):
    lp = torch.log_softmax(logits, 1)
    nll = -lp.gather(1, cue.long().unsqueeze(1)).squeeze(1) * mask
    return nll.sum() / mask.sum().clamp_min(1)


# The train::TrainBatch fields that apply_reset, the forward and the objective read, by name.
BATCH_FIELDS = ("images", "proprio", "text", "text_len", "is_first", "target", "mask", "weight",
                "goal", "goal_mask", "end_goal", "end_goal_mask", "objects", "objects_mask",
                "object_uv", "object_uv_mask", "cue", "cue_mask")


def objective(out, batch, weights, sigma=0.06, squared=False, dims=None):
    """(Σ weight · term, {term: value}) over the terms with a weight > 0 (the action term always),
    in the order of train::LossTerms(). `batch` holds the TrainBatch fields by name."""
    terms = {}
    mask = batch["mask"]
    if batch.get("weight") is not None:
        mask = mask * batch["weight"].view(-1, 1)
    terms["action"] = masked_action_loss(out["actions"], batch["target"], mask, squared, dims)
    if weights.get("goal", 0) > 0:
        terms["goal"] = _point_l1(out["goal"], batch["goal"], batch["goal_mask"])
    if weights.get("hindsight", 0) > 0:
        terms["hindsight"] = _point_l1(out["goal"], batch["end_goal"], batch["end_goal_mask"])
    if weights.get("objects", 0) > 0:
        terms["objects"] = _point_l1(out["objects"], batch["objects"], batch["objects_mask"])
    if weights.get("heatmap", 0) > 0:
        terms["heatmap"] = heatmap_loss(out["keypoint_log_probs"], batch["object_uv"],
                                        batch["object_uv_mask"], sigma)
    if weights.get("cue", 0) > 0:
        terms["cue"] = cue_loss(out["cue_logits"], batch["cue"], batch["cue_mask"])
    total = None
    for name, value in terms.items():
        w = weights.get(name, 0.0)
        weighted = value if w == 1.0 else w * value
        total = weighted if total is None else total + weighted
    return total, terms


def window_loss(model, batches, memory, weights, sigma=0.06, squared=False, dims=None):
    """One TBPTT window (Trainer::TrainStep with grad_accum 1): per batch M ← ApplyReset(M),
    forward, loss; M ← M' in the graph; returns (Σ_k loss_k / K, the outputs, the last memory)."""
    K = len(batches)
    acc, outs = None, []
    for b in batches:
        B = b["images"].shape[0]
        m_in = apply_reset(memory, b["is_first"], model.initial_memory(B))
        out = model(b["images"], b["proprio"], b["text"], b["text_len"], m_in)
        loss, terms = objective(out, b, weights, sigma, squared, dims)
        out["loss"], out["terms"] = loss, terms
        outs.append(out)
        acc = loss / K if acc is None else acc + loss / K
        memory = out["memory"]
    return acc, outs, memory


def load_run(path):
    """The mirror of a muvla run or checkpoint directory (a run's `latest`, or a released run's
    directory with model.safetensors and config.json), weights loaded strictly."""
    ckpt = path
    latest = os.path.join(path, "latest")
    if not os.path.exists(os.path.join(path, "model.safetensors")) and os.path.exists(latest):
        with open(latest) as f:
            ckpt = os.path.join(path, f.read().strip())
    with open(os.path.join(ckpt, "config.json")) as f:
        config = json.load(f)["model"]
    model = Vla(config)
    tensors, _ = read_safetensors(os.path.join(ckpt, "model.safetensors"))
    model.load_state_dict(tensors, strict=True)
    return model
