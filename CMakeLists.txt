cmake_minimum_required(VERSION 3.22)
project(tripod VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

include(GNUInstallDirs)
# the parts, each with what it needs (Debian packages, scripts/install-deps.sh):
#   core      Eigen, Boost's headers (odeint); xsimd if present (SIMD kernels, else scalar ones)
#   dcu       nothing (freestanding C++)
#   io        yaml-cpp                    host, sim   libsodium, SQLite
#   the tool  CLI11, nlohmann-json        report      Node.js and web/node_modules
#   python    pybind11, numpy             firmware    gcc-arm-none-eabi, newlib
# TRIPOD_CORE_ONLY=ON builds the core and the DCU's core alone, with only those two needs.
option(TRIPOD_CORE_ONLY "Build only the libraries tripod::core and tripod::dcu (Eigen, Boost headers)" OFF)
if(TRIPOD_CORE_ONLY)
  set(_tripod_default OFF)
else()
  set(_tripod_default ON)
endif()
option(TRIPOD_BUILD_IO "Build tripod::io (robot files, data files; yaml-cpp)" ${_tripod_default})
option(TRIPOD_BUILD_CONTROL "Build tripod::host and tripod::sim (the PC's side of the link and the simulator; libsodium, SQLite)" ${_tripod_default})
option(TRIPOD_BUILD_CLI "Build the command-line tool (needs io and control; CLI11, nlohmann-json)" ${_tripod_default})
option(TRIPOD_BUILD_TESTS "Build the tests (needs everything else that is on)" ${_tripod_default})
option(TRIPOD_BUILD_BENCH "Build the benchmarks" OFF)
option(TRIPOD_BUILD_REPORT "Bundle the visual report's page (Node.js and web/node_modules, from scripts/install-deps.sh)" ${_tripod_default})
option(TRIPOD_BUILD_PYTHON "Build the Python module (pybind11, numpy)" ${_tripod_default})
option(TRIPOD_BUILD_EXAMPLES "Build the C++ examples (examples/)" ON)
if(TRIPOD_BUILD_CLI AND NOT (TRIPOD_BUILD_IO AND TRIPOD_BUILD_CONTROL))
  message(FATAL_ERROR "TRIPOD_BUILD_CLI needs TRIPOD_BUILD_IO and TRIPOD_BUILD_CONTROL")
endif()
if(TRIPOD_BUILD_TESTS AND NOT TRIPOD_BUILD_CLI)
  message(FATAL_ERROR "TRIPOD_BUILD_TESTS needs the tool (TRIPOD_BUILD_CLI); configure with -DTRIPOD_BUILD_TESTS=OFF")
endif()
if(TRIPOD_BUILD_REPORT AND NOT TRIPOD_BUILD_CLI)
  set(TRIPOD_BUILD_REPORT OFF)
endif()
if(TRIPOD_BUILD_PYTHON AND NOT (TRIPOD_BUILD_IO AND TRIPOD_BUILD_CONTROL))
  message(FATAL_ERROR "TRIPOD_BUILD_PYTHON needs TRIPOD_BUILD_IO and TRIPOD_BUILD_CONTROL")
endif()
# the libraries are static, and position-independent so that the Python module can take them in
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost REQUIRED)
find_package(xsimd 8 QUIET)
if(TRIPOD_BUILD_IO)
  find_package(yaml-cpp REQUIRED)
endif()
if(TRIPOD_BUILD_CLI)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
endif()

add_compile_options(-Wall -Wextra -Wpedantic)

# the core: pure computation, no I/O. On x86-64 the checks' sample kernel (src/sample_batch*.cpp) is
# also built for AVX2 and AVX-512 and chosen at run time by what the processor has.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(TRIPOD_X86_64 ON)
else()
  set(TRIPOD_X86_64 OFF)
endif()
if(NOT xsimd_FOUND)
  message(STATUS "xsimd not found: the checks' sample kernel is built scalar only")
  set(TRIPOD_X86_64 OFF)
