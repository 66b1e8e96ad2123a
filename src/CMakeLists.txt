# One library; the folders inside it are the architecture (see docs/architecture.md).
file(GLOB_RECURSE MURK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(murk_lib STATIC ${MURK_SOURCES})
target_include_directories(murk_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(murk_lib PUBLIC MURK_VERSION="${PROJECT_VERSION}")
target_link_libraries(murk_lib
  PUBLIC TBB::tbb Threads::Threads
  PRIVATE OpenVDB::openvdb embree PkgConfig::OIIO nlohmann_json::nlohmann_json)
