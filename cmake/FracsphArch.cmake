# Which code the core is compiled for: FRACSPH_ARCH = auto (default), portable, x86-64-v3 or native.
#
# One set of flags is not the fastest everywhere: on one AVX-512 machine the -march=native build ran
# the tank 2.2 times slower than the portable build and 2.7 times slower than an x86-64-v3 (AVX2 +
# FMA) build, on another AVX-512 machine native was 2.3 times faster than portable (issue 23). So
# "auto" measures: it compiles the pair-loop probe (cpp/probe/pair_loop_probe.cpp: the engine's
# own pair driver and evaluators on a cohesive cube, one thread) once per candidate flag set, runs
# them interleaved PROBE_ROUNDS times, keeps each one's best rate (a busy machine only slows a
# run), and builds with the fastest. A more specific flag set must beat a more portable one by
# PROBE_MARGIN_PERCENT to be chosen: a tie goes to the code that runs on more machines.
#
# The measured choice is kept in the build folder's cache (FRACSPH_ARCH_AUTO_*), keyed on the
# compiler: a second configure of the same folder (pip install . keeps build/<wheel tag>) builds
# the same code, not a new draw of a noisy measurement; -DFRACSPH_ARCH_REPROBE=ON measures again.
# Flags given in CMAKE_CXX_FLAGS or CXXFLAGS reach every target, the probes included: a -march
# there is not the portable build's.
#
# Sets: FRACSPH_ARCH_NAME (the flag set used), FRACSPH_ARCH_FLAGS (its compiler flags),
# FRACSPH_ARCH_PROBE (what the probe measured, "name=pairs/s ..." or why it did not run), and
# the global compile options. bindings/CMakeLists.txt writes all three into build_info.json
# beside the module (fracsph.bench.arch.build_info()), and the probes of the chosen and the
# portable flags are installed there for `fracsph bench tank`.
set(FRACSPH_ARCH "auto" CACHE STRING "auto (the fastest on this machine's pair-loop probe), portable, x86-64-v3 or native")
set_property(CACHE FRACSPH_ARCH PROPERTY STRINGS auto portable x86-64-v3 native)
option(FRACSPH_ARCH_REPROBE "Measure the auto choice again instead of keeping the cached one" OFF)
# The switch of earlier versions, then forgotten (FRACSPH_ARCH holds the choice from here on): OFF
# asked for a portable build and still does where FRACSPH_ARCH is left at auto. ON was its default,
# so every older build folder's cache holds it: it asks for nothing, and auto measures.
if(DEFINED FRACSPH_NATIVE)
  if(NOT FRACSPH_NATIVE AND FRACSPH_ARCH STREQUAL "auto")
    set(FRACSPH_ARCH portable CACHE STRING "auto (the fastest on this machine's pair-loop probe), portable, x86-64-v3 or native" FORCE)
    message(WARNING "fracsph: FRACSPH_NATIVE=OFF is now FRACSPH_ARCH=portable (auto, portable, x86-64-v3, native)")
  endif()
  unset(FRACSPH_NATIVE CACHE)
endif()

# The probe is compiled as the core is: the Release flags and every target's own
# (FRACSPH_COMMON_FLAGS, cmake/FracsphOptions.cmake).
set(FRACSPH_PROBE_COMMON_FLAGS -O3 -DNDEBUG ${FRACSPH_COMMON_FLAGS})
set(FRACSPH_ARCH_CANDIDATES portable x86-64-v3 native)
set(_flags_portable "")
set(_flags_x86-64-v3 -march=x86-64-v3)
set(_flags_native -march=native)
set(PROBE_ROUNDS 3)
set(PROBE_MARGIN_PERCENT 3)

if(NOT FRACSPH_ARCH IN_LIST FRACSPH_ARCH_CANDIDATES AND NOT FRACSPH_ARCH STREQUAL "auto")
  message(FATAL_ERROR "FRACSPH_ARCH = '${FRACSPH_ARCH}': allowed auto, portable, x86-64-v3, native")
endif()

set(FRACSPH_ARCH_PROBE "not run (FRACSPH_ARCH = ${FRACSPH_ARCH})")
set(_auto_key "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_CXX_COMPILER}")
if(FRACSPH_ARCH STREQUAL "auto" AND NOT FRACSPH_ARCH_REPROBE AND DEFINED FRACSPH_ARCH_AUTO_NAME
   AND FRACSPH_ARCH_AUTO_KEY STREQUAL _auto_key)
  set(FRACSPH_ARCH_NAME ${FRACSPH_ARCH_AUTO_NAME})
  set(FRACSPH_ARCH_PROBE "${FRACSPH_ARCH_AUTO_PROBE} [kept from an earlier configure]")
