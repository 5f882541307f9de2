#!/usr/bin/env bash
# Shell test of eval --tasks, table and reproduce: runs the built binary and greps its reports.
#   usage: eval_cli_test.sh path/to/muvla path/to/source
source "$(dirname "${BASH_SOURCE[0]}")/../common/shell_test.sh" "$@"
# the PIDs whose parent is $1 (from /proc: procps may not be installed)
children_of() {
  local d
  for d in /proc/[0-9]*; do
    [ "$(awk '/^PPid:/ {print $2}' "$d/status" 2> /dev/null)" = "$1" ] && echo "${d#/proc/}"
  done
  return 0
}

# eval --tasks: comma list, threaded environments, results files with a condition name
"$MUVLA" eval --policy expert --tasks DelayedCue3-v0,DelayedCue5-v0 --episodes 4 --num-envs 4 \
  --env-threads 2 --condition expert-ref --out "$WORK/expert.json" > "$WORK/eval.txt"
grep -q "DelayedCue5-v0 *4 *1.000" "$WORK/eval.txt" || fail "expert SR via --tasks"
grep -q '"condition": "expert-ref"' "$WORK/expert.json" || fail "condition recorded"
grep -q '"eval_mode": "receding"' "$WORK/expert.json" || fail "eval mode recorded"
"$MUVLA" eval --policy zero --task DelayedCue3-v0 --episodes 4 --out "$WORK/zero.json" > /dev/null
# neither --tasks nor --task
if "$MUVLA" eval --policy zero --episodes 1 2> "$WORK/err0.txt"; then fail "no tasks accepted"; fi
grep -q -- "--tasks or --task" "$WORK/err0.txt" || fail "no-task message"
# a split: either every task is registered (then the episode count is the error) or the missing
# ones are named
if "$MUVLA" eval --policy zero --tasks all --episodes 0 2> "$WORK/err1.txt"; then fail "episodes 0"; fi
grep -q -e "not in the task registry yet: .*-VLA-v0" -e "--episodes: 0 is below the minimum 1" "$WORK/err1.txt" \
  || fail "split message: $(cat "$WORK/err1.txt")"

# table: Markdown on stdout, CSV and Markdown files, columns titled by condition / file stem
"$MUVLA" table "$WORK/expert.json" "$WORK/zero.json" --csv "$WORK/t.csv" --md "$WORK/t.md" \
  > "$WORK/table.txt"
grep -q "^| Environment | expert-ref | zero |$" "$WORK/table.txt" || fail "table header"
grep -q "^| \*Training tasks (in-distribution)\* |" "$WORK/table.txt" || fail "training group"
grep -q "^| RememberColor5 | – | – |$" "$WORK/table.txt" || fail "missing cells"
grep -q "^| DelayedCue3 | 1.00 | 0.00 |$" "$WORK/table.txt" || fail "DelayedCue3 row"
grep -q "^| \*\*Avg. over 23 environments\*\* | – | – |$" "$WORK/table.txt" || fail "overall row"
cmp -s "$WORK/table.txt" "$WORK/t.md" || fail "--md differs from stdout"
grep -q "^split,kind,environment,expert-ref,zero$" "$WORK/t.csv" || fail "csv header"
grep -q "^other,task,DelayedCue5,1.0000,$" "$WORK/t.csv" || fail "csv row"
# --measured: only the environments the files have (here the one task of no split)
"$MUVLA" table "$WORK/expert.json" "$WORK/zero.json" --measured > "$WORK/table_m.txt"
grep -q "^| DelayedCue3 | 1.00 | 0.00 |$" "$WORK/table_m.txt" || fail "--measured lost the row"
grep -q "RememberColor5\|Avg. over" "$WORK/table_m.txt" && fail "--measured kept unmeasured rows"
if "$MUVLA" table "$WORK/nothing.json" 2> "$WORK/err2.txt"; then fail "missing file accepted"; fi
grep -q "nothing.json" "$WORK/err2.txt" || fail "missing file message"
# --paper: the paper's table alone, then beside a condition it has, also in a document's marker
PAPER="$SRC/docs/data/paper/table1.json"
"$MUVLA" table --paper "$PAPER" > "$WORK/paper.txt" || fail "--paper alone"
grep -q "^| RememberColor5 | 0.12 | 0.04 | 0.09 | 0.24 | 0.35 | 0.93 |" "$WORK/paper.txt" \
  || fail "the paper's RememberColor5 row: $(grep RememberColor5 "$WORK/paper.txt")"
