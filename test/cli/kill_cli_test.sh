#!/usr/bin/env bash
# Kill tests: `collect`, `train`, a multi-environment `eval` and `reproduce` are killed (kill -9)
# at random points, a bounded number of times, then run again to the end; what they leave must
# equal an uninterrupted run's, byte for byte (the results: all but the wall times).
#   usage: kill_cli_test.sh path/to/muvla path/to/source
source "$(dirname "${BASH_SOURCE[0]}")/../common/shell_test.sh" "$@"
lines() { if [ -e "$1" ]; then wc -l < "$1"; else echo 0; fi; }
RANDOM=20261221  # the kill points are random, and the same on every run of the test
KILLS=0
# kill_at_random MAX_KILLS MIN_MS SPAN_MS CMD...: starts CMD up to MAX_KILLS times, each killed
# with SIGKILL after MIN_MS + a random share of SPAN_MS milliseconds (unless it ends first), then
# once more to the end, which must succeed.
kill_at_random() {
  local max="$1" min_ms="$2" span_ms="$3" i pid ms
  shift 3
  for ((i = 0; i < max; ++i)); do
    "$@" > /dev/null 2>&1 &
    pid=$!
    ms=$(( min_ms + RANDOM % span_ms ))
    sleep "$(( ms / 1000 )).$(printf '%03d' $(( ms % 1000 )))"
    if kill -9 $pid 2> /dev/null; then KILLS=$((KILLS + 1)); fi
    wait $pid 2> /dev/null || true
  done
  "$@" > "$WORK/last.txt" 2>&1 || fail "after the kills: $* failed: $(tail -3 "$WORK/last.txt")"
}
# the PIDs of `muvla train` processes whose command line mentions $1 (from /proc: procps may
# not be installed)
trainings_under() {
  local d cmd
  for d in /proc/[0-9]*; do
    cmd="$(tr '\0' ' ' < "$d/cmdline" 2> /dev/null)" || continue
    case "$cmd" in *muvla*" train "*"$1"*) echo "${d#/proc/}" ;; esac
  done
  return 0
}
# results JSON without the wall times (the one thing a resumed evaluation may change); with
# "tasks", only the per-task outcomes (runs in other directories, trained by other processes)
strip_times() {
  python3 - "$@" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for t in d["tasks"].values():
    t.pop("seconds", None)
if len(sys.argv) > 2:
    d = {"tasks": d["tasks"], "mean_success_rate": d["mean_success_rate"]}
print(json.dumps(d, sort_keys=True))
PY
}

# --- collect ------------------------------------------------------------------------------
TASK=RememberColor3-VLA-v0
"$MUVLA" collect --task $TASK --episodes 12 --seed 0 --out "$WORK/ref_data" > /dev/null 2>&1
KILLS=0
kill_at_random 5 100 600 "$MUVLA" collect --task $TASK --episodes 12 --seed 0 --out "$WORK/data"
[ "$KILLS" -ge 2 ] || fail "collect: only $KILLS kills landed"
diff <(cd "$WORK/ref_data/$TASK" && ls) <(cd "$WORK/data/$TASK" && ls) > /dev/null \
  || fail "collect: other files after the kills: $(ls "$WORK/data/$TASK")"
