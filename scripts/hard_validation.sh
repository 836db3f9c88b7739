#!/usr/bin/env bash
# Validation of descriptor-training choices without looking at the test sets
# (graf, HPatches): HPatches-layout sequences with strong viewpoint changes
# (the training warps at difficulty k/5 for image k+1, foreshortening up to
# 0.5, affine tilt up to 2.0 = 60 degrees out of plane, photometric changes)
# from the images scripts/train_descriptors.sh holds out of training (images
# 0, 5, 10, ... of the sorted YorkUrban list and of the sorted opencv-doc
# photographs), then `lowvis eval matching` on them (75 pairs).
#   scripts/hard_validation.sh [DESCRIPTOR...]
# DESCRIPTOR as `lowvis eval matching --descriptors` takes it (a table file
# FILE.txt@orb included); default: ORB and the six shipped tables.
#   LOWVIS=path/to/lowvis  LOWVIS_DATA=../shared/data  BUILD=build
#   OPENCV_DATA=/usr/share/doc/opencv-doc/examples/data
#   SEQUENCES=build/hard_sequences (written once, reused)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
BUILD=${BUILD:-build}
LOWVIS=${LOWVIS:-$BUILD/apps/lowvis/lowvis}
DATA=${LOWVIS_DATA:-../shared/data}
OPENCV_DATA=${OPENCV_DATA:-/usr/share/doc/opencv-doc/examples/data}
SEQUENCES=${SEQUENCES:-$BUILD/hard_sequences}
if [ ! -d "$DATA/yorkurban" ]; then
  echo "hard_validation.sh: $DATA/yorkurban not found (set LOWVIS_DATA)" >&2
  exit 2
fi
# The held-out images, chosen as lowvis train --holdout-every 5 chooses them
# (each group sorted by path in byte order, every fifth from the first; the
# extensions of lowvis's IsImageFileName).
source "$ROOT/scripts/training_photos.sh"
held=()
i=0
while IFS= read -r f; do
  if [ $((i % 5)) -eq 0 ]; then held+=("$f"); fi
  i=$((i + 1))
done < <(find "$DATA/yorkurban" -type f \( -iname '*.jpg' -o -iname '*.jpeg' -o -iname '*.png' -o -iname '*.ppm' \
            -o -iname '*.pgm' -o -iname '*.bmp' -o -iname '*.tif' -o -iname '*.tiff' \) | LC_ALL=C sort)
if [ -d "$OPENCV_DATA" ]; then
  i=0
  while IFS= read -r f; do
    if [ $((i % 5)) -eq 0 ]; then held+=("$f"); fi
    i=$((i + 1))
  done < <(for p in "${training_photos[@]}"; do echo "$OPENCV_DATA/$p"; done | LC_ALL=C sort)
fi
if [ ! -d "$SEQUENCES" ]; then
  rm -rf "$SEQUENCES.tmp"  # our own scratch, left by an interrupted run
  cmake --build "$BUILD" --target lowvis_hard_sequences >/dev/null
  "$BUILD/src/lowvis/train/lowvis_hard_sequences" "$SEQUENCES.tmp" 2.0 "${held[@]}" >/dev/null
  mv "$SEQUENCES.tmp" "$SEQUENCES"
fi
if [ $# -eq 0 ]; then
  set -- orb beblid-256 beblid-512 bad-256 bad-512 hashsift-256 hashsift-512
fi
echo "Hard validation: ${#held[@]} held-out images, sequences in $SEQUENCES" >&2
"$LOWVIS" eval matching --sequences "$SEQUENCES" --descriptors "$@"