sed 's/"condition": *"[^"]*"/"condition": "oft-episodic"/' "$WORK/expert.json" > "$WORK/r2.json"
grep -q '"oft-episodic"' "$WORK/r2.json" || fail "could not rename the condition"
"$MUVLA" table --paper "$PAPER" --measured "$WORK/r2.json" > "$WORK/paper2.txt" \
  || fail "--paper beside"
grep -q "^| Environment | oft-episodic | oft-episodic (paper) | Δ oft-episodic |$" "$WORK/paper2.txt" \
  || fail "--paper header: $(head -1 "$WORK/paper2.txt")"
if "$MUVLA" table --paper "$WORK/nothing.json" 2> "$WORK/err3.txt"; then
  fail "missing paper table accepted"
fi
grep -q "nothing.json" "$WORK/err3.txt" || fail "missing paper table message"
mkdir -p "$WORK/docroot"
printf '<!-- muvla table --paper -->\n<!-- end muvla table -->\n' > "$WORK/docroot/p.md"
if "$MUVLA" table --check-doc "$WORK/docroot/p.md" --root "$WORK/docroot" 2> "$WORK/err4.txt"; then
  fail "a marker's --paper without a path accepted"
fi
grep -q "p.md:1: --paper in the table marker needs the paper table's path" "$WORK/err4.txt" \
  || fail "marker --paper message: $(cat "$WORK/err4.txt")"

# reproduce: plan, then the whole pipeline on a tiny preset, then a rerun that skips every stage
PRESET="$SRC/test/cli/testdata/tiny_preset.toml"
"$MUVLA" reproduce --preset "$PRESET" --out "$WORK/rep" --plan > "$WORK/plan.txt"
grep -q "train   synthetic-k2: muvla train --config .*synthetic-k2.toml" "$WORK/plan.txt" || fail "plan"
grep -q "train.data=\[\"$WORK/rep/data/DelayedCue3-v0\"\]" "$WORK/plan.txt" || fail "plan data override"
"$MUVLA" reproduce --preset "$PRESET" --out "$WORK/rep" --parallel 2 > "$WORK/rep1.txt" 2> "$WORK/rep1.err"
grep -q "^\[reproduce 2/6\] train synthetic-k2 (child process, 1 thread, log " "$WORK/rep1.txt" \
  || fail "parallel train stage: $(cat "$WORK/rep1.txt")"
grep -q "trained 2 steps" "$WORK/rep/runs/synthetic-m0.log" || fail "child training log"
# render a trained VLA's episode with the expert's action in the same state beside each action
"$MUVLA" render --task DelayedCue3-v0 --seed 1 --checkpoint "$WORK/rep/runs/synthetic-k2" \
  --out "$WORK/vla.png" > "$WORK/vla.txt"
[ -s "$WORK/vla.png" ] || fail "render --checkpoint wrote no PNG"
grep -q "policy vla:" "$WORK/vla.txt" || fail "render: policy name"
grep -q "| expert action\[7\] in the same state" "$WORK/vla.txt" || fail "render header"
grep -q "^  0 cue .* | " "$WORK/vla.txt" || fail "render listing lacks the expert column"
if "$MUVLA" eval --checkpoint "$WORK/rep/runs/synthetic-k2" --task DelayedCue3-v0 --episodes 1 \
    --hard-goal > /dev/null 2> "$WORK/err_hard.txt"; then fail "--hard-goal without a goal pointer accepted"; fi
grep -q "hard goal decoding needs a goal pointer" "$WORK/err_hard.txt" || fail "--hard-goal message"
grep -q "^\[reproduce 1/6\] collect DelayedCue3-v0 (6 episodes): kept 6" "$WORK/rep1.txt" || fail "collect stage"
grep -q "^\[reproduce 3/6\] train synthetic-m0: checkpoint" "$WORK/rep1.txt" || fail "train stage"
grep -q "^\[reproduce 5/6\] eval synthetic-m0: mean SR" "$WORK/rep1.txt" || fail "eval stage"
grep -q "^| Environment | synthetic-k2 | synthetic-m0 |$" "$WORK/rep1.txt" || fail "reproduce table"
grep -q "RememberColor5" "$WORK/rep1.txt" && fail "the reproduce table lists environments nobody evaluated"
[ -s "$WORK/rep/table.csv" ] || fail "table.csv"
grep -q '"chunk": 4' "$WORK/rep/results/synthetic-m0.json" || fail "chunk recorded"
grep -q '"peak_rss_mib"' "$WORK/rep/runs/synthetic-k2/cost.json" || fail "training cost written"
# diagnose: the report's command is the one to type again, thread counts included
"$MUVLA" diagnose --checkpoint "$WORK/rep/runs/synthetic-k2" --tasks DelayedCue3-v0 --only cost \
  --episodes 2 --env-threads 1 --threads 1 --no-videos --out "$WORK/diag" > "$WORK/diag.txt" 2>&1 \
  || fail "diagnose failed: $(tail -3 "$WORK/diag.txt")"
