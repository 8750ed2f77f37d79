#!/usr/bin/env bash
# The recognizers on the user's path (issues 20, 21): meshes the project did not make, dropped by
# `make-scene` in random orientations, cameras where make-scene puts them, default flags; mopg
# trained on every resting pose, ppf from the meshes; fused over each arrangement's views and
# single frame. Two sets: the five YCB scans of ../shared/meshes, and five procedural objects of
# another seed. Prints one table (recall and precision at ADD(-S) < 0.1 d, ms per recognition,
# model sizes) for mopg, ppf and their union, then each method's fused recall per object.
# Usage: bash tools/bench_clutter.sh [OUT_DIR] [ARRANGEMENTS]   (defaults /tmp/posebench_clutter, 4)
# About 15 minutes on 2 cores. Every step is skipped when its output exists (delete OUT_DIR to redo).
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
  [ -d "$d/models_ppf" ] || "$bin" train --method ppf --data "$d/train" --out "$d/models_ppf" --quiet > "$d/train_ppf.log"
  for method in mopg ppf; do
    local m=$d/models; [ $method = ppf ] && m=$d/models_ppf
    [ -f "$d/${method}_fused.csv" ] || "$bin" recognize --models "$m" --data "$d/test" --out "$d/${method}_fused.csv" --quiet > "$d/${method}_fused.log"
    [ -f "$d/${method}_single.csv" ] || "$bin" recognize --models "$m" --data "$d/test" --out "$d/${method}_single.csv" --single-frame --quiet > "$d/${method}_single.log"
  done
  for mode in fused single; do
    # The union: every estimate of both methods (an instance either finds counts as found).
    # Times set to -1: the two methods' times of an image differ, and BOP wants one per image.
    { cat "$d/mopg_$mode.csv"; tail -n +2 "$d/ppf_$mode.csv"; } |
      awk -F, 'BEGIN { OFS = "," } NR == 1 { print; next } { $NF = -1; print }' > "$d/union_$mode.csv"
    for method in mopg ppf union; do
      "$bin" evaluate --data "$d/test" --results "$d/${method}_$mode.csv" --out "$d/eval_${method}_$mode" --no-vsd --quiet > /dev/null
    done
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
print(f"{'set':<11} {'method':<6} {'mode':<7} {'recall':>7} {'precision':>9} {'ms/recognition':>15} {'largest model KiB':>18}")
per_object = {}
for name in ("ycb", "procedural"):
    d = os.path.join(out, name)
    for method in ("mopg", "ppf", "union"):
        sizes = []
        if method != "union":
            folder = "models" if method == "mopg" else "models_ppf"
            sizes = [o["bytes"] / 1024 for o in json.load(open(os.path.join(d, folder, "models.json")))["objects"]]
        for mode in ("fused", "single"):
            m = json.load(open(os.path.join(d, f"eval_{method}_{mode}", "metrics.json")))
            det = m["add_detection"]["0.1"]
            recall, precision = det["recall"], det["precision"]
            if method == "union":  # both methods' estimates: precision counts the duplicates
                print(f"{name:<11} {method:<6} {mode:<7} {recall:>7.3f} {'-':>9} {'-':>15} {'-':>18}")
            else:
                ms = float(re.search(r"recognition ([0-9.]+) ms", open(os.path.join(d, f"{method}_{mode}.log")).read()).group(1))
                print(f"{name:<11} {method:<6} {mode:<7} {recall:>7.3f} {precision:>9.3f} {ms:>15.1f} {max(sizes):>18.1f}")
            if mode == "fused":
                for obj, o in sorted(m["per_object"].items(), key=lambda kv: int(kv[0])):
                    per_object.setdefault((name, obj), {})[method] = o["add_0.1"]["recall"]
print()
print("fused recall per object (ADD(-S) < 0.1 d): which method finds what")
print(f"{'set':<11} {'obj':>4} {'mopg':>6} {'ppf':>6} {'union':>6}")
for (name, obj), r in per_object.items():
    print(f"{name:<11} {obj:>4} {r.get('mopg', 0):>6.2f} {r.get('ppf', 0):>6.2f} {r.get('union', 0):>6.2f}")
PY
