# libcore: all of pipescan's logic. Tools are thin mains over it.
# PCL/VTK are slow to compile: keep their includes in align/icp_pcl.cpp (the src/*/*_pcl.cpp glob) and map/vtk_export.cpp.
file(GLOB_RECURSE core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# io/imgcodecs_module.cpp is the imgcodecs plugin, a MODULE library of its own (below).
set(imgcodecs_module_source ${CMAKE_CURRENT_SOURCE_DIR}/src/io/imgcodecs_module.cpp)
list(REMOVE_ITEM core_sources ${imgcodecs_module_source})
add_library(pipescan_core STATIC ${core_sources} ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_dependencies(pipescan_core pipescan_version)
set_source_files_properties(${CMAKE_BINARY_DIR}/generated/version.cpp PROPERTIES GENERATED TRUE)
target_include_directories(pipescan_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pipescan_core PUBLIC
  ${OpenCV_LIBS} Eigen3::Eigen Boost::program_options Ceres::ceres OpenEXR::OpenEXR
  nlohmann_json::nlohmann_json Threads::Threads)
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
# PCL's include paths only on its own sources, so every other object keeps its flags (and ccache hits).
file(GLOB pcl_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*_pcl.cpp)
# (/usr/include as -I would break libstdc++'s #include_next <math.h>.)
set(pcl_include_dirs ${PCL_INCLUDE_DIRS})
list(REMOVE_ITEM pcl_include_dirs /usr/include)
set_source_files_properties(${pcl_sources} PROPERTIES INCLUDE_DIRECTORIES "${pcl_include_dirs}")
target_link_libraries(pipescan_core PRIVATE ${PCL_LIBRARIES})