grep -q "command: muvla diagnose --checkpoint $WORK/rep/runs/synthetic-k2 --tasks DelayedCue3-v0 .*--only cost --env-threads 1 --threads 1 --no-videos" \
  "$WORK/diag/report.txt" || fail "diagnose command: $(grep command: "$WORK/diag/report.txt")"
grep -q '"training_cost"' "$WORK/rep/results/synthetic-k2.json" || fail "training cost recorded"
grep -q "^- synthetic-k2: .*; trained 2 steps (16 samples) in .*, peak memory" "$WORK/rep1.txt" \
  || fail "training cost in the table's sources"
grep -q '"weights_sha256": "[0-9a-f]\{64\}"' "$WORK/rep/results/synthetic-k2.json" || fail "sha recorded"
"$MUVLA" reproduce --preset "$PRESET" --out "$WORK/rep" > "$WORK/rep2.txt" 2> /dev/null
# [table] paper: a condition the paper has gets the paper's column and the difference beside it
sed -e "s|^conditions = .*|conditions = [\"oft-episodic\"]|" -e "s|^config_dir = .*|config_dir = \"$SRC/configs\"|" \
  -e "/^\[conditions.synthetic-m0\]/,/^chunk/d" "$PRESET" > "$WORK/paper_preset.toml"
printf '[conditions.oft-episodic]\nconfig = "%s/configs/synthetic-m0.toml"\n[table]\npaper = "%s"\n' \
  "$SRC" "$SRC/docs/data/paper/table1.json" >> "$WORK/paper_preset.toml"
"$MUVLA" reproduce --preset "$WORK/paper_preset.toml" --out "$WORK/rep_paper" --plan \
  | grep -q "the paper's values beside (11 columns of" || fail "the plan does not name the paper's table"
"$MUVLA" reproduce --preset "$WORK/paper_preset.toml" --out "$WORK/rep_paper" > "$WORK/rep_paper.txt" 2>&1 \
  || fail "reproduce with [table] paper: $(tail -3 "$WORK/rep_paper.txt")"
grep -q "^| Environment | oft-episodic | oft-episodic (paper) | Δ oft-episodic |$" "$WORK/rep_paper.txt" \
  || fail "reproduce's table beside the paper: $(grep Environment "$WORK/rep_paper.txt")"
grep -q "^| DelayedCue3 | [0-9.]* | – | – |$" "$WORK/rep_paper.txt" \
  || fail "the paper's column on a task it lacks: $(grep DelayedCue3 "$WORK/rep_paper.txt")"
# the same preset trained in-process, one condition after the other: the same weights
"$MUVLA" reproduce --preset "$PRESET" --out "$WORK/seq" > "$WORK/seq.txt" 2> /dev/null
for c in synthetic-k2 synthetic-m0; do
  a="$(grep -o '"weights_sha256": "[0-9a-f]*"' "$WORK/rep/results/$c.json")"
  b="$(grep -o '"weights_sha256": "[0-9a-f]*"' "$WORK/seq/results/$c.json")"
  [ -n "$a" ] && [ "$a" = "$b" ] || fail "$c: parallel and sequential training differ: $a vs $b"
done
[ "$(grep -c "skipped" "$WORK/rep2.txt")" -eq 5 ] || fail "rerun skips: $(cat "$WORK/rep2.txt")"
# more training steps: only the train and eval stages of that run are redone
"$MUVLA" reproduce --preset "$PRESET" --out "$WORK/rep" --conditions synthetic-k2 --steps 3 \
  > "$WORK/rep3.txt" 2> /dev/null
