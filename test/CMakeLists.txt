find_package(GTest REQUIRED)
include(GoogleTest)
set(TRIPOD_TESTS
  kinematics_test
  intervals_test
  workspace_test
  positioning_test
  identify_test
  robot_file_test
  csv_test
  motion_test
  dynamics_test
  planner_test
  dcu_test
  sim_test
  sample_batch_test
  certify_test
  topp_test
  link_test
  epos_test
)
foreach(t ${TRIPOD_TESTS})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE tripod_io tripod_sim GTest::gtest_main)
  target_compile_definitions(${t} PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60)
endforeach()
# (certify_test compares the enclosures in SIMD lanes with the scalar ones bit for bit: both rounded where
# written, as in src/certify.cpp)
set_source_files_properties(certify_test.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")
# the DCU's SHA-256 and HMAC-SHA-256 against libsodium (Debian: libsodium-dev)
add_executable(mac_test mac_test.cpp)
target_link_libraries(mac_test PRIVATE tripod_dcu PkgConfig::SODIUM GTest::gtest_main)
gtest_discover_tests(mac_test DISCOVERY_TIMEOUT 60)

# fsync that fails, preloaded into the tool by cli_test
add_library(fail_fsync SHARED fail_fsync.cpp)
add_executable(cli_test cli_test.cpp)
target_link_libraries(cli_test PRIVATE tripod_io tripod_sim GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(cli_test PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRIPOD_BIN="$<TARGET_FILE:tripod>"
                                            TRIPOD_FAIL_FSYNC="$<TARGET_FILE:fail_fsync>")
add_dependencies(cli_test tripod fail_fsync)
gtest_discover_tests(cli_test DISCOVERY_TIMEOUT 60)
# the installed package: cmake --install, a consumer with find_package(tripod), the core built alone
add_test(NAME install_package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(install_package PROPERTIES TIMEOUT 900)
# no tracked file names a path outside the repository
add_test(NAME repo_paths COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/repo_paths.sh ${CMAKE_SOURCE_DIR})
# the README's promises: its command blocks run, its examples are the files and print what it shows,
# its `tripod demo` figures are the demo's (test/readme_test.py)
find_package(Python3 COMPONENTS Interpreter REQUIRED)
if(TRIPOD_BUILD_PYTHON)
  set(_readme_pythonpath ${CMAKE_BINARY_DIR}/python)
else()
  set(_readme_pythonpath "")
endif()
add_test(NAME readme_test COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme_test.py ${CMAKE_SOURCE_DIR}
                                  ${CMAKE_BINARY_DIR}/bin ${_readme_pythonpath})
set_tests_properties(readme_test PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
# the command line under hostile input: every command, mutated robot files, readings and report folders
add_executable(hostile_cli_test hostile_cli_test.cpp)
target_link_libraries(hostile_cli_test PRIVATE tripod_io GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(hostile_cli_test PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRIPOD_BIN="$<TARGET_FILE:tripod>")
add_dependencies(hostile_cli_test tripod)
gtest_discover_tests(hostile_cli_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# the control system as processes: dcu-sim and run over UDP and a pty, through a lossy proxy (udp_proxy)
add_executable(udp_proxy udp_proxy.cpp)
add_executable(control_test control_test.cpp)
target_link_libraries(control_test PRIVATE tripod_dcu GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(control_test PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRIPOD_BIN="$<TARGET_FILE:tripod>"
                                                TRIPOD_PROXY="$<TARGET_FILE:udp_proxy>" TRIPOD_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(control_test tripod udp_proxy)
# a hostile peer against dcu-sim while a legitimate host streams a program (docs/protocol.md section 13)
add_executable(hostile_peer_test hostile_peer_test.cpp)
target_link_libraries(hostile_peer_test PRIVATE tripod_dcu GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(hostile_peer_test PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRIPOD_BIN="$<TARGET_FILE:tripod>"
                                                      TRIPOD_PROXY="$<TARGET_FILE:udp_proxy>")
add_dependencies(hostile_peer_test tripod udp_proxy)
gtest_discover_tests(hostile_peer_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
# in real time (or twice it): alone, so that another test's load does not starve the links' watchdogs
gtest_discover_tests(control_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# tripod station and its clients as processes, against dcu-sim: alone, as control_test
add_executable(station_test station_test.cpp)
target_link_libraries(station_test PRIVATE tripod_dcu Boost::headers GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(station_test PRIVATE ${CMAKE_SOURCE_DIR}/sim/include)  # (sim/plant.hpp: the drives' parameters)
target_compile_definitions(station_test PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRIPOD_BIN="$<TARGET_FILE:tripod>")
add_dependencies(station_test tripod)
gtest_discover_tests(station_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# the DCU core under hostile values, with AddressSanitizer and UndefinedBehaviorSanitizer: core.cpp is
# compiled into the test with the sanitizers (not taken from the tripod_dcu library)
add_executable(dcu_hostile_test dcu_hostile_test.cpp ${CMAKE_SOURCE_DIR}/dcu/src/core.cpp)
target_include_directories(dcu_hostile_test PRIVATE ${CMAKE_SOURCE_DIR}/dcu/include)
target_compile_options(dcu_hostile_test PRIVATE -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all)
target_link_options(dcu_hostile_test PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=all)
target_link_libraries(dcu_hostile_test PRIVATE GTest::gtest_main)
gtest_discover_tests(dcu_hostile_test DISCOVERY_TIMEOUT 60)
# each rule of the certified check deleted in turn: some test of certify_test must fail
add_test(NAME certify_mutations COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/certify_mutations.sh ${CMAKE_SOURCE_DIR}
         $<TARGET_FILE:tripod_core>)
set_tests_properties(certify_mutations PROPERTIES TIMEOUT 600)
# each safety rule deleted in turn: some test of dcu_test must fail
add_test(NAME safety_mutations COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/safety_mutations.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(safety_mutations PROPERTIES TIMEOUT 300 ENVIRONMENT SAFETY_MUTATIONS_FILES=core.cpp)
# ... and the EPOS client's, against the EPOS tests (the simulated EPOS linked in, not mutated)
add_test(NAME safety_mutations_epos COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/safety_mutations.sh ${CMAKE_SOURCE_DIR}
         test/epos_test.cpp sim/src/epos_sim.cpp)
set_tests_properties(safety_mutations_epos PROPERTIES TIMEOUT 300 ENVIRONMENT SAFETY_MUTATIONS_FILES=epos.cpp)
# scripts/flash.sh against stand-ins for openocd and st-flash: what goes where, the key's record, refusals
add_test(NAME flash_script COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/flash_test.sh ${CMAKE_SOURCE_DIR} $<TARGET_FILE:tripod>)
# the link's decoders under libFuzzer with the sanitizers (Debian's clang): a fixed number of runs each
add_test(NAME link_fuzz COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz.sh ${CMAKE_SOURCE_DIR} 1000000)
set_tests_properties(link_fuzz PROPERTIES TIMEOUT 900)
# the input parsers (robot file, readings, CSV tables, PLY, run.json), seeded by the tool's own outputs
add_test(NAME parser_fuzz COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_parsers.sh ${CMAKE_SOURCE_DIR} $<TARGET_FILE:tripod> 30000)
set_tests_properties(parser_fuzz PROPERTIES TIMEOUT 900)

# the replay window against a model of its rule, under UBSan with every finding fatal (an off-by-one at
# its edge shifts by 64: undefined, and 0 on the Cortex-M4)
add_test(NAME replay_window_ubsan COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/replay_window_ubsan.sh ${CMAKE_SOURCE_DIR})
add_test(NAME dcu_cortex_m4f_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dcu_cortex_m4f.sh ${CMAKE_SOURCE_DIR})
if(TRIPOD_X86_64)
  add_test(NAME sample_kernels COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sample_kernels.sh ${CMAKE_SOURCE_DIR}
                                       "$<TARGET_OBJECTS:tripod_core>")
endif()

# the visual report in Debian's headless Chromium (playwright-core): demo, report --from, plan and
# simulate pages, every figure drawn with data, the 3D view's slider, selector and play button
if(TRIPOD_BUILD_REPORT)
  add_test(NAME report_browser
           COMMAND ${NODE_EXECUTABLE} ${TRIPOD_WEB}/test/report_test.mjs --tripod $<TARGET_FILE:tripod>
                   --work ${CMAKE_BINARY_DIR}/report_test
           WORKING_DIRECTORY ${TRIPOD_WEB})
  set_tests_properties(report_browser PROPERTIES TIMEOUT 900)
  # the operator's console in Chromium against tripod station on tripod dcu-sim: targets clicked, previews,
  # Go, Hold and Resume, E-stop, a watcher and control, jogs held and the tab closed, touch, taught points
  add_test(NAME console_browser
           COMMAND ${NODE_EXECUTABLE} ${TRIPOD_WEB}/test/console_test.mjs --tripod $<TARGET_FILE:tripod>
                   --work ${CMAKE_BINARY_DIR}/console_test
           WORKING_DIRECTORY ${TRIPOD_WEB})
  set_tests_properties(console_browser PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
endif()

# the firmware's register set-up against a fake STM32F407, field by field from RM0090 (no ARM compiler needed)
add_executable(firmware_regs_test firmware_regs_test.cpp)
target_include_directories(firmware_regs_test PRIVATE ${CMAKE_SOURCE_DIR}/firmware/src)
target_link_libraries(firmware_regs_test PRIVATE GTest::gtest_main)
target_compile_definitions(firmware_regs_test PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(firmware_regs_test DISCOVERY_TIMEOUT 60)

# Appendix A of docs/protocol.md, the test vectors: made by the project's code and checked to be what it
# makes; and checked independently by the conformance suite's own CRC, HMAC and COBS (Python's stdlib)
add_executable(protocol_vectors ${CMAKE_SOURCE_DIR}/tools/vectors/protocol_vectors.cpp)
target_link_libraries(protocol_vectors PRIVATE tripod_io tripod_sim)
target_compile_definitions(protocol_vectors PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_test(NAME protocol_vectors COMMAND protocol_vectors --check ${CMAKE_SOURCE_DIR}/docs/protocol-vectors.md)
# the conformance suite, a second implementation written from docs/protocol.md, against dcu-sim over UDP
# and a pty, against the firmware in QEMU over its pty, and on the test vectors with its own CRC, HMAC
# and COBS
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME conformance_vectors COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/conformance/conformance.py
         --vectors ${CMAKE_SOURCE_DIR}/docs/protocol-vectors.md)
foreach(m udp pty firmware)
  add_test(NAME conformance_${m} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/conformance.sh ${m} ${CMAKE_SOURCE_DIR} $<TARGET_FILE:tripod>)
endforeach()
set_tests_properties(conformance_udp conformance_pty PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
set_tests_properties(conformance_firmware PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)

# the masses of eq. 3 from telemetry (tripod/masses.hpp) and tripod identify --masses: 100 seeded
# simulated runs of the designed move (some 20 s), the command line on a telemetry CSV and a station's log
add_executable(masses_test masses_test.cpp)
target_link_libraries(masses_test PRIVATE tripod_io tripod_sim GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(masses_test PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRIPOD_BIN="$<TARGET_FILE:tripod>")
add_dependencies(masses_test tripod)
gtest_discover_tests(masses_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# the MuJoCo export (tripod/io/mjcf.hpp) loaded and run in Debian's MuJoCo (libmujoco-dev): its
# accelerations, tendon lengths and moments against eq. 3 at random states and forces
find_package(mujoco CONFIG REQUIRED)
if(TARGET mujoco::mujoco)
  # Debian 12's package config names /usr/include/libqhull_r/, which only libqhull-dev installs and
  # MuJoCo's public headers do not need: the target keeps the directories that exist
  get_target_property(_mujoco_inc mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
  set(_mujoco_inc_found)
  foreach(_dir IN LISTS _mujoco_inc)
    if(EXISTS "${_dir}")
      list(APPEND _mujoco_inc_found "${_dir}")
    endif()
  endforeach()
  set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_mujoco_inc_found}")
  add_executable(mjcf_test mjcf_test.cpp)
  target_link_libraries(mjcf_test PRIVATE tripod_io mujoco::mujoco GTest::gtest_main)
  gtest_discover_tests(mjcf_test DISCOVERY_TIMEOUT 60)
endif()
