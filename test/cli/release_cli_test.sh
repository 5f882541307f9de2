#!/usr/bin/env bash
# Shell test of released runs (cli/release.h): `muvla release` copies a reproduce directory's
# finished runs with a manifest, `--check` finds every kind of tampering, `muvla eval` takes a
# released run as a checkpoint, and `muvla reproduce` treats a released run as a finished stage
# (a released chain head: only what follows it trains, with the same weights as from scratch).
#   usage: release_cli_test.sh path/to/muvla path/to/source
source "$(dirname "${BASH_SOURCE[0]}")/../common/shell_test.sh" "$@"
sha() { grep -o '"weights_sha256": "[0-9a-f]*"' "$1"; }

# a tiny chain: head (2 steps, not evaluated) -> ft (2 steps from head, evaluated), and solo
cat > "$WORK/chain.toml" <<TOML
[collect]
tasks = ["DelayedCue3-v0"]
episodes = 6
seed = 0

[train]
conditions = ["ft", "head", "solo"]
config_dir = "$SRC/configs"
set = ["train.steps=2", "train.batch=4", "train.warmup_steps=1", "train.log_every=1"]
threads = 1

[eval]
tasks = ["DelayedCue3-v0"]
episodes = 3
num_envs = 3
env_threads = 2
threads = 1

[conditions.head]
config = "$SRC/configs/synthetic-k2.toml"
eval = false

[conditions.ft]
config = "$SRC/configs/synthetic-k2.toml"
init = "head"
set = ["train.lr=1e-4"]

[conditions.solo]
config = "$SRC/configs/synthetic-m0.toml"
TOML
P="$WORK/chain.toml"
M="$WORK/models"
"$MUVLA" reproduce --preset "$P" --out "$WORK/a" --models "$M" > "$WORK/a.txt" 2>&1 \
  || fail "reproduce: $(tail -3 "$WORK/a.txt")"

# release: --conditions ft brings its chain head along, in chain order
"$MUVLA" release --preset "$P" --from "$WORK/a" --conditions ft --models "$M" > "$WORK/r1.txt" \
  2>&1 || fail "release: $(cat "$WORK/r1.txt")"
[ "$(grep -n "release chain/head:" "$WORK/r1.txt" | cut -d: -f1)" -lt \
  "$(grep -n "release chain/ft:" "$WORK/r1.txt" | cut -d: -f1)" ] || fail "order: $(cat "$WORK/r1.txt")"
grep -q "2 runs added" "$WORK/r1.txt" || fail "release count: $(cat "$WORK/r1.txt")"
for f in model.safetensors config.json stats.json tokenizer.json trainer.json run_config.json \
  cost.json provenance.json results.json; do
  [ -e "$M/chain/ft/$f" ] || fail "released ft lacks $f"
done
[ -e "$M/chain/head/results.json" ] && fail "head (eval = false) has results"
ls "$M/chain/ft" | grep -q optimizer && fail "optimizer state released"
grep -q loader_state "$M/chain/ft/trainer.json" && fail "loader state released"
python3 - "$M/manifest.json" "$WORK/a/results/ft.json" <<'PY' || fail "manifest content"
import json, sys, hashlib, os
m = json.load(open(sys.argv[1]))
assert m["format"] == "muvla-release-manifest" and m["format_version"] == 1, m["format"]
ft, head = m["runs"]["chain/ft"], m["runs"]["chain/head"]
assert ft["init"]["name"] == "chain/head", ft["init"]
assert ft["init"]["model_sha256"] == head["files"]["model.safetensors"]["sha256"]
assert head["init"] is None and head["results"] is None
# synthetic-k2 trains with no privileged signal (a recall perception stage would list
# object_loss_weight and heatmap_loss_weight under "perception")
assert ft["auxiliary"] == {"run": {"perception": [], "answer": []},
                           "chain": {"perception": [], "answer": []}}, ft["auxiliary"]
