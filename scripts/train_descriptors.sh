#!/usr/bin/env bash
# Reproduces every shipped learned-descriptor table (data/descriptors/*.txt)
# and data/descriptors/MANIFEST.json with our own training (lowvis train) on
# YorkUrban plus a fixed list of opencv-doc photographs. Images 0, 5, 10, ...
# of each input group (the sorted YorkUrban list; the sorted opencv-doc files)
# are held out for validation (and for `lowvis eval patches`; `lowvis eval
# matching` builds its synthetic set from the held-out YorkUrban images).
# Never train on the test sets: graf1/graf3 of opencv-doc are Oxford graf and
# are not in the list (nor leuvenA/B, another Oxford sequence).
# Rebuild afterwards: the tables are compiled into lowvis_learned.
#   LOWVIS=path/to/lowvis  LOWVIS_DATA=../shared/data  THREADS=2  SEED=1
#   OPENCV_DATA=/usr/share/doc/opencv-doc/examples/data (skipped if missing)
#   METHODS="beblid bad hashsift"  BITS="256 512" (a subset retrains only
#   those tables; the others stay as the last run of this script left them)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
LOWVIS=${LOWVIS:-build/apps/lowvis/lowvis}
DATA=${LOWVIS_DATA:-../shared/data}
OPENCV_DATA=${OPENCV_DATA:-/usr/share/doc/opencv-doc/examples/data}
THREADS=${THREADS:-2}
SEED=${SEED:-1}
METHODS=${METHODS:-beblid bad hashsift}
BITS=${BITS:-256 512}
for m in $METHODS; do
  case "$m" in beblid|bad|hashsift) ;; *) echo "train_descriptors.sh: METHODS: expected beblid, bad or hashsift, got '$m'" >&2; exit 2 ;; esac
done
for b in $BITS; do
  case "$b" in 256|512) ;; *) echo "train_descriptors.sh: BITS: expected 256 or 512, got '$b'" >&2; exit 2 ;; esac
done
OUT=data/descriptors
mkdir -p "$OUT"
source "$ROOT/scripts/training_photos.sh"
images=("$DATA/yorkurban")
if [ -d "$OPENCV_DATA" ]; then
  for p in "${training_photos[@]}"; do images+=("$OPENCV_DATA/$p"); done
fi
# Mining: 4 warped views per image, foreshortening as in the synthetic
# sequences plus an affine tilt up to 1.5 (48 degrees out of plane).
common=(--images "${images[@]}" --seed "$SEED" --threads "$THREADS" --holdout-every 5
        --views 4 --tilt 1.5 --manifest "$OUT/MANIFEST.json" --force --quiet)
want() { [[ " $METHODS " == *" $1 "* ]]; }
for bits in $BITS; do
  # BEBLID: each weak learner chosen by Youden's index (TPR - FPR with the
  # weights normalised per class: the thesis's criterion; held-out matching
  # mAP 0.79 -> 0.92 at 256 bits against the weighted accuracy); half of the
  # negatives re-mined every 16 bits as the hardest of a random pool; shared weight
  # 5.12 / bits; 1000 random point pairs (x 7 box sizes) per bit (300 gave
  # held-out matching mAP 0.921 at 256 bits, 1000 gives 0.926). The hard
  # negatives are the hardest of 2048 random ones (256 gave hard-validation
  # margins over ORB of +0.097-0.100 at 256 bits over three seeds, 1024
  # +0.105; scripts/hard_validation.sh).
  gamma=$(awk "BEGIN { print 5.12 / $bits }")
  if want beblid; then
    nice "$LOWVIS" train beblid --bits "$bits" --out "$OUT/beblid-$bits.txt" "${common[@]}" \
      --youden --hard-negatives 0.5 --remine-every 16 --gamma "$gamma" --candidates 1000 --pairs 20000 \
      --negative-candidates 2048
  fi
  # BAD: hardest of 256 negatives, anchor swap; 20 K triplets per bit at 256
  # bits and 10 K at 512, as the names of the authors' result files say
  # (Aug_20K_..._256, Aug_10K_..._512; 10 K at 256 bits gave held-out matching
  # mAP 0.922, 20 K gives 0.926).
  if want bad; then
    triplets=$([ "$bits" = 256 ] && echo 20000 || echo 10000)
    nice "$LOWVIS" train bad --bits "$bits" --out "$OUT/bad-$bits.txt" "${common[@]}" --candidates 300 \
      --pairs "$triplets"
  fi
  # HashSIFT: each triplet's negative is the hardest of 2048 random patches
  # under the current codes (hard-validation margin over ORB at 512 bits:
  # 256 -> +0.055-0.058 over three seeds, 1024 -> +0.059-0.062, 2048 -> +0.064
  # over two, 4096 -> +0.065: the plateau).
  if want hashsift; then
    nice "$LOWVIS" train hashsift --bits "$bits" --out "$OUT/hashsift-$bits.txt" "${common[@]}" \
      --negative-candidates 2048
  fi
done
echo "Tables in $OUT; rebuild to embed them."
