find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(_fracsph MODULE module.cpp)
target_link_libraries(_fracsph PRIVATE fracsph_core)
target_compile_options(_fracsph PRIVATE ${FRACSPH_WARNINGS})
install(TARGETS _fracsph LIBRARY DESTINATION fracsph)
