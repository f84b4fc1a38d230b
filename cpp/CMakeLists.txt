add_library(fracsph_core STATIC
  src/case.cpp
  src/case_schema.cpp
  src/case_file.cpp
  src/checkpoint.cpp
  src/engine/boundaries.cpp
  src/engine/decomposition.cpp
  src/engine/engine.cpp
  src/engine/engine_analysis.cpp
  src/engine/engine_input_checks.cpp
  src/engine/engine_run.cpp
  src/engine/engine_setup.cpp
  src/engine/guards.cpp
  src/engine/inlets.cpp
  src/engine/integrator.cpp
  src/engine/interaction_lists.cpp
  src/engine/mass_ledger.cpp
  src/engine/output_schedule.cpp
  src/engine/sph_passes.cpp
  src/engine/watches.cpp
  src/frame_writer.cpp
  src/hdf5_file.cpp
  src/neighbors.cpp
  src/particle_store.cpp
  src/halo.cpp
  src/communicator.cpp
  src/rcb.cpp
  src/run_case.cpp
)
target_include_directories(fracsph_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(fracsph_core SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(fracsph_core PUBLIC OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json Eigen3::Eigen
                                   PRIVATE ${HDF5_C_LIBRARIES})
target_compile_definitions(fracsph_core PUBLIC FRACSPH_VERSION="${PROJECT_VERSION}" PRIVATE ${HDF5_DEFINITIONS})
target_compile_options(fracsph_core PRIVATE ${FRACSPH_WARNINGS})
if(FRACSPH_WITH_MPI)
  target_link_libraries(fracsph_core PUBLIC MPI::MPI_CXX)
  target_compile_definitions(fracsph_core PUBLIC FRACSPH_HAVE_MPI=1)
endif()

add_executable(fracsph-run app/fracsph_main.cpp)
target_link_libraries(fracsph-run PRIVATE fracsph_core CLI11::CLI11)
target_compile_options(fracsph-run PRIVATE ${FRACSPH_WARNINGS})

if(DEFINED SKBUILD_SCRIPTS_DIR)
  install(TARGETS fracsph-run RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR})
else()
  install(TARGETS fracsph-run RUNTIME DESTINATION bin)
endif()

# The pair-loop probe (probe/pair_loop_probe.cpp) of the flags the core was built with and of the
# portable ones: `fracsph bench tank` runs both side by side and says whether the chosen code is
# the faster on the machine it runs on (cmake/FracsphArch.cmake chose it on the build machine).
foreach(flavour chosen portable)
  add_executable(fracsph-probe-${flavour} probe/pair_loop_probe.cpp)
  target_include_directories(fracsph-probe-${flavour} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(fracsph-probe-${flavour} PRIVATE OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
  target_compile_options(fracsph-probe-${flavour} PRIVATE ${FRACSPH_WARNINGS})
endforeach()
# The portable probe: every compile option of the directory but the architecture's.
get_target_property(_portable_options fracsph-probe-portable COMPILE_OPTIONS)
if(FRACSPH_ARCH_FLAGS)
  list(REMOVE_ITEM _portable_options ${FRACSPH_ARCH_FLAGS})
endif()
set_property(TARGET fracsph-probe-portable PROPERTY COMPILE_OPTIONS ${_portable_options})
