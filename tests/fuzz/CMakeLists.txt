# libFuzzer targets, one per reader (docs/reliability.md), built only with -DPIPESCAN_FUZZ=ON
# (clang; libcore then carries coverage instrumentation). Every tests/fuzz/fuzz_*.cpp defines
# targets with PIPESCAN_FUZZ_TARGET(<name>, ...); all go into one executable, pipescan_fuzz (one
# link of the instrumented libcore, not one per target), and <build>/fuzz/fuzz_<name> is a
# symlink to it: the name it runs under picks the target (support.hpp).
#
# PIPESCAN_FUZZ_SMOKE=ON (`make sanitize-smoke`, part of `make test`): only the readers' targets,
# over a library of the libcore sources they need (pipescan_smoke_core), and smoke_unit_tests,
# the unit suites of those sources: a cold sanitizer build in a few minutes instead of all of
# libcore. A reader that starts to need another source fails to link here: add it to the list.
option(PIPESCAN_FUZZ_SMOKE "Build only the reader fuzz targets and their unit suites (make sanitize-smoke)" OFF)
if(PIPESCAN_FUZZ_SMOKE)
  set(smoke_core_sources
    cli/harness.cpp cli/harness_paths.cpp core/error.cpp core/log.cpp
    deploy/check.cpp deploy/deployment.cpp deploy/logs.cpp deploy/meta_calib.cpp deploy/plausibility.cpp
    deploy/poses.cpp io/atomic_file.cpp io/codecs.cpp io/csv.cpp io/plugin.cpp io/ply.cpp io/png.cpp io/read_file.cpp
    io/text_bounds.cpp io/yaml_lines.cpp io/yaml_map.cpp io/yaml_text.cpp report/banner.cpp report/summary.cpp
    rfid/gp.cpp rfid/gp_model.cpp rfid/gp_phase.cpp sim/ray_table.cpp sim/render.cpp sim/render_ir.cpp
    sim/render_noise.cpp sim/render_red.cpp sim/render_rgb.cpp sim/robot.cpp sim/scene.cpp sim/scene_surface.cpp sim/world.cpp)
  list(TRANSFORM smoke_core_sources PREPEND ${CMAKE_SOURCE_DIR}/libcore/src/)
  add_library(pipescan_smoke_core STATIC ${smoke_core_sources} ${CMAKE_BINARY_DIR}/generated/version.cpp)
  add_dependencies(pipescan_smoke_core pipescan_version pipescan_imgcodecs)
  target_include_directories(pipescan_smoke_core PUBLIC ${CMAKE_SOURCE_DIR}/libcore/include)
  target_link_libraries(pipescan_smoke_core PUBLIC
    ${OpenCV_LIBS} Eigen3::Eigen Boost::program_options Ceres::ceres OpenEXR::OpenEXR
    nlohmann_json::nlohmann_json Threads::Threads PkgConfig::LIBDEFLATE ${CMAKE_DL_LIBS})
  target_compile_definitions(pipescan_smoke_core PRIVATE
    "PIPESCAN_IMGCODECS_MODULE=\"$<TARGET_FILE:pipescan_imgcodecs>\"")
  set(fuzz_core pipescan_smoke_core)
  set(fuzz_sources fuzz_csv.cpp fuzz_yaml.cpp fuzz_ply.cpp fuzz_png.cpp fuzz_gp_model.cpp)
  list(TRANSFORM fuzz_sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)

  find_package(GTest REQUIRED)
  set(smoke_tests atomic_file bounds csv deployment gp harness logs meta_calib ply png poses sim_scene)
  set(smoke_test_sources ${CMAKE_SOURCE_DIR}/tests/support/test_support.cpp)
  foreach(t ${smoke_tests})
    list(APPEND smoke_test_sources ${CMAKE_SOURCE_DIR}/tests/unit/test_${t}.cpp)
  endforeach()
  add_executable(smoke_unit_tests ${smoke_test_sources})
  target_include_directories(smoke_unit_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
  target_link_libraries(smoke_unit_tests PRIVATE pipescan_smoke_core GTest::gtest_main PkgConfig::LIBDEFLATE)
  target_compile_definitions(smoke_unit_tests PRIVATE PIPESCAN_TEST_UNIT=
    PIPESCAN_SOURCE_DIR="${CMAKE_SOURCE_DIR}" PIPESCAN_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
    PIPESCAN_RENDER_CACHE_DIR="${CMAKE_BINARY_DIR}/tests/render-cache")
  set_target_properties(smoke_unit_tests PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
else()
  set(fuzz_core pipescan_core)
  file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
endif()
add_executable(pipescan_fuzz ${fuzz_sources} ${CMAKE_CURRENT_SOURCE_DIR}/support.cpp)
target_link_libraries(pipescan_fuzz PRIVATE ${fuzz_core})
target_link_options(pipescan_fuzz PRIVATE -fsanitize=fuzzer)
set_target_properties(pipescan_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
# Re-read the target names when a fuzz source changes.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${fuzz_sources})
set(fuzz_names "")
foreach(src ${fuzz_sources})
  file(STRINGS ${src} lines REGEX "^PIPESCAN_FUZZ_TARGET\\(")
  foreach(line ${lines})
    string(REGEX REPLACE "^PIPESCAN_FUZZ_TARGET\\(([a-z0-9_]+).*" "\\1" name "${line}")
    list(APPEND fuzz_names ${name})
    add_custom_command(TARGET pipescan_fuzz POST_BUILD
                       COMMAND ${CMAKE_COMMAND} -E create_symlink pipescan_fuzz ${CMAKE_BINARY_DIR}/fuzz/fuzz_${name})
  endforeach()
endforeach()
list(JOIN fuzz_names " " fuzz_names_text)
file(WRITE ${CMAKE_BINARY_DIR}/fuzz/targets.txt "${fuzz_names_text}\n")

# Writes the seed corpora (tests/fuzz/run.sh) from a small simulated deployment.
add_executable(fuzz_seeds ${CMAKE_CURRENT_SOURCE_DIR}/seeds.cpp)
target_link_libraries(fuzz_seeds PRIVATE ${fuzz_core} PkgConfig::LIBDEFLATE)
set_target_properties(fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
