# A program outside the tree that uses the installed package, as a researcher's project would:
# find_package(tripod), every public header included, the libraries linked. Built by test/install_test.sh.
cmake_minimum_required(VERSION 3.22)
project(tripod_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
option(CONSUMER_FULL "use tripod::io, ::host and ::sim as well (a full install)" ON)
find_package(tripod 0.1 REQUIRED)

# one translation unit that includes every installed header: each must compile on its own terms
get_target_property(_inc tripod::core INTERFACE_INCLUDE_DIRECTORIES)
list(GET _inc 0 _inc)
file(GLOB_RECURSE _headers RELATIVE ${_inc} ${_inc}/tripod/*.hpp ${_inc}/dcu/*.hpp ${_inc}/host/*.hpp ${_inc}/sim/*.hpp
     ${_inc}/firmware/*.hpp)
list(LENGTH _headers _n)
message(STATUS "the installed headers: ${_n}")
set(_all "")
foreach(h ${_headers})
  string(APPEND _all "#include \"${h}\"\n")
endforeach()
file(WRITE ${CMAKE_BINARY_DIR}/all_headers.cpp "${_all}int tripod_consumer_headers = ${_n};\n")

add_executable(consumer consumer.cpp ${CMAKE_BINARY_DIR}/all_headers.cpp)
if(CONSUMER_FULL)
  target_compile_definitions(consumer PRIVATE CONSUMER_FULL TRIPOD_DATA_DIR="${tripod_DATA_DIR}")
  target_link_libraries(consumer PRIVATE tripod::io tripod::sim tripod::host tripod::dcu tripod::core)
else()
  target_link_libraries(consumer PRIVATE tripod::dcu tripod::core)
endif()
