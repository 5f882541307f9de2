#!/usr/bin/env bash
# The m = 0 arm of the recall chain with model.compute = bfloat16 (stage 2 + fine-tune, from the
# released perception run, one thread), then the protocol evaluation of both bf16 arms.
set -euo pipefail
cd /work/main
M=/work/bf16/bin/muvla
D=/work/bf16/data
R=/work/bf16/runs
date
$M train --config configs/recall-policy-m0.toml --out $R/rc5-m0-bf16 --resume --init models/recall/rc5-perception \
  --set train.checkpoint_every=500 --set train.log_every=50 --set train.steps=4000 \
  --set model.compute=bfloat16 --set "train.data=[\"$D/RememberColor5-VLA-v0\"]" --threads 1
date
$M train --config configs/recall-policy-m0.toml --out $R/rc5-m0-bf16-ft --resume --init $R/rc5-m0-bf16 \
  --set train.checkpoint_every=500 --set train.log_every=50 --set train.steps=1000 --set train.lr=1e-4 \
  --set train.warmup_steps=0 --set model.compute=bfloat16 --set "train.data=[\"$D/RememberColor5-VLA-v0\"]" --threads 1
date
$M eval --checkpoint $R/rc5-m0-bf16-ft --tasks RememberColor5-VLA-v0 --episodes 100 --validation --threads 1 --out /work/bf16/val-m0-bf16.json
$M eval --checkpoint $R/rc5-k2-bf16-ft --tasks RememberColor5-VLA-v0 --episodes 100 --threads 1 --out /work/bf16/protocol-k2-bf16.json
$M eval --checkpoint $R/rc5-m0-bf16-ft --tasks RememberColor5-VLA-v0 --episodes 100 --threads 1 --out /work/bf16/protocol-m0-bf16.json
date
echo ALLDONE
