find_package(Catch2 2 REQUIRED)
include(Catch)

# The CATCH_CONFIG_MAIN unit is slow to compile at -O3: build it once, unoptimised.
add_library(fracsph_catch_main OBJECT catch_main.cpp)
target_link_libraries(fracsph_catch_main PUBLIC Catch2::Catch2)
target_compile_options(fracsph_catch_main PRIVATE -O0)

add_executable(fracsph_tests
  test_kernel.cpp
  test_neighbors.cpp
  test_pair_terms.cpp
  test_engine.cpp
  test_case.cpp
  test_walls.cpp
  test_pair_force.cpp
  test_checkpoint.cpp
  test_run_case.cpp
  test_rcb.cpp
  test_inlets.cpp
  test_contact_line_friction.cpp
  test_particle_shifting.cpp
  $<TARGET_OBJECTS:fracsph_catch_main>)
target_link_libraries(fracsph_tests PRIVATE fracsph_core Catch2::Catch2)
target_compile_options(fracsph_tests PRIVATE ${FRACSPH_WARNINGS})
catch_discover_tests(fracsph_tests)

# The MPI tests: one executable, run by ctest at 1, 2, 3 and 4 ranks (oversubscribed on small
# machines; Open MPI refuses root without the two variables; no core binding so OpenMP works).
if(FRACSPH_WITH_MPI)
  add_executable(fracsph_mpi_tests test_mpi.cpp mpi_main.cpp)
  target_link_libraries(fracsph_mpi_tests PRIVATE fracsph_core Catch2::Catch2 MPI::MPI_CXX)
  target_compile_options(fracsph_mpi_tests PRIVATE ${FRACSPH_WARNINGS})
  foreach(ranks 1 2 3 4)
    add_test(NAME mpi_tests_on_${ranks}_ranks
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${ranks} --oversubscribe --bind-to none
                     $<TARGET_FILE:fracsph_mpi_tests>)
    set_tests_properties(mpi_tests_on_${ranks}_ranks PROPERTIES
      ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1"
      TIMEOUT 600 PROCESSORS ${ranks})
  endforeach()
endif()

# The pair-loop probes (cpp/probe/pair_loop_probe.cpp, cmake/FracsphArch.cmake) run, and exit 0
# only when every pass measured a rate and every sum is finite; the chosen flags' and the portable
# flags' sums are compared in tests/python/test_arch.py.
foreach(flavour chosen portable)
  add_test(NAME pair_loop_probe_${flavour} COMMAND fracsph-probe-${flavour} ${flavour} 0.01)
endforeach()