grep -q "train synthetic-k2: checkpoint" "$WORK/rep3.txt" || fail "retrain with more steps"
grep -q "moved to .*synthetic-k2.json.stale-" "$WORK/rep3.txt" || fail "stale results set aside"
grep -q "eval synthetic-k2: mean SR" "$WORK/rep3.txt" || fail "re-evaluated after retraining"
# more evaluation episodes: the results files are extended, not redone
"$MUVLA" reproduce --preset "$PRESET" --out "$WORK/rep" --episodes 4 > "$WORK/rep4.txt" 2> /dev/null
grep -q "eval synthetic-m0: mean SR" "$WORK/rep4.txt" || fail "eval extended to 4 episodes"
grep -q '"episodes_per_task": 4' "$WORK/rep/results/synthetic-m0.json" || fail "episodes_per_task 4"
if "$MUVLA" reproduce --preset "$PRESET" --out "$WORK/rep" --conditions nope 2> "$WORK/err3.txt"; then
  fail "unknown condition accepted"; fi
grep -q "'nope' is not a condition" "$WORK/err3.txt" || fail "unknown condition message"
# [collect] hold: the demonstrations go on past the first success (collect --hold)
sed -e 's|^seed = 0$|seed = 0\nhold = 2|' -e "s|^config_dir = .*|config_dir = \"$SRC/configs\"|" \
  "$PRESET" > "$WORK/hold.toml"
"$MUVLA" reproduce --preset "$WORK/hold.toml" --out "$WORK/hold" --plan > "$WORK/hold_plan.txt"
grep -q "collect DelayedCue3-v0: 6 episodes from seed 0, hold 2 -> " "$WORK/hold_plan.txt" \
  || fail "plan without the hold: $(cat "$WORK/hold_plan.txt")"
"$MUVLA" reproduce --preset "$WORK/hold.toml" --out "$WORK/hold" --conditions synthetic-k2 \
  > /dev/null 2>&1 || fail "reproduce with a hold failed"
grep -q '"hold": 2' "$WORK/hold/data/DelayedCue3-v0/collect.json" || fail "collect.json lacks the hold"
grep -q '"hold": 2' "$WORK/hold/stages/collect-DelayedCue3-v0.json" || fail "stage marker lacks the hold"
sed -i 's|^hold = 2$|hold = -1|' "$WORK/hold.toml"
if "$MUVLA" reproduce --preset "$WORK/hold.toml" --out "$WORK/hold" --plan 2> "$WORK/err4.txt"; then
  fail "negative hold accepted"; fi
grep -q "hold must be >= 0, got -1" "$WORK/err4.txt" || fail "negative hold message"
# a chain: [conditions.X] init trains X after the condition it starts from and fine-tunes its
# run; eval = false trains without evaluating; --conditions brings the chain along. The longest
# chain starts first: synthetic-k2 (2 steps, then k2-ft's 2) before m0-long (3 steps) and
# synthetic-m0 (2), though m0-long has the most steps of its own
sed -e "s|^config_dir = .*|config_dir = \"$SRC/configs\"|" \
  -e 's|^conditions = .*|conditions = ["k2-ft", "synthetic-m0", "synthetic-k2", "m0-long"]|' \
  "$PRESET" > "$WORK/chain.toml"
cat >> "$WORK/chain.toml" <<TOML
[conditions.k2-ft]
config = "$SRC/configs/synthetic-k2.toml"
init = "synthetic-k2"
set = ["train.lr=1e-4"]
eval_tasks = ["DelayedCue3-v0"]

[conditions.synthetic-k2]
eval = false

[conditions.m0-long]
config = "$SRC/configs/synthetic-m0.toml"
set = ["train.steps=3"]
eval = false
TOML
"$MUVLA" reproduce --preset "$WORK/chain.toml" --out "$WORK/chain" --plan > "$WORK/chain_plan.txt"
grep -q "train   k2-ft: muvla train .* --init $WORK/chain/runs/synthetic-k2 " "$WORK/chain_plan.txt" \
  || fail "plan without the init: $(cat "$WORK/chain_plan.txt")"
[ "$(grep -n "train   synthetic-k2:" "$WORK/chain_plan.txt" | cut -d: -f1)" -lt \
  "$(grep -n "train   k2-ft:" "$WORK/chain_plan.txt" | cut -d: -f1)" ] || fail "chain order in the plan"
