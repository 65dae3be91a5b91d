# End-to-end checks of the `vlp` subcommands: one shell script per command.
add_test(NAME cli_allan COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_allan_cli.sh $<TARGET_FILE:vlp>
         ${PROJECT_SOURCE_DIR}/deploy/maps/paper-darkroom.toml)
add_test(NAME cli_solve_track
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_solve_track_cli.sh $<TARGET_FILE:vlp>
          ${PROJECT_SOURCE_DIR}/deploy/maps/paper-darkroom.toml)
# `vlp plot` draws with matplotlib (Debian's /usr/bin/python3, python3-matplotlib).
add_test(NAME cli_plot
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_cli.sh $<TARGET_FILE:vlp>
          ${PROJECT_SOURCE_DIR}/deploy/maps/paper-darkroom.toml)
# With the services built, it also checks that vlp-demod and vlp-mcu-sim refuse a map
# without frequency_hz (at start-up, before DDS).
set(field_input_services "")
if(TARGET vlp-demod AND TARGET vlp-mcu-sim)
  set(field_input_services $<TARGET_FILE:vlp-demod> $<TARGET_FILE:vlp-mcu-sim>)
endif()
add_test(NAME cli_field_input
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_field_input_cli.sh $<TARGET_FILE:vlp>
          ${PROJECT_SOURCE_DIR}/deploy/maps/paper-darkroom.toml ${PROJECT_SOURCE_DIR}/tests/data/ob-gins-vlp-1203
          ${field_input_services})
set_tests_properties(cli_field_input PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/tools/cyclonedds-loopback.xml")

# tools/make-pki (DDS Security credentials, docs/security.md): openssl only, no DDS.
find_program(VLP_OPENSSL openssl)
if(VLP_OPENSSL)
  add_test(NAME cli_make_pki COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_make_pki.sh ${PROJECT_SOURCE_DIR})
endif()

# vlp calibrate and vlp eval field on the shared field runs (tests/data/ob-gins-vlp-1203).
find_program(VLP_JQ jq)
if(VLP_JQ)
  add_test(NAME cli_calibrate COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_calibrate_cli.sh $<TARGET_FILE:vlp>
           ${PROJECT_SOURCE_DIR}/tests/data/ob-gins-vlp-1203)
endif()
