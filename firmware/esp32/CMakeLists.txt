# ESP-IDF project (not part of the host build; see README.md). Supported: ESP-IDF
# v5.3 to v5.5 (component names esp_driver_i2c / esp_driver_ledc / esp_driver_gpio
# and the legacy TWAI driver in `driver`, as in those releases).
cmake_minimum_required(VERSION 3.16)
include($ENV{IDF_PATH}/tools/cmake/project.cmake)
if(NOT IDF_VERSION_MAJOR EQUAL 5 OR IDF_VERSION_MINOR LESS 3 OR IDF_VERSION_MINOR GREATER 5)
  message(FATAL_ERROR "snake firmware supports ESP-IDF v5.3 to v5.5, found "
                      "v${IDF_VERSION_MAJOR}.${IDF_VERSION_MINOR} (see firmware/esp32/README.md)")
endif()
project(snake_firmware_esp32)
# The node role is the Kconfig choice SNAKE_ROLE (main/Kconfig.projbuild), not a
# CMake variable: a -D on the idf.py line never reached the compiler.
if(DEFINED SNK_BODY)
  message(FATAL_ERROR "SNK_BODY is gone: choose the role in menuconfig (Snake robot -> Node "
                      "role) or with -D SDKCONFIG_DEFAULTS=\"sdkconfig.defaults;roles/bN.defaults\"")
endif()
