cmake_minimum_required(VERSION 3.20)
project(murk VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

option(MURK_BUILD_TESTS "Build the GoogleTest suite" ON)

# Debian 12 ships FindOpenVDB.cmake as a module, not a config file.
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# Debian 12's OpenImageIO CMake config names a missing opencv include dir.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# CI builds (.ci/run) turn warnings into errors; a user's build does not.
option(MURK_WERROR "Treat compiler warnings as errors" OFF)
if(MURK_WERROR)
  add_compile_options(-Werror)
endif()

add_subdirectory(src)
add_subdirectory(tools)

if(MURK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

option(MURK_BUILD_BENCH "Build the C++ micro-benchmarks in bench/" ON)
if(MURK_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

option(MURK_BUILD_PYTHON "Build the Python module" ON)
if(MURK_BUILD_PYTHON)
  add_subdirectory(python)
endif()
