#!/usr/bin/env python3
"""Per-query latency of a policy through `muvla serve` against the same policy in process,
measured side by side in one run (docs/PERFORMANCE.md, "Policy server").

    PYTHONPATH=build/python /usr/bin/python3 bench/serve_latency.py --muvla build/bin/muvla \
        --run models/recall/rc5-k2-ft --queries 200 --out serve_latency.json

Each client replays the observations of one RememberColor5 episode (recorded once, so every
configuration answers the same inputs). Reported: the median and 90th percentile of one
query's round trip, per configuration, and their ratio to in process; with 8 clients also the
total queries per second and the server's mean forward size."""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import muvla
from muvla.client import PolicyClient

TASK = "RememberColor5-VLA-v0"


def episode_observations(run, seed):
    env, policy = muvla.make(TASK), muvla.load_policy(run)
    obs, _ = env.reset(seed=seed)
    policy.reset(1)
    seen, first = [], True
    while True:
        seen.append(obs)
        obs, _, terminated, truncated, _ = env.step(policy.act([obs], [first])[0])
        first = False
        if terminated or truncated:
            return seen


def in_process(run, observations, queries):
    policy = muvla.load_policy(run)
    policy.reset(1)
    times = []
    for q in range(queries):
        obs = observations[q % len(observations)]
        t = time.perf_counter()
        policy.act([obs], [q % len(observations) == 0])
        times.append(time.perf_counter() - t)
    return times


def through_server(address, observations, queries, clients):
    times = [[] for _ in range(clients)]
    start = threading.Barrier(clients)

    def client(k):
        with PolicyClient(address) as c:
            s = c.new_session()
            start.wait()
            for q in range(queries):
                obs = observations[q % len(observations)]
                t = time.perf_counter()
                c.act(s, obs, q % len(observations) == 0)
                times[k].append(time.perf_counter() - t)
            c.close_session(s)

    t0 = time.perf_counter()
    threads = [threading.Thread(target=client, args=(k,)) for k in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    return [x for per in times for x in per], clients * queries / wall


def summary(times):
    ms = np.array(times) * 1000
    return {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)), "queries": len(ms)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--muvla", default="build/bin/muvla")
    ap.add_argument("--run", default="models/recall/rc5-k2-ft")
    ap.add_argument("--queries", type=int, default=200, help="per client")
    ap.add_argument("--threads", type=int, default=1, help="intra-op threads, both sides")
    ap.add_argument("--out", default=None, help="results JSON")
    args = ap.parse_args()
    observations = episode_observations(args.run, muvla.EVAL_SEED_BASE)
    results = {"task": TASK, "run": args.run, "threads": args.threads,
               "episode_steps": len(observations)}
    muvla.load_policy(args.run, threads=args.threads)
    results["in_process"] = summary(in_process(args.run, observations, args.queries))
    with tempfile.TemporaryDirectory() as tmp:
        address = f"ipc://{tmp}/serve.sock"
        server = subprocess.Popen([args.muvla, "serve", "--checkpoint", args.run, "--bind", address,
                                   "--threads", str(args.threads)], stderr=subprocess.PIPE, text=True)
        try:
            with PolicyClient(address) as c:
                c.hello()
            for clients in (1, 8):
                with PolicyClient(address) as c:
                    before = c.hello()["stats"]
                times, qps = through_server(address, observations, args.queries, clients)
                with PolicyClient(address) as c:
                    after = c.hello()["stats"]
                r = summary(times)
                r["mean_forward_size"] = (after["acts"] - before["acts"]) / max(1, after["forwards"] - before["forwards"])
                r["queries_per_s"] = qps
                r["median_vs_in_process"] = r["median_ms"] / results["in_process"]["median_ms"]
                results[f"server_{clients}_clients"] = r
        finally:
            server.send_signal(signal.SIGTERM)
            _, err = server.communicate(timeout=60)
        results["server_log_tail"] = err.strip().splitlines()[-1:]
    print(json.dumps(results, indent=2))
    if args.out:
        with open(args.out + ".tmp", "w") as f:
            json.dump(results, f, indent=2)
        os.replace(args.out + ".tmp", args.out)


if __name__ == "__main__":
    sys.exit(main())
