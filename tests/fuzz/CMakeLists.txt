# libFuzzer targets, one per reader (docs/reliability.md), built only with -DPIPESCAN_FUZZ=ON
# (clang; libcore then carries coverage instrumentation). Every tests/fuzz/fuzz_*.cpp defines
# targets with PIPESCAN_FUZZ_TARGET(<name>, ...); all go into one executable, pipescan_fuzz (one
# link of the instrumented libcore, not one per target), and <build>/fuzz/fuzz_<name> is a
# symlink to it: the name it runs under picks the target (support.hpp).
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
add_executable(pipescan_fuzz ${fuzz_sources} ${CMAKE_CURRENT_SOURCE_DIR}/support.cpp)
target_link_libraries(pipescan_fuzz PRIVATE pipescan_core)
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
target_link_libraries(fuzz_seeds PRIVATE pipescan_core PkgConfig::LIBDEFLATE)
set_target_properties(fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
