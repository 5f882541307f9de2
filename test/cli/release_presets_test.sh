#!/usr/bin/env bash
# Every released run is still what its preset trains: `muvla reproduce --plan` takes each one
# from the release instead of training it again (an option added with a default that keeps the
# old behaviour must not make the released runs stale; scripts/run would retrain otherwise).
#   usage: release_presets_test.sh path/to/muvla path/to/source
source "$(dirname "${BASH_SOURCE[0]}")/../common/shell_test.sh" "$@"
cd "$SRC"
python3 - models/manifest.json > "$WORK/conditions.txt" <<'PY'
import collections, json, sys
runs = json.load(open(sys.argv[1]))["runs"]
by_preset = collections.defaultdict(list)
for entry in runs.values():
    by_preset[entry["preset"]].append(entry["condition"])
for preset, conditions in sorted(by_preset.items()):
    print(preset, ",".join(sorted(conditions)), len(conditions))
PY
[ -s "$WORK/conditions.txt" ] || fail "models/manifest.json lists no run"
while read -r preset conditions count; do
  "$MUVLA" reproduce --preset "$preset" --conditions "$conditions" --out "$WORK/plan" --plan \
    > "$WORK/plan.txt" 2>&1 || { cat "$WORK/plan.txt" >&2; exit 1; }
  if grep "^  train .*: muvla train" "$WORK/plan.txt" >&2; then
    echo "FAIL: preset $preset would train the released runs above again" >&2
    exit 1
  fi
  taken=$(grep -c "^  train .*: from the release" "$WORK/plan.txt" || true)
  [ "$taken" -ge "$count" ] || { echo "FAIL: $preset: $taken of $count runs from the release" >&2; cat "$WORK/plan.txt" >&2; exit 1; }
  echo "$preset: all $count released runs taken from the release"
done < "$WORK/conditions.txt"
