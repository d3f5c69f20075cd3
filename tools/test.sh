#!/usr/bin/env bash
# Install everything the tests need, then run all of them: C++ (ctest) and Python
# (pytest), plus the linter. This is the README's test command and what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}

# System packages for the C++ tests: googletest and Eigen (Debian).
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  missing=()
  # clang + libclang-rt-14-dev: libFuzzer for the protocol decoder (tools/fuzz.sh)
  # xvfb: a virtual display for the PyBullet GUI test of --gui (tests/python/test_viewer.py)
  # libmbedtls-dev: HMAC-SHA256 of the authenticated UDP link (firmware/common/secoc.c)
  # i386 + armhf toolchains: the firmware's portable C on other ABIs (tools/check_firmware_ports.sh)
  dpkg --print-foreign-architectures | grep -qx i386 || dpkg --add-architecture i386
  for pkg in libgtest-dev libeigen3-dev clang libclang-rt-14-dev xvfb libmbedtls-dev \
             libc6-dev-i386 lib32gcc-12-dev lib32stdc++-12-dev linux-libc-dev:i386 \
             libmbedtls-dev:i386 gcc-arm-linux-gnueabihf; do
    dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
  fi
fi

# CPU build of PyTorch first, so nothing pulls a CUDA build: the local 2.13.0 wheel on the
# project's machines, or PyTorch's CPU index when TORCH_INDEX_URL is set (README).
if [ -n "${TORCH_INDEX_URL:-}" ]; then
  "$PYTHON" -m pip install -q torch --index-url "$TORCH_INDEX_URL"
else
  "$PYTHON" -m pip install -q torch==2.13.0
fi
# This project was distributed as "snake" before it became soft-snake-cpg: remove an install
# of it under the old name, which would sit next to the new one and own the same files (only
# when its summary is this project's; PyPI's unrelated "snake" is left alone, and
# tests/python/test_packaging.py reports it). grep reads all of pip's output (pipefail).
if "$PYTHON" -m pip show snake 2>/dev/null \
    | grep "^Summary: Contact-aware soft snake robot stack" >/dev/null; then
  "$PYTHON" -m pip uninstall -y -q snake
fi
"$PYTHON" -m pip install -q ".[test]"

echo "== ctest =="
cmake -S . -B build/ctest -DSNAKE_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/ctest -j "$(nproc)"
ctest --test-dir build/ctest --output-on-failure --no-tests=error

echo "== firmware on i386 (-m32) and armhf (-Wcast-align=strict) =="
bash tools/check_firmware_ports.sh build/ports

echo "== ruff =="
"$PYTHON" -m ruff check python tests tools

echo "== import layers (lint-imports, [tool.importlinter] in pyproject.toml) =="
"$PYTHON" -c "import sys; from importlinter.cli import lint_imports_command as c; sys.argv[0] = 'lint-imports'; sys.exit(c())" --no-cache

echo "== pytest =="
"$PYTHON" -m pytest

echo "== fuzz (protocol decoders, C libFuzzer + Python atheris) =="
PYTHON="$PYTHON" RUNS=1000000 bash tools/fuzz.sh
