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
  test_rcb.cpp
  $<TARGET_OBJECTS:fracsph_catch_main>)
target_link_libraries(fracsph_tests PRIVATE fracsph_core Catch2::Catch2)
target_compile_options(fracsph_tests PRIVATE ${FRACSPH_WARNINGS})
catch_discover_tests(fracsph_tests)
