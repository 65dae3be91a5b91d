# The hostile peer of test_hardening and tools/soak (issue 9): publishes well-formed
# samples and RSS frames under fresh ids or floods one id. Built into build/bin beside
# the services.
add_executable(hostile_publisher hostile_publisher.cpp)
target_link_libraries(hostile_publisher PRIVATE vlp_service CLI11::CLI11)
target_compile_options(hostile_publisher PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                 -Wno-sign-conversion)
if(TARGET test_hardening)
  add_dependencies(test_hardening hostile_publisher)
  # Its latency checks (one id's flood keeps every other receiver's p99 within 2x of the
  # quiet run) compare two windows of the same run: another test on the 2 cores between
  # them decides the ratio (CI once: 1.45 ms quiet, 5.8 ms flooded beside another test;
  # alone and idle: 1.35-1.39 ms quiet, 0.74-0.88 ms flooded).
  set_tests_properties(test_hardening PROPERTIES RUN_SERIAL TRUE)
endif()
# tools/soak, shortened (domain 170): needs jq, the vlp tool and vlp-mcu-sim.
find_program(VLP_SOAK_JQ jq)
if(VLP_SOAK_JQ AND TARGET vlp AND TARGET vlp-mcu-sim)
  add_test(NAME test_soak
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_soak.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
                   ${CMAKE_CURRENT_BINARY_DIR}/test_soak)
  set_tests_properties(test_soak PROPERTIES
    ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/tools/cyclonedds-loopback.xml"
    TIMEOUT 150
    # Eight receivers, the services and the hostile peers: not alongside other stack tests.
    RUN_SERIAL TRUE)
endif()
