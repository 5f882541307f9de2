#!/usr/bin/env python3
"""Evaluation speed of a trained policy through `muvla eval` itself, side by side in one run:
each setting evaluates the same episodes (validation seeds) of the same tasks, and reports its
wall time, the CPU time its process used (user + system), episodes per wall second and episodes
per CPU second. Settings run in order, then again in reverse order; each gets the mean of its
two runs, so a drift of the machine over the run cancels. Every run writes its own results file,
so the success rates of the settings can be compared too.

A setting is NAME=FLAGS, the flags passed to `muvla eval`, e.g.
    serial=--serial --threads 2 --env-threads 2      (before the pipelined rollout)
    pipelined=                                       (the defaults)
    pipelined-bf16=--compute bfloat16

    python3 bench/eval_speed.py [--checkpoint models/recall/rc5-k2-ft] [--tasks all]
        [--episodes 10] [--num-envs 10] [--settings NAME=FLAGS ...] [--out docs/data/eval_speed.json]
"""
import argparse
import json
import os
import resource
import shlex
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

DEFAULT_SETTINGS = [
    "serial=--serial --threads 2 --env-threads 2",
    "pipelined=",
    "pipelined-bf16=--compute bfloat16",
]


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def measure(args, tmp, name, flags, tag):
    out = os.path.join(tmp, f"{name}-{tag}.json")
    cmd = [args.muvla, "eval", "--checkpoint", args.checkpoint, "--tasks", args.tasks,
           "--episodes", str(args.episodes), "--num-envs", str(args.num_envs), "--validation",
           "--out", out] + shlex.split(flags)
    cpu0, t0 = children_cpu(), time.monotonic()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall, cpu = time.monotonic() - t0, children_cpu() - cpu0
    with open(out) as f:
        doc = json.load(f)
    episodes = sum(len(t["episodes"]) for t in doc["tasks"].values())
    return {"wall_s": wall, "cpu_s": cpu, "episodes": episodes,
            "mean_success_rate": doc["mean_success_rate"],
            "success": {k: t["success_rate"] for k, t in doc["tasks"].items()}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", default=os.path.join(ROOT, "models", "recall", "rc5-k2-ft"))
    ap.add_argument("--muvla", default=os.path.join(ROOT, "build", "bin", "muvla"))
    ap.add_argument("--tasks", default="all")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--num-envs", type=int, default=10)
    ap.add_argument("--settings", nargs="+", default=DEFAULT_SETTINGS, help="NAME=FLAGS")
    ap.add_argument("--out", help="write the results here (JSON)")
    args = ap.parse_args()
    settings = []
    for s in args.settings:
        if "=" not in s:
            sys.exit(f"eval_speed.py: setting '{s}' is not NAME=FLAGS")
        name, flags = s.split("=", 1)
        settings.append((name, flags))

    runs = {name: [] for name, _ in settings}
    with tempfile.TemporaryDirectory(prefix="muvla_eval_speed_") as tmp:
        for tag, order in (("a", settings), ("b", list(reversed(settings)))):
            for name, flags in order:
                r = measure(args, tmp, name, flags, tag)
                runs[name].append(r)
                print(f"{name:>16} ({tag}): {r['wall_s']:7.1f} s wall {r['cpu_s']:7.1f} s CPU "
                      f"{r['episodes']} episodes, mean SR {r['mean_success_rate']:.3f}",
                      file=sys.stderr)

    base = settings[0][0]
    mean = lambda xs: sum(xs) / len(xs)
    summary = {}
    for name, flags in settings:
        wall = mean([r["wall_s"] for r in runs[name]])
        cpu = mean([r["cpu_s"] for r in runs[name]])
        eps = runs[name][0]["episodes"]
        summary[name] = {"flags": flags, "wall_s": wall, "cpu_s": cpu,
                         "episodes_per_wall_s": eps / wall, "episodes_per_cpu_s": eps / cpu,
                         "runs": runs[name]}
    print(f"{'setting':>16} {'wall s':>8} {'CPU s':>8} {'eps/s':>7} {'eps/CPU-s':>10} "
          f"{'wall vs ' + base:>14} {'CPU vs ' + base:>14}  mean SR")
    for name, _ in settings:
        s, b = summary[name], summary[base]
        print(f"{name:>16} {s['wall_s']:8.1f} {s['cpu_s']:8.1f} {s['episodes_per_wall_s']:7.2f} "
              f"{s['episodes_per_cpu_s']:10.2f} {b['wall_s'] / s['wall_s']:13.2f}x "
              f"{b['cpu_s'] / s['cpu_s']:13.2f}x  "
              + " / ".join(f"{r['mean_success_rate']:.3f}" for r in s["runs"]))
    if args.out:
        doc = {"command": " ".join([os.path.basename(sys.argv[0])] + sys.argv[1:]),
               "checkpoint": args.checkpoint, "tasks": args.tasks, "episodes": args.episodes,
               "num_envs": args.num_envs, "cores": os.cpu_count(), "settings": summary}
        tmp_out = args.out + ".tmp"
        with open(tmp_out, "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")
        os.replace(tmp_out, args.out)


if __name__ == "__main__":
    main()
