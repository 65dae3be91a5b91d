# vlp-web: the live map. The state and its JSON (web_state.cpp) are vlp_web_state,
# testable without DDS or HTTP; the server is cpp-httplib (Debian's libcpp-httplib-dev).
# The page (www/) and uPlot from npm (package-lock.json, `npm ci`) are assembled into
# share/vlp/www of the build tree, where vlp-web finds them beside bin/, and installed
# there (services/CMakeLists.txt installs the program). Without npm, vlp-web is not built.
find_program(VLP_NPM npm)
pkg_check_modules(CPP_HTTPLIB IMPORTED_TARGET cpp-httplib)
if(NOT VLP_NPM OR NOT CPP_HTTPLIB_FOUND)
  message(STATUS "vlp-web: skipped (needs npm and libcpp-httplib-dev, tools/install-deps)")
  return()
endif()

add_library(vlp_web_state STATIC web_state.cpp)
# receivers.hpp of the service skeleton is header-only: its headers, not its DDS.
target_include_directories(vlp_web_state PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                ${PROJECT_SOURCE_DIR}/services/common/include)
target_link_libraries(vlp_web_state PUBLIC vlp::map nlohmann_json::nlohmann_json)
target_compile_features(vlp_web_state PUBLIC cxx_std_20)

add_executable(vlp-web main.cpp)
target_link_libraries(vlp-web PRIVATE vlp_web_state vlp_service vlp::map PkgConfig::CPP_HTTPLIB)
foreach(t vlp_web_state vlp-web)
  target_compile_options(${t} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                      -Wno-sign-conversion)
endforeach()

set(www_out ${PROJECT_BINARY_DIR}/share/vlp/www)
set(npm_dir ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(uplot_dist ${npm_dir}/node_modules/uplot/dist)
add_custom_command(
  OUTPUT ${uplot_dist}/uPlot.iife.min.js ${uplot_dist}/uPlot.min.css
  COMMAND ${CMAKE_COMMAND} -E make_directory ${npm_dir}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${npm_dir}
  # npm checks every tarball against the lockfile's sha512 (also a cached one, which
  # --prefer-offline takes without asking the registry again); no install scripts run.
  COMMAND ${VLP_NPM} ci --prefer-offline --prefix ${npm_dir} --ignore-scripts --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${uplot_dist}/uPlot.iife.min.js ${uplot_dist}/uPlot.min.css
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "npm ci: uPlot for vlp-web"
  VERBATIM)
file(GLOB www_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/www/*)
set(www_outputs "")
foreach(f IN LISTS www_files)
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${www_out}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy ${f} ${www_out}/${name}
                     DEPENDS ${f} VERBATIM)
  list(APPEND www_outputs ${www_out}/${name})
endforeach()
foreach(name uPlot.iife.min.js uPlot.min.css)
  add_custom_command(OUTPUT ${www_out}/vendor/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy ${uplot_dist}/${name} ${www_out}/vendor/${name}
                     DEPENDS ${uplot_dist}/${name} VERBATIM)
  list(APPEND www_outputs ${www_out}/vendor/${name})
endforeach()
add_custom_command(OUTPUT ${www_out}/vendor/uPlot.LICENSE
                   COMMAND ${CMAKE_COMMAND} -E copy ${npm_dir}/node_modules/uplot/LICENSE
                           ${www_out}/vendor/uPlot.LICENSE
                   DEPENDS ${uplot_dist}/uPlot.iife.min.js VERBATIM)
list(APPEND www_outputs ${www_out}/vendor/uPlot.LICENSE)
add_custom_target(vlp-web-www DEPENDS ${www_outputs})
add_dependencies(vlp-web vlp-web-www)
install(DIRECTORY ${www_out}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/vlp/www COMPONENT runtime)
