# The DCU firmware for the STM32F407 (tripod-dcu) and for QEMU's netduinoplus2 in the loop with the plant
# simulator (tripod-dcu-pil), both with Debian's arm-none-eabi toolchain; the project's build runs this as
# an external project (../CMakeLists.txt) and puts the images in build/firmware/.
cmake_minimum_required(VERSION 3.22)
project(tripod_firmware CXX C)

set(TRIPOD_SOURCE_DIR "" CACHE PATH "the tripod source tree")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(cpu -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb)
# the same float arithmetic as the virtual DCU's x86-64 build: no fused multiply-adds; freestanding, but
# with the compiler's own memcpy and memset for small fixed sizes (-fbuiltin: a 4-byte copy is a load
# and a store, not a call)
add_compile_options(${cpu} -O3 -g -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -ffreestanding -fbuiltin
                    -fno-math-errno -ffp-contract=off -fno-threadsafe-statics -Wall -Wextra -Wdouble-promotion -Werror)
add_compile_definitions(DCU_FLOAT_ONLY)

set(dcu ${TRIPOD_SOURCE_DIR}/dcu)
set(common src/startup.cpp src/main.cpp
    ${dcu}/src/core.cpp ${dcu}/src/sha256.cpp ${dcu}/src/wire.cpp ${dcu}/src/unit.cpp ${dcu}/src/epos.cpp ${dcu}/src/config_record.cpp)

# (tripod-dcu-pil-ring32: the PIL image with a host ring of 32 bytes, for the test of a full ring)
foreach(image tripod-dcu tripod-dcu-pil tripod-dcu-pil-ring32)
  if(image STREQUAL tripod-dcu)
    set(board src/board_f407.cpp)
    set(ld stm32f407.ld)
  else()
    set(board src/board_pil.cpp)
    set(ld netduinoplus2.ld)
  endif()
  add_executable(${image} ${common} ${board})
  if(image STREQUAL tripod-dcu-pil-ring32)
    target_compile_definitions(${image} PRIVATE PIL_HOST_RING=32)
  endif()
  set_target_properties(${image} PROPERTIES SUFFIX ".elf")
  target_include_directories(${image} PRIVATE src include ${dcu}/include)
  target_link_options(${image} PRIVATE ${cpu} -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections
                      -L${CMAKE_CURRENT_SOURCE_DIR}/ld -T${CMAKE_CURRENT_SOURCE_DIR}/ld/${ld}
                      -Wl,-Map=${CMAKE_BINARY_DIR}/../${image}.map -Wl,--print-memory-usage)
  set_target_properties(${image} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/..)
  # relinked when a linker script changes
  set_target_properties(${image} PROPERTIES LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/ld/${ld};${CMAKE_CURRENT_SOURCE_DIR}/ld/common.ld")
  add_custom_command(TARGET ${image} POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${image}> ${CMAKE_BINARY_DIR}/../${image}.bin
    COMMAND ${CMAKE_OBJCOPY} -O ihex $<TARGET_FILE:${image}> ${CMAKE_BINARY_DIR}/../${image}.hex
    COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${image}>)
endforeach()
