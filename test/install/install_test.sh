#!/usr/bin/env bash
# `cmake --install` into a fresh prefix, then what a user does with it: the out-of-tree example
# (examples/custom_policy: a C++ policy through find_package(muvla)) built and run, the installed
# `muvla` binary, and the installed Python package imported from the prefix.
# Usage: install_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD="$1"; SRC="$2"
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
cmake --install "$BUILD" --prefix "$TMP/prefix" > "$TMP/install.log" || { cat "$TMP/install.log"; fail "install"; }
for f in bin/muvla lib/cmake/muvla/muvlaConfig.cmake lib/cmake/muvla/muvlaTargets.cmake \
         include/muvla/eval/policy.h lib/libmuvla_eval.a; do
  [ -e "$TMP/prefix/$f" ] || fail "$f not installed"
done
cmake -S "$SRC/examples/custom_policy" -B "$TMP/example" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$TMP/prefix" > "$TMP/example.log" 2>&1 || { cat "$TMP/example.log"; fail "configure the example"; }
cmake --build "$TMP/example" > "$TMP/example-build.log" 2>&1 || { cat "$TMP/example-build.log"; fail "build the example"; }
out="$("$TMP/example/custom_policy" RememberColor5-VLA-v0 2 0.8)"
echo "$out"
[[ "$out" == "RememberColor5-VLA-v0 success_rate "*" over 2 episodes" ]] || fail "example output: $out"
# (into a file: `| grep -q` stops reading at the first match, and with pipefail the writer's
# SIGPIPE on the rest of the 63 lines fails the pipeline)
"$TMP/prefix/bin/muvla" tasks > "$TMP/tasks.txt" || fail "installed muvla tasks failed"
grep -q RememberColor5-VLA-v0 "$TMP/tasks.txt" || fail "installed muvla tasks: no RememberColor5"
grep -q LiberoLong9-v0 "$TMP/tasks.txt" || fail "installed muvla tasks: no LiberoLong9"
if ls "$TMP/prefix"/lib/python3/dist-packages/muvla/_muvla*.so > /dev/null 2>&1; then
  where="$(cd "$TMP" && PYTHONPATH="$TMP/prefix/lib/python3/dist-packages" /usr/bin/python3 -c \
    'import muvla; e = muvla.make("RememberColor5-VLA-v0"); e.reset(seed=1); print(muvla.__file__)')"
  [[ "$where" == "$TMP/prefix/"* ]] || fail "python imported muvla from $where, not the prefix"
fi
echo "install_test: OK"