assert ft["data"]["tasks"] == ["DelayedCue3-v0"], ft["data"]
assert ft["data"]["collect"]["DelayedCue3-v0"]["episodes"] == 6, ft["data"]["collect"]
assert ft["training"]["steps"] == 2 and ft["training"]["threads"] >= 1, ft["training"]
assert ft["training"]["peak_rss_mib"] > 0 and ft["training"]["wall_seconds"] > 0, ft["training"]
assert len(ft["commit"]) == 40 and ft["train_command"].startswith("muvla train "), ft["commit"]
res = json.load(open(sys.argv[2]))
assert ft["results"]["episodes_per_task"] == 3
assert ft["results"]["success"]["DelayedCue3-v0"] == res["tasks"]["DelayedCue3-v0"]["success_rate"]
d = os.path.join(os.path.dirname(sys.argv[1]), "chain/ft")
for name, f in ft["files"].items():
    assert hashlib.sha256(open(os.path.join(d, name), "rb").read()).hexdigest() == f["sha256"], name
PY
# again: nothing to add; ft trained again with other weights is refused without --replace
"$MUVLA" release --preset "$P" --from "$WORK/a" --conditions ft --models "$M" > "$WORK/r2.txt" 2>&1
grep -q "release chain/ft: already released with these weights" "$WORK/r2.txt" || fail "re-release"
"$MUVLA" release --list --models "$M" > "$WORK/list.txt"
grep -q "^chain/ft .*step 2 .*DelayedCue3-v0 .* (3 episodes) \[privileged: none\]" "$WORK/list.txt" || fail "list: $(cat "$WORK/list.txt")"
# an unfinished run is refused
sed 's|^set = \["train.steps=2"|set = ["train.steps=5"|' "$P" > "$WORK/longer.toml"
if "$MUVLA" release --preset "$WORK/longer.toml" --from "$WORK/a" --conditions solo --models "$M" \
  2> "$WORK/err1.txt"; then fail "an unfinished run was released"; fi
grep -q "is not finished (checkpoint at step 2 of 5)" "$WORK/err1.txt" || fail "unfinished: $(cat "$WORK/err1.txt")"
# a release that fails half-way (a run file gone) leaves neither a partial folder nor an entry
cp -r "$WORK/a" "$WORK/a_broken" && rm "$WORK/a_broken/runs/solo/cost.json"
if "$MUVLA" release --preset "$P" --from "$WORK/a_broken" --conditions solo --models "$M" \
  2> "$WORK/err1b.txt"; then fail "a run without cost.json was released"; fi
grep -q "a_broken/runs/solo/cost.json is missing" "$WORK/err1b.txt" || fail "missing file: $(cat "$WORK/err1b.txt")"
ls "$M/chain" | grep -q solo && fail "a failed release left $(ls "$M/chain")"
grep -q "chain/solo" "$M/manifest.json" && fail "a failed release left an entry"
# a run whose muvla predates an option (its config.json lacks the key) counts at the option's
# default: it trained as that default does
cp -r "$WORK/a" "$WORK/a_old"
python3 - "$WORK/a_old/runs/solo" <<'PY' || fail "strip"
import json, pathlib, sys
for f in pathlib.Path(sys.argv[1]).rglob("config.json"):
    c = json.loads(f.read_text())
    del c["model"]["goal_reads_memory"], c["train"]["hindsight_loss_weight"]
    f.write_text(json.dumps(c))
PY
"$MUVLA" release --preset "$P" --from "$WORK/a_old" --conditions solo --models "$WORK/m_old" \
  > "$WORK/old.txt" 2>&1 || fail "a run predating an option: $(cat "$WORK/old.txt")"
# results on the validation seeds (muvla eval --validation) are for recipe decisions, not releases
cp -r "$WORK/a" "$WORK/a_val" && rm "$WORK/a_val/results/solo.json"
"$MUVLA" eval --checkpoint "$WORK/a_val/runs/solo" --tasks DelayedCue3-v0 --episodes 3 --num-envs 3 \
  --validation --threads 1 --out "$WORK/a_val/results/solo.json" > "$WORK/val.txt" 2>&1 \
  || fail "eval --validation: $(tail -3 "$WORK/val.txt")"
