# googletest suite of the firmware logic (C code called from C++ tests).
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(snake_fw_tests
  test_protocol.cpp
  test_mlx_driver.cpp
  test_mlx_model.cpp
  test_sensor_node.cpp
  test_head_node.cpp
  test_body_node.cpp
  test_runtime.cpp
  test_secoc.cpp
  test_sim_robot.cpp
)
target_link_libraries(snake_fw_tests PRIVATE snake_fwsim_core snake_fw GTest::gtest GTest::gtest_main)
target_compile_definitions(snake_fw_tests PRIVATE
  SNK_GOLDEN_FILE="${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/common/golden_frames.txt"
  SNK_GOLDEN_SECOC_FILE="${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/common/golden_secoc.txt"
  SNK_KCONFIG_FILE="${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/esp32/main/Kconfig.projbuild"
  SNK_SDKCONFIG_DEFAULTS="${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/esp32/sdkconfig.defaults")
set_target_properties(snake_fw_tests PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
gtest_discover_tests(snake_fw_tests DISCOVERY_TIMEOUT 60 TEST_PREFIX "fw.")
