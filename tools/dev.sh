#!/usr/bin/env bash
# posebench set-up and entry point for a fresh Debian 12 machine.
#   bash tools/dev.sh demo   install what is missing, build, run the demo
#   bash tools/dev.sh test   install what is missing, build, run the whole test suite
#   bash tools/dev.sh build  install what is missing, build
#   bash tools/dev.sh sanitize  the whole test suite built with ASan + UBSan (in build-sanitize)
#   bash tools/dev.sh fuzz [FLAGS]  install what is missing, build, run the long fuzz test of the
#                            CLI's parsers (tests/fuzz/README.md); FLAGS go to tests_fuzz, e.g.
#                            --cases 5000 --seed 7 --keep-failures DIR
# Environment: BUILD_DIR (default build, build-sanitize for sanitize), JOBS (default: all cores);
# for fuzz also FUZZ_CASES (default 2000), FUZZ_SEED (default: the date, printed), FUZZ_KEEP
# (default BUILD_DIR/fuzz_failures).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
mode=${1:-}
case "$mode" in
  demo|test|build|sanitize|fuzz) ;;
  *) echo "usage: bash tools/dev.sh demo|test|build|sanitize|fuzz [fuzz flags]" >&2; exit 2 ;;
esac
shift || true

# Every dependency is a Debian 12 package (see CMakeLists.txt).
packages=(
  cmake ninja-build g++ pkg-config clang-format
  libeigen3-dev libopencv-dev libopencv-contrib-dev libpcl-dev
  libembree-dev libbullet-dev libassimp-dev libtinygltf-dev
  nlohmann-json3-dev libcli11-dev libspdlog-dev libtbb-dev
  libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev libpng-dev
  python3  # tests/external/gt_recognizer.py, the stand-in external recognizer of the tests
  chromium  # tests/browser_test.sh: the report pages in a real (headless) browser
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module (python/)
  # LibTorch trains seed 003's encoder (recognizer/liu); OpenBLAS (serial: deterministic) makes that
  # training 4.9x faster than the reference BLAS libtorch would otherwise get.
  libtorch-dev libopenblas0-serial
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "posebench: installing ${#missing[@]} missing packages: ${missing[*]}"
  sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "posebench: run as root or install sudo to install: ${missing[*]}" >&2; exit 1; }
    sudo=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

jobs=${JOBS:-$(nproc)}
if [ "$mode" = sanitize ]; then
  build_dir=${BUILD_DIR:-build-sanitize}
  # Optimized (the suite must stay fast) with line numbers in the reports.
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOSEBENCH_SANITIZE=ON >/dev/null
else
  build_dir=${BUILD_DIR:-build}
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build "$build_dir" -j "$jobs"

case "$mode" in
  build) ;;
  test)
    ctest --test-dir "$build_dir" --output-on-failure -j "$jobs"
    ;;
  sanitize)
    # Any report ends the process with an error, so the test that triggered it fails.
    export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:exitcode=86"
    export LSAN_OPTIONS="suppressions=$root/tools/sanitizer_suppressions.txt:print_suppressions=0"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=87"
    start=$(date +%s)
    ctest --test-dir "$build_dir" --output-on-failure -j "$jobs" --timeout 1800
    echo "sanitize: the whole suite passed under ASan + UBSan in $(( $(date +%s) - start )) s"
    ;;
  fuzz)
    # The long run of the fuzz test (CTest's tests/fuzz runs 120 cases of seed 1). Two cases at a
    # time (each posebench runs one thread); a new seed each day unless FUZZ_SEED says otherwise.
    # Later flags win, so "bash tools/dev.sh fuzz --cases 100" overrides FUZZ_CASES.
    "$build_dir/tests/tests_fuzz" --cases "${FUZZ_CASES:-2000}" --seed "${FUZZ_SEED:-$(date +%Y%m%d)}" \
      --jobs 2 --keep-failures "${FUZZ_KEEP:-$build_dir/fuzz_failures}" "$@"
    ;;
  demo)
    # The main job: the demo suite (turntables of five default objects, training, the
    # second-sequence comparison, two cluttered scenes, recognition and the report), then a
    # picture of one test frame. The work folder is reused when nothing changed.
    posebench="$build_dir/tools/posebench"
    out="$build_dir/demo"
    "$posebench" --version
    "$posebench" run scenes/demo_suite.json --work "$out"
    "$posebench" preview --data "$out/test_data" --out "$out/scene_preview.png"
    echo "verdict: $out/verdict.html; report: $out/report/report.html; a test frame: $out/scene_preview.png"
    ;;
esac
