"""The PyTorch mirror (muvla.torch_mirror) against the C++ model, on the same weights and inputs:
one TBPTT K = 2 window written by model_reference_case (test/python/reference_case.cc), for the
default model (fresh weights) and for the released recall policy (its keypoints, tied object
head, goal pointer and every loss term of its recipe). The forward agrees to 1e-4 relative, the
window's gradients to 1e-3. Also checks that the comparison can fail: a mirror with one detail
wrong (no memory carried across the window, the guard mask off) misses the tolerance."""
import json
import os
import re
import subprocess

import pytest

import torch  # noqa: E402  (Debian python3-torch, installed by scripts/setup)
from muvla import torch_mirror as tm  # noqa: E402

SOURCE = os.environ.get("MUVLA_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
CASE_BIN = os.environ.get("MUVLA_REFERENCE_CASE", "model_reference_case")
RECALL_RUN = os.path.join(SOURCE, "models", "recall", "rc5-k2-ft")

FORWARD_RTOL = 1e-4  # the bar for the forward pass
GRAD_RTOL = 1e-3     # and for the gradients of one window
# Gradients that are zero in exact arithmetic, so that float32 leaves only rounding noise there:
# a key bias adds q·b to every score of a query row, and the keypoint maps' last bias adds one
# constant to every cell of a map; softmax is invariant to both. Each is checked to be noise on
# both sides (≤ ZERO_ATOL of the largest gradient) instead of relatively.
EXACT_ZERO_GRADS = re.compile(r"^vit_blocks\.\d+\.k\.bias$|^kp_conv3\.bias$")
ZERO_ATOL = 1e-5


def rel_error(got, want):
    """max |got − want| / max |want| (a relative error that a near-zero element cannot inflate)."""
    scale = want.abs().max().item()
    return (got - want).abs().max().item() / max(scale, 1e-12)


def write_case(tmp_path, name, *args):
    out = tmp_path / name
    subprocess.run([CASE_BIN, "--out", str(out), *args], check=True)
    with open(out / "config.json") as f:
        meta = json.load(f)
    tensors, _ = tm.read_safetensors(str(out / "case.safetensors"))
    model = tm.Vla(meta["model"])
    weights, _ = tm.read_safetensors(str(out / "model.safetensors"))
    model.load_state_dict(weights, strict=True)
    return meta, tensors, model


def batches_of(case, window):
    return [{f: case[f"step{k}.{f}"] for f in tm.BATCH_FIELDS if f"step{k}.{f}" in case}
            for k in range(window)]


def run_window(meta, case, model):
    model.train()
    model.zero_grad()
    loss, outs, _ = tm.window_loss(model, batches_of(case, meta["window"]), case["memory"],
                                   meta["loss_weights"], meta["heatmap_sigma"],
                                   meta["squared_loss"], case["action_dims"])
    loss.backward()
    return loss, outs


def compare(meta, case, model):
    """The worst relative error of each compared quantity, by name."""
    loss, outs = run_window(meta, case, model)
    errors = {}
    for k, out in enumerate(outs):
        for name in ["actions", "memory", "hidden", "goal", "cue_logits", "objects", "keypoints"]:
            key = f"step{k}.out.{name}"
            if key in case:
                assert name in out, f"the mirror gives no {name}; the C++ model does"
                errors[key] = rel_error(out[name].detach(), case[key])
        for name, value in out["terms"].items():
            errors[f"step{k}.term.{name}"] = rel_error(value.detach(), case[f"step{k}.term.{name}"])
    errors["window_loss"] = rel_error(loss.detach(), case["window_loss"])
    grads = {n: p.grad for n, p in model.named_parameters() if p.grad is not None}
    assert set(grads) == {k[5:] for k in case if k.startswith("grad.")}, \
        "the mirror and the C++ model give gradients to different parameters"
    largest = max(g.abs().max().item() for g in grads.values())
    for n, g in grads.items():
        want = case[f"grad.{n}"]
        if EXACT_ZERO_GRADS.match(n):
            noise = max(g.abs().max().item(), want.abs().max().item()) / largest
            assert noise <= ZERO_ATOL, f"grad.{n} should be zero, is {noise:.2e} of the largest"
            continue
        errors[f"grad.{n}"] = rel_error(g, want)
    return errors


def check(errors):
    fwd = {k: v for k, v in errors.items() if not k.startswith("grad.")}
    grad = {k: v for k, v in errors.items() if k.startswith("grad.")}
    worst_f = max(fwd, key=fwd.get)
    worst_g = max(grad, key=grad.get)
    print(f"worst forward error {fwd[worst_f]:.2e} ({worst_f}), worst gradient error "
          f"{grad[worst_g]:.2e} ({worst_g}) over {len(grad)} parameters")
    assert fwd[worst_f] <= FORWARD_RTOL, f"forward: {worst_f} differs by {fwd[worst_f]:.3e} relative"
    assert grad[worst_g] <= GRAD_RTOL, f"gradient: {worst_g} differs by {grad[worst_g]:.3e} relative"


def test_default_model_matches(tmp_path):
    meta, case, model = write_case(tmp_path, "default")
    assert meta["window"] == 2 and meta["model"]["memory_tokens"] > 0
    # the mirror's defaults are ModelConfig's (the case's model is the default one)
    assert meta["model"] == pytest.approx(tm.DEFAULT_CONFIG, rel=1e-6)
    check(compare(meta, case, model))


def test_recall_policy_matches(tmp_path):
    meta, case, model = write_case(tmp_path, "recall", "--checkpoint", RECALL_RUN)
    c = meta["model"]
    assert c["keypoints"] > 0 and c["goal_pointer"] and c["goal_to_action"]
    assert {k for k, w in meta["loss_weights"].items() if w > 0} == \
        {"action", "goal", "objects", "heatmap", "cue"}
    check(compare(meta, case, model))


# Mixed precision (model.compute = "bfloat16": every product's operands rounded to bfloat16)
# against the float32 mirror: close, not equal. Measured on this case: actions within 2.4% of
# their largest value, every gradient's cosine to float32's ≥ 0.994.
BF16_FORWARD_RTOL = 0.05
BF16_GRAD_COSINE = 0.98


def test_bfloat16_products_stay_close_to_float32(tmp_path):
    meta, case, model = write_case(tmp_path, "bf16", "--compute", "bfloat16")
    assert meta["model"]["compute"] == "bfloat16"
    model.set_compute("float32")  # the reference: the same weights, float32 products
    loss, outs = run_window(meta, case, model)
    worst = max((rel_error(case[f"step{k}.out.{n}"], o[n].detach()), f"step{k}.out.{n}")
                for k, o in enumerate(outs) for n in ["actions", "memory"])
    cosines = {n: torch.nn.functional.cosine_similarity(case[f"grad.{n}"].flatten(),
                                                        p.grad.flatten(), 0).item()
               for n, p in model.named_parameters()
               if p.grad is not None and not EXACT_ZERO_GRADS.match(n)}
    low = min(cosines, key=cosines.get)
    print(f"bfloat16 products: worst forward error {worst[0]:.2e} ({worst[1]}), lowest gradient "
          f"cosine {cosines[low]:.4f} ({low})")
    assert worst[0] <= BF16_FORWARD_RTOL, f"{worst[1]} differs by {worst[0]:.3e} relative"
    assert cosines[low] >= BF16_GRAD_COSINE, f"grad.{low}: cosine {cosines[low]:.4f} to float32's"
    assert worst[0] > 1e-4, "the bfloat16 case computed in float32 (no rounding seen)"


def test_the_comparison_catches_a_wrong_mirror(tmp_path):
    meta, case, model = write_case(tmp_path, "default")
    # the memory not carried to the second batch (each batch reads the window's first state)
    original = tm.window_loss

    def no_carry(model, batches, memory, *args):
        acc, outs = 0, []
        for b in batches:
            a, o, _ = original(model, [b], memory, *args)
            acc, outs = acc + a / len(batches), outs + o
        return acc, outs, None

    tm.window_loss = no_carry
    try:
        errors = compare(meta, case, model)
    finally:
        tm.window_loss = original
    assert max(v for k, v in errors.items() if k.startswith("step1.out.")) > 10 * FORWARD_RTOL
    # the memory-action guard off: the context rows see the action placeholders
    meta["model"]["mask_mode"] = "full"
    wrong = tm.Vla(meta["model"])
    wrong.load_state_dict(model.state_dict(), strict=True)
    errors = compare(meta, case, wrong)
    assert errors["step0.out.memory"] > 10 * FORWARD_RTOL


def test_load_run_reads_a_released_run():
    model = tm.load_run(RECALL_RUN)
    c = model.c
    B = 1
    out = model(torch.rand(B, c["num_cameras"], 3, c["image_size"], c["image_size"]),
                torch.zeros(B, c["proprio_dim"]), torch.full((B, 3), 5, dtype=torch.long),
                torch.tensor([3]), model.initial_memory(B))
    assert out["actions"].shape == (B, c["chunk"], c["action_dim"])
    assert out["memory"].shape == (B, c["memory_tokens"], c["width"])


def test_read_safetensors_names_a_bad_file(tmp_path):
    bad = tmp_path / "bad.safetensors"
    header = json.dumps({"w": {"dtype": "F32", "shape": [4], "data_offsets": [0, 8]}}).encode()
    bad.write_bytes(len(header).to_bytes(8, "little") + header + b"\0" * 8)
    with pytest.raises(ValueError, match="bad.safetensors: tensor 'w' has offsets"):
        tm.read_safetensors(str(bad))
