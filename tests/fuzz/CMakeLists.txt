# Fuzz targets (issue 14). With MURK_FUZZ=ON (clang 14 + libclang-rt-14-dev:
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DMURK_FUZZ=ON
# ) each is a libFuzzer binary built with ASan + UBSan, like the library.
# On every build, replay_<target> runs the seed corpus and every crashing
# input kept in regressions/<target> through the same code (CTest FuzzReplay.*).
set(MURK_FUZZ_TARGETS scene obj vdb exr)
if(MURK_FUZZ)
  # TBB's concurrent_hash_map (OpenVDB's accessor registry, in every Tree
  # destructor) casts a marker pointer (0x3) to a node: UBSan's alignment
  # check stops the first input. Not murk's code, but in the headers of every
  # source that uses OpenVDB, so the check is off in those (as in
  # tools/fuzz_build.sh for the vdb target); and OpenVDB's templates are
  # left out of coverage tracing (vdb_coverage_ignore.txt).
  file(GLOB_RECURSE murk_fuzz_sources ${PROJECT_SOURCE_DIR}/src/*.cpp ${PROJECT_SOURCE_DIR}/tests/*.cpp)
  foreach(f ${murk_fuzz_sources})
    file(READ ${f} text)
    string(FIND "${text}" "openvdb" at)
    if(NOT at EQUAL -1)
      get_filename_component(dir ${f} DIRECTORY)
      string(FIND "${dir}" "${PROJECT_SOURCE_DIR}/src" in_src)
      if(in_src EQUAL 0)
        set(scope ${PROJECT_SOURCE_DIR}/src)
      elseif(dir STREQUAL CMAKE_CURRENT_SOURCE_DIR)
        set(scope ${CMAKE_CURRENT_SOURCE_DIR})
      elseif(MURK_BUILD_TESTS)
        set(scope ${PROJECT_SOURCE_DIR}/tests)
      else()
        continue()
      endif()
      set_property(SOURCE ${f} DIRECTORY ${scope} APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=alignment
                   -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/vdb_coverage_ignore.txt)
    endif()
  endforeach()
endif()
foreach(t ${MURK_FUZZ_TARGETS})
  if(MURK_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE murk_lib OpenVDB::openvdb)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_compile_definitions(fuzz_${t} PRIVATE MURK_FUZZING_BUILD)
  endif()
  add_executable(replay_${t} fuzz_${t}.cpp replay_main.cpp)
  target_link_libraries(replay_${t} PRIVATE murk_lib OpenVDB::openvdb)
  if(MURK_BUILD_TESTS)
    add_test(NAME FuzzReplay.${t}
             COMMAND replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(FuzzReplay.${t} PROPERTIES TIMEOUT 120)
  endif()
endforeach()
