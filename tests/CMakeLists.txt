# Unit tests: every tests/unit/test_*.cpp goes into one GoogleTest binary, so adding a test
# file needs no CMake edit. End-to-end suites (tests/e2e/test_*.cpp) carry the label `slow`
# so CI can select them: ctest -L slow / ctest -LE slow.
find_package(GTest REQUIRED)
include(GoogleTest)

set(PIPESCAN_TEST_DATA ${CMAKE_SOURCE_DIR}/tests/data)

# The unit and cli binaries run under CTest one process per suite (Suite.* and its
# instantiations */Suite.*): a test binary takes ~0.2 s of CPU to start (its ~180 shared
# libraries), which one process per test paid ~450 times. The suites come from a scan of the
# sources for lines starting TEST(Suite, / TEST_F(Suite, / TEST_P(Suite, (a source edit
# re-runs the scan), and the test <Label>Suites.AllRegistered fails when the binary holds a
# suite the scan missed. `ctest -R Suite` runs one suite; `<binary> --gtest_filter=...` one test.
function(pipescan_add_suites target label sources)
  set(suites "")
  foreach(src ${sources})
    file(STRINGS ${src} lines REGEX "^(TEST|TEST_F|TEST_P)\\([A-Za-z0-9_]+,")
    foreach(line ${lines})
      string(REGEX REPLACE "^(TEST|TEST_F|TEST_P)\\(([A-Za-z0-9_]+),.*" "\\2" suite "${line}")
      list(APPEND suites ${suite})
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES suites)
  list(SORT suites)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${sources})
  foreach(suite ${suites})
    add_test(NAME ${suite} COMMAND ${target} --gtest_filter=${suite}.*:*/${suite}.*)
    set_tests_properties(${suite} PROPERTIES LABELS ${label})
  endforeach()
  string(SUBSTRING ${label} 0 1 first)
  string(TOUPPER ${first} first)
  string(SUBSTRING ${label} 1 -1 rest)
  add_test(NAME ${first}${rest}Suites.AllRegistered
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/support/check_suites.sh $<TARGET_FILE:${target}> ${suites})
  set_tests_properties(${first}${rest}Suites.AllRegistered PROPERTIES LABELS ${label})
endfunction()

