#!/usr/bin/env python3
"""Per-task perception numbers of run.sh's probes: the object head's L1 (decimetres) and the
heatmap KL over the 40 no-update batches of each probe-<task>/metrics.jsonl.
   usage: probe_summary.py OUT/UNIT..."""
import json, sys, pathlib
for unit in sys.argv[1:]:
    for probe in sorted(pathlib.Path(unit).glob("probe-*/metrics.jsonl")):
        rows = [json.loads(l) for l in probe.read_text().splitlines() if l.strip()]
        obj = [r["loss_objects"] for r in rows]
        heat = [r["loss_heatmap"] for r in rows]
        task = probe.parent.name[len("probe-"):]
        print(f"{pathlib.Path(unit).name:>14} {task:<26} {len(rows)} object L1 {sum(obj)/len(obj):.3f} dm "
              f"(batch range {min(obj):.3f}-{max(obj):.3f}), heatmap KL {sum(heat)/len(heat):.3f}")
