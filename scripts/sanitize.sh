#!/usr/bin/env bash
# The C++ tests (MPI tests at 1-4 ranks included) under AddressSanitizer and UBSan, in their own
# build folder, then the bad-input catalogue through that build's fracsph-run (below). Not part of
# CI (the build takes about 6 minutes on 2 cores); run it after changes to the particle store, the
# halo, the pair loops or the case reader. Leak checking is off for the C++ tests: Open MPI keeps
# allocations alive until exit by design. UBSan stops at its first report.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build-sanitize -G Ninja -DFRACSPH_BUILD_TESTS=ON -DFRACSPH_SANITIZE=ON \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build-sanitize
ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 OMP_NUM_THREADS=1 \
  ctest --test-dir build-sanitize --output-on-failure --no-tests=error
# The bad-input catalogue (tests/python/test_case_reader_fuzz.py -k catalogue) against this build's
# fracsph-run: each bad case must exit 2, with no sanitizer report and no leak (either exits 1).
# Leak checking is on here: Open MPI's own allocations are suppressed by library (the slow
# unwinder sees through its frames), a leak on fracsph's refusal paths is still reported.
. .venv/bin/activate
suppressions=$(mktemp)
trap 'rm -f "$suppressions"' EXIT
printf 'leak:%s\n' libmpi.so libopen-pal.so libopen-rte.so libpmix.so libhwloc.so libevent mca_ >"$suppressions"
FRACSPH_RUN_EXE="$PWD/build-sanitize/cpp/fracsph-run" ASAN_OPTIONS=detect_leaks=1:fast_unwind_on_malloc=0 \
  LSAN_OPTIONS="suppressions=$suppressions:print_suppressions=0" UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
  OMP_NUM_THREADS=1 python -m pytest tests/python/test_case_reader_fuzz.py -k catalogue -q -p no:cacheprovider
