#!/usr/bin/env bash
# Rebuilds the shipped vocabulary, recognizer/data/vocabulary_200.pbvocab (see its README.md):
# k-means (200 words) over 100 000 SIFT descriptors of rendered images that show none of the test
# objects: 12 procedural objects of another seed (9001) on the turntable, with a cluttered and a
# wall background, 384 images. Usage: bash tools/make_default_vocabulary.sh [posebench binary]
set -euo pipefail
cd "$(dirname "$0")/.."
posebench=${1:-build/tools/posebench}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$posebench" make-objects --count 12 --seed 9001 --out "$work/objects" >/dev/null
meshes=()
for mesh in "$work"/objects/*.glb; do meshes+=(--mesh "$mesh"); done
"$posebench" turntable "${meshes[@]}" --out "$work/t1" --elevations 25,50 --frames-per-rev 8 \
  --background clutter --seed 9001 --quiet
"$posebench" turntable "${meshes[@]}" --out "$work/t2" --elevations 38,70 --frames-per-rev 8 \
  --background wall --distance 0.6 --seed 9002 --quiet
images=()
for dir in "$work"/t1/train/*/rgb "$work"/t2/train/*/rgb; do images+=(--images "$dir"); done
"$posebench" vocab "${images[@]}" --words 200 --max-descriptors 100000 --seed 0 \
  --out recognizer/data/vocabulary_200.pbvocab --overwrite