grep -q '"seed_base": 3000000000' "$WORK/a_val/results/solo.json" || fail "validation seed_base"
if "$MUVLA" release --preset "$P" --from "$WORK/a_val" --conditions solo --models "$M" \
  2> "$WORK/err1c.txt"; then fail "validation results were released"; fi
grep -q "was evaluated on seeds from 3000000000" "$WORK/err1c.txt" || fail "validation: $(cat "$WORK/err1c.txt")"

# check: passes, and answers one query per model
"$MUVLA" release --check --models "$M" > "$WORK/c1.txt" 2>&1 || fail "check: $(cat "$WORK/c1.txt")"
grep -q "2 runs, hashes, sizes, results and inits agree with the manifest; 2 models answered" \
  "$WORK/c1.txt" || fail "check output: $(cat "$WORK/c1.txt")"
# tampering: each is found, named, and fails the check
tamper() {  # name, command run in a copy of the release; the check must fail with $3 in it
  rm -rf "$WORK/bad" && cp -r "$M" "$WORK/bad"
  (cd "$WORK/bad" && eval "$2")
  if "$MUVLA" release --check --models "$WORK/bad" > "$WORK/bad.txt" 2>&1; then
    fail "check passed a release with $1"
  fi
  grep -q -- "$3" "$WORK/bad.txt" || fail "$1: $(cat "$WORK/bad.txt")"
}
tamper "a changed stats file" "echo ' ' >> chain/ft/stats.json" "chain/ft/stats.json: sha256 "
tamper "a missing file" "rm chain/head/tokenizer.json" "chain/head/tokenizer.json: missing"
tamper "an unlisted file" "touch chain/ft/optimizer.safetensors" "optimizer.safetensors: not in the manifest"
tamper "results that disagree" \
  "python3 -c \"import json; m=json.load(open('manifest.json')); m['runs']['chain/ft']['results']['success']['DelayedCue3-v0']=0.123; json.dump(m, open('manifest.json','w'))\"" \
  "disagrees with the manifest: success.DelayedCue3-v0: 0.123 (manifest) vs "
tamper "an init of other weights" \
  "python3 -c \"import json; m=json.load(open('manifest.json')); m['runs']['chain/ft']['init']['model_sha256']='0'*64; json.dump(m, open('manifest.json','w'))\"" \
  "chain/ft: init chain/head has weights"
tamper "a broken manifest" "echo '{' > manifest.json" "manifest.json: not valid JSON"

# eval --checkpoint takes a released run; results record its run config and training cost
"$MUVLA" eval --checkpoint "$M/chain/ft" --task DelayedCue3-v0 --episodes 3 --num-envs 3 \
  --out "$WORK/ft_eval.json" > /dev/null 2>&1 || fail "eval of a released run"
[ "$(sha "$WORK/ft_eval.json")" = "$(sha "$M/chain/ft/results.json")" ] || fail "eval weights"
python3 - "$WORK/ft_eval.json" "$M/chain/ft/results.json" <<'PY' || fail "eval of the release differs"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
assert a["run_config"] is not None and a["training_cost"]["samples"] > 0, "run dir files not found"
sa = [e["success_once"] for e in a["tasks"]["DelayedCue3-v0"]["episodes"]]
sb = [e["success_once"] for e in b["tasks"]["DelayedCue3-v0"]["episodes"]]
assert sa == sb, (sa, sb)
PY

