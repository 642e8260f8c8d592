# libcore: all of pipescan's logic. Tools are thin mains over it.
# PCL/VTK are slow to compile: keep their includes in align/icp_pcl.cpp (the src/*/*_pcl.cpp glob) and map/vtk_export.cpp.
file(GLOB_RECURSE core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# io/imgcodecs_module.cpp is the imgcodecs plugin, a MODULE library of its own (below).
set(imgcodecs_module_source ${CMAKE_CURRENT_SOURCE_DIR}/src/io/imgcodecs_module.cpp)
list(REMOVE_ITEM core_sources ${imgcodecs_module_source})
# io/video_module.cpp is the video plugin (OpenCV videoio + FFmpeg), likewise its own MODULE (below).
set(video_module_source ${CMAKE_CURRENT_SOURCE_DIR}/src/io/video_module.cpp)
list(REMOVE_ITEM core_sources ${video_module_source})
# The numeric kernels (the renderer, profiling, the RFID filters and models, the PNG codec's
# per-pixel loops: sim/, profile/, rfid/, io/png*) are where the tools spend their time and
# keep the build type's -O3; the other modules (file formats, maps, reports, alignment's
# bookkeeping, the CLI) compile at -O2 in Release: 5-13 % less compile time for them, the
# tools' outputs the same (docs/benchmarks.md).
set(kernel_regex "/src/(sim/|profile/|rfid/|io/png)")
set(kernel_sources ${core_sources})
list(FILTER kernel_sources INCLUDE REGEX ${kernel_regex})
list(FILTER core_sources EXCLUDE REGEX ${kernel_regex})
# The modules a run spends next to no CPU in (calibration's bookkeeping, the CLI, deployment
# files, ingest's containers, reports, trajectories, the viewer: their heavy work is OpenCV's,
# Ceres's, cairo's or FFmpeg's) compile at -O1 in Release, the object library pipescan_cold:
# 15 % less compile time for them than at -O2 (104 -> 88 CPU-s), outputs the same.
set(cold_regex "/src/(calib|cli|core|deploy|ingest|report|traj|view)/")
set(cold_sources ${core_sources})
list(FILTER cold_sources INCLUDE REGEX ${cold_regex})
list(FILTER core_sources EXCLUDE REGEX ${cold_regex})
set(core_public_libs ${OpenCV_LIBS} Eigen3::Eigen Boost::program_options Ceres::ceres OpenEXR::OpenEXR
    nlohmann_json::nlohmann_json Threads::Threads)
# A part of libcore compiled with its own optimisation level `opt`, linked into pipescan_core.
function(pipescan_core_part target opt)
  add_library(${target} OBJECT ${ARGN})
  target_include_directories(${target} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${target} PUBLIC ${core_public_libs} PRIVATE PkgConfig::LIBDEFLATE)
  target_compile_options(${target} PRIVATE -Wall -Wextra ${opt})
endfunction()
pipescan_core_part(pipescan_kernels "" ${kernel_sources})
pipescan_core_part(pipescan_cold "$<$<CONFIG:Release>:-O1>" ${cold_sources})
add_dependencies(pipescan_cold pipescan_view_assets)

add_library(pipescan_core STATIC ${core_sources} $<TARGET_OBJECTS:pipescan_kernels> $<TARGET_OBJECTS:pipescan_cold>
            ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_dependencies(pipescan_core pipescan_version)
set_source_files_properties(${CMAKE_BINARY_DIR}/generated/version.cpp PROPERTIES GENERATED TRUE)
target_include_directories(pipescan_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pipescan_core PUBLIC ${core_public_libs})
target_compile_options(pipescan_core PRIVATE $<$<CONFIG:Release>:-O2>)
target_link_libraries(pipescan_core PRIVATE ${VTK_LIBRARIES} PkgConfig::LIBDEFLATE)
# cairo/pango's include paths on report/pdf_cairo.cpp alone: the other sources' commands (and
# their ccache entries) stay as they are.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/report/pdf_cairo.cpp PROPERTIES
  INCLUDE_DIRECTORIES "${PANGOCAIRO_INCLUDE_DIRS}" COMPILE_OPTIONS "${PANGOCAIRO_CFLAGS_OTHER}")
target_link_libraries(pipescan_core PRIVATE ${PANGOCAIRO_LINK_LIBRARIES})
target_compile_options(pipescan_core PRIVATE -Wall -Wextra)

# OpenCV's image codecs as a module that io/codecs.cpp dlopens on first use (cv::imread,
# cv::imdecode): tools that decode only plain PNGs (io::read_image) then do not load
# libopencv_imgcodecs and its ~120 libraries at start-up. Built into build/lib, where the tools
# (build/bin/../lib) look first; the build path is compiled in as the fallback (test binaries).
add_library(pipescan_imgcodecs MODULE ${imgcodecs_module_source})
target_link_libraries(pipescan_imgcodecs PRIVATE opencv_core opencv_imgcodecs)
target_include_directories(pipescan_imgcodecs PRIVATE ${OpenCV_INCLUDE_DIRS})
set_target_properties(pipescan_imgcodecs PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib PREFIX "lib"
                                                   CXX_VISIBILITY_PRESET hidden)
add_dependencies(pipescan_core pipescan_imgcodecs)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/io/codecs.cpp PROPERTIES COMPILE_DEFINITIONS
                            "PIPESCAN_IMGCODECS_MODULE=\"$<TARGET_FILE:pipescan_imgcodecs>\"")
