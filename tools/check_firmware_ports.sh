#!/usr/bin/env bash
# The firmware's portable C on other ABIs than the host's (tools/test.sh runs it):
#   1. i386 (-m32: 32-bit pointers and size_t, as on the ESP32's Xtensa): googletest
#      built from Debian's /usr/src/googletest with -m32, the firmware tests built
#      against it and i386 mbedTLS (libmbedtls-dev:i386), run with ctest;
#   2. armhf (arm-linux-gnueabihf-gcc, strict-alignment ARM): every portable C file
#      compiled with the project's warnings plus -Wcast-align=strict, as errors.
# Needs libc6-dev-i386 lib32gcc-12-dev lib32stdc++-12-dev linux-libc-dev:i386
# libmbedtls-dev:i386 gcc-arm-linux-gnueabihf (tools/test.sh installs them; Debian's
# gcc-multilib conflicts with the ARM cross compiler, so its parts are installed instead).
# usage: tools/check_firmware_ports.sh [BUILD_DIR]   (default build/ports)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/ports}
jobs=$(nproc)

echo "== firmware tests, i386 (-m32) =="
cmake -S /usr/src/googletest -B "$out/gtest32" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_C_FLAGS=-m32 -DCMAKE_CXX_FLAGS=-m32 -DCMAKE_INSTALL_PREFIX="$PWD/$out/gtest32/install" \
  >/dev/null
cmake --build "$out/gtest32" -j "$jobs" >/dev/null
cmake --install "$out/gtest32" >/dev/null
cmake -S firmware -B "$out/fw32" -DSNAKE_FW_TESTS=ON -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_C_FLAGS=-m32 -DCMAKE_CXX_FLAGS=-m32 -DGTest_ROOT="$PWD/$out/gtest32/install" \
  -DSNAKE_MBEDCRYPTO=/usr/lib/i386-linux-gnu/libmbedcrypto.so >/dev/null
# the project's warnings are on for the firmware targets: any warning fails the step
if cmake --build "$out/fw32" -j "$jobs" 2>&1 | tee "$out/fw32.log" | grep -E "warning:"; then
  echo "warnings in the 32-bit build" >&2
  exit 1
fi
file "$out/fw32/tests/snake_fw_tests" | grep -q "ELF 32-bit" || { echo "not a 32-bit build" >&2; exit 1; }
ctest --test-dir "$out/fw32" --output-on-failure --no-tests=error

echo "== firmware, armhf (-Wcast-align=strict) =="
# only mbedTLS's headers from the host (arch-independent), not its x86 libc headers
mkdir -p "$out/armhf/include"
ln -sfn /usr/include/mbedtls "$out/armhf/include/mbedtls"
n=0
for f in firmware/common/*.c firmware/sensor_node/*.c firmware/head_node/*.c \
         firmware/body_node/*.c firmware/runtime/*.c firmware/sim/*.c; do
  arm-linux-gnueabihf-gcc -std=c11 -O2 -Wall -Wextra -Wpedantic -Wshadow -Wconversion \
    -Wno-sign-conversion -Wcast-align=strict -Werror \
    -Ifirmware/common -Ifirmware/hal -Ifirmware/sensor_node -Ifirmware/head_node \
    -Ifirmware/body_node -Ifirmware/runtime -Ifirmware/sim -isystem "$out/armhf/include" \
    -c "$f" -o "$out/armhf/$(basename "$f" .c).o"
  n=$((n + 1))
done
echo "armhf: $n files compiled, no warnings"
