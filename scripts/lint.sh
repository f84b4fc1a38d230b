#!/usr/bin/env bash
# The style checks CI runs before the tests (scripts/test.sh): ruff over the Python (rules and
# line length in pyproject.toml, [tool.ruff]) and clang-format over the C++ (.clang-format).
# Both tools are pinned in pyproject.toml's `test` extra, so every machine formats alike.
# To fix what they report: `bash scripts/lint.sh --fix` (clang-format rewrites the C++; ruff fixes
# what it can and lists the rest).
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t cxx < <(git ls-files -co --exclude-standard 'cpp/*.cpp' 'cpp/*.hpp' 'bindings/*.cpp' 'tests/cpp/*.cpp' 'tests/cpp/*.hpp')
if [ "${1:-}" = "--fix" ]; then
  clang-format -i "${cxx[@]}"
  ruff check --fix .   # what it cannot fix it lists, and exits 1
  exit 0
fi
ruff check .
clang-format --dry-run --Werror "${cxx[@]}"
echo "lint: ruff and clang-format clean (${#cxx[@]} C++ files)"
