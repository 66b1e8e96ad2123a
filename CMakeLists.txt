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

# libFuzzer targets (tests/fuzz): everything built with ASan + UBSan and
# libFuzzer's coverage, which needs clang (CC=clang-14 CXX=clang++-14).
option(MURK_FUZZ "Build the libFuzzer targets in tests/fuzz (clang, ASan + UBSan)" OFF)
if(MURK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MURK_FUZZ=ON needs clang: CC=clang-14 CXX=clang++-14 (apt-get install clang-14 libclang-rt-14-dev)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(src)
add_subdirectory(tools)

if(MURK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(tests/fuzz)

option(MURK_BUILD_BENCH "Build the C++ micro-benchmarks in bench/" ON)
if(MURK_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

option(MURK_BUILD_PYTHON "Build the Python module" ON)
if(MURK_BUILD_PYTHON)
  add_subdirectory(python)
endif()
