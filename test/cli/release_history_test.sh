#!/usr/bin/env bash
# The released runs' budget counts git history too: every version of every file ever committed
# under models/ stays in each clone. Fails when the sum of their sizes passes the budget.
#   usage: release_history_test.sh path/to/source [budget MiB, default 120: cli/release.h]
set -euo pipefail
SRC="$1"
BUDGET_MIB="${2:-120}"
cd "$SRC"
if ! git rev-parse --git-dir > /dev/null 2>&1; then
  echo "not a git checkout: nothing to measure"
  exit 0
fi
bytes="$(git rev-list --objects --all -- models | awk 'NF == 2 {print $1}' \
  | git cat-file --batch-check='%(objecttype) %(objectsize)' | awk '$1 == "blob" {s += $2} END {print s + 0}')"
echo "models/ in git history: $bytes bytes (budget $BUDGET_MIB MiB)"
[ "$bytes" -le $((BUDGET_MIB << 20)) ] || {
  echo "FAIL: models/ holds $bytes bytes over its history, over the $BUDGET_MIB MiB budget" >&2
  exit 1
}