grep -q "eval    synthetic-k2: none (eval = false)" "$WORK/chain_plan.txt" || fail "plan: eval = false"
grep -q "eval    k2-ft: --chunk 1 on DelayedCue3-v0 -> " "$WORK/chain_plan.txt" || fail "plan: eval_tasks"
"$MUVLA" reproduce --preset "$WORK/chain.toml" --out "$WORK/chain" --conditions k2-ft --plan \
  > "$WORK/chain_plan2.txt"
grep -q "train   synthetic-k2:" "$WORK/chain_plan2.txt" || fail "--conditions without its chain"
grep -q "train   synthetic-m0:" "$WORK/chain_plan2.txt" && fail "--conditions k2-ft trains synthetic-m0"
"$MUVLA" reproduce --preset "$WORK/chain.toml" --out "$WORK/chain" --parallel 2 > "$WORK/chain.txt" \
  2> "$WORK/chain.err" || fail "chained reproduce failed: $(tail -3 "$WORK/chain.err")"
grep -q "initialised weights from $WORK/chain/runs/synthetic-k2/step-000002" \
  "$WORK/chain/runs/k2-ft.log" || fail "k2-ft did not start from synthetic-k2: $(cat "$WORK/chain.txt")"
[ "$(grep -n "train synthetic-k2: checkpoint" "$WORK/chain.txt" | cut -d: -f1)" -lt \
  "$(grep -n "\] train k2-ft (child process" "$WORK/chain.txt" | cut -d: -f1)" ] \
  || fail "k2-ft started before synthetic-k2 finished: $(cat "$WORK/chain.txt")"
[ -e "$WORK/chain/results/synthetic-k2.json" ] && fail "a condition with eval = false was evaluated"
grep -q "^| Environment | k2-ft | synthetic-m0 |$" "$WORK/chain.txt" || fail "chain table header"
grep -q "^\[reproduce 8/8\] table" "$WORK/chain.txt" || fail "chain stage count: $(cat "$WORK/chain.txt")"
grep "(child process" "$WORK/chain.txt" | head -2 | grep -q "train synthetic-k2 " \
  || fail "the longest chain did not start first: $(cat "$WORK/chain.txt")"
grep "(child process" "$WORK/chain.txt" | head -2 | grep -q "train m0-long " \
  || fail "m0-long (3 steps) not among the first two: $(cat "$WORK/chain.txt")"
# in-process, one after the other: the chain in order, and the same weights
"$MUVLA" reproduce --preset "$WORK/chain.toml" --out "$WORK/chain1" --parallel 1 > "$WORK/chain1.txt" \
  2> /dev/null || fail "sequential chained reproduce failed"
[ "$(grep -n "\] train synthetic-k2: checkpoint" "$WORK/chain1.txt" | cut -d: -f1)" -lt \
  "$(grep -n "\] train k2-ft \.\.\.$" "$WORK/chain1.txt" | cut -d: -f1)" ] \
  || fail "sequential: k2-ft before synthetic-k2: $(cat "$WORK/chain1.txt")"
a="$(grep -o '"weights_sha256": "[0-9a-f]*"' "$WORK/chain/results/k2-ft.json")"
b="$(grep -o '"weights_sha256": "[0-9a-f]*"' "$WORK/chain1/results/k2-ft.json")"
[ -n "$a" ] && [ "$a" = "$b" ] || fail "k2-ft: parallel and sequential chains differ: $a vs $b"
# a run no other can train beside (every other is an init of it or starts from it) gets all of
# [train] threads; runs that may overlap get threads / parallel
sed '0,/^threads = 1$/s//threads = 2/' "$WORK/chain.toml" > "$WORK/chain2t.toml"
"$MUVLA" reproduce --preset "$WORK/chain2t.toml" --out "$WORK/chain2t" --parallel 2 \
  --conditions k2-ft > "$WORK/chain2t.txt" 2>&1 || fail "2-thread chain: $(tail -3 "$WORK/chain2t.txt")"
for c in synthetic-k2 k2-ft; do
  grep -q "\] train $c (child process, 2 threads, " "$WORK/chain2t.txt" \
    || fail "$c trains alone but did not get both threads: $(cat "$WORK/chain2t.txt")"
