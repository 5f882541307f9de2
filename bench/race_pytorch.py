#!/usr/bin/env python3
"""muvla's C++ model against its exact PyTorch eager mirror (muvla.torch_mirror), side by side in
one run, on the same config, weights, inputs and thread count:
  - a receding-horizon query at batch 1 (no grad, the memory advancing);
  - one optimizer step: a TBPTT window of K = 2 batches of B = 16, backward, AdamW.
Each side's time is the median over --rounds. PyTorch runs with muvla's process settings (glibc
malloc thresholds as core::ConfigureProcess sets them) and, at T > 1 threads, gets its better of
two layouts of the same T cores (T intra-op threads with one OpenBLAS thread, as muvla runs, or
one intra-op thread with T OpenBLAS threads), so that it is slowed by nothing that muvla avoids.
Both sides run each --compute (model.compute: float32, or bfloat16 products). muvla's training step is also given as a share of the
machine's matmul rate (torch::mm 512², same threads).

    build/bin/model_reference_case must exist (scripts/build)
    python3 bench/race_pytorch.py [--rounds 15] [--threads 1 2] [--out docs/data/race_pytorch.json]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIGS = {  # name -> model_reference_case arguments
    "default": [],
    "recall": ["--checkpoint", os.path.join(ROOT, "models", "recall", "rc5-k2-ft")],
}


def time_mirror(case_dir, threads, rounds, compute):
    """Runs in a child process (so the BLAS environment applies before torch loads)."""
    sys.path.insert(0, os.path.join(ROOT, "python", "muvla"))
    import torch
    import torch_mirror as tm
    torch.set_num_threads(threads)
    with open(os.path.join(case_dir, "config.json")) as f:
        meta = json.load(f)
    case, _ = tm.read_safetensors(os.path.join(case_dir, "case.safetensors"))
    model = tm.Vla({**meta["model"], "compute": compute})
    model.load_state_dict(tm.read_safetensors(os.path.join(case_dir, "model.safetensors"))[0])
    K = meta["window"]
    batches = [{f: case[f"step{k}.{f}"] for f in tm.BATCH_FIELDS if f"step{k}.{f}" in case}
               for k in range(K)]
    one = {f: batches[0][f][:1] for f in ["images", "proprio", "text", "text_len"]}
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    query, step = [], []
    for r in range(rounds + 1):  # the first round warms up
        model.eval()
        with torch.no_grad():
            mem = model.initial_memory(1).clone()
            t0 = time.perf_counter()
            for _ in range(20):
                mem = model(one["images"], one["proprio"], one["text"], one["text_len"], mem)["memory"]
            if r:
                query.append((time.perf_counter() - t0) * 1e3 / 20)
        model.train()
        t0 = time.perf_counter()
        opt.zero_grad()
        loss, _, _ = tm.window_loss(model, batches, case["memory"], meta["loss_weights"],
                                    meta["heatmap_sigma"], meta["squared_loss"], case["action_dims"])
        loss.backward()
        opt.step()
        if r:
            step.append((time.perf_counter() - t0) * 1e3)
    med = lambda v: sorted(v)[len(v) // 2]
    return {"query_ms": med(query), "step_ms": med(step)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--compute", nargs="+", default=["float32", "bfloat16"],
                    choices=["float32", "bfloat16"], help="model.compute of both sides")
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin", "model_reference_case"))
    ap.add_argument("--out", help="write the results here (JSON)")
    ap.add_argument("--_mirror", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._mirror:
        d, threads, rounds, compute = args._mirror
        print(json.dumps(time_mirror(d, int(threads), int(rounds), compute)))
        return
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, compute, threads in [(n, c, t) for n in args.configs for c in args.compute
                                       for t in args.threads]:
            case = os.path.join(tmp, f"{name}-{compute}-{threads}")
            subprocess.run([args.bin, "--out", case, "--time", str(args.rounds), "--threads",
                            str(threads), "--compute", compute, *CONFIGS[name]], check=True)
            with open(os.path.join(case, "timing.json")) as f:
                cpp = json.load(f)
            torch_runs = {}
            # glibc's malloc as muvla's core::ConfigureProcess sets it (freed activations stay
            # in the heap; without it every large tensor is a fresh mmap, page faults and all)
            malloc = {"MALLOC_MMAP_THRESHOLD_": str(32 << 20),
                      "MALLOC_TRIM_THRESHOLD_": str(256 << 20)}
            # the same cores either way: T intra-op threads and one BLAS thread (muvla's layout),
            # or, with T > 1, one intra-op thread and T OpenBLAS threads
            layouts = [(f"intra-{threads} blas-1", threads, 1)]
            if threads > 1:
                layouts.append((f"intra-1 blas-{threads}", 1, threads))
            for layout, intra, blas in layouts:
                e = dict(os.environ, OPENBLAS_NUM_THREADS=str(blas), **malloc)
                r = subprocess.run([sys.executable, __file__, "--_mirror", case, str(intra),
                                    str(args.rounds), compute], check=True, capture_output=True,
                                   text=True, env=e)
                torch_runs[layout] = json.loads(r.stdout.strip().splitlines()[-1])
            best_q = min(torch_runs, key=lambda b: torch_runs[b]["query_ms"])
            best_s = min(torch_runs, key=lambda b: torch_runs[b]["step_ms"])
            row = {
                "config": name, "compute": compute, "threads": threads, "rounds": args.rounds,
                "muvla": cpp, "pytorch": torch_runs,
                "query_speedup": torch_runs[best_q]["query_ms"] / cpp["query_ms"],
                "step_speedup": torch_runs[best_s]["step_ms"] / cpp["step_ms"],
                "pytorch_best": {"query": best_q, "step": best_s},
            }
            rows.append(row)
            print(f"{name:8s} {compute:8s} {threads} thr: query muvla {cpp['query_ms']:.2f} ms vs PyTorch "
                  f"{torch_runs[best_q]['query_ms']:.2f} ms ({row['query_speedup']:.2f}x); step "
                  f"{cpp['step_ms']:.0f} ms vs {torch_runs[best_s]['step_ms']:.0f} ms "
                  f"({row['step_speedup']:.2f}x); muvla step at "
                  f"{100 * cpp['step_peak_share']:.0f}% of {cpp['matmul_gflops']:.0f} GFLOP/s",
                  flush=True)
    if args.out:
        tmp = args.out + ".tmp"
        with open(tmp, "w") as f:
            json.dump({"command": " ".join(["python3", "bench/race_pytorch.py"] + sys.argv[1:]),
                       "rows": rows}, f, indent=2)
            f.write("\n")
        os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
