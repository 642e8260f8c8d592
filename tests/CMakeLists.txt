# Unit tests: every tests/unit/test_*.cpp goes into one GoogleTest binary, so adding a test
# file needs no CMake edit. End-to-end suites (tests/e2e/test_*.cpp) carry the label `slow`
# so CI can select them: ctest -L slow / ctest -LE slow.
find_package(GTest REQUIRED)
include(GoogleTest)

set(PIPESCAN_TEST_DATA ${CMAKE_SOURCE_DIR}/tests/data)

file(GLOB unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
add_executable(unit_tests ${unit_sources} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
target_include_directories(unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
# libdeflate: test_png.cpp makes hand-filtered PNGs with it.
target_link_libraries(unit_tests PRIVATE pipescan_core GTest::gtest_main PkgConfig::LIBDEFLATE)
target_compile_definitions(unit_tests PRIVATE
  PIPESCAN_SOURCE_DIR="${CMAKE_SOURCE_DIR}" PIPESCAN_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# Tool-level tests (run the built executables; quick): label `cli`.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.cpp)
if(cli_sources)
  add_executable(cli_tests ${cli_sources} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(cli_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(cli_tests PRIVATE pipescan_core GTest::gtest_main)
  target_compile_definitions(cli_tests PRIVATE
    PIPESCAN_SOURCE_DIR="${CMAKE_SOURCE_DIR}" PIPESCAN_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  foreach(tool ${tool_dirs})
    if(TARGET ${tool})
      add_dependencies(cli_tests ${tool})
    endif()
  endforeach()
  gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS cli)
endif()

file(GLOB e2e_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_*.cpp)
if(e2e_sources)
  add_executable(e2e_tests ${e2e_sources} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(e2e_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(e2e_tests PRIVATE pipescan_core GTest::gtest_main)
  target_compile_definitions(e2e_tests PRIVATE
    PIPESCAN_SOURCE_DIR="${CMAKE_SOURCE_DIR}" PIPESCAN_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  # The tools must be built before the end-to-end tests run them.
  foreach(tool ${tool_dirs})
    if(TARGET ${tool})
      add_dependencies(e2e_tests ${tool})
    endif()
  endforeach()
  gtest_discover_tests(e2e_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS slow TIMEOUT 1200)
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
      "HeatmapTool.ExrReadsBackAndPassesExrheader:HeatmapTool.VtkReadsBackInPythonVtk:HeatmapTool.MeshLabOpensMeshAndCloud:ReportCli.ChromiumScreenshot:AlignCli.ReportIsSelfContainedEscapedAndRenders:GptrainCli.MatchesScikitLearn")
  set_tests_properties(SuiteWithoutPeers.CliTestsSkip PROPERTIES LABELS cli)
endif()

if(PIPESCAN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