elseif(FRACSPH_ARCH STREQUAL "auto")
  if(CMAKE_CROSSCOMPILING)
    set(FRACSPH_ARCH_NAME portable)
    set(FRACSPH_ARCH_PROBE "not run (cross-compiling)")
  else()
    set(_built "")
    foreach(name IN LISTS FRACSPH_ARCH_CANDIDATES)
      set(_exe ${CMAKE_BINARY_DIR}/arch-probe/pair_loop_probe_${name})
      try_compile(_ok ${CMAKE_BINARY_DIR}/arch-probe/build-${name}
                  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cpp/probe/pair_loop_probe.cpp
                  CMAKE_FLAGS "-DINCLUDE_DIRECTORIES=${CMAKE_CURRENT_SOURCE_DIR}/cpp/include"
                  COMPILE_DEFINITIONS ${FRACSPH_PROBE_COMMON_FLAGS} ${_flags_${name}}
                  LINK_LIBRARIES OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json
                  CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                  OUTPUT_VARIABLE _log COPY_FILE ${_exe})
      if(_ok)
        list(APPEND _built ${name})
        set(_best_${name} 0)
        set(_failed_${name} FALSE)
      else()
        file(WRITE ${CMAKE_BINARY_DIR}/arch-probe/${name}.log "${_log}")
        message(STATUS "fracsph: the ${name} probe does not compile here (${_flags_${name}}): not a candidate "
                       "(${CMAKE_BINARY_DIR}/arch-probe/${name}.log)")
      endif()
    endforeach()
    foreach(round RANGE 1 ${PROBE_ROUNDS})
      foreach(name IN LISTS _built)
        execute_process(COMMAND ${CMAKE_BINARY_DIR}/arch-probe/pair_loop_probe_${name} ${name} 0.15
                        RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_QUIET TIMEOUT 60)
        if(_rc EQUAL 0 AND _out MATCHES "step=([0-9]+)")
          set(_rate_int ${CMAKE_MATCH_1})     # whole pairs/s: CMake compares integers
        else()
          # An instruction this CPU lacks (SIGILL), a crash or a timeout, in any round: not a
          # candidate.
          set(_failed_${name} TRUE)
          set(_rate_int 0)
        endif()
        if(_rate_int GREATER _best_${name})
          set(_best_${name} ${_rate_int})
        endif()
      endforeach()
    endforeach()
    set(FRACSPH_ARCH_NAME portable)
    set(_chosen_rate -1)
    set(FRACSPH_ARCH_PROBE "")
    foreach(name IN LISTS _built)
      if(_failed_${name})
        string(APPEND FRACSPH_ARCH_PROBE "${name}=failed ")
        continue()
      endif()
      string(APPEND FRACSPH_ARCH_PROBE "${name}=${_best_${name}} ")
      # Candidates run from the most portable: a later one must beat the chosen by the margin.
      if(_chosen_rate LESS 0)
        set(FRACSPH_ARCH_NAME ${name})
        set(_chosen_rate ${_best_${name}})
      else()
        math(EXPR _bar "${_chosen_rate} * (100 + ${PROBE_MARGIN_PERCENT}) / 100")
        if(_best_${name} GREATER _bar)
          set(FRACSPH_ARCH_NAME ${name})
          set(_chosen_rate ${_best_${name}})
        endif()
      endif()
    endforeach()
    string(STRIP "${FRACSPH_ARCH_PROBE}" FRACSPH_ARCH_PROBE)
    if(_chosen_rate LESS 0)
      set(FRACSPH_ARCH_PROBE "no candidate compiled and ran (${FRACSPH_ARCH_PROBE}): portable, unmeasured")
    else()
      string(APPEND FRACSPH_ARCH_PROBE " (pair-loop probe, best of ${PROBE_ROUNDS}, pair evaluations/s)")
    endif()
  endif()
  set(FRACSPH_ARCH_AUTO_NAME ${FRACSPH_ARCH_NAME} CACHE INTERNAL "the auto choice of FRACSPH_ARCH")
  set(FRACSPH_ARCH_AUTO_PROBE "${FRACSPH_ARCH_PROBE}" CACHE INTERNAL "what the auto choice measured")
  set(FRACSPH_ARCH_AUTO_KEY "${_auto_key}" CACHE INTERNAL "the compiler the auto choice was made with")
  set(FRACSPH_ARCH_REPROBE OFF CACHE BOOL "Measure the auto choice again instead of keeping the cached one" FORCE)
else()
  set(FRACSPH_ARCH_NAME ${FRACSPH_ARCH})
endif()
set(FRACSPH_ARCH_FLAGS ${_flags_${FRACSPH_ARCH_NAME}})
message(STATUS "fracsph: compiling for '${FRACSPH_ARCH_NAME}' (${FRACSPH_ARCH_FLAGS}); probe: ${FRACSPH_ARCH_PROBE}")
if(FRACSPH_ARCH_FLAGS)
  add_compile_options(${FRACSPH_ARCH_FLAGS})
endif()
