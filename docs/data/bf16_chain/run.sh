#!/usr/bin/env bash
# The recall chain's stage 2 and fine-tune with model.compute = bfloat16, from the released
# perception run, one thread: does mixed precision change the result, and how much faster is it?
set -euo pipefail
cd /work/main
M=/work/bf16/bin/muvla
D=/work/bf16/data
R=/work/bf16/runs
date
[ -f $D/RememberColor5-VLA-v0/.done ] || { $M collect --task RememberColor5-VLA-v0 --episodes 1000 --seed 0 --hold 5 --out $D && touch $D/RememberColor5-VLA-v0/.done; }
date
$M train --config configs/recall-policy.toml --out $R/rc5-k2-bf16 --resume --init models/recall/rc5-perception \
  --set train.checkpoint_every=500 --set train.log_every=50 --set train.steps=4000 \
  --set model.compute=bfloat16 --set "train.data=[\"$D/RememberColor5-VLA-v0\"]" --threads 1
date
$M train --config configs/recall-policy.toml --out $R/rc5-k2-bf16-ft --resume --init $R/rc5-k2-bf16 \
  --set train.checkpoint_every=500 --set train.log_every=50 --set train.steps=1000 --set train.lr=1e-4 \
  --set train.warmup_steps=0 --set model.compute=bfloat16 --set "train.data=[\"$D/RememberColor5-VLA-v0\"]" --threads 1
date
$M eval --checkpoint $R/rc5-k2-bf16-ft --tasks RememberColor5-VLA-v0 --episodes 100 --validation --threads 1 --out /work/bf16/val-bf16.json
$M eval --checkpoint models/recall/rc5-k2-ft --tasks RememberColor5-VLA-v0 --episodes 100 --validation --threads 1 --out /work/bf16/val-fp32.json
date
echo ALLDONE
