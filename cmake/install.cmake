# cmake --install: the headers, the libraries as exported targets tripod::core, tripod::dcu and, where
# built, tripod::io, tripod::host, tripod::sim; tripodConfig.cmake and its version file
# (lib/cmake/tripod); the robot files (share/tripod/config) and the report's and console's bundles
# (share/tripod/report, share/tripod/console); the tool (bin/tripod).
include(CMakePackageConfigHelpers)

set(TRIPOD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/tripod)
set(_tripod_targets tripod_core tripod_dcu)
set_target_properties(tripod_core PROPERTIES EXPORT_NAME core)
set_target_properties(tripod_dcu PROPERTIES EXPORT_NAME dcu)
add_library(tripod::core ALIAS tripod_core)
add_library(tripod::dcu ALIAS tripod_dcu)
if(TRIPOD_BUILD_IO)
  install(DIRECTORY include/tripod DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
else()
  # the robot file's reader is not built: its headers are not installed either
  install(DIRECTORY include/tripod DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp"
          PATTERN "io" EXCLUDE)
endif()
install(DIRECTORY dcu/include/dcu DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
if(TRIPOD_BUILD_IO)
  list(APPEND _tripod_targets tripod_io)
  set_target_properties(tripod_io PROPERTIES EXPORT_NAME io)
  add_library(tripod::io ALIAS tripod_io)
endif()
if(TRIPOD_BUILD_CONTROL)
  list(APPEND _tripod_targets tripod_host tripod_sim)
  set_target_properties(tripod_host PROPERTIES EXPORT_NAME host)
  set_target_properties(tripod_sim PROPERTIES EXPORT_NAME sim)
  add_library(tripod::host ALIAS tripod_host)
  add_library(tripod::sim ALIAS tripod_sim)
  install(DIRECTORY host/include/host sim/include/sim firmware/include/firmware
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
endif()
install(TARGETS ${_tripod_targets} EXPORT tripodTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT tripodTargets NAMESPACE tripod:: DESTINATION ${TRIPOD_CMAKE_DIR})

set(TRIPOD_PACKAGE_HAS_IO ${TRIPOD_BUILD_IO})
set(TRIPOD_PACKAGE_HAS_CONTROL ${TRIPOD_BUILD_CONTROL})
set(TRIPOD_DATA_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/tripod)
configure_package_config_file(cmake/tripodConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/tripodConfig.cmake
                              INSTALL_DESTINATION ${TRIPOD_CMAKE_DIR} PATH_VARS TRIPOD_DATA_INSTALL_DIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tripodConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tripodConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/tripodConfigVersion.cmake
        DESTINATION ${TRIPOD_CMAKE_DIR})

# the robot files, where the installed tool looks for its default (share/tripod/config/paper.yaml)
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tripod/config FILES_MATCHING PATTERN "*.yaml")
if(TRIPOD_BUILD_CLI)
  install(TARGETS tripod RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(TRIPOD_BUILD_REPORT)
  install(DIRECTORY ${TRIPOD_REPORT_DIR} ${TRIPOD_CONSOLE_DIR} DESTINATION ${CMAKE_INSTALL_DATADIR}/tripod)
endif()
