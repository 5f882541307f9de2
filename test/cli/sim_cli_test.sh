#!/usr/bin/env bash
# Shell test of the simulator subcommands: runs the built binary and greps its reports.
#   usage: sim_cli_test.sh path/to/muvla
source "$(dirname "${BASH_SOURCE[0]}")/../common/shell_test.sh" "$@"

# tasks: table and JSON list the nine Remember tasks with horizon 25
"$MUVLA" tasks > "$WORK/tasks.txt"
grep -q "RememberShapeAndColor5x3-VLA-v0" "$WORK/tasks.txt" || fail "tasks table"
"$MUVLA" tasks --json > "$WORK/tasks.json"
[ "$(grep -c '"name": "Remember' "$WORK/tasks.json")" -eq 9 ] || fail "tasks --json: 9 Remember tasks"
grep -q '"horizon": 25' "$WORK/tasks.json" || fail "tasks --json horizon"

# unknown task: non-zero exit and the list of valid names
if "$MUVLA" eval --task NoSuchTask-v0 --episodes 1 2> "$WORK/err.txt"; then fail "unknown task accepted"; fi
grep -q "valid tasks: .*RememberColor3-VLA-v0" "$WORK/err.txt" || fail "unknown task message"
# bad parameter
if "$MUVLA" eval --task RememberColor3-VLA-v0 --episodes 1 --param cue_stepz=3 2> "$WORK/err2.txt"; then
  fail "unknown parameter accepted"; fi
grep -q "unknown task parameter 'cue_stepz'" "$WORK/err2.txt" || fail "bad parameter message"

# render: a PNG plus the step/phase listing
"$MUVLA" render --task RememberColor3-VLA-v0 --seed 3 --out "$WORK/sheet.png" > "$WORK/render.txt"
[ -s "$WORK/sheet.png" ] || fail "render wrote no PNG"
grep -q "^  0 cue" "$WORK/sheet.png.txt" || fail "render listing lacks step 0 cue"
grep -q "success_once 1" "$WORK/render.txt" || fail "expert episode not successful"
# render --video: an mp4 (ftyp box first) beside the PNG, or alone (listing next to the mp4)
"$MUVLA" render --task RememberColor3-VLA-v0 --seed 3 --out "$WORK/sheet2.png" \
  --video "$WORK/ep.mp4" --fps 4 > "$WORK/render2.txt"
[ -s "$WORK/sheet2.png" ] || fail "render --out --video wrote no PNG"
[ -s "$WORK/ep.mp4" ] || fail "render --video wrote no mp4"
[ "$(head -c 8 "$WORK/ep.mp4" | tail -c 4)" = "ftyp" ] || fail "render --video: no mp4 ftyp box"
grep -q "wrote $WORK/ep.mp4" "$WORK/render2.txt" || fail "render --video report"
"$MUVLA" render --task RememberColor3-VLA-v0 --seed 3 --video "$WORK/only.mp4" > /dev/null
[ "$(head -c 8 "$WORK/only.mp4" | tail -c 4)" = "ftyp" ] || fail "render --video alone: no mp4"
grep -q "^  0 cue" "$WORK/only.mp4.txt" || fail "render --video alone: no listing"
if "$MUVLA" render --task RememberColor3-VLA-v0 --seed 3 2> "$WORK/err3.txt"; then
  fail "render without --out or --video accepted"; fi
grep -q "give --out FILE.png" "$WORK/err3.txt" || fail "render without outputs: message"

# eval: expert solves, JSON written, resume keeps episodes
"$MUVLA" eval --policy expert --task RememberColor3-VLA-v0 --episodes 2 --out "$WORK/r.json" > "$WORK/eval.txt"
grep -q "RememberColor3-VLA-v0 *2 *1.000" "$WORK/eval.txt" || fail "expert SR on 2 episodes"
grep -q '"seed": 4242424243' "$WORK/r.json" || fail "eval seeds"
"$MUVLA" eval --policy expert --task RememberColor3-VLA-v0 --episodes 2 --out "$WORK/r.json" > /dev/null
if "$MUVLA" eval --policy zero --task RememberColor3-VLA-v0 --episodes 2 --out "$WORK/r.json" 2> /dev/null; then
  fail "resume with another policy accepted"; fi

# collect: two episodes, then a resumed run writes nothing new
"$MUVLA" collect --task RememberColor3-VLA-v0 --episodes 2 --seed 0 --out "$WORK/demos" > "$WORK/c1.txt"
[ "$(ls "$WORK/demos/RememberColor3-VLA-v0/" | grep -c 'ep_.*\.safetensors')" -eq 2 ] || fail "collect files"
"$MUVLA" collect --task RememberColor3-VLA-v0 --episodes 2 --seed 0 --out "$WORK/demos" > "$WORK/c2.txt"
grep -q "(2 already on disk, 0 damaged ones collected again)" "$WORK/c2.txt" || fail "collect resume"
echo "sim CLI tests passed"
