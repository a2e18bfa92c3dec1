find_package(benchmark REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE tripod_core benchmark::benchmark)
# a plain loop for valgrind --tool=callgrind: instructions per kinematics call
add_executable(count_kinematics count_kinematics.cpp)
target_link_libraries(count_kinematics PRIVATE tripod_core)
add_executable(bench_dcu bench_dcu.cpp)
target_link_libraries(bench_dcu PRIVATE tripod_sim benchmark::benchmark)
