#!/usr/bin/env bash
# Builds lowvis incrementally: Release with tests and benchmarks into build/.
#   scripts/build.sh            Release build in build/
#   LOWVIS_SANITIZE=1 scripts/build.sh   ASan+UBSan build in build-asan/
# Extra arguments are passed to the CMake configure step.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
jobs="${LOWVIS_JOBS:-$(nproc)}"
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
if [ "${LOWVIS_SANITIZE:-0}" = "1" ]; then
  dir="$root/build-asan"
  flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DLOWVIS_SANITIZE=ON)
else
  dir="$root/build"
  flags=(-DCMAKE_BUILD_TYPE=Release)
fi
if [ ! -f "$dir/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$dir" "${generator[@]}" "${flags[@]}" \
    -DLOWVIS_BUILD_TESTS=ON -DLOWVIS_BUILD_BENCHMARKS=ON "$@"
elif [ $# -gt 0 ]; then
  cmake "$dir" "$@"
fi
cmake --build "$dir" -j "$jobs"
echo "build: $dir"
