#!/usr/bin/env bash
# The format check (CTest tools/check_format): every C++ source follows .clang-format. Prints the
# files that do not (fix them with: clang-format -i FILE...) and exits 1 if any.
# Usage: check_format.sh [ROOT]
set -euo pipefail
root=${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
cd "$root"
command -v clang-format >/dev/null || { echo "check_format: clang-format is not installed (bash tools/dev.sh installs it)"; exit 1; }
files=$(git ls-files '*.h' '*.cc' 2>/dev/null || find . -name '*.h' -o -name '*.cc' | sed 's#^\./##')
bad=0
for f in $files; do
  if ! clang-format --dry-run --Werror "$f" >/dev/null 2>&1; then
    echo "check_format: $f does not follow .clang-format"
    bad=$((bad + 1))
  fi
done
echo "check_format: $(echo "$files" | wc -w) files checked, $bad not formatted"
((bad == 0))