# reproduce from the release: everything of ft's chain is released, so ft is only evaluated
# (its results taken from the release), nothing is collected for it, solo trains
"$MUVLA" reproduce --preset "$P" --out "$WORK/b" --models "$M" --plan > "$WORK/bplan.txt"
grep -q "train 3 conditions (2 from the release $M)" "$WORK/bplan.txt" || fail "plan header: $(head -1 "$WORK/bplan.txt")"
grep -q "train   head: from the release $M/chain/head" "$WORK/bplan.txt" || fail "plan: head"
grep -q "train   ft: from the release $M/chain/ft" "$WORK/bplan.txt" || fail "plan: ft"
grep -q "train   solo: muvla train" "$WORK/bplan.txt" || fail "plan: solo"
"$MUVLA" reproduce --preset "$P" --out "$WORK/b" --models "$M" --conditions ft > "$WORK/b.txt" 2>&1 \
  || fail "reproduce from the release: $(tail -3 "$WORK/b.txt")"
grep -q "collect 0 tasks" "$WORK/b.txt" || fail "collected for released runs: $(head -1 "$WORK/b.txt")"
grep -q "\] train head: from the release $M/chain/head (step 2)" "$WORK/b.txt" || fail "head: $(cat "$WORK/b.txt")"
grep -q "\] train ft: from the release $M/chain/ft (step 2)" "$WORK/b.txt" || fail "ft: $(cat "$WORK/b.txt")"
grep -q "\] eval ft: from the release $M/chain/ft/results.json" "$WORK/b.txt" || fail "eval ft: $(cat "$WORK/b.txt")"
[ -e "$WORK/b/runs" ] && fail "reproduce trained a released run: $(ls "$WORK/b/runs")"
cmp -s "$WORK/b/results/ft.json" "$M/chain/ft/results.json" || fail "ft results not the release's"
grep -q "eval    ft: from the release $M/chain/ft/results.json" "$WORK/bplan.txt" || fail "plan: eval ft"
# --reevaluate: the released run is evaluated again, and agrees with its released results
"$MUVLA" reproduce --preset "$P" --out "$WORK/b2" --models "$M" --conditions ft --reevaluate \
  > "$WORK/b2.txt" 2>&1 || fail "--reevaluate: $(tail -3 "$WORK/b2.txt")"
grep -q "\] eval ft: mean SR .* -> $WORK/b2/results/ft.json; agrees with $M/chain/ft/results.json" \
  "$WORK/b2.txt" || fail "--reevaluate: $(cat "$WORK/b2.txt")"
[ -e "$WORK/b2/runs" ] && fail "--reevaluate trained"

# a released chain head: only what follows it trains, from the released weights, and ends with
# the weights the chain had from scratch (same seed, same result)
"$MUVLA" release --preset "$P" --from "$WORK/a" --conditions head --models "$WORK/heads" > /dev/null
"$MUVLA" reproduce --preset "$P" --out "$WORK/c" --models "$WORK/heads" --conditions ft > "$WORK/c.txt" \
  2>&1 || fail "reproduce from a released head: $(tail -3 "$WORK/c.txt")"
grep -q "\] train head: from the release $WORK/heads/chain/head (step 2)" "$WORK/c.txt" || fail "head not taken"
grep -q "initialised weights from $WORK/heads/chain/head" "$WORK/c/runs/ft.log" "$WORK/c.txt" 2> /dev/null \
  || fail "ft did not start from the released head: $(cat "$WORK/c.txt")"
[ -e "$WORK/c/runs/head" ] && fail "the released head was trained again"
[ "$(sha "$WORK/c/results/ft.json")" = "$(sha "$WORK/a/results/ft.json")" ] \
  || fail "ft from the released head has other weights than from scratch"

# a release that no longer matches the preset is trained again, and the plan says why
mkdir -p "$WORK/x"  # the same preset name (the file stem), ft's learning rate changed
sed 's|^set = \["train.lr=1e-4"\]|set = ["train.lr=2e-4"]|' "$P" > "$WORK/x/chain.toml"
"$MUVLA" reproduce --preset "$WORK/x/chain.toml" --out "$WORK/d" --models "$M" --plan > "$WORK/dplan.txt"
grep -q "the released chain/ft is not what the preset trains now (config train.lr: " "$WORK/dplan.txt" \
  || fail "stale release not named: $(cat "$WORK/dplan.txt")"
