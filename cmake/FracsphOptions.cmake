# Build switches. The pip build (pyproject.toml) and the plain CMake test build use these
# same options; only FRACSPH_BUILD_PYTHON / FRACSPH_BUILD_TESTS differ between them.
option(FRACSPH_WITH_MPI "Build the MPI communicator (domain decomposition; off: one rank only)" ON)
option(FRACSPH_BUILD_PYTHON "Build the _fracsph pybind11 module" OFF)
option(FRACSPH_BUILD_TESTS "Build the Catch2 tests" OFF)
# On by default: fracsph is built from source on the machine that runs it (pip install .), and the
# vectorised pair loops use the host's vector units: on this project's AVX-512 machine a cohesive
# step (the 2 mL puddle, 1 thread) ran 2.3 times faster native than portable (5.0e5 against 2.2e5
# fluid-steps/s; the pair-force pass 2.7 times). Turn it off to build a portable wheel.
option(FRACSPH_NATIVE "Compile for the host CPU (-march=native); off for portable wheels" ON)
option(FRACSPH_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

set(FRACSPH_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(FRACSPH_NATIVE)
  add_compile_options(-march=native)
endif()
# sqrt and the other math functions need not set errno (fracsph never reads it): with errno, a
# sqrt is a possible call with a side effect and no pair loop can be vectorised. IEEE results
# are unchanged (this is not -ffast-math).
add_compile_options(-fno-math-errno)
# Floating-point operations do not trap (fracsph enables no FP exceptions; Clang's default). With
# GCC's default -ftrapping-math a compare is an operation that may trap, so the out-of-range
# select of the pair loop cannot be if-converted and the loop is not vectorised on AVX2.
# Measured on the 2 mL puddle checkpoint (AVX2, one thread): see the commit that added it.
add_compile_options(-fno-trapping-math)
if(FRACSPH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
