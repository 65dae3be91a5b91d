# One GoogleTest executable per tests/test_<name>.cpp. It links vlp::<name> when that
# component exists (so a test builds only what it needs), vlp::core otherwise.
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS test_sources)
  get_filename_component(exe ${src} NAME_WE)
  string(REGEX REPLACE "^test_" "" component ${exe})
  add_executable(${exe} ${src})
  if(TARGET vlp_${component})
    target_link_libraries(${exe} PRIVATE vlp::${component})
  else()
    target_link_libraries(${exe} PRIVATE vlp::core)
  endif()
  target_link_libraries(${exe} PRIVATE GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${exe} PRIVATE VLP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${exe} COMMAND ${exe})
endforeach()
# The tracker's tests walk the paths of the track study (vlp/eval.hpp).
target_link_libraries(test_tracker PRIVATE vlp::eval)

# Google Benchmark executables: tests/bench/bench_<name>.cpp. Built, not run by ctest.
# Like the tests, bench_tool_io also links the tool's readers (vlp::tool_io).
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.cpp)
foreach(src IN LISTS bench_sources)
  get_filename_component(exe ${src} NAME_WE)
  add_executable(${exe} ${src})
  target_link_libraries(${exe} PRIVATE vlp::core benchmark::benchmark benchmark::benchmark_main)
  if(exe STREQUAL "bench_tool_io")
    target_link_libraries(${exe} PRIVATE vlp::tool_io)
  endif()
endforeach()

add_subdirectory(cli)
add_subdirectory(deploy)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt AND VLP_BUILD_SERVICES)
  add_subdirectory(integration)
endif()
if(VLP_BUILD_FUZZERS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
