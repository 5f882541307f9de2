#!/usr/bin/env bash
# Shell test of the CLI under bad input, signals and a full disk (issue "nothing lost, nothing
# silent"): every case names what was wrong, exits non-zero, and leaves what was there intact.
#   usage: faults_cli_test.sh path/to/muvla path/to/source
source "$(dirname "${BASH_SOURCE[0]}")/../common/shell_test.sh" "$@"
# expect_error NAME PATTERN CMD...: CMD must exit non-zero with PATTERN (grep -E) on stderr
expect_error() {
  local name="$1" pattern="$2"
  shift 2
  if "$@" > "$WORK/$name.out" 2> "$WORK/$name.err"; then fail "$name: exit 0: $*"; fi
  grep -qE -- "$pattern" "$WORK/$name.err" || fail "$name: no '$pattern' in: $(cat "$WORK/$name.err")"
}
# await PID WHAT: waits up to 60 s for PID to end and sets rc to its exit status; a process still
# running then is killed and named (a stop signal it lost would otherwise hang the test)
await() {
  local pid="$1" what="$2" i
  for ((i = 0; i < 600; ++i)); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2> /dev/null; then kill -9 "$pid"; fail "$what: still running 60 s later"; fi
  rc=0; wait "$pid" || rc=$?
}

"$MUVLA" collect --task DelayedCue3-v0 --episodes 6 --seed 0 --out "$WORK/data" > /dev/null 2>&1
CONFIG="$SRC/configs/synthetic-k2.toml"
TRAIN=(--config "$CONFIG" --set "train.data=[\"$WORK/data/DelayedCue3-v0\"]" --set train.batch=4
       --set train.warmup_steps=1 --set train.log_every=1 --threads 1)

# --- a run directory holds exactly one run --------------------------------------------------
"$MUVLA" train "${TRAIN[@]}" --out "$WORK/run" --steps 3 > /dev/null 2>&1
sha3="$(sha256 "$WORK/run/step-000003/model.safetensors")"
expect_error existing "$WORK/run already holds a run \(latest -> step-000003, 1 checkpoint, metrics.jsonl.*--resume.*--overwrite" \
  "$MUVLA" train "${TRAIN[@]}" --out "$WORK/run" --steps 2
[ "$(sha256 "$WORK/run/step-000003/model.safetensors")" = "$sha3" ] || fail "a refused train touched the run"
[ "$(wc -l < "$WORK/run/metrics.jsonl")" -eq 3 ] || fail "a refused train appended to metrics.jsonl"
touch "$WORK/run/notes.txt"
expect_error overwrite_foreign "also holds entries no training run writes \(notes.txt\)" \
  "$MUVLA" train "${TRAIN[@]}" --out "$WORK/run" --steps 2 --overwrite
rm "$WORK/run/notes.txt"
"$MUVLA" train "${TRAIN[@]}" --out "$WORK/run" --steps 2 --overwrite > /dev/null 2>&1 || fail "--overwrite"
[ -e "$WORK/run/step-000003" ] && fail "--overwrite left the old run's later checkpoint"
[ "$(cat "$WORK/run/latest")" = "step-000002" ] || fail "--overwrite: latest"
[ "$(wc -l < "$WORK/run/metrics.jsonl")" -eq 2 ] || fail "--overwrite kept the old metrics"
grep -q '"sessions": 1' "$WORK/run/cost.json" || fail "--overwrite merged the old cost.json"
expect_error resume_overwrite "exclude each other" \
  "$MUVLA" train "${TRAIN[@]}" --out "$WORK/run" --steps 2 --overwrite --resume
# --resume with `latest` gone: the newest complete checkpoint
rm "$WORK/run/latest"
"$MUVLA" train "${TRAIN[@]}" --out "$WORK/run" --steps 4 --resume > "$WORK/resume.txt" 2>&1
grep -q "resuming from step-000002, the newest complete checkpoint" "$WORK/resume.txt" \
  || fail "resume without latest: $(cat "$WORK/resume.txt")"
[ "$(grep -o '"step":[0-9]*' "$WORK/run/metrics.jsonl" | tr '\n' ' ')" = '"step":1 "step":2 "step":3 "step":4 ' ] \
  || fail "metrics.jsonl steps after the resume: $(grep -o '"step":[0-9]*' "$WORK/run/metrics.jsonl")"

# --- SIGTERM / SIGINT: a checkpoint, exit 128 + signal; a second signal exits at once -------
"$MUVLA" train "${TRAIN[@]}" --out "$WORK/sig" --steps 100000 > "$WORK/sig.txt" 2>&1 &
pid=$!
while [ "$(cat "$WORK/sig/metrics.jsonl" 2> /dev/null | wc -l)" -lt 3 ]; do
  kill -0 $pid 2> /dev/null || fail "training died: $(tail -3 "$WORK/sig.txt")"; sleep 0.1
