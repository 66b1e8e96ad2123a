find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per file keeps rebuilds small and lets ctest run them in parallel.
file(GLOB MURK_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${MURK_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE murk_lib OpenVDB::openvdb GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MURK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MURK_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "MURK_BIN=$<TARGET_FILE:murk>")
endforeach()
