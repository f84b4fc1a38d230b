cmake_minimum_required(VERSION 3.18)
project(fracsph VERSION 0.1.0 LANGUAGES C CXX)
# C is enabled because FindHDF5 needs it (its checks compile C).

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FracsphOptions)
include(FracsphDependencies)
include(FracsphArch)

add_subdirectory(cpp)

if(FRACSPH_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()

if(FRACSPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
