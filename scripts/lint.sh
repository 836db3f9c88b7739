#!/usr/bin/env bash
# Static checks: clang-tidy (.clang-tidy) over the library and CLI sources, and
# clang-format in dry-run mode. Needs a configured build/ (scripts/build.sh)
# for compile_commands.json. Usage: scripts/lint.sh [FILE...]
# Exit status 1 if clang-tidy reports a warning or a file is not formatted.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${LOWVIS_BUILD_DIR:-build}
if [[ ! -f "$BUILD_DIR/compile_commands.json" ]]; then
  echo "lint.sh: $BUILD_DIR/compile_commands.json is missing; run scripts/build.sh first" >&2
  exit 1
fi
if [[ $# -gt 0 ]]; then
  files=("$@")
else
  mapfile -t files < <(git ls-files 'src/*.cc' 'apps/*.cc' | grep -v '_test\.cc$')
fi
status=0
tidy_log=$(mktemp)
trap 'rm -f "$tidy_log"' EXIT
clang-tidy -p "$BUILD_DIR" --quiet "${files[@]}" >"$tidy_log" 2>/dev/null || true
if grep -q "warning:" "$tidy_log"; then
  grep -A3 "warning:" "$tidy_log"
  echo "lint.sh: clang-tidy found $(grep -c 'warning:' "$tidy_log") warning(s)" >&2
  status=1
fi
if ! clang-format --dry-run --Werror "${files[@]}" 2>/dev/null; then
  echo "lint.sh: some files are not clang-formatted (clang-format -i FILE)" >&2
  status=1
fi
exit $status