target_link_libraries(pipescan_core PUBLIC ${CMAKE_DL_LIBS})
# Video files (io/video.cpp dlopens it): FFmpeg's libavformat/libavcodec, reading and writing
# (io/video_module.cpp says why not through OpenCV's videoio).
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavcodec libavformat libavutil libswscale)
add_library(pipescan_video MODULE ${video_module_source})
target_link_libraries(pipescan_video PRIVATE opencv_core PkgConfig::LIBAV)
target_include_directories(pipescan_video PRIVATE ${OpenCV_INCLUDE_DIRS})
set_target_properties(pipescan_video PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib PREFIX "lib"
                                               CXX_VISIBILITY_PRESET hidden)
add_dependencies(pipescan_core pipescan_video)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/io/video.cpp PROPERTIES COMPILE_DEFINITIONS
                            "PIPESCAN_VIDEO_MODULE=\"$<TARGET_FILE:pipescan_video>\"")
# PCL's include paths only on its own sources, so every other object keeps its flags (and ccache hits).
file(GLOB pcl_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*_pcl.cpp)
# (/usr/include as -I would break libstdc++'s #include_next <math.h>.)
set(pcl_include_dirs ${PCL_INCLUDE_DIRS})
list(REMOVE_ITEM pcl_include_dirs /usr/include)
set_source_files_properties(${pcl_sources} PROPERTIES INCLUDE_DIRECTORIES "${pcl_include_dirs}")
target_link_libraries(pipescan_core PRIVATE ${PCL_LIBRARIES})

# The viewer page's JavaScript and style sheet (libcore/src/view/assets), embedded into the library
# as a generated header so they stay editable source files (cmake/embed_assets.cmake).
set(view_asset_names ViewerJs ViewerCss)
set(view_asset_files ${CMAKE_CURRENT_SOURCE_DIR}/src/view/assets/viewer.js ${CMAKE_CURRENT_SOURCE_DIR}/src/view/assets/viewer.css)
set(view_assets_header ${CMAKE_BINARY_DIR}/generated/view_assets.hpp)
add_custom_command(OUTPUT ${view_assets_header}
  COMMAND ${CMAKE_COMMAND} "-DNAMES=${view_asset_names}" "-DFILES=${view_asset_files}" -DOUT=${view_assets_header}
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${view_asset_files} ${CMAKE_SOURCE_DIR}/cmake/embed_assets.cmake VERBATIM)
add_custom_target(pipescan_view_assets DEPENDS ${view_assets_header})
add_dependencies(pipescan_core pipescan_view_assets)
# The header's folder on that one source only: every other object keeps its flags (and ccache hits).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/view/view_page.cpp PROPERTIES
  OBJECT_DEPENDS ${view_assets_header} INCLUDE_DIRECTORIES ${CMAKE_BINARY_DIR}/generated)
