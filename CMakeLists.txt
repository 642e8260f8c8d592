cmake_minimum_required(VERSION 3.25)
# C is declared because Debian's VTK 9.1 config (pulled in by PCL) needs MPI::MPI_C.
project(pipescan C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(PIPESCAN_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PIPESCAN_BUILD_BENCH "Build the Google Benchmark suites" ON)
# Sanitizer and fuzzing builds (docs/reliability.md), each in its own build folder with clang:
# `make test-asan` (build-asan/) and `make fuzz` / `make fuzz-smoke` (build-fuzz/).
set(PIPESCAN_SANITIZE "" CACHE STRING "sanitizers for every target, e.g. address,undefined")
option(PIPESCAN_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; libcore gets coverage instrumentation)" OFF)
if(PIPESCAN_SANITIZE)
  # UB aborts at the first report (a test cannot pass over it); frame pointers for ASan's stacks.
  add_compile_options(-fsanitize=${PIPESCAN_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${PIPESCAN_SANITIZE})
endif()
if(PIPESCAN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PIPESCAN_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Lean executables: functions nothing calls are dropped at link time (-ffunction-sections,
# --gc-sections), then every shared library nothing left refers to (--as-needed). A tool then
# loads ~50 libraries instead of ~217 and starts in ~0.03 s of CPU instead of ~0.16 s (the suite
# starts ~1 100 tool processes; nightly runs start thousands). It takes lld: GNU ld settles
# --as-needed before it collects sections, so it would keep every library. Code and results are
# the same; without lld the build links as before.
option(PIPESCAN_LEAN_LINK "Link with lld, dropping unused sections and libraries" ON)
if(PIPESCAN_LEAN_LINK AND NOT PIPESCAN_SANITIZE AND NOT PIPESCAN_FUZZ)
  include(CheckLinkerFlag)
  check_linker_flag(CXX "-fuse-ld=lld" PIPESCAN_HAVE_LLD)
  if(PIPESCAN_HAVE_LLD)
    add_compile_options(-ffunction-sections -fdata-sections)
    add_link_options(-fuse-ld=lld LINKER:--gc-sections LINKER:--as-needed)
  endif()
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d video)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(Ceres REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# libdeflate for the frame loops' PNG decoding (io/png.hpp: inflate was most of triangulate's CPU).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
# cairo + pango for report --pdf; their headers stay in libcore/src/report/pdf_cairo.cpp.
pkg_check_modules(PANGOCAIRO REQUIRED IMPORTED_TARGET pangocairo cairo-pdf)
# VTK for the heat map's pipe.vtk (ParaView); its headers stay in libcore/src/map/vtk_export.cpp.
find_package(VTK REQUIRED COMPONENTS CommonCore CommonDataModel IOLegacy)
# PCL for align-scans' ICP; its headers stay in libcore/src/align/icp_pcl.cpp (src/*/*_pcl.cpp).
find_package(PCL 1.12 REQUIRED COMPONENTS common kdtree search registration)
# ingest's containers: ROS 1 bags through Debian's librosbag (headers only in
# libcore/src/ingest/bag_ros1.cpp), .db3 through sqlite3, MCAP chunks through zstd and lz4.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LIBLZ4 REQUIRED IMPORTED_TARGET liblz4)
find_library(ROSBAG_LIBRARY rosbag REQUIRED)
find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)

# git describe, baked in at build time (not configure time) so --version is never stale.
add_custom_target(pipescan_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/version.cpp
          -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/version.cpp
  COMMENT "Stamping version")

add_subdirectory(libcore)

# Every folder under tools/ is one executable of the same name.
file(GLOB tool_dirs RELATIVE ${CMAKE_SOURCE_DIR}/tools ${CMAKE_SOURCE_DIR}/tools/*)
# The mains share one precompiled header: the CLI harness's Boost.ProgramOptions and
# nlohmann/json, which every main includes and which cost most of its compile time. It is built
# by an object library of its own, so no tool waits for another to be built and linked.
add_library(pipescan_tool_pch OBJECT cmake/pch_host.cpp)
target_link_libraries(pipescan_tool_pch PRIVATE pipescan_core)
target_precompile_headers(pipescan_tool_pch PRIVATE <boost/program_options.hpp> <nlohmann/json.hpp>
  <functional> <sstream> <string> <vector>)
foreach(tool ${tool_dirs})
  if(EXISTS ${CMAKE_SOURCE_DIR}/tools/${tool}/main.cpp)
    add_executable(${tool} tools/${tool}/main.cpp)
    target_link_libraries(${tool} PRIVATE pipescan_core)
    target_precompile_headers(${tool} REUSE_FROM pipescan_tool_pch)
    set_target_properties(${tool} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  endif()
endforeach()

if(PIPESCAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(PIPESCAN_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
