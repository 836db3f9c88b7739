#!/usr/bin/env bash
# Hartmann et al.'s descriptor comparison (Table I, Fig. 3) on the real
# tum_fr1_rpy_part1 frames and four rendered sequences (lowvis make-rgbd):
#   xyz       the fr1/xyz ground-truth path, 6 s
#   desk      the fr2/desk path (around a desk), 8 s
#   loop      one lap of a generated room loop in 10 s (the loop must be closed)
#   xyz-blur  the fr1/xyz path in another room (seed), with motion blur and exposure changes
# Sequences are rendered once into build/slam_sequences/ (deterministic for
# their seeds); the table goes to build/slam_compare/ as JSON, text and plots.
#   scripts/slam_compare.sh [extra lowvis slam compare options, e.g. --runs 3]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
lowvis="${LOWVIS_BIN:-$root/build/apps/lowvis/lowvis}"
data="${LOWVIS_DATA:-$root/../shared/data}"
seqs="$root/build/slam_sequences"  # rendered once; delete to re-render
out="$root/build/slam_compare"
mkdir -p "$seqs" "$out"
traj="$data/tum_trajectories"
render() {  # name, make-rgbd options...
  local name="$1"; shift
  [ -f "$seqs/$name/groundtruth.txt" ] || "$lowvis" make-rgbd --out "$seqs/$name" "$@"
}
render xyz --trajectory "$traj/freiburg1_xyz-groundtruth.txt" --seconds 6 --seed 1
render desk --trajectory "$traj/fr2_desk_groundtruth.txt" --seconds 8 --seed 2
render loop --loop-room --seconds 10 --seed 3
render xyz-blur --trajectory "$traj/freiburg1_xyz-groundtruth.txt" --seconds 6 --seed 4 \
  --motion-blur --exposure-jitter
"$lowvis" slam compare "$data/tum_fr1_rpy_part1" "$seqs/xyz" "$seqs/desk" "$seqs/loop" "$seqs/xyz-blur" \
  --descriptors orb,brief,brisk,akaze,sift,bad-256 --speeds 0.25,0.5,1,2 \
  --json "$out/compare.json" --plot "$out" --force "$@" | tee "$out/compare.txt"
