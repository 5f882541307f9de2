#!/bin/bash
# Issue 28 pilot (session 30): the five-task mixture with the perception stage supervised on the
# per-step object tracks of every task (object + heatmap losses; privileged perception only),
# then K = 2 and m = 0 policies by the action loss alone (no cue, goal or pointer), one thread,
# evaluated on the five training tasks, 50 validation episodes each.
set -euo pipefail
R=${1:?usage: run.sh OUT}; M=${MUVLA:-build/bin/muvla}; mkdir -p "$R"
TASKS="ShellGamePush-VLA-v0 InterceptMedium-VLA-v0 TakeItBack-VLA-v0 RememberColor5-VLA-v0 RememberShapeAndColor3x3-VLA-v0"
# run from the repository root
data="["
for t in $TASKS; do
  [ -d $R/data/$t ] || $M collect --task $t --episodes 200 --seed 0 --hold 5 --out $R/data > $R/collect-$t.log 2>&1
  data="$data\"$R/data/$t\","
done
data="${data%,}]"
common=(--threads 1 --set train.checkpoint_every=500 --set train.log_every=50 --set 'model.compute="bfloat16"'
  --set model.object_slots=9 --set "train.data=$data")
$M train --config configs/recall-perception.toml --out $R/perception --resume "${common[@]}" > $R/perception.log 2>&1
for arm in k2 m0; do
  cfg=configs/recall-policy.toml; [ $arm = m0 ] && cfg=configs/recall-policy-m0.toml
  $M train --config $cfg --out $R/$arm --resume --init $R/perception "${common[@]}" --set train.steps=4000 \
    --set train.cue_loss_weight=0 --set train.goal_loss_weight=0 --set model.goal_pointer=false \
    --set model.goal_to_action=false > $R/$arm.log 2>&1
  $M eval --checkpoint $R/$arm --tasks train --episodes 50 --validation --num-envs 10 --env-threads 1 \
    --threads 1 --out $R/val-$arm.json > $R/val-$arm.log 2>&1
done
echo done > $R/pilot.done
# the perception run's object and heatmap losses per task (40 batches each, lr 1e-12: no update)
for t in $TASKS; do
  $M train --config configs/recall-perception.toml --out $R/probe-${t%-VLA-v0} --init $R/perception --threads 1 \
    --set model.object_slots=9 --set 'model.compute="bfloat16"' --set train.lr=1e-12 --set train.warmup_steps=0 \
    --set train.steps=40 --set train.log_every=40 --set "train.data=[\"$R/data/$t\"]"
done
