find_package(GTest REQUIRED)
include(GoogleTest)
set(TRIPOD_TESTS
  kinematics_test
  intervals_test
  workspace_test
  positioning_test
  identify_test
  robot_file_test
)
foreach(t ${TRIPOD_TESTS})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE tripod_io GTest::gtest_main)
  target_compile_definitions(${t} PRIVATE TRIPOD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60)
endforeach()
add_test(NAME cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:tripod> ${CMAKE_SOURCE_DIR})
