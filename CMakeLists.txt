cmake_minimum_required(VERSION 3.18)

# The version lives only in pyproject.toml; scikit-build-core passes it in, a plain
# CMake build reads it from the file so both builds report the same number.
if(DEFINED SKBUILD_PROJECT_VERSION)
  set(SNAKE_VERSION "${SKBUILD_PROJECT_VERSION}")
else()
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml" _snake_version_line
       REGEX "^version = \"[^\"]+\"")
  string(REGEX REPLACE "^version = \"([^\"]+)\"" "\\1" SNAKE_VERSION "${_snake_version_line}")
endif()

project(snake VERSION ${SNAKE_VERSION} LANGUAGES C CXX)

option(SNAKE_BUILD_PYTHON "Build the pybind11 module snake._core" OFF)
option(SNAKE_BUILD_TESTS "Build the googletest suite (run with ctest)" ON)
option(SNAKE_BUILD_FIRMWARE "Host build of the firmware logic and its tests" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Python COMPONENTS Interpreter Development.Module QUIET)

# Eigen: under pip the cmeel-eigen wheel of the build environment is used (the same
# on every machine); a plain CMake build takes a system Eigen (Debian libeigen3-dev)
# and falls back to a cmeel-eigen wheel of the current Python.
macro(snake_add_cmeel_prefix)
  if(Python_EXECUTABLE)
    execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                    OUTPUT_VARIABLE _cmeel_prefix OUTPUT_STRIP_TRAILING_WHITESPACE
                    ERROR_QUIET RESULT_VARIABLE _cmeel_rc)
    if(_cmeel_rc EQUAL 0 AND _cmeel_prefix)
      list(PREPEND CMAKE_PREFIX_PATH ${_cmeel_prefix})
    endif()
  endif()
endmacro()
if(SKBUILD)
  snake_add_cmeel_prefix()
endif()
find_package(Eigen3 3.3 CONFIG QUIET)
if(NOT Eigen3_FOUND)
  snake_add_cmeel_prefix()
  find_package(Eigen3 3.3 CONFIG REQUIRED)
endif()
message(STATUS "snake ${SNAKE_VERSION}: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")

# ---- core library: the one implementation of the CPG, reflex and tactile math ----
add_library(snake_core
  cpp/src/cpg.cpp
  cpp/src/reflex.cpp
  cpp/src/contact_gate.cpp
  cpp/src/planar_snake.cpp
  cpp/src/mlx90393.cpp
  cpp/src/tactile.cpp
  cpp/src/tactile_conditioning.cpp
)
add_library(snake::core ALIAS snake_core)
target_include_directories(snake_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
# firmware/common/sensor_config.h: the one sensor configuration, shared with the firmware
target_include_directories(snake_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/firmware/common>)
target_link_libraries(snake_core PUBLIC Eigen3::Eigen)
target_compile_definitions(snake_core PUBLIC SNAKE_VERSION="${SNAKE_VERSION}")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(snake_core PRIVATE -Wall -Wextra -Wpedantic)
endif()

# ---- Python module snake._core ----
if(SNAKE_BUILD_PYTHON)
  find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core
    cpp/bindings/module.cpp
    cpp/bindings/bind_cpg.cpp
    cpp/bindings/bind_reflex.cpp
    cpp/bindings/bind_sim.cpp
    cpp/bindings/bind_tactile.cpp
  )
  target_link_libraries(_core PRIVATE snake::core)
  install(TARGETS _core LIBRARY DESTINATION snake)
  # the firmware sources as package data: snake.hw.fwsim builds the firmware simulator
  # from them on first use in an installed package (no repository checkout there)
  install(DIRECTORY firmware/common firmware/hal firmware/head_node firmware/body_node
                    firmware/sensor_node firmware/runtime firmware/sim
          DESTINATION snake/_firmware FILES_MATCHING PATTERN "*.c" PATTERN "*.h" PATTERN "*.txt")
  install(FILES firmware/CMakeLists.txt DESTINATION snake/_firmware)
endif()

# ---- C++ tests ----
if(SNAKE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(snake_core_tests
    tests/cpp/test_cpg.cpp
    tests/cpp/test_reflex.cpp
    tests/cpp/test_tactile.cpp
  )
  target_link_libraries(snake_core_tests PRIVATE snake::core GTest::gtest GTest::gtest_main)
  gtest_discover_tests(snake_core_tests DISCOVERY_TIMEOUT 60)
  # Benchmarks are built with the tests but not run by ctest (timings are not tests).
  add_executable(snake_bench_tactile_eval tools/bench_tactile_eval.cpp)
  target_link_libraries(snake_bench_tactile_eval PRIVATE snake::core)
endif()

# ---- firmware: host build of the ESP32 logic and its tests ----
if(SNAKE_BUILD_FIRMWARE AND SNAKE_BUILD_TESTS)
  add_subdirectory(firmware)
endif()
