#!/usr/bin/env bash
# Paired A/B timing of ELSED: this working tree's build against an older
# revision, both in one process (bench/tools/elsed_ab.cc).
#   scripts/elsed_ab.sh REV [REPS] [IMAGE...]
# REV: a git revision (e.g. HEAD, 5d45cd3); REPS: repetitions per image
# (default 4); images: default the 51 YorkUrban images under $LOWVIS_DATA.
# Needs build/ (scripts/build.sh); builds into build/elsed_ab/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
rev="${1:?usage: scripts/elsed_ab.sh REV [REPS] [IMAGE...]}"
reps="${2:-4}"
shift $(( $# >= 2 ? 2 : 1 ))
data="${LOWVIS_DATA:-$root/../shared/data}"
images=("$@")
if [ ${#images[@]} -eq 0 ]; then
  mapfile -t images < <(ls "$data"/yorkurban/*/*.jpg 2>/dev/null | head -51)
fi
if [ ${#images[@]} -eq 0 ]; then
  echo "elsed_ab: no images given and none under $data/yorkurban" >&2
  exit 2
fi
[ -f "$root/build/CMakeCache.txt" ] || { echo "elsed_ab: run scripts/build.sh first" >&2; exit 2; }
cmake --build "$root/build" --target lowvis_lines >/dev/null
out="$root/build/elsed_ab"
rm -rf "$out/old"
mkdir -p "$out/old"
git -C "$root" archive "$rev" src | tar -x -C "$out/old"
# The flags the Release build compiles lowvis_lines with (CMAKE_BUILD_TYPE=Release).
flags=(-O3 -DNDEBUG -fPIC -std=c++17 $(pkg-config --cflags opencv4))
objs=()
for f in src/lowvis/lines/elsed.cc src/lowvis/lines/internal/elsed_kernels.cc src/lowvis/core/image.cc \
         src/lowvis/core/error.cc src/lowvis/core/cpu.cc src/lowvis/lines/internal/elsed_validate_avx2.cc; do
  [ -f "$out/old/$f" ] || continue  # files a revision does not have yet
  o="$out/old_$(basename "$f").o"
  extra=()
  case "$f" in *_avx2.cc) extra=(-mavx2) ;; esac  # as src/lowvis/lines/CMakeLists.txt
  g++ "${flags[@]}" "${extra[@]}" -Dlowvis=lowvis_old -I"$out/old/src" -c "$out/old/$f" -o "$o"
  objs+=("$o")
done
g++ "${flags[@]}" -Dlowvis=lowvis_old -I"$out/old/src" -c "$root/bench/tools/elsed_ab_old.cc" -o "$out/old_side.o"
g++ "${flags[@]}" -I"$root/src" "$root/bench/tools/elsed_ab.cc" "$out/old_side.o" "${objs[@]}" \
  "$root/build/src/lowvis/lines/liblowvis_lines.a" "$root/build/src/lowvis/core/liblowvis_core.a" \
  $(pkg-config --libs opencv4) -pthread -o "$out/elsed_ab"
echo "paired A/B: working tree (new) against $rev (old), ${#images[@]} images, $reps repetitions"
"$out/elsed_ab" 1 "$reps" "${images[@]}"
"$out/elsed_ab" 0 "$reps" "${images[@]}"
echo "Reproduce: scripts/elsed_ab.sh $rev $reps"