# ingest: librosbag's headers (and the folders its headers include from) only on
# ingest/bag_ros1.cpp; sqlite3, zstd and lz4 are plain C libraries.
set(ros1_bag_source ${CMAKE_CURRENT_SOURCE_DIR}/src/ingest/bag_ros1.cpp)
set(ros1_include_dirs ${ROSBAG_INCLUDE_DIR}/pluginlib ${ROSBAG_INCLUDE_DIR}/class_loader
    ${ROSBAG_INCLUDE_DIR}/rcpputils ${ROSBAG_INCLUDE_DIR}/rcutils ${ROSBAG_INCLUDE_DIR}/ament_index_cpp)
list(REMOVE_ITEM ros1_include_dirs /usr/include)
set_source_files_properties(${ros1_bag_source} PROPERTIES INCLUDE_DIRECTORIES "${ros1_include_dirs}")
target_link_libraries(pipescan_core PRIVATE rosbag rosbag_storage roscpp_serialization rostime cpp_common
                      console_bridge boost_filesystem roslz4 bz2 PkgConfig::SQLITE3 PkgConfig::LIBZSTD PkgConfig::LIBLZ4)

# Unity build (docs/benchmarks.md, the test suite): libcore's sources compiled in batches, so
# the OpenCV/Eigen/Boost headers most of them include are parsed once a batch instead of once
# a source. The sources with their own include paths or definitions stay apart.
option(PIPESCAN_UNITY "Compile libcore and the test binaries in unity batches (faster cold builds)" ON)
if(PIPESCAN_UNITY)
  set_target_properties(pipescan_core pipescan_kernels pipescan_cold PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  # Batches hold one module's sources (at most 8, cli/ and core/ together): a tool's link takes
  # a batch's object whole, and mixed batches chained every tool to all of libcore, PCL's,
  # VTK's and ROS's libraries included (~13 ms more start-up for each of the thousands of
  # tool runs in the suite).
  foreach(list core_sources kernel_sources cold_sources)
    foreach(src ${${list}})
      if(NOT src MATCHES "/src/([a-z0-9_]+)/")
        continue()
      endif()
      set(module ${CMAKE_MATCH_1})
      if(module STREQUAL "cli")
        set(module core)
      endif()
      if(NOT DEFINED unity_count_${list}_${module})
        set(unity_count_${list}_${module} 0)
      endif()
      math(EXPR chunk "${unity_count_${list}_${module}} / 8")
      set_source_files_properties(${src} PROPERTIES UNITY_GROUP "${module}_${chunk}")
      math(EXPR unity_count_${list}_${module} "${unity_count_${list}_${module}} + 1")
    endforeach()
  endforeach()
  # GCC warns of a class using an anonymous-namespace type as if the class were in a header
  # (each source is #included into its batch): not a problem in a unity batch.
  foreach(target pipescan_core pipescan_kernels pipescan_cold)
    target_compile_options(${target} PRIVATE -Wno-subobject-linkage)
  endforeach()
  set_source_files_properties(${pcl_sources} ${ros1_bag_source} ${CMAKE_CURRENT_SOURCE_DIR}/src/report/pdf_cairo.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/io/codecs.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/io/video.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/view/view_page.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/map/vtk_export.cpp
    ${CMAKE_BINARY_DIR}/generated/version.cpp
    PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
endif()