# tests/support, compiled once for the three binaries. The render cache (cached_simulation)
# lives in the build tree: a fresh build renders afresh, `make clean` removes it.
add_library(pipescan_test_support STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
target_include_directories(pipescan_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(pipescan_test_support PUBLIC pipescan_core GTest::gtest_main)
# -Og for the test code (libcore and the tools keep the build type's -O3): the test binaries'
# code is assertions, fixtures and tool invocations, and compiles 15-26 % faster at -Og than
# at -O1 (itself ~25 % faster than -O3); their heavy work runs in libcore and the tools.
target_compile_options(pipescan_test_support PUBLIC -Og)
target_compile_definitions(pipescan_test_support PUBLIC
  PIPESCAN_SOURCE_DIR="${CMAKE_SOURCE_DIR}" PIPESCAN_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  PIPESCAN_RENDER_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}/render-cache")

# One precompiled header for the three test binaries: the headers most test sources include
# (GoogleTest, nlohmann/json, OpenCV core, Eigen, the standard library), parsed once instead of
# once per source. Declarations only, so a test's meaning does not change.
set(pipescan_test_pch <gtest/gtest.h> <nlohmann/json.hpp> <opencv2/core.hpp> <opencv2/imgproc.hpp>
  <Eigen/Core> <Eigen/Geometry> <algorithm> <cmath> <cstdio> <filesystem> <fstream> <functional>
  <map> <random> <regex> <sstream> <string> <vector>)
# Built by an object library of its own, so cli_tests and e2e_tests need not wait for unit_tests.
add_library(pipescan_test_pch OBJECT ${CMAKE_SOURCE_DIR}/cmake/pch_host.cpp)
target_link_libraries(pipescan_test_pch PRIVATE pipescan_test_support)
target_precompile_headers(pipescan_test_pch PRIVATE ${pipescan_test_pch})

# The test binaries compile in unity batches (with PIPESCAN_UNITY, as libcore): the sources
# share GoogleTest's, json's and the standard library's template instantiations, which are most
# of a test source's compile time. Each source keeps its own names in
# `namespace { namespace PIPESCAN_TEST_UNIT {` (a per-source identifier in a batch, empty
# otherwise), so helpers of the same name in two sources do not clash.
function(pipescan_test_batches target)
  if(PIPESCAN_UNITY)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8
      UNITY_BUILD_UNIQUE_ID PIPESCAN_TEST_UNIT)
  else()
    target_compile_definitions(${target} PRIVATE PIPESCAN_TEST_UNIT=)
  endif()
endfunction()

file(GLOB unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
add_executable(unit_tests ${unit_sources})
pipescan_test_batches(unit_tests)
target_precompile_headers(unit_tests REUSE_FROM pipescan_test_pch)
# libdeflate: test_png.cpp makes hand-filtered PNGs with it.
target_link_libraries(unit_tests PRIVATE pipescan_test_support PkgConfig::LIBDEFLATE)
pipescan_add_suites(unit_tests unit "${unit_sources}")

# Tool-level tests (run the built executables; quick): label `cli`.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.cpp)
if(cli_sources)
  add_executable(cli_tests ${cli_sources})
  pipescan_test_batches(cli_tests)
  target_link_libraries(cli_tests PRIVATE pipescan_test_support)
  target_precompile_headers(cli_tests REUSE_FROM pipescan_test_pch)
  foreach(tool ${tool_dirs})
    if(TARGET ${tool})
      add_dependencies(cli_tests ${tool})
    endif()
  endforeach()
  pipescan_add_suites(cli_tests cli "${cli_sources}")
endif()

file(GLOB e2e_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_*.cpp)
if(e2e_sources)
  add_executable(e2e_tests ${e2e_sources})
  pipescan_test_batches(e2e_tests)
  target_link_libraries(e2e_tests PRIVATE pipescan_test_support)
  target_precompile_headers(e2e_tests REUSE_FROM pipescan_test_pch)
  # The tools must be built before the end-to-end tests run them.
  foreach(tool ${tool_dirs})
    if(TARGET ${tool})
      add_dependencies(e2e_tests ${tool})
    endif()
  endforeach()
  gtest_discover_tests(e2e_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS slow TIMEOUT 1200)
endif()

# Long tests first under ctest -j (COST; after the discovered tests' lists in CTestTestfile.cmake).
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/schedule.cmake)

# The code base: no source over 1000 lines (tests/support/check_sizes.sh).
add_test(NAME CodeBase.SourcesAtMost1000Lines
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/support/check_sizes.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(CodeBase.SourcesAtMost1000Lines PROPERTIES LABELS cli)

# The build: executables load only the heavy libraries they use (tests/support/check_needed.sh),
# where the lean link (lld, --as-needed) is on.
if(PIPESCAN_LEAN_LINK AND PIPESCAN_HAVE_LLD AND NOT PIPESCAN_SANITIZE AND NOT PIPESCAN_FUZZ)
  set(pipescan_executables "")
  foreach(tool ${tool_dirs})
    if(TARGET ${tool})
      list(APPEND pipescan_executables $<TARGET_FILE:${tool}>)
    endif()
  endforeach()
  foreach(t unit_tests cli_tests e2e_tests)
    if(TARGET ${t})
      list(APPEND pipescan_executables $<TARGET_FILE:${t}>)
    endif()
  endforeach()
  set(check_needed ${CMAKE_CURRENT_SOURCE_DIR}/support/check_needed.sh)
  add_test(NAME CodeBase.ImageCodecsLoadedOnlyByTheViewer
    COMMAND ${check_needed} libopencv_imgcodecs viewer ${pipescan_executables})
  add_test(NAME CodeBase.RosLibrariesLoadedOnlyByIngest
    COMMAND ${check_needed} "librosbag|libroscpp" ingest,unit_tests ${pipescan_executables})
  add_test(NAME CodeBase.VtkLoadedByNoTool COMMAND ${check_needed} libvtk unit_tests ${pipescan_executables})
  set_tests_properties(CodeBase.ImageCodecsLoadedOnlyByTheViewer CodeBase.RosLibrariesLoadedOnlyByIngest
    CodeBase.VtkLoadedByNoTool PROPERTIES LABELS cli)
endif()

# The suite itself: with no peer tool on PATH, the tests that use one must all skip and pass
# (tests/support/without_peers.sh). The filters list every test that calls
# PIPESCAN_SKIP_UNLESS_ON_PATH (or a macro over it).
add_test(NAME SuiteWithoutPeers.UnitTestsSkip
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/support/without_peers.sh $<TARGET_FILE:unit_tests> "PlyPeers.*")
set_tests_properties(SuiteWithoutPeers.UnitTestsSkip PROPERTIES LABELS cli)
if(TARGET cli_tests)
  add_test(NAME SuiteWithoutPeers.CliTestsSkip
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/support/without_peers.sh $<TARGET_FILE:cli_tests>
      "HeatmapTool.ExrReadsBackAndPassesExrheader:HeatmapTool.VtkReadsBackInPythonVtk:HeatmapTool.MeshLabOpensMeshAndCloud:ReportCli.ChromiumScreenshot:AlignCli.ReportIsSelfContainedEscapedAndRenders:GptrainCli.MatchesScikitLearn:ViewerCli.PrePostPageInChromium:IngestCli.Ros1BagRoundTripGivesTheSameDeployment:IngestCli.McapRoundTripWithZstdLz4AndCompressedImages:IngestCli.Db3RoundTripWithBuiltInDefinitionsAndAReaderCsvExport:IngestCli.BadInputIsRefusedWithoutPublishing")
  set_tests_properties(SuiteWithoutPeers.CliTestsSkip PROPERTIES LABELS cli)
endif()

if(PIPESCAN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
