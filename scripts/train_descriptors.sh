#!/usr/bin/env bash
# Reproduces every shipped learned-descriptor table (data/descriptors/*.txt)
# and data/descriptors/MANIFEST.json from YorkUrban with our own training
# (lowvis train). Images 0, 5, 10, ... of the sorted YorkUrban list are held
# out for validation (and for `lowvis eval patches`). Rebuild afterwards: the
# tables are compiled into lowvis_learned.
#   LOWVIS=path/to/lowvis  LOWVIS_DATA=../shared/data  THREADS=2  SEED=1
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
LOWVIS=${LOWVIS:-build/apps/lowvis/lowvis}
DATA=${LOWVIS_DATA:-../shared/data}
THREADS=${THREADS:-2}
SEED=${SEED:-1}
OUT=data/descriptors
mkdir -p "$OUT"
common=(--images "$DATA/yorkurban" --seed "$SEED" --threads "$THREADS" --holdout-every 5
        --manifest "$OUT/MANIFEST.json" --force --quiet)
for bits in 256 512; do
  nice "$LOWVIS" train beblid --bits "$bits" --out "$OUT/beblid-$bits.txt" "${common[@]}"
  nice "$LOWVIS" train bad --bits "$bits" --out "$OUT/bad-$bits.txt" "${common[@]}"
  nice "$LOWVIS" train hashsift --bits "$bits" --out "$OUT/hashsift-$bits.txt" "${common[@]}"
done
echo "Tables in $OUT; rebuild to embed them."
