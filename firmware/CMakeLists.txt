# Host build of the snake firmware logic (the ESP32 glue in esp32/ is not built
# here: it needs ESP-IDF). Usable as a subdirectory of the top-level project
# (SNAKE_BUILD_FIRMWARE) or standalone: `cmake -S firmware -B build/fw`
# (what snake.hw.fwsim does when it needs the simulator and finds no build).
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.18)
  project(snake_firmware LANGUAGES C CXX)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  option(SNAKE_FW_TESTS "Build the firmware googletest suite" OFF)
  if(SNAKE_FW_TESTS)
    enable_testing()
  endif()
else()
  set(SNAKE_FW_TESTS ON)
endif()

set(_fw_warn)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set(_fw_warn -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
endif()

# Firmware logic: protocol, MLX90393 driver, sensor node, head node, body node and
# the runtime policies the ESP32 glue only maps (bus recovery, fail-safe timer,
# link drains, delays, valve PWM) (all C11).
set(SNAKE_FW_RUNTIME_SOURCES
  runtime/can_monitor.c runtime/failsafe.c runtime/link_drain.c runtime/udp_link.c
  runtime/delay_plan.c runtime/valve_pwm.c runtime/pin_map.c)
# HMAC-SHA256 of the authenticated datagrams (common/secoc.c): mbedTLS, as in
# ESP-IDF; on the host Debian's libmbedtls-dev.
find_path(SNAKE_MBEDTLS_INCLUDE mbedtls/md.h)
find_library(SNAKE_MBEDCRYPTO mbedcrypto)
if(NOT SNAKE_MBEDTLS_INCLUDE OR NOT SNAKE_MBEDCRYPTO)
  message(FATAL_ERROR "mbedTLS not found: install libmbedtls-dev (Debian) for the firmware's MAC")
endif()

add_library(snake_fw STATIC
  common/protocol.c
  common/secoc.c
  sensor_node/mlx90393_driver.c
  sensor_node/sensor_node.c
  head_node/head_node.c
  body_node/body_node.c
  ${SNAKE_FW_RUNTIME_SOURCES}
)
target_include_directories(snake_fw PUBLIC common hal sensor_node head_node body_node runtime)
target_include_directories(snake_fw SYSTEM PUBLIC ${SNAKE_MBEDTLS_INCLUDE})
target_link_libraries(snake_fw PUBLIC ${SNAKE_MBEDCRYPTO})
set_target_properties(snake_fw PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(snake_fw PRIVATE ${_fw_warn})

# Firmware simulator: the whole robot on the host (chip models + in-memory bus).
add_library(snake_fwsim_core STATIC sim/mlx90393_model.c sim/sim_robot.c)
target_include_directories(snake_fwsim_core PUBLIC sim)
target_link_libraries(snake_fwsim_core PUBLIC snake_fw)
set_target_properties(snake_fwsim_core PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
target_compile_options(snake_fwsim_core PRIVATE ${_fw_warn})

# Shared library for snake.hw.fwsim (ctypes) and the UDP simulator executable.
add_library(snake_fwsim SHARED sim/mlx90393_model.c sim/sim_robot.c
  common/protocol.c common/secoc.c sensor_node/mlx90393_driver.c sensor_node/sensor_node.c head_node/head_node.c
  body_node/body_node.c ${SNAKE_FW_RUNTIME_SOURCES})
target_include_directories(snake_fwsim PRIVATE common hal sensor_node head_node body_node runtime sim)
target_include_directories(snake_fwsim SYSTEM PRIVATE ${SNAKE_MBEDTLS_INCLUDE})
target_link_libraries(snake_fwsim PRIVATE ${SNAKE_MBEDCRYPTO})
set_target_properties(snake_fwsim PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)

add_executable(snk_fw_sim sim/fw_sim_udp.c)
target_link_libraries(snk_fw_sim PRIVATE snake_fwsim_core)
set_target_properties(snk_fw_sim PROPERTIES C_STANDARD 11)

# Codec throughput benchmark (tools/bench_protocol.py runs it); absent from the copy
# of the sources installed with the Python package (snake/_firmware).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/../tools/bench_protocol.c)
  add_executable(snk_bench_protocol ${CMAKE_CURRENT_SOURCE_DIR}/../tools/bench_protocol.c)
  target_link_libraries(snk_bench_protocol PRIVATE snake_fw)
  set_target_properties(snk_bench_protocol PROPERTIES C_STANDARD 11)
endif()

if(SNAKE_FW_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/../tests/firmware)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../tests/firmware ${CMAKE_CURRENT_BINARY_DIR}/tests)
endif()
