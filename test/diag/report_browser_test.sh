#!/usr/bin/env bash
# The diagnostics report in headless Chromium: the fixture's good report passes check_report.py
# (with a non-empty PNG screenshot); its broken variant fails, naming the missing image and the
# empty figure. Fails when there is no Chromium (scripts/setup installs it); exits 77 (skipped)
# instead only with MUVLA_ALLOW_NO_CHROMIUM=1.
#   usage: report_browser_test.sh path/to/report_fixture path/to/check_report.py
# MUVLA_DIAG_SCREENSHOT=FILE.png keeps the good report's screenshot there.
set -euo pipefail
FIXTURE="$1"
CHECK="$2"
PYTHON="${PYTHON:-/usr/bin/python3}"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
if [ ! -x "$CHROMIUM" ]; then
  [ "${MUVLA_ALLOW_NO_CHROMIUM:-0}" = 1 ] && { echo "SKIP: no chromium at $CHROMIUM"; exit 77; }
  echo "FAIL: no chromium at $CHROMIUM (scripts/setup installs Debian's chromium)"; exit 1
fi

"$FIXTURE" "$WORK/good" > /dev/null
if ! "$PYTHON" "$CHECK" "$WORK/good/report.html" --screenshot "$WORK/good.png" > "$WORK/good.txt" 2>&1; then
  cat "$WORK/good.txt" >&2
  fail "check_report.py rejected the good report"
fi
cat "$WORK/good.txt"
grep -q "OK (6 figures, 1 images, 0 videos)" "$WORK/good.txt" || fail "good report: unexpected summary"
[ "$(head -c 8 "$WORK/good.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] ||
  fail "screenshot is not a PNG"
[ "$(stat -c %s "$WORK/good.png")" -gt 20000 ] || fail "screenshot suspiciously small"
if [ -n "${MUVLA_DIAG_SCREENSHOT:-}" ]; then cp "$WORK/good.png" "$MUVLA_DIAG_SCREENSHOT"; fi

"$FIXTURE" "$WORK/broken" --broken > /dev/null
set +e
"$PYTHON" "$CHECK" "$WORK/broken/report.html" > "$WORK/broken.txt" 2>&1
rc=$?
set -e
cat "$WORK/broken.txt"
[ "$rc" -eq 1 ] || fail "broken report: exit $rc, expected 1"
grep -q "broken image: img/missing.png" "$WORK/broken.txt" || fail "missing image not named"
grep -q "missing file: img/missing.png (<img src>)" "$WORK/broken.txt" ||
  fail "missing image not found by the static check"
grep -q "empty figure .*'Empty figure'" "$WORK/broken.txt" || fail "empty figure not named"
[ "$(grep -c '^  ' "$WORK/broken.txt")" -eq 3 ] || fail "broken report: expected exactly 3 problems"
echo "PASS"