grep -q "train   head: from the release" "$WORK/dplan.txt" || fail "the unchanged head not taken"
grep -q "train   ft: muvla train .* --init $M/chain/head " "$WORK/dplan.txt" || fail "ft not from the released head"
# --retrain: every condition trains
"$MUVLA" reproduce --preset "$P" --out "$WORK/e" --models "$M" --retrain --plan > "$WORK/eplan.txt"
grep -q "from the release" "$WORK/eplan.txt" && fail "--retrain took the release"
grep -q "train   head: muvla train" "$WORK/eplan.txt" || fail "--retrain: head"

# bad input: a release needs --from, and names what is missing
if "$MUVLA" release --preset "$P" --models "$M" 2> "$WORK/err2.txt"; then fail "no --from accepted"; fi
grep -q -- "--from DIR" "$WORK/err2.txt" || fail "no --from message"
if "$MUVLA" release --preset "$P" --from "$WORK/nothing" --models "$WORK/m2" --conditions solo \
  2> "$WORK/err3.txt"; then fail "an empty --from accepted"; fi
grep -q "nothing/runs/solo holds no run" "$WORK/err3.txt" || fail "empty --from: $(cat "$WORK/err3.txt")"
# a document's marked tables are regenerated from the released results and checked against them
printf '# Doc\n\ntext\n<!-- muvla table --measured models/chain/ft/results.json -->\nold\n<!-- end muvla table -->\ntail\n' \
  > "$WORK/doc.md"
if "$MUVLA" table --check-doc "$WORK/doc.md" --root "$WORK" > /dev/null 2> "$WORK/err4.txt"; then
  fail "a stale table passed the check"
fi
grep -q "doc.md:4: the table differs from its results files at line 5: 'old' in the document" \
  "$WORK/err4.txt" || fail "stale table message: $(cat "$WORK/err4.txt")"
"$MUVLA" table --update-doc "$WORK/doc.md" --root "$WORK" > /dev/null || fail "--update-doc"
"$MUVLA" table --check-doc "$WORK/doc.md" --root "$WORK" > "$WORK/doc.txt" || fail "--check-doc after update"
grep -q "doc.md: 1 table, all match their results files" "$WORK/doc.txt" || fail "$(cat "$WORK/doc.txt")"
(cd "$WORK" && "$MUVLA" table --measured models/chain/ft/results.json) > "$WORK/direct.md"
sed -n '/^<!-- muvla table/,/^<!-- end muvla table/p' "$WORK/doc.md" | sed '1d;$d' > "$WORK/block.md"
cmp -s "$WORK/direct.md" "$WORK/block.md" || fail "the doc table is not what muvla table prints"
[ "$(head -3 "$WORK/doc.md" | tail -1)" = text ] && [ "$(tail -1 "$WORK/doc.md")" = tail ] \
  || fail "--update-doc changed the text around the table"
sed -i 's/^| DelayedCue3 | \([0-9.]*\) |$/| DelayedCue3 | 0.99 |/' "$WORK/doc.md"
if "$MUVLA" table --check-doc "$WORK/doc.md" --root "$WORK" > /dev/null 2> "$WORK/err5.txt"; then
  fail "an edited cell passed the check"
fi
grep -q "'| DelayedCue3 | 0.99 |' in the document" "$WORK/err5.txt" || fail "edited cell: $(cat "$WORK/err5.txt")"
printf '<!-- muvla table models/chain/ft/results.json -->\n| a |\n' > "$WORK/open.md"
if "$MUVLA" table --check-doc "$WORK/open.md" --root "$WORK" 2> "$WORK/err6.txt"; then fail "unclosed"; fi
grep -q "open.md:1: the table is not closed" "$WORK/err6.txt" || fail "unclosed: $(cat "$WORK/err6.txt")"
echo "release CLI OK"
