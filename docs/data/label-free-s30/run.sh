#!/bin/bash
# Issue 25, session 30: three more label-free probes of the named control (name_target = 1: the
# instruction names the target, nothing to remember), validation seeds 3000000000 + i only
# (docs/RESULTS.md, "Session 30"). Run from the repository root after the build:
#   docs/data/label-free-s30/run.sh OUT NAMED_PERCEPTION NAMED5_DATA [STD_DATA]
# NAMED_PERCEPTION: the named control's perception run and NAMED5_DATA its 1000 demonstrations,
# both made by part 2 of docs/data/label-free-s29/run.sh (OUT/named-perception,
# OUT/data-named/RememberColor5-VLA-v0). Every stage: the action loss alone after perception
# (no cue loss, no goal loss), bfloat16 products, one intra-op thread.
set -euo pipefail
OUT=${1:?usage: run.sh OUT NAMED_PERCEPTION NAMED5_DATA [STD_DATA]}; P=${2:?}; D5=${3:?}; M=${MUVLA:-build/bin/muvla}
mkdir -p "$OUT"
D2=$OUT/data-named2/RememberColor5-VLA-v0
common=(--threads 1 --set train.checkpoint_every=500 --set train.log_every=50 --set 'model.compute="bfloat16"'
        --set train.cue_loss_weight=0 --set train.goal_loss_weight=0)
nopointer=(--set model.goal_pointer=false --set model.goal_to_action=false)
val() {  # RUN OUT.json [--param ...]: 100 validation episodes of the named control
  local run=$1 json=$2; shift 2
  $M eval --checkpoint "$run" --tasks RememberColor5-VLA-v0 --episodes 100 --validation --num-envs 10 \
    --env-threads 1 --threads 1 --param name_target=1 --out "$json" "$@"
}
# two candidates (objects 0 and 1; chance 0.5), 1000 demonstrations
$M collect --task RememberColor5-VLA-v0 --episodes 1000 --seed 200000 --hold 5 --param name_target=1 \
  --param num_candidates=2 --out "$OUT/data-named2"
# c2: the choice between two, 8000 batches, no pointer
$M train --config configs/recall-policy.toml --out "$OUT/c2" --resume --init "$P" "${common[@]}" "${nopointer[@]}" \
  --set "train.data=[\"$D2\"]" --set train.steps=4000
val "$OUT/c2" "$OUT/val-c2.json" --param num_candidates=2
# d2: the same with the decisive samples weighted 1000× (the expert's first move and the step
# before it dominate the loss), 4000 batches
$M train --config configs/recall-policy.toml --out "$OUT/d2" --resume --init "$P" "${common[@]}" "${nopointer[@]}" \
  --set train.onset_weight=1000 --set "train.data=[\"$D2\"]" --set train.steps=2000
val "$OUT/d2" "$OUT/val-d2.json" --param num_candidates=2
# h5: five candidates, the goal pointer trained by the hindsight goal (the demonstration's own end,
# from the step before the first move on) beside the action loss, 6000 batches
$M train --config configs/recall-policy.toml --out "$OUT/h5" --resume --init "$P" "${common[@]}" \
  --set train.hindsight_loss_weight=1 --set 'train.goal_steps="visible"' --set "train.data=[\"$D5\"]" \
  --set train.steps=3000
val "$OUT/h5" "$OUT/val-h5.json"
for r in c2 d2; do build/bin/probe_memory "$OUT/$r" "$D2" 300 > "$OUT/probe-$r.txt"; done
build/bin/probe_memory "$OUT/h5" "$D5" 300 > "$OUT/probe-h5.txt"
# hk2 / hk8: the memory task itself with the hindsight-trained pointer, from the released claim
# perception run; STD: the claim preset's RememberColor5 demonstrations (muvla reproduce --preset
# claim collects them: 1000 episodes, seeds 0…, --hold 5)
STD=${4:-}
if [ -n "$STD" ]; then
  hind=(--threads 1 --set train.log_every=50 --set 'model.compute="bfloat16"' --set train.cue_loss_weight=0
        --set train.goal_loss_weight=0 --set train.hindsight_loss_weight=1 --set 'train.goal_steps="visible"'
        --set "train.data=[\"$STD\"]")
  $M train --config configs/recall-policy.toml --out "$OUT/hk2" --resume --init models/claim/rc5-perception \
    "${hind[@]}" --set train.checkpoint_every=500 --set train.steps=3000
  $M train --config configs/recall-policy.toml --out "$OUT/hk8" --resume --init models/claim/rc5-perception \
    "${hind[@]}" --set train.checkpoint_every=250 --set train.steps=750 --set train.tbptt_k=8
  for r in hk2 hk8; do
    $M eval --checkpoint "$OUT/$r" --tasks RememberColor5-VLA-v0 --episodes 100 --validation --num-envs 10 \
      --env-threads 1 --threads 1 --out "$OUT/val-$r.json"
    build/bin/probe_memory "$OUT/$r" "$STD" 300 > "$OUT/probe-$r.txt"
  done
fi
