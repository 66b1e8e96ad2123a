# C++ micro-benchmarks. Built with the project, run by hand (not by ctest).

# nanoflann (Debian: libnanoflann-dev) is header-only; it is the kd-tree the
# photon map is measured against.
find_path(NANOFLANN_INCLUDE nanoflann.hpp)
if(NANOFLANN_INCLUDE)
  add_executable(bench_photon_map bench_photon_map.cpp)
  target_include_directories(bench_photon_map PRIVATE ${NANOFLANN_INCLUDE})
  target_link_libraries(bench_photon_map PRIVATE murk_lib OpenVDB::openvdb TBB::tbb)
else()
  message(STATUS "nanoflann.hpp not found: skipping bench_photon_map")
endif()
