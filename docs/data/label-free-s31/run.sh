#!/bin/bash
# Issue 25, session 31: the hindsight-trained goal pointer (session 30's h5 recipe: the pointer
# trained towards the demonstration's own end at every step from the decision on) reading the
# memory tokens directly (model.goal_reads_memory), on RememberColor5 itself, from the released
# claim perception run. Validation seeds 3000000000 + i only (docs/RESULTS.md, "Without any label
# of the answer"). hm2 and hm8 are the claim preset's rc5-dense-k2 and rc5-dense-k8 (the same run config).
# Run from the repository root after the build:
#   docs/data/label-free-s31/run.sh OUT [STD_DATA]
# STD_DATA: the claim preset's RememberColor5 demonstrations; collected here when not given
# (1000 episodes, seeds 0…, --min-length 10 --hold 5, as `muvla reproduce --preset claim`).
# Signals after the perception stage: the action loss and the hindsight goal (the tcp of the
# demonstration's last step: no simulator state, no label of the answer). No cue loss, no goal
# loss. bfloat16 products, one intra-op thread per run, the two runs side by side.
set -euo pipefail
OUT=${1:?usage: run.sh OUT [STD_DATA]}; M=${MUVLA:-build/bin/muvla}
mkdir -p "$OUT"
STD=${2:-$OUT/data/RememberColor5-VLA-v0}
if [ ! -f "$STD/collect.json" ]; then
  $M collect --task RememberColor5-VLA-v0 --episodes 1000 --seed 0 --min-length 10 --hold 5 --out "$OUT/data"
fi
hind=(--threads 1 --set train.log_every=50 --set 'model.compute="bfloat16"' --set train.cue_loss_weight=0
      --set train.goal_loss_weight=0 --set train.hindsight_loss_weight=1 --set 'train.goal_steps="visible"'
      --set model.goal_reads_memory=true --set "train.data=[\"$STD\"]")
# hm2: K = 2, 12000 batches; hm8: K = 8, 12000 batches (1500 optimizer steps)
$M train --config configs/recall-policy.toml --out "$OUT/hm2" --resume --init models/claim/rc5-perception \
  "${hind[@]}" --set train.checkpoint_every=500 --set train.steps=6000 > "$OUT/hm2.log" 2>&1 &
$M train --config configs/recall-policy.toml --out "$OUT/hm8" --resume --init models/claim/rc5-perception \
  "${hind[@]}" --set train.checkpoint_every=125 --set train.steps=1500 --set train.tbptt_k=8 > "$OUT/hm8.log" 2>&1 &
wait
for r in hm2 hm8; do
  $M eval --checkpoint "$OUT/$r" --tasks RememberColor5-VLA-v0 --episodes 100 --validation --num-envs 10 \
    --env-threads 1 --threads 2 --out "$OUT/val-$r.json"
  build/bin/probe_memory "$OUT/$r" "$STD" 300 > "$OUT/probe-$r.txt"
done