endif()
add_library(tripod_core
  src/robot.cpp
  src/kinematics.cpp
  src/limits.cpp
  src/intervals.cpp
  src/workspace.cpp
  src/positioning.cpp
  src/identify.cpp
  src/calibration.cpp
  src/masses.cpp
  src/dynamics.cpp
  src/motion.cpp
  src/analysis.cpp
  src/sample_batch.cpp
  $<$<BOOL:${TRIPOD_X86_64}>:src/sample_batch_avx2.cpp src/sample_batch_avx512.cpp>
  src/topp.cpp
  src/planner.cpp
  src/certify.cpp
)
target_include_directories(tripod_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# the core never reads errno: let sqrt be one instruction instead of a call guarded by a check
target_compile_options(tripod_core PRIVATE -fno-math-errno)
target_link_libraries(tripod_core PUBLIC Eigen3::Eigen Boost::headers)
# the certified checks round each operation where it is written (src/enclosure.hpp): no fused
# multiply-adds in their place
# (and its first look in SIMD lanes passes 64-byte vectors only between functions inlined into one:
# GCC's note that their ABI differs with AVX-512 does not apply)
set_source_files_properties(src/certify.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")
# xsimd is header-only; Debian's package config also names an `xtl` library that the headers do not
# need (and the package does not ship), so only its include directory is used
if(xsimd_FOUND)
  target_include_directories(tripod_core PRIVATE ${xsimd_INCLUDE_DIRS})
  target_compile_definitions(tripod_core PRIVATE TRIPOD_HAVE_XSIMD)
endif()
if(TRIPOD_X86_64)
  target_compile_definitions(tripod_core PRIVATE TRIPOD_X86_64_KERNELS)
  set_source_files_properties(src/sample_batch_avx2.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64-v3")
  # GCC 12's own AVX-512 headers trip its uninitialised-value warnings (false positives)
  set_source_files_properties(src/sample_batch_avx512.cpp PROPERTIES
    COMPILE_OPTIONS "-march=x86-64-v4;-Wno-uninitialized;-Wno-maybe-uninitialized")
endif()

# the drive control unit's core: freestanding (no exceptions, no RTTI, no heap, no I/O)
add_library(tripod_dcu dcu/src/core.cpp dcu/src/sha256.cpp dcu/src/wire.cpp dcu/src/unit.cpp dcu/src/epos.cpp dcu/src/config_record.cpp)
target_include_directories(tripod_dcu PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/dcu/include>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(tripod_dcu PRIVATE -fno-exceptions -fno-rtti -fno-math-errno -ffreestanding)

if(TRIPOD_BUILD_CONTROL)
# the PC's side of the control system: trajectory -> DCU program, telemetry
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
add_library(tripod_host host/src/program.cpp host/src/telemetry.cpp host/src/session.cpp host/src/move.cpp host/src/link.cpp
            host/src/driver.cpp host/src/station_log.cpp host/src/jog.cpp host/src/dcu_config.cpp)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
target_include_directories(tripod_host PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/host/include>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(tripod_host PUBLIC tripod_core tripod_dcu PkgConfig::SODIUM PRIVATE PkgConfig::SQLITE3)

# plant models, the simulated board and the closed-loop runner
add_library(tripod_sim sim/src/plant.cpp sim/src/rig.cpp sim/src/closed_loop.cpp sim/src/virtual_dcu.cpp sim/src/pil.cpp sim/src/epos_sim.cpp)
target_include_directories(tripod_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/sim/include>
                                             $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/firmware/include>
                                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(tripod_sim PUBLIC tripod_core tripod_dcu tripod_host)
endif()

if(TRIPOD_BUILD_IO)
# the edge: robot files and data files
add_library(tripod_io src/io/robot_file.cpp src/io/files.cpp src/io/csv.cpp src/io/mjcf.cpp)
target_link_libraries(tripod_io PUBLIC tripod_core PRIVATE yaml-cpp)
endif()

if(TRIPOD_BUILD_CLI)
# the command-line tool: apps/tripod/main.cpp dispatches, one file per command
file(GLOB TRIPOD_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/tripod/*.cpp
                                                ${CMAKE_CURRENT_SOURCE_DIR}/apps/tripod/commands/*.cpp)
add_executable(tripod ${TRIPOD_CLI_SOURCES})
target_link_libraries(tripod PRIVATE tripod_io tripod_sim CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp)
# the tool's files in batches of eight, each batch one translation unit: every file includes CLI11 and
# nlohmann-json, whose inline code is then compiled once a batch rather than once a file (the station's
# three files, the largest, and alike in their names, alone)
set_target_properties(tripod PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
set_source_files_properties(apps/tripod/station.cpp apps/tripod/station_api.cpp apps/tripod/station_client.cpp
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_compile_definitions(tripod PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}" TRIPOD_BINARY_DIR="${CMAKE_BINARY_DIR}"
                           TRIPOD_VERSION="${PROJECT_VERSION}")
endif()

# the visual report's page: web/src bundled with three.js and Plotly.js (from web/node_modules) into
# share/tripod/report, which `tripod report` inlines into every page
if(TRIPOD_BUILD_REPORT)
  find_program(NODE_EXECUTABLE node)
  set(TRIPOD_WEB ${CMAKE_CURRENT_SOURCE_DIR}/web)
  if(NOT NODE_EXECUTABLE OR NOT EXISTS ${TRIPOD_WEB}/node_modules/esbuild/package.json
     OR NOT EXISTS ${TRIPOD_WEB}/node_modules/three/package.json)
    message(FATAL_ERROR "The report needs Node.js and web/node_modules: run scripts/install-deps.sh "
                        "(or configure with -DTRIPOD_BUILD_REPORT=OFF to build without the report)")
  endif()
  set(TRIPOD_REPORT_DIR ${CMAKE_BINARY_DIR}/share/tripod/report)
  set(TRIPOD_CONSOLE_DIR ${CMAKE_BINARY_DIR}/share/tripod/console)
  file(GLOB_RECURSE TRIPOD_WEB_SOURCES CONFIGURE_DEPENDS ${TRIPOD_WEB}/src/*)
  add_custom_command(
    OUTPUT ${TRIPOD_REPORT_DIR}/report.js ${TRIPOD_REPORT_DIR}/report.css ${TRIPOD_REPORT_DIR}/template.html
           ${TRIPOD_CONSOLE_DIR}/console.js ${TRIPOD_CONSOLE_DIR}/console.css ${TRIPOD_CONSOLE_DIR}/index.html
           ${TRIPOD_CONSOLE_DIR}/jog-worker.js
    COMMAND ${NODE_EXECUTABLE} ${TRIPOD_WEB}/build.mjs ${TRIPOD_REPORT_DIR} ${TRIPOD_CONSOLE_DIR}
    DEPENDS ${TRIPOD_WEB_SOURCES} ${TRIPOD_WEB}/build.mjs ${TRIPOD_WEB}/package-lock.json
    WORKING_DIRECTORY ${TRIPOD_WEB}
    COMMENT "Bundling the report's page (three.js, Plotly.js) and the station's console (three.js, uPlot)")
  add_custom_target(report_assets ALL DEPENDS ${TRIPOD_REPORT_DIR}/report.js)
  add_dependencies(tripod report_assets)
endif()

# the DCU firmware (firmware/): the images for the STM32F407 and for QEMU's netduinoplus2, built with
# Debian's arm-none-eabi toolchain into build/firmware/ (ELF, .bin, .hex, .map). No robot is built in:
# a host configures the DCU at run time (`tripod dcu configure`), and the firmware keeps that record in
# flash (firmware/include/firmware/config_sector.hpp)
option(TRIPOD_BUILD_FIRMWARE "Build the DCU firmware (arm-none-eabi, from scripts/install-deps.sh)" ${_tripod_default})
if(TRIPOD_BUILD_FIRMWARE)
  set(TRIPOD_FIRMWARE_DIR ${CMAKE_BINARY_DIR}/firmware)
  include(ExternalProject)
  ExternalProject_Add(firmware
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/firmware
    BINARY_DIR ${TRIPOD_FIRMWARE_DIR}/build
    CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${CMAKE_CURRENT_SOURCE_DIR}/firmware/arm-none-eabi.cmake
               -DCMAKE_BUILD_TYPE=Release -DTRIPOD_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
    BUILD_ALWAYS ON
    INSTALL_COMMAND "")
endif()

if(TRIPOD_BUILD_EXAMPLES)
  foreach(ex 00_first_move 01_kinematics 02_volume_study)
    add_executable(example_${ex} examples/${ex}.cpp)
    target_link_libraries(example_${ex} PRIVATE tripod_core)
  endforeach()
endif()

# the Python module (python/): import tripod
if(TRIPOD_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# cmake --install: headers, the libraries as tripod::core, ::dcu, ::io, ::host, ::sim, tripodConfig.cmake,
# the robot files and the report's bundle (cmake/install.cmake)
include(cmake/install.cmake)

if(TRIPOD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(TRIPOD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
