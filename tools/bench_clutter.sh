#!/usr/bin/env bash
# The recognizer on the user's path (issue 20): meshes the project did not make, dropped by
# `make-scene` in random orientations, cameras where make-scene puts them, models trained on every
# resting pose with default flags; fused over each arrangement's views and single frame.
# Two sets: the five YCB scans of ../shared/meshes, and five procedural objects of another seed.
# Prints one table (recall and precision at ADD(-S) < 0.1 d, ms per recognition, model sizes).
# Usage: bash tools/bench_clutter.sh [OUT_DIR] [ARRANGEMENTS]   (defaults /tmp/posebench_clutter, 4)
# About 6 minutes on 2 cores. Every step is skipped when its output exists (delete OUT_DIR to redo).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bin=${POSEBENCH:-$root/build/tools/posebench}
out=${1:-/tmp/posebench_clutter}
arrangements=${2:-4}
shared=$root/../shared/meshes
[ -x "$bin" ] || { echo "bench_clutter: no $bin (build first: bash tools/dev.sh build)" >&2; exit 2; }
[ -d "$shared" ] || { echo "bench_clutter: $shared not found (the YCB meshes)" >&2; exit 2; }
mkdir -p "$out"

run_set() {  # name, mesh flags...
  local name=$1; shift
  local d=$out/$name
  mkdir -p "$d"
  [ -f "$d/scene.json" ] || "$bin" make-scene "$@" --count 8 --out "$d/scene.json" > /dev/null
  [ -d "$d/test" ] || "$bin" scene --config "$d/scene.json" --out "$d/test" --scenes "$arrangements" --quiet > /dev/null
  [ -d "$d/train" ] || "$bin" turntable "$@" --placements resting --frames-per-rev 36 --out "$d/train" --quiet > /dev/null
  [ -d "$d/models" ] || "$bin" train --data "$d/train" --out "$d/models" --quiet > "$d/train.log"
  "$bin" recognize --models "$d/models" --data "$d/test" --out "$d/fused.csv" --quiet > "$d/fused.log"
  "$bin" recognize --models "$d/models" --data "$d/test" --out "$d/single.csv" --single-frame --quiet > "$d/single.log"
  for mode in fused single; do
    "$bin" evaluate --data "$d/test" --results "$d/$mode.csv" --out "$d/eval_$mode" --no-vsd --quiet > /dev/null
  done
}

ycb=()
for m in ycb-003_cracker_box ycb-004_sugar_box ycb-005_tomato_soup_can ycb-006_mustard_bottle ycb-010_potted_meat_can; do
  ycb+=(--mesh "$shared/$m/textured.obj")
done
run_set ycb "${ycb[@]}"
[ -d "$out/objects" ] || "$bin" make-objects --count 5 --seed 77 --out "$out/objects" > /dev/null
procedural=()
for m in "$out"/objects/*.glb; do procedural+=(--mesh "$m"); done
run_set procedural "${procedural[@]}"

python3 - "$out" <<'PY'
import json, os, re, sys
out = sys.argv[1]
print(f"{'set':<11} {'mode':<7} {'recall':>7} {'precision':>9} {'ms/recognition':>15} {'largest model KiB':>18}")
for name in ("ycb", "procedural"):
    d = os.path.join(out, name)
    sizes = [o["bytes"] / 1024 for o in json.load(open(os.path.join(d, "models", "models.json")))["objects"]]
    for mode in ("fused", "single"):
        m = json.load(open(os.path.join(d, f"eval_{mode}", "metrics.json")))
        det = m["add_detection"]["0.1"]
        recall, precision = det["recall"], det["precision"]
        ms = float(re.search(r"recognition ([0-9.]+) ms", open(os.path.join(d, f"{mode}.log")).read()).group(1))
        print(f"{name:<11} {mode:<7} {recall:>7.3f} {precision:>9.3f} {ms:>15.1f} {max(sizes):>18.1f}")
PY
