#!/usr/bin/env bash
# Installs the Debian packages, builds lowvis and runs the main job on the
# embedded sample images (Debian opencv-doc): ELSED segments drawn into
# build/demo/ and a table of counts and times against OpenCV's LSD, vanishing
# points, matches of every descriptor, and the RGB-D SLAM on a rendered room loop.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh"
"$root/build/apps/lowvis/lowvis" demo --out "$root/build/demo" --force "$@"
