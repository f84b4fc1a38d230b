# Build switches. The pip build (pyproject.toml) and the plain CMake test build use these
# same options; only FRACSPH_BUILD_PYTHON / FRACSPH_BUILD_TESTS differ between them.
option(FRACSPH_WITH_MPI "Build the MPI communicator (domain decomposition; off: one rank only)" ON)
option(FRACSPH_BUILD_PYTHON "Build the _fracsph pybind11 module" OFF)
option(FRACSPH_BUILD_TESTS "Build the Catch2 tests" OFF)
# The architecture the code is compiled for (FRACSPH_ARCH: auto, portable, x86-64-v3, native) is
# chosen in cmake/FracsphArch.cmake, after the dependencies (its probe needs OpenMP).
option(FRACSPH_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

set(FRACSPH_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
# sqrt and the other math functions need not set errno (fracsph never reads it): with errno, a
# sqrt is a possible call with a side effect and no pair loop can be vectorised. IEEE results
# are unchanged (this is not -ffast-math).
set(FRACSPH_COMMON_FLAGS -fno-math-errno)
# Floating-point operations do not trap (fracsph enables no FP exceptions; Clang's default). With
# GCC's default -ftrapping-math a compare is an operation that may trap, so the out-of-range
# select of the pair loop cannot be if-converted and the loop is not vectorised on AVX2.
# Measured on the 2 mL puddle checkpoint (AVX2, one thread): see the commit that added it.
list(APPEND FRACSPH_COMMON_FLAGS -fno-trapping-math)
# Every target's flags besides the architecture's (cmake/FracsphArch.cmake); the arch probe is
# compiled with the same list, so it times what the core runs.
add_compile_options(${FRACSPH_COMMON_FLAGS})
if(FRACSPH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
