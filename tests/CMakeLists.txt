find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per file keeps rebuilds small and lets ctest run them in parallel.
# gtest filter (patterns joined by ':') of the tests labelled slow: those
# over ~1 s on 2 busy cores (renders, photon-map brute-force checks).
set(MURK_SLOW_TESTS "Adaptive.EdgePixels*:Progressive.Furnace*:Progressive.SmallCloud*:Determinism.*:Furnace.*:IrradianceCache.*:IrradianceCacheBias.*:KernelSupport.HalfSpace*:MarchStep.PointDrawn*:MarchStep.DenseCube*:Passes.*:PhotonCaustics.*"
  ":PhotonMap.*BruteForce:PhotonMap.HugeExtent*:PhotonMediaPass.*:PhotonIntegrator.*:RadianceCache.*"
  ":RayMarcher.*:Scenes/Stability.*:SingleLightImages.*:ViewCache.*:MultiLightImages.*:LightVisibility.TwoLight*:Slab.*:StabilityTrend.*:Scenes/PhotonConsistency.*:Surfaces.*"
  ":MotionBlur.*:MotionBlurPhoton.*:EmissionBalance.*:EmissionPhotons.Slab*:EmissionPhotons.FireThroughGlass*:EmissionRender.HeterogeneousGrid*"
  ":EmissionRender.EmittingAbsorbingSlab*:EmissionDistanceRender.*:EmissionRoulette.*:EmissionEscape.LinePdf*:EmissionEscape.ImageMean*:Progressive.Deterministic*:Progressive.TimeLimit*:MediumLight.MeanIsTheSum*")
string(REPLACE ";" "" MURK_SLOW_TESTS "${MURK_SLOW_TESTS}")
file(GLOB MURK_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${MURK_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE murk_lib OpenVDB::openvdb GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MURK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MURK_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
    MURK_BUILD_TOOLS_DIR="$<TARGET_FILE_DIR:murk-vdb-read>")
  add_dependencies(${name} murk-vdb-read)
  # Tests that take more than about a second (renders, brute-force checks)
  # carry the label "slow": `ctest -LE slow` runs the rest in seconds.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${MURK_SLOW_TESTS}"
    PROPERTIES ENVIRONMENT "MURK_BIN=$<TARGET_FILE:murk>" LABELS slow)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${MURK_SLOW_TESTS}"
    PROPERTIES ENVIRONMENT "MURK_BIN=$<TARGET_FILE:murk>")
endforeach()

# The C++ tree is kept formatted to .clang-format (Debian's clang-format 14,
# installed by tools/bootstrap.sh); skipped where clang-format is absent.
find_program(MURK_CLANG_FORMAT NAMES clang-format clang-format-14)
find_program(MURK_GIT git)
if(MURK_CLANG_FORMAT AND MURK_GIT AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  add_test(NAME Lint.ClangFormat
           COMMAND bash -c "git ls-files -z '*.cpp' '*.h' | xargs -0 '${MURK_CLANG_FORMAT}' --dry-run -Werror"
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