for f in "$WORK/ref_data/$TASK"/*; do
  cmp -s "$f" "$WORK/data/$TASK/$(basename "$f")" || fail "collect: $(basename "$f") differs"
done
echo "collect: $KILLS kills, the same 12 episodes"

# --- train (a checkpoint every step) --------------------------------------------------------
"$MUVLA" collect --task DelayedCue3-v0 --episodes 6 --seed 0 --out "$WORK/cue" > /dev/null 2>&1
TRAIN=(train --config "$SRC/configs/synthetic-k2.toml" --set "train.data=[\"$WORK/cue/DelayedCue3-v0\"]"
       --set train.batch=4 --set train.warmup_steps=1 --set train.checkpoint_every=1 --threads 1
       --steps 40)
"$MUVLA" "${TRAIN[@]}" --out "$WORK/ref_run" > /dev/null 2>&1
KILLS=0
kill_at_random 6 300 1500 "$MUVLA" "${TRAIN[@]}" --out "$WORK/run" --resume
[ "$KILLS" -ge 3 ] || fail "train: only $KILLS kills landed"
[ "$(cat "$WORK/run/latest")" = "step-000040" ] || fail "train: latest $(cat "$WORK/run/latest")"
[ "$(sha256 "$WORK/run/step-000040/model.safetensors")" = "$(sha256 "$WORK/ref_run/step-000040/model.safetensors")" ] \
  || fail "train: the weights after $KILLS kills differ from the uninterrupted run's"
[ "$(grep -o '"step":[0-9]*' "$WORK/run/metrics.jsonl" | sort -u | wc -l)" -eq 40 ] && \
  [ "$(wc -l < "$WORK/run/metrics.jsonl")" -eq 40 ] || fail "train: metrics.jsonl has repeated steps"
python3 - "$WORK/run/cost.json" <<'PY' || fail "train: cost.json $(cat "$WORK/run/cost.json")"
import json, sys
c = json.load(open(sys.argv[1]))
# (how many killed processes got to write it depends on the machine's speed; that every one
# that did is counted is cli_faults_test's deterministic case)
assert c["steps"] == 40 and c["sessions"] >= 1 and c["wall_seconds"] >= c["train_seconds"], c
PY
echo "train: $KILLS kills, the same weights"

# --- eval: several environments per policy call, a recurrent policy -------------------------
EVAL=(eval --checkpoint "$WORK/ref_run" --task DelayedCue3-v0 --task DelayedCue5-v0 --episodes 12
      --num-envs 3 --env-threads 2 --threads 1)
"$MUVLA" "${EVAL[@]}" --out "$WORK/ref.json" > /dev/null 2>&1
KILLS=0
kill_at_random 5 300 900 "$MUVLA" "${EVAL[@]}" --out "$WORK/r.json"
[ "$KILLS" -ge 2 ] || fail "eval: only $KILLS kills landed"
[ "$(strip_times "$WORK/r.json")" = "$(strip_times "$WORK/ref.json")" ] \
  || fail "eval: the results after $KILLS kills differ from the uninterrupted run's"
echo "eval: $KILLS kills, the same results"

# --- reproduce: the parent killed while its children train ----------------------------------
PRESET="$SRC/test/cli/testdata/tiny_preset.toml"
REP=(reproduce --preset "$PRESET" --parallel 2 --steps 60)
"$MUVLA" "${REP[@]}" --out "$WORK/ref_rep" > /dev/null 2>&1 || fail "reproduce (uninterrupted)"
for sig in KILL TERM; do
  logged="$(lines "$WORK/rep/runs/synthetic-k2/metrics.jsonl")"
  "$MUVLA" "${REP[@]}" --out "$WORK/rep" > "$WORK/rep_$sig.txt" 2>&1 &
  pid=$!
  # until the child has trained a step of its own (its stop handler is in place by then)
  until [ "$(lines "$WORK/rep/runs/synthetic-k2/metrics.jsonl")" -gt "$logged" ]; do
    kill -0 $pid 2> /dev/null || fail "reproduce ended before its children trained"; sleep 0.1
  done
  kill -$sig $pid
  rc=0; wait $pid 2> /dev/null || rc=$?
  if [ $sig = TERM ]; then
    [ "$rc" -eq 143 ] || fail "reproduce: SIGTERM gave exit $rc, expected 143"
    grep -q "reproduce interrupted by signal 15" "$WORK/rep_$sig.txt" || fail "reproduce SIGTERM message"
  fi
  # no training outlives its reproduce, even one killed with SIGKILL (core::StopWithParent)
  for ((i = 0; i < 100; ++i)); do
    [ -z "$(trainings_under "$WORK/rep/runs/")" ] && break
    sleep 0.1
  done
  [ -z "$(trainings_under "$WORK/rep/runs/")" ] || fail "training children outlived reproduce (SIG$sig)"
  saved="$(cat "$WORK/rep/runs/synthetic-k2/latest" 2> /dev/null || echo none)"
  [ "$saved" = "$(printf 'step-%06d' "$(lines "$WORK/rep/runs/synthetic-k2/metrics.jsonl")")" ] \
    || fail "the stopped child did not checkpoint its last step (SIG$sig): latest $saved"
done
"$MUVLA" "${REP[@]}" --out "$WORK/rep" > "$WORK/rep_end.txt" 2>&1 || fail "reproduce after the kills: $(tail -3 "$WORK/rep_end.txt")"
for c in synthetic-k2 synthetic-m0; do
  a="$(grep -o '"weights_sha256": "[0-9a-f]*"' "$WORK/ref_rep/results/$c.json")"
  b="$(grep -o '"weights_sha256": "[0-9a-f]*"' "$WORK/rep/results/$c.json")"
  [ -n "$a" ] && [ "$a" = "$b" ] || fail "reproduce: $c differs after the kills: $a vs $b"
  [ "$(strip_times "$WORK/rep/results/$c.json" tasks)" = "$(strip_times "$WORK/ref_rep/results/$c.json" tasks)" ] \
    || fail "reproduce: $c's results differ after the kills"
done
echo "reproduce: killed (SIGKILL, then SIGTERM) while training, the same weights and results"
echo "kill_cli_test: all passed"
