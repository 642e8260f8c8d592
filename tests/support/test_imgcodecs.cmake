# The tests' cv::imread & co. (support/test_imgcodecs.hpp) for `consumer`, a test binary or the
# test support library: support/test_imgcodecs.cpp compiled into it, and the module it loads on
# first use, so the test binaries do not link libopencv_imgcodecs (~100 ms less start-up for
# each of the ~190 processes CTest starts).
function(pipescan_use_test_imgcodecs consumer)
  if(NOT TARGET pipescan_test_imgcodecs)
    add_library(pipescan_test_imgcodecs MODULE ${PROJECT_SOURCE_DIR}/tests/support/imgcodecs_module.cpp)
    target_link_libraries(pipescan_test_imgcodecs PRIVATE opencv_core opencv_imgcodecs)
    target_include_directories(pipescan_test_imgcodecs PRIVATE ${OpenCV_INCLUDE_DIRS})
  endif()
  target_sources(${consumer} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support/test_imgcodecs.cpp)
  add_dependencies(${consumer} pipescan_test_imgcodecs)
  target_link_libraries(${consumer} PRIVATE ${CMAKE_DL_LIBS})
  target_compile_definitions(${consumer} PRIVATE "PIPESCAN_TEST_IMGCODECS=\"$<TARGET_FILE:pipescan_test_imgcodecs>\"")
endfunction()
