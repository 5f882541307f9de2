#!/bin/bash
# Issue 28 pilot 2 (session 33): is each non-cue skill of the mixture learnable at our scale
# when trained alone, with the label-free recipe that solved both cue-recall tasks (claim preset,
# rc5-dense-k8: no cue, goal or object label in the policy stage; the action loss plus a dense
# hindsight goal, the demonstration's own final gripper place; TBPTT K = 8; the pointer reads the
# memory; 1500 steps = 12000 batches)? And the same recipe on the five-task mixture.
# Signals: privileged perception in stage 1 (object tracks and keypoint heatmaps), none in the
# policy stage. Evaluation: 50 validation episodes per task (seeds 3000000000 + i), one thread.
#   usage: run.sh OUT UNIT...   UNIT: a task id (1000 demonstrations, trained alone), "mixture"
#   (the five training tasks, 200 demonstrations each, as the session-30 pilot) or "share:TASK"
#   (the task alone at its share of the mixture: 200 demonstrations, 400 perception steps, 2400
#   policy batches)
# STEPS=N sets the policy steps (default 1500; a share: unit takes N / 5), PST=N the perception
# steps (default 2000; a share: unit takes N / 5). Pilot 3 (session 34) is STEPS=4500 on the
# mixture, its data and perception run hard-linked from pilot 2's; its perception probe is
# PST=10000 on the same data with ONLY_PERCEPTION=1 (perception and its probes; no policy).
# Run from the repository root. Stages are resumed (--resume) or skipped when finished; the
# training logs are appended to, so a rerun keeps the first run's log.
set -euo pipefail
R=${1:?usage: run.sh OUT UNIT...}; shift; M=${MUVLA:-build/bin/muvla}; mkdir -p "$R"
MIX="ShellGamePush-VLA-v0 InterceptMedium-VLA-v0 TakeItBack-VLA-v0 RememberColor5-VLA-v0 RememberShapeAndColor3x3-VLA-v0"
for unit in "$@"; do
  pst=${PST:-2000}; steps=${STEPS:-1500}  # perception steps; policy steps (x K = 8 batches)
  if [ "$unit" = mixture ]; then tasks=$MIX; n=200; name=mixture; eval_tasks=train
  elif [ "${unit#share:}" != "$unit" ]; then
    tasks=${unit#share:}; n=200; name=share-${tasks%-VLA-v0}; eval_tasks=$tasks; pst=$((pst / 5)); steps=$((steps / 5))
  else tasks=$unit; n=1000; name=${unit%-VLA-v0}; eval_tasks=$unit; fi
  U=$R/$name; mkdir -p $U; data="["
  for t in $tasks; do
    [ -f $U/data/$t/collect.json ] || $M collect --task $t --episodes $n --seed 0 --hold 5 --out $U/data \
      > $U/collect-${t%-VLA-v0}.log 2>&1
    data="$data\"$U/data/$t\","
  done
  data="${data%,}]"
  common=(--threads 1 --set train.log_every=50 --set 'model.compute="bfloat16"' --set model.object_slots=9
    --set "train.data=$data")
  { /usr/bin/time -v $M train --config configs/recall-perception.toml --out $U/perception --resume \
      "${common[@]}" --set train.checkpoint_every=500 --set train.steps=$pst ; } >> $U/perception.log 2>&1
  if [ -z "${ONLY_PERCEPTION:-}" ]; then
    { /usr/bin/time -v $M train --config configs/recall-policy.toml --out $U/dense-k8 --resume --init $U/perception \
        "${common[@]}" --set train.steps=$steps --set train.tbptt_k=8 --set train.checkpoint_every=125 \
        --set train.cue_loss_weight=0 --set train.goal_loss_weight=0 --set train.hindsight_loss_weight=1 \
        --set 'train.goal_steps="visible"' --set model.goal_reads_memory=true ; } >> $U/dense-k8.log 2>&1
    $M eval --checkpoint $U/dense-k8 --tasks $eval_tasks --episodes 50 --validation --num-envs 10 \
      --env-threads 1 --threads 1 --out $U/val-dense-k8.json > $U/val-dense-k8.log 2>&1
  fi
  # the perception run's object and heatmap losses per task (40 batches each, lr 1e-12: no update;
  # the later --set of train.data and log_every win over common's)
  for t in $tasks; do
    $M train --config configs/recall-perception.toml --out $U/probe-${t%-VLA-v0} --init $U/perception \
      "${common[@]}" --set train.lr=1e-12 --set train.warmup_steps=0 --set train.steps=40 \
      --set train.log_every=40 --set "train.data=[\"$U/data/$t\"]" > $U/probe-${t%-VLA-v0}.log 2>&1
  done
  echo done > $U/unit.done
done
