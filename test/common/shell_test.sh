# Sourced by the CLI shell tests (test/cli/*_test.sh) as
#   source "$(dirname "${BASH_SOURCE[0]}")/../common/shell_test.sh" "$@"
# Strict mode; MUVLA and SRC from the test's arguments (path/to/muvla [path/to/source]); WORK, a
# scratch directory removed at exit; fail MESSAGE; sha256 FILE.
set -euo pipefail
MUVLA="$1"
SRC="${2:-}"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
sha256() { sha256sum "$1" | cut -d' ' -f1; }
