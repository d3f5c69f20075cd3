# ESP-IDF project (not part of the host build; see README.md)
cmake_minimum_required(VERSION 3.16)
include($ENV{IDF_PATH}/tools/cmake/project.cmake)
project(snake_firmware_esp32)
