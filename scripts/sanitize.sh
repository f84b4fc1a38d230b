#!/usr/bin/env bash
# The C++ tests (MPI tests at 1-4 ranks included) under AddressSanitizer and UBSan, in their own
# build folder. Not part of CI (the build takes about 6 minutes on 2 cores); run it after changes
# to the particle store, the halo or the pair loops. Leak checking is off: Open MPI keeps
# allocations alive until exit by design. UBSan stops at its first report.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build-sanitize -G Ninja -DFRACSPH_BUILD_TESTS=ON -DFRACSPH_SANITIZE=ON \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build-sanitize
ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 OMP_NUM_THREADS=1 \
  ctest --test-dir build-sanitize --output-on-failure --no-tests=error
