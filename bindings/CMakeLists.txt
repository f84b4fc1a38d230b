find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(_fracsph MODULE module.cpp)
target_link_libraries(_fracsph PRIVATE fracsph_core)
target_compile_options(_fracsph PRIVATE ${FRACSPH_WARNINGS})
install(TARGETS _fracsph LIBRARY DESTINATION fracsph)
# What the build chose (cmake/FracsphArch.cmake), read by fracsph.bench.arch: a file beside the
# module, not compiled into it, so that the module's hash (core_build) is the code's alone and
# not the probe's measured rates.
string(REPLACE ";" " " FRACSPH_ARCH_FLAGS_STRING "${FRACSPH_ARCH_FLAGS}")
configure_file(build_info.json.in ${CMAKE_CURRENT_BINARY_DIR}/build_info.json @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/build_info.json DESTINATION fracsph)
install(TARGETS fracsph-probe-chosen fracsph-probe-portable RUNTIME DESTINATION fracsph)
