#!/usr/bin/env bash
# Installs everything (scripts/setup.sh), then runs the C++ tests (Catch2 via ctest) and the
# Python tests (pytest). Exit status non-zero when anything fails or when no test ran.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
bash scripts/lint.sh          # ruff and clang-format, seconds: before the long part
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
cmake -S . -B build-tests -G Ninja -DFRACSPH_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build-tests
ctest --test-dir build-tests --output-on-failure --no-tests=error
set +e
python -m pytest -q --durations=15
rc=$?
set -e
if [ $rc -eq 5 ]; then echo "pytest collected no tests: failing" >&2; exit 1; fi
exit $rc