done
kill -TERM $pid
await $pid "training after SIGTERM"
[ "$rc" -eq 143 ] || fail "SIGTERM: exit $rc, expected 143: $(tail -3 "$WORK/sig.txt")"
steps="$(wc -l < "$WORK/sig/metrics.jsonl")"
[ "$(cat "$WORK/sig/latest")" = "$(printf 'step-%06d' "$steps")" ] \
  || fail "SIGTERM saved $(cat "$WORK/sig/latest"), but $steps steps were logged"
grep -q "training stopped by signal 15 after step $steps of 100000: checkpoint .* saved" "$WORK/sig.txt" \
  || fail "SIGTERM message: $(tail -2 "$WORK/sig.txt")"
"$MUVLA" train "${TRAIN[@]}" --out "$WORK/sig" --steps 100000 --resume > "$WORK/sig2.txt" 2>&1 &
pid=$!
while ! grep -q "resumed from" "$WORK/sig2.txt"; do
  kill -0 $pid 2> /dev/null || fail "resumed training died: $(tail -3 "$WORK/sig2.txt")"; sleep 0.1
done
kill -INT $pid; kill -INT $pid  # (a background job starts with SIGINT ignored: still caught)
await $pid "training after two SIGINTs (resumed: $(tail -1 "$WORK/sig2.txt"))"
[ "$rc" -eq 130 ] || fail "two SIGINTs: exit $rc, expected 130"
# kill -9, then resume: cost.json counts both processes' time
"$MUVLA" train "${TRAIN[@]}" --out "$WORK/kill" --steps 100000 --set train.checkpoint_every=2 \
  > /dev/null 2>&1 &
pid=$!
while [ ! -e "$WORK/kill/step-000004" ]; do
  kill -0 $pid 2> /dev/null || fail "training (for kill -9) died"; sleep 0.1
done
sleep 0.5
kill -9 $pid; wait $pid 2> /dev/null || true
grep -q '"sessions": 1' "$WORK/kill/cost.json" || fail "no cost.json while training"
"$MUVLA" train "${TRAIN[@]}" --out "$WORK/kill" --steps 8 --set train.checkpoint_every=2 --resume \
  > /dev/null 2>&1 || fail "resume after kill -9"
python3 - "$WORK/kill/cost.json" <<'PY' || fail "cost.json after kill + resume: $(cat "$WORK/kill/cost.json")"
import json, sys
c = json.load(open(sys.argv[1]))
assert c["sessions"] == 2, c
assert c["wall_seconds"] >= c["train_seconds"] > 0, c
PY

# --- values: integers in range, negative numbers, --set, JSON fields, paths -----------------
expect_error big_int "key 'train.batch' = 4294967300 is out of range \[-2147483648, 2147483647\]" \
  "$MUVLA" train "${TRAIN[@]}" --out "$WORK/x" --set train.batch=4294967300
expect_error neg_seed "key 'train.seed' = -1 is out of range \[0, " \
  "$MUVLA" train "${TRAIN[@]}" --out "$WORK/x" --set train.seed=-1
expect_error neg_steps "--steps: -3 is below the minimum 1" "$MUVLA" train "${TRAIN[@]}" --steps -3
expect_error neg_threads "--threads: -2 is below the minimum 0" "$MUVLA" train "${TRAIN[@]}" --threads -2
expect_error neg_collect_seed "--seed: -1 is below the minimum 0" \
  "$MUVLA" collect --task DelayedCue3-v0 --episodes 1 --seed -1 --out "$WORK/x"
expect_error neg_episodes "--episodes: -1 is below the minimum 1" \
  "$MUVLA" eval --policy zero --task DelayedCue3-v0 --episodes -1
expect_error bad_set "--set 'train.data=\[\"x': the value is not valid TOML" \
  "$MUVLA" train --config "$CONFIG" --set 'train.data=["x'
cp -r "$WORK/run/step-000004" "$WORK/badconfig"
sed -i 's/"width": \([0-9]*\)/"width": "\1"/' "$WORK/badconfig/config.json"
expect_error json_field "badconfig/config.json \(model\): field 'width' must be an integer, got \"[0-9]+\" \(a string\)" \
  "$MUVLA" eval --checkpoint "$WORK/badconfig" --task DelayedCue3-v0 --episodes 1
mkdir "$WORK/outdir"
expect_error out_dir "'$WORK/outdir' is a directory: the results \(--out\) must be a file path" \
  "$MUVLA" eval --policy zero --task DelayedCue3-v0 --episodes 1 --out "$WORK/outdir"
