#!/usr/bin/env python3
"""Training speed of the recall chain's stage 2 (configs/recall-policy.toml, from the released
perception run), measured through `muvla train` itself, side by side in one run: each setting
(model.compute, threads, OMP_WAIT_POLICY) trains --steps optimizer steps from the same init on
the same data, and its time per step is the median over the steps after the first --skip
(metrics.jsonl `seconds`). Settings run in order, then again in reverse order; each gets the
median of its two medians, so a drift of the machine over the run cancels.

With --beside, every measurement runs next to a second training (the same config, float32, one
thread, started first and stopped after): the "busy machine" case.

    python3 bench/train_speed.py --data DIR/RememberColor5-VLA-v0 [--steps 40] [--beside]
        [--settings float32:1 bfloat16:1 float32:2 bfloat16:2 bfloat16:2:PASSIVE]
        [--out docs/data/train_speed.json]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def train_cmd(args, out, compute, threads, steps):
    return [args.muvla, "train", "--config", os.path.join(ROOT, "configs", "recall-policy.toml"),
            "--out", out, "--init", args.init, "--steps", str(steps), "--threads", str(threads),
            "--set", f"model.compute={compute}", "--set", f'train.data=["{args.data}"]',
            "--set", "train.log_every=1", "--set", "train.checkpoint_every=1000000"]


def measure(args, tmp, setting, tag):
    compute, threads, policy = (setting.split(":") + [""])[:3]
    out = os.path.join(tmp, f"{tag}-{compute}-{threads}-{policy or 'default'}")
    env = dict(os.environ)
    env.pop("OMP_WAIT_POLICY", None)
    if policy:
        env["OMP_WAIT_POLICY"] = policy
    subprocess.run(train_cmd(args, out, compute, int(threads), args.steps), check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "metrics.jsonl")) as f:
        secs = [json.loads(line)["seconds"] for line in f if line.strip()]
    return statistics.median(secs[args.skip:])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="the RememberColor5 demonstrations (collect --hold 5)")
    ap.add_argument("--init", default=os.path.join(ROOT, "models", "recall", "rc5-perception"))
    ap.add_argument("--muvla", default=os.path.join(ROOT, "build", "bin", "muvla"))
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--skip", type=int, default=5, help="steps left out of the median (warm-up)")
    ap.add_argument("--settings", nargs="+",
                    default=["float32:1", "bfloat16:1", "float32:2", "bfloat16:2"],
                    help="compute:threads[:OMP_WAIT_POLICY]")
    ap.add_argument("--beside", action="store_true", help="next to a 1-thread float32 training")
    ap.add_argument("--out", help="write the results here (JSON)")
    args = ap.parse_args()
    if args.skip >= args.steps:
        sys.exit(f"--skip {args.skip} must be below --steps {args.steps}")
    results = {s: [] for s in args.settings}
    with tempfile.TemporaryDirectory() as tmp:
        load = None
        if args.beside:
            load = subprocess.Popen(train_cmd(args, os.path.join(tmp, "load"), "float32", 1, 100000),
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(20)  # past its start-up
        try:
            for rep, order in enumerate([args.settings, list(reversed(args.settings))]):
                for s in order:
                    results[s].append(measure(args, tmp, s, f"r{rep}"))
                    print(f"{s:24s} pass {rep + 1}: {results[s][-1]:.3f} s/step", flush=True)
        finally:
            if load:
                load.terminate()
                load.wait()
    rows = [{"setting": s, "compute": s.split(":")[0], "threads": int(s.split(":")[1]),
             "omp_wait_policy": (s.split(":") + [""])[2] or "default",
             "seconds_per_step": statistics.median(v), "passes": v} for s, v in results.items()]
    base = rows[0]["seconds_per_step"]
    for r in rows:
        r["speedup_vs_first"] = base / r["seconds_per_step"]
        print(f"{r['setting']:24s} {r['seconds_per_step']:.3f} s/step  {r['speedup_vs_first']:.2f}x "
              f"vs {rows[0]['setting']}")
    if args.out:
        doc = {"command": " ".join(["python3", "bench/train_speed.py"] + sys.argv[1:]),
               "beside_a_training": args.beside, "steps": args.steps, "skip": args.skip,
               "rows": rows}
        with open(args.out + ".tmp", "w") as f:
            json.dump(doc, f, indent=2)
            f.write("\n")
        os.replace(args.out + ".tmp", args.out)


if __name__ == "__main__":
    main()
