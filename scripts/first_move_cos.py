#!/usr/bin/env python3
"""The policy's first move against the expert's, in the expert's own states.

usage: scripts/first_move_cos.py RUN_OR_CHECKPOINT TASK [EPISODES=20] [MUVLA=build/bin/muvla]
                                  [FIRST_SEED=4242424242]

For seeds FIRST_SEED + i (default: the evaluation seeds; 0 gives the demonstrations' own
seeds, to tell generalisation from memorisation), runs `muvla render --expert-acts` (the expert acts, the
VLA's action in the same state is listed beside it), takes the first act-phase step where the
expert moves (|(dx, dy)| or |dz| > 0.05) and compares the lateral (dx, dy) of the two: mean
cosine (0 = chance, 1 = the expert's direction) and how many episodes exceed 0.9.
"""
import math
import os
import subprocess
import sys
import tempfile


def first_move(listing):
    for line in listing.splitlines():
        if line.startswith("#") or "|" not in line:
            continue
        left, right = line.split("|")
        f, g = left.split(), right.split()
        if len(f) < 7 or f[1] != "act":
            continue
        ex, ey, ez = float(f[4]), float(f[5]), float(f[6])
        if math.hypot(ex, ey) < 0.05 and abs(ez) < 0.05:
            continue
        return (ex, ey), (float(g[0]), float(g[1]))
    return None


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    ckpt, task = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 20
    muvla = sys.argv[4] if len(sys.argv) > 4 else "build/bin/muvla"
    first_seed = int(sys.argv[5]) if len(sys.argv) > 5 else 4242424242
    cosines = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(n):
            png = os.path.join(tmp, f"ep{i}.png")
            subprocess.run([muvla, "render", "--task", task, "--seed", str(first_seed + i),
                            "--checkpoint", ckpt, "--expert-acts", "--out", png],
                           check=True, capture_output=True)
            with open(png + ".txt") as listing:
                move = first_move(listing.read())
            if move is None:
                continue
            (ex, ey), (vx, vy) = move
            ne, nv = math.hypot(ex, ey), math.hypot(vx, vy)
            cosines.append((ex * vx + ey * vy) / (ne * nv) if ne > 1e-6 and nv > 1e-6 else 0.0)
    if not cosines:
        sys.exit(f"{task}: no episode with an expert move")
    hits = sum(c > 0.9 for c in cosines)
    print(f"{ckpt} (seeds {first_seed}+): first move, lateral cos(VLA, expert) mean {sum(cosines) / len(cosines):.3f}, "
          f"> 0.9 in {hits}/{len(cosines)}")


if __name__ == "__main__":
    main()