# a checkpoint whose weights hold a NaN is refused at loading, naming the tensor and the file
cp -r "$WORK/run/step-000004" "$WORK/nan"
python3 - "$WORK/nan/model.safetensors" <<'PY'
import json, struct, sys
path = sys.argv[1]
data = bytearray(open(path, "rb").read())
n = struct.unpack("<Q", data[:8])[0]
header = json.loads(data[8:8 + n])
name = sorted(k for k, v in header.items() if k != "__metadata__" and v["dtype"] == "F32")[0]
begin = 8 + n + header[name]["data_offsets"][0]
data[begin:begin + 4] = struct.pack("<f", float("nan"))
open(path, "wb").write(bytes(data))

PY
expect_error nan_weights "nan/model.safetensors: tensor '.*' holds 1 non-finite value" \
  "$MUVLA" eval --checkpoint "$WORK/nan" --task DelayedCue3-v0 --episodes 1

# --- a full disk: the write fails, what was there stays intact and readable -----------------
# (RLIMIT_FSIZE stands in for a full disk: a write past it fails with EFBIG; SIGXFSZ ignored)
before="$(sha256 "$WORK/run/step-000004/model.safetensors")"
size_kib=$(( $(stat -c %s "$WORK/run/step-000004/model.safetensors") / 2048 ))
rc=0
( trap '' XFSZ; ulimit -f "$size_kib"
  exec "$MUVLA" train "${TRAIN[@]}" --out "$WORK/run" --steps 6 --resume ) > "$WORK/full.txt" 2>&1 || rc=$?
[ "$rc" -ne 0 ] || fail "a checkpoint larger than the disk was written"
grep -q "write to .*failed.*File too large" "$WORK/full.txt" || fail "disk-full message: $(tail -2 "$WORK/full.txt")"
[ "$(cat "$WORK/run/latest")" = "step-000004" ] || fail "a failed checkpoint moved latest"
[ "$(sha256 "$WORK/run/step-000004/model.safetensors")" = "$before" ] || fail "the previous checkpoint changed"
ls "$WORK/run" | grep -q "\.tmp\." && fail "a failed checkpoint left its temp dir: $(ls "$WORK/run")"
"$MUVLA" eval --checkpoint "$WORK/run" --task DelayedCue3-v0 --episodes 1 > /dev/null 2>&1 \
  || fail "the previous checkpoint no longer loads"
# results and episodes: the previous file survives a failed rewrite
"$MUVLA" eval --policy zero --task DelayedCue3-v0 --episodes 2 --out "$WORK/r.json" > /dev/null 2>&1
cp "$WORK/r.json" "$WORK/r.before"
rc=0
# (the run resumes the file and adds a task, so the rewrite is larger than the 1 KiB limit)
( trap '' XFSZ; ulimit -f 1
  exec "$MUVLA" eval --policy zero --task DelayedCue3-v0 --task DelayedCue5-v0 --episodes 2 \
    --out "$WORK/r.json" ) > "$WORK/full_eval.txt" 2>&1 || rc=$?
[ "$rc" -ne 0 ] || fail "results larger than the disk were written"
grep -q "write to .*r.json.*failed.*File too large" "$WORK/full_eval.txt" \
  || fail "results disk-full message: $(tail -2 "$WORK/full_eval.txt")"
cmp -s "$WORK/r.json" "$WORK/r.before" || fail "a failed results write changed the file"
"$MUVLA" eval --policy zero --task DelayedCue3-v0 --task DelayedCue5-v0 --episodes 2 \
  --out "$WORK/r.json" > "$WORK/eval_after.txt" 2>&1 || fail "the results no longer resume: $(tail -2 "$WORK/eval_after.txt")"
rc=0
( trap '' XFSZ; ulimit -f 4
  exec "$MUVLA" collect --task DelayedCue3-v0 --episodes 8 --seed 0 --out "$WORK/data" ) \
  > "$WORK/full_collect.txt" 2>&1 || rc=$?
[ "$rc" -ne 0 ] || fail "an episode larger than the disk was written"
[ ! -e "$WORK/data/DelayedCue3-v0/ep_6.safetensors" ] || fail "a failed episode write left a file"
"$MUVLA" collect --task DelayedCue3-v0 --episodes 6 --seed 0 --out "$WORK/data" > "$WORK/c.txt" 2>&1
grep -q "kept 6 (6 already on disk, 0 damaged" "$WORK/c.txt" || fail "episodes damaged: $(cat "$WORK/c.txt")"
# muvla serve: no listening beyond loopback without --allow-remote, no address it cannot use
RUN="$SRC/models/recall/rc5-k2-ft"
expect_error serve_remote "--bind tcp://0.0.0.0:5555 listens beyond this machine.*--allow-remote" \
  "$MUVLA" serve --checkpoint "$RUN" --bind tcp://0.0.0.0:5555
expect_error serve_scheme "--bind bogus://x: not an address to listen on" \
  "$MUVLA" serve --checkpoint "$RUN" --bind bogus://x
expect_error serve_missing "'$WORK/none' is neither a checkpoint directory" \
  "$MUVLA" serve --checkpoint "$WORK/none"
echo "faults_cli_test: all passed"
