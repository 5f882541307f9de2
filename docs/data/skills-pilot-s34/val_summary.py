#!/usr/bin/env python3
"""One line per task of each `muvla eval` results file: success, and the partial outcomes the
Table 1 pilots read: `chose` (the cue-recall tasks' outcome_means.chosen_correct) and `latched`
(TakeItBack's episodes whose return exceeds 3.0, the most an episode earns without the cube on
the latch disk).
   usage: val_summary.py RESULTS.json..."""
import json, sys

for path in sys.argv[1:]:
    doc = json.load(open(path))
    cells = []
    for task, t in sorted(doc["tasks"].items()):
        eps = t["episodes"]
        cell = f"{task.replace('-VLA-v0', '')} {t['success_rate']:.2f}"
        if "chosen_correct" in t.get("outcome_means", {}):
            cell += f" (chose {t['outcome_means']['chosen_correct']:.2f})"
        if task.startswith("TakeItBack"):
            cell += f" (latched {sum(e['return'] > 3.0 for e in eps)}/{len(eps)})"
        cells.append(cell)
    print(f"{path}: mean {doc['mean_success_rate']:.3f} | " + " | ".join(cells))
