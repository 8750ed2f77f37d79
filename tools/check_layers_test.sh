#!/usr/bin/env bash
# Test of the layer check (CTest tools/check_layers_test): on a small tree of its own it must
# pass when every include points down, and name each include that points up.
set -euo pipefail
check="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/check_layers.sh"
tree=$(mktemp -d)
trap 'rm -rf "$tree"' EXIT
put() { mkdir -p "$tree/$(dirname "$1")"; printf '#include "%s"\n' "${@:2}" > "$tree/$1"; }

put core/pose.h "core/error.h"
put core/bop/reader.cc "core/io/mesh_io.h" "core/pose.h"
put sim/scene/rig.cc "sim/sensor/render_world.h" "core/io/mesh_io.h"
put recognizer/mog/modes.cc "core/pose.h"
put eval/matching.cc "core/bop/results_csv.h"
put pipelines/datagen/turntable.cc "sim/scene/rig.h" "recognizer/recognizer.h" "eval/matching.h"
put tools/main.cc "pipelines/suites/run_suite.h" "tools/flags.h"
put sim/sensor/render_world_test.cc "sim/shapes/primitives.h" "tests/support/test_support.h"
bash "$check" "$tree" > "$tree/clean.txt" || { cat "$tree/clean.txt"; echo "FAIL: a clean tree was rejected"; exit 1; }

put recognizer/bad.cc "sim/sensor/render_world.h"
put eval/bad.cc "sim/scene/scene_file.h"
put core/bad.h "core/bop/bop_dataset.h"
put core/io/bad.cc "pipelines/version.h"
put tools/bad.cc "sim/physics/bullet_world.h"
put sim/sensor/bad.cc "sim/physics/bullet_world.h"
put pipelines/bad.cc "tools/flags.h"
if bash "$check" "$tree" > "$tree/bad.txt"; then cat "$tree/bad.txt"; echo "FAIL: upward includes passed"; exit 1; fi
for file in recognizer/bad.cc eval/bad.cc core/bad.h core/io/bad.cc tools/bad.cc sim/sensor/bad.cc pipelines/bad.cc; do
  grep -q "^check_layers: $file:1 includes" "$tree/bad.txt" || { cat "$tree/bad.txt"; echo "FAIL: $file not reported"; exit 1; }
done
count=$(grep -c 'which its layer may not use' "$tree/bad.txt")
[ "$count" -eq 7 ] || { cat "$tree/bad.txt"; echo "FAIL: $count violations reported, 7 expected"; exit 1; }
echo "check_layers_test: passed"
