# The tool's file readers (RSS CSV, maps, NOISE.json) are a library with a public header,
# vlp/io.hpp, so that tests/test_tool_io.cpp can test them directly.
add_library(vlp_tool_io STATIC vlp/io.cpp)
add_library(vlp::tool_io ALIAS vlp_tool_io)
target_sources(vlp_tool_io PUBLIC FILE_SET HEADERS BASE_DIRS vlp FILES vlp/io.hpp)
target_link_libraries(vlp_tool_io PUBLIC vlp::map PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(vlp_tool_io PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
# `vlp monitor`'s table (rows, marks, printable ids): a header of its own for
# tests/test_monitor_view.cpp.
add_library(vlp_monitor_view INTERFACE)
add_library(vlp::monitor_view ALIAS vlp_monitor_view)
target_sources(vlp_monitor_view INTERFACE FILE_SET HEADERS BASE_DIRS vlp FILES vlp/monitor_view.hpp)
# Its bounded quantiles (latency and error percentiles): tests/test_quantile_sketch.cpp.
add_library(vlp_quantile_sketch INTERFACE)
add_library(vlp::quantile_sketch ALIAS vlp_quantile_sketch)
target_sources(vlp_quantile_sketch INTERFACE FILE_SET HEADERS BASE_DIRS vlp FILES vlp/quantile_sketch.hpp)
# MCAP files (vlp record / vlp replay), no DDS.
add_subdirectory(mcap)

# The `vlp` command line tool: one file per subcommand in tools/vlp/cmd_*.cpp, each
# registering itself (see tools/vlp/command.hpp).
# `vlp echo`, `monitor`, `record` and `replay` speak DDS: they are built only with the
# services (vlp_service, see services/).
file(GLOB vlp_tool_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vlp/*.cpp)
list(FILTER vlp_tool_sources EXCLUDE REGEX "/io\\.cpp$")
list(FILTER vlp_tool_sources EXCLUDE REGEX "/cdr_sample\\.cpp$")  # vlp_cdr_sample below
if(NOT TARGET vlp_service)
  list(FILTER vlp_tool_sources EXCLUDE REGEX "/(cmd_(echo|monitor|record|replay)|sample_json|recorded_topics|interrupts)\\.cpp$")
endif()
add_executable(vlp ${vlp_tool_sources})
target_link_libraries(vlp PRIVATE vlp_tool_io vlp::core vlp_version CLI11::CLI11 nlohmann_json::nlohmann_json
                                  spdlog::spdlog)
vlp_install_program(vlp)
# `vlp plot` draws with tools/vlp/vlp-plot.py (matplotlib), found in share/vlp beside bin/.
configure_file(vlp/vlp-plot.py ${PROJECT_BINARY_DIR}/share/vlp/vlp-plot.py COPYONLY)
install(FILES vlp/vlp-plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/vlp COMPONENT runtime)
if(TARGET vlp_service)
  # Decoding recorded CDR (vlp replay); a library of its own for test_cdr_sample.
  add_library(vlp_cdr_sample STATIC vlp/cdr_sample.cpp)
  target_include_directories(vlp_cdr_sample PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/vlp)
  target_link_libraries(vlp_cdr_sample PUBLIC vlp_service)  # for Cyclone DDS
  target_compile_options(vlp_cdr_sample PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                -Wno-sign-conversion)
  target_link_libraries(vlp PRIVATE vlp_service vlp_mcap vlp_cdr_sample)
  # vlp record embeds idl/vlp.idl in its MCAP files as the schema of every topic.
  file(READ ${PROJECT_SOURCE_DIR}/idl/vlp.idl VLP_IDL_TEXT)
  configure_file(vlp/idl_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp @ONLY)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/idl/vlp.idl)
  target_sources(vlp PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp)
  target_include_directories(vlp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vlp)
endif()
target_compile_options(vlp PRIVATE -Wall -Wextra)

# The simulated receiver MCU (tools/mcu-sim): publishes truth over DDS.
if(TARGET vlp_service)
  add_subdirectory(mcu-sim)
endif()