done
# the child keeps OpenBLAS's own pool at one thread beside its intra-op threads (reproduce once
# passed OPENBLAS_NUM_THREADS=<threads>: 4 busy threads on 2 cores, 2.6x slower), and records
# what trained it
for c in synthetic-k2 k2-ft; do
  grep -q '"blas_threads": 1,' "$WORK/chain2t/runs/$c/cost.json" \
    || fail "$c trained with another BLAS pool: $(cat "$WORK/chain2t/runs/$c/cost.json")"
  grep -q '"threads": 2' "$WORK/chain2t/runs/$c/cost.json" || fail "$c cost.json threads"
  # and its OpenMP threads slept when idle (muvla re-executes its long commands with
  # OMP_WAIT_POLICY=PASSIVE unless the variable is set)
  grep -q '"omp_wait_policy": "PASSIVE"' "$WORK/chain2t/runs/$c/cost.json" \
    || fail "$c trained with spinning OpenMP threads: $(cat "$WORK/chain2t/runs/$c/cost.json")"
  grep -q "\"command\": \"muvla train --config .* --out $WORK/chain2t/runs/$c --resume" \
    "$WORK/chain2t/runs/$c/provenance.json" || fail "$c provenance: $(cat "$WORK/chain2t/runs/$c/provenance.json")"
  grep -q '"commit": "[0-9a-f]\{40\}"' "$WORK/chain2t/runs/$c/provenance.json" \
    || fail "$c provenance lacks the commit"
done
OPENBLAS_NUM_THREADS=2 "$MUVLA" reproduce --preset "$WORK/chain2t.toml" --out "$WORK/chain2t_env" \
  --parallel 2 --conditions k2-ft > /dev/null 2>&1 || fail "2-thread chain with OPENBLAS_NUM_THREADS"
grep -q '"blas_threads": 2,' "$WORK/chain2t_env/runs/k2-ft/cost.json" \
  || fail "a user's OPENBLAS_NUM_THREADS was not passed on"
OMP_WAIT_POLICY=ACTIVE "$MUVLA" train --config "$SRC/configs/synthetic-k2.toml" --out "$WORK/active" \
  --steps 2 --set "train.data=[\"$WORK/rep/data/DelayedCue3-v0\"]" > "$WORK/active.txt" 2>&1 \
  || fail "train with OMP_WAIT_POLICY=ACTIVE: $(tail -3 "$WORK/active.txt")"
grep -q '"omp_wait_policy": "ACTIVE"' "$WORK/active/cost.json" \
  || fail "a user's OMP_WAIT_POLICY was not kept: $(cat "$WORK/active/cost.json")"
"$MUVLA" reproduce --preset "$WORK/chain2t.toml" --out "$WORK/chain2t_b" --parallel 2 \
  --conditions k2-ft,synthetic-m0 > "$WORK/chain2t_b.txt" 2>&1 || fail "2-thread pair failed"
for c in synthetic-k2 synthetic-m0; do
  grep -q "\] train $c (child process, 1 thread, " "$WORK/chain2t_b.txt" \
    || fail "$c may overlap another run but got more than its share: $(cat "$WORK/chain2t_b.txt")"
done
# --conditions collects only what the chosen chain trains on, and the header counts what it
# evaluates (the recall preset collects two tasks; rc5-k2-ft's chain trains on RememberColor5)
"$MUVLA" reproduce --preset "$SRC/configs/presets/recall.toml" --out "$WORK/rp" \
  --conditions rc5-k2-ft --plan > "$WORK/rp_plan.txt" || fail "recall plan failed"
grep -q "collect 1 task, train 3 conditions, eval 1 task x 100 episodes" "$WORK/rp_plan.txt" \
  || fail "recall plan header: $(head -1 "$WORK/rp_plan.txt")"
