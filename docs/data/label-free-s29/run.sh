#!/bin/bash
# Issue 25, session 29: five label-free probes on RememberColor5 (validation seeds 3000000000 + i
# only; docs/RESULTS.md, "Where the label-free runs fail"). Run from the repository root after the
# build:
#   docs/data/label-free-s29/run.sh OUT [STD_DATA]
# STD_DATA: the claim preset's RememberColor5 demonstrations (default OUT/data-std, collected
# here as `muvla reproduce --preset claim` does: 1000 episodes, seeds 0…, --hold 5). The parts on
# the task start from the released claim perception run (models/claim/rc5-perception); the named
# control trains its own (its tokenizer must know the colour words).
# Every stage: the action loss alone after perception (no cue loss, no goal loss), bfloat16
# products, one intra-op thread (the two chains of each part ran side by side, as here), except
# part 4 (two threads; it ran beside part 5).
set -euo pipefail
OUT=${1:?usage: run.sh OUT [STD_DATA]}; M=${MUVLA:-build/bin/muvla}
mkdir -p "$OUT"
STD=${2:-$OUT/data-std/RememberColor5-VLA-v0}
[ -d "$STD" ] || $M collect --task RememberColor5-VLA-v0 --episodes 1000 --seed 0 --hold 5 --out "$OUT/data-std"
common=(--set train.checkpoint_every=500 --set train.log_every=50 --set 'model.compute="bfloat16"'
        --set train.cue_loss_weight=0 --set train.goal_loss_weight=0)
nopointer=(--set model.goal_pointer=false --set model.goal_to_action=false)
val() {  # RUN OUT.json [--param ...]: 100 validation episodes
  local run=$1 json=$2; shift 2
  $M eval --checkpoint "$run" --tasks RememberColor5-VLA-v0 --episodes 100 --validation --num-envs 10 \
    --env-threads 1 --threads 1 --out "$json" "$@"
}

# Part 1, the delay curriculum: E = 0 first (the cubes appear the step after the cue), then E = 0
# and the task's E ~ U{1..5} pooled, then the task alone; 4000 + 4000 + 2000 batches, as rc5-action.
E0=$OUT/data-e0/RememberColor5-VLA-v0
$M collect --task RememberColor5-VLA-v0 --episodes 1000 --seed 100000 --hold 5 \
  --param empty_min=0 --param empty_max=0 --out "$OUT/data-e0"
curriculum() {  # NAME SETS...
  local n=$1; shift
  $M train --config configs/recall-policy.toml --out "$OUT/$n-a" --resume --init models/claim/rc5-perception \
    --threads 1 "${common[@]}" "$@" --set "train.data=[\"$E0\"]" --set train.steps=2000
  val "$OUT/$n-a" "$OUT/val-e0-$n-a.json" --param empty_min=0 --param empty_max=0
  [ "$n" = currB ] && return  # the pointer arm was stopped after its first stage
  $M train --config configs/recall-policy.toml --out "$OUT/$n-b" --resume --init "$OUT/$n-a" \
    --threads 1 "${common[@]}" "$@" --set "train.data=[\"$E0\",\"$STD\"]" --set train.steps=2000
  $M train --config configs/recall-policy.toml --out "$OUT/$n-ft" --resume --init "$OUT/$n-b" \
    --threads 1 "${common[@]}" "$@" --set "train.data=[\"$STD\"]" --set train.steps=1000 --set train.lr=1e-4 \
    --set train.warmup_steps=0
  for s in a b ft; do val "$OUT/$n-$s" "$OUT/val-$n-$s.json"; done
}
curriculum currA "${nopointer[@]}" & curriculum currB --set model.goal_reads_memory=true & wait

# Part 2, the fully observable control: the instruction names the target (name_target = 1), so
# nothing has to be remembered. Its own perception stage (the tokenizer must know the colour
# words), then 8000 batches of the action loss alone, with and without the goal pointer.
D=$OUT/data-named/RememberColor5-VLA-v0
$M collect --task RememberColor5-VLA-v0 --episodes 1000 --seed 0 --hold 5 --param name_target=1 \
  --out "$OUT/data-named"
$M train --config configs/recall-perception.toml --out "$OUT/named-perception" --resume --threads 1 \
  --set train.checkpoint_every=500 --set train.log_every=50 --set 'model.compute="bfloat16"' \
  --set "train.data=[\"$D\"]"
named() {  # NAME SETS...
  local n=$1; shift
  $M train --config configs/recall-policy.toml --out "$OUT/$n" --resume --init "$OUT/named-perception" \
    --threads 1 "${common[@]}" "$@" --set "train.data=[\"$D\"]" --set train.steps=4000
  val "$OUT/$n" "$OUT/val-$n.json" --param name_target=1
}
named namedA "${nopointer[@]}" & named namedB & wait

# Part 3, the squared action loss (train.loss = "mse"; the paper's and the recipe's is L1), no
# pointer: on the named control and on the task itself (from the claim perception run).
mse=(--threads 1 "${common[@]}" "${nopointer[@]}" --set 'train.loss="mse"' --set train.steps=4000)
( $M train --config configs/recall-policy.toml --out "$OUT/namedC" --resume --init "$OUT/named-perception" \
    "${mse[@]}" --set "train.data=[\"$D\"]"
  val "$OUT/namedC" "$OUT/val-namedC.json" --param name_target=1 ) &
( $M train --config configs/recall-policy.toml --out "$OUT/mse-k2" --resume --init models/claim/rc5-perception \
    "${mse[@]}" --set "train.data=[\"$STD\"]"
  val "$OUT/mse-k2" "$OUT/val-mse-k2.json" ) &
wait

# Part 4, the budget: the named control without pointer, 8000 batches more (two threads, alone).
$M train --config configs/recall-policy.toml --out "$OUT/namedA2" --resume --init "$OUT/namedA" \
  "${common[@]}" "${nopointer[@]}" --threads 2 --set "train.data=[\"$D\"]" --set train.steps=4000
val "$OUT/namedA2" "$OUT/val-namedA2.json" --param name_target=1

# Part 5, the decisive samples weighted 50× instead of 5× (train.onset_weight: the expert's first
# move and the step before it, found from the demonstration's own actions), named control.
$M train --config configs/recall-policy.toml --out "$OUT/namedD" --resume --init "$OUT/named-perception" \
  --threads 1 "${common[@]}" "${nopointer[@]}" --set "train.data=[\"$D\"]" --set train.steps=4000 \
  --set train.onset_weight=50
val "$OUT/namedD" "$OUT/val-namedD.json" --param name_target=1