grep -q "collect RememberColor5-VLA-v0: 1000 episodes" "$WORK/rp_plan.txt" || fail "RC5 not collected"
grep -q "collect RememberShapeAndColor3x3" "$WORK/rp_plan.txt" && fail "collects a task nothing trains on"
# every shipped preset parses and plans (run files, chains, task names); table1's shape
for f in "$SRC"/configs/presets/*.toml; do
  "$MUVLA" reproduce --preset "$f" --out "$WORK/plan-$(basename "$f" .toml)" --plan \
    > "$WORK/plan.txt" 2>&1 || fail "preset $f does not plan: $(tail -2 "$WORK/plan.txt")"
done
"$MUVLA" reproduce --preset "$SRC/configs/presets/table1.toml" --out "$WORK/t1" --plan \
  > "$WORK/t1_plan.txt"
grep -q "collect 5 tasks, train 11 conditions, eval 23 tasks x 100 episodes" "$WORK/t1_plan.txt" \
  || fail "table1 plan header: $(head -1 "$WORK/t1_plan.txt")"
grep -q "eval    oft: --chunk 8 on " "$WORK/t1_plan.txt" || fail "table1: R1 not open-loop H = 8"
grep -q "train   muvla-k2: .* --init $WORK/t1/runs/perception .*'train.tbptt_k=2' --set 'train.steps=30000'" \
  "$WORK/t1_plan.txt" || fail "table1: muvla-k2 is not 30000 K = 2 steps from the perception run"
# equal data: 60000 batches in every policy stage (steps x window)
grep -q "train   muvla-k8: .*'train.tbptt_k=8' --set 'train.steps=7500'" "$WORK/t1_plan.txt" \
  || fail "table1: muvla-k8 is not 7500 K = 8 steps"
grep -q "train   muvla-ema: .*'train.tbptt_k=1' --set 'train.steps=60000'.*'train.write_rule=\"ema\"'" \
  "$WORK/t1_plan.txt" || fail "table1: muvla-ema is not 60000 one-batch steps"
# an init whose training fails: the conditions that start from it are not started, the others
# finish, and the stage fails naming both (synthetic-k2's run directory cannot be made)
mkdir -p "$WORK/chainfail/runs" && touch "$WORK/chainfail/runs/synthetic-k2"
if "$MUVLA" reproduce --preset "$WORK/chain.toml" --out "$WORK/chainfail" --parallel 2 \
  > "$WORK/chainfail.txt" 2>&1; then fail "a chain whose init failed succeeded"; fi
grep -q "\] train k2-ft: FAILED: not started, its init synthetic-k2 failed" "$WORK/chainfail.txt" \
  || fail "no 'not started' line: $(cat "$WORK/chainfail.txt")"
grep -q "training failed for synthetic-k2, k2-ft " "$WORK/chainfail.txt" \
  || fail "the stage does not name both: $(cat "$WORK/chainfail.txt")"
[ -e "$WORK/chainfail/runs/k2-ft.log" ] && fail "k2-ft was started after its init failed"
[ -e "$WORK/chainfail/runs/m0-long/latest" ] || fail "m0-long did not finish beside the failure"
sed -i 's|^init = "synthetic-k2"$|init = "nope"|' "$WORK/chain.toml"
if "$MUVLA" reproduce --preset "$WORK/chain.toml" --out "$WORK/chain" --plan 2> "$WORK/err5.txt"; then
  fail "an unknown init accepted"; fi
grep -q "\[conditions.k2-ft\] init = 'nope' is not a condition" "$WORK/err5.txt" || fail "init message"
sed -i -e 's|^init = "nope"$|init = "synthetic-k2"|' -e 's|^eval = false$|eval = false\ninit = "k2-ft"|' \
  "$WORK/chain.toml"
if "$MUVLA" reproduce --preset "$WORK/chain.toml" --out "$WORK/chain" --plan 2> "$WORK/err6.txt"; then
  fail "an init cycle accepted"; fi
grep -q "the init chain of condition 'k2-ft' comes back to 'k2-ft' (a cycle)" "$WORK/err6.txt" \
  || fail "cycle message: $(cat "$WORK/err6.txt")"

# SIGTERM to a reproduce whose children train: it stops them, waits for them, and fails
"$MUVLA" reproduce --preset "$PRESET" --out "$WORK/sig" --parallel 2 --steps 100000 \
  > "$WORK/sig.txt" 2>&1 &
REP=$!
for _ in $(seq 1 300); do
  [ "$(children_of "$REP" | wc -l)" -eq 2 ] && break
  sleep 0.2
done
CHILDREN="$(children_of "$REP" | tr '\n' ' ')"
[ "$(echo $CHILDREN | wc -w)" -eq 2 ] || fail "reproduce --parallel 2 started: '$CHILDREN'"
kill -TERM "$REP"
if wait "$REP"; then fail "an interrupted reproduce exited 0"; fi
ALIVE=""
for c in $CHILDREN; do
  if kill -0 "$c" 2> /dev/null; then kill -9 "$c"; ALIVE="$ALIVE $c"; fi
done
[ -z "$ALIVE" ] || fail "training children outlived their parent:$ALIVE"

grep -q "reproduce interrupted by signal 15: stopped 2 training child processes" "$WORK/sig.txt" \
  || fail "interrupt message: $(tail -3 "$WORK/sig.txt")"
echo "eval CLI tests passed"
