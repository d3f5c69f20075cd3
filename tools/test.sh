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
  for pkg in libgtest-dev libeigen3-dev clang libclang-rt-14-dev; do
    dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
  fi
fi

# CPU build of PyTorch from the local wheel first, so nothing pulls a CUDA build.
"$PYTHON" -m pip install -q torch==2.13.0
"$PYTHON" -m pip install -q ".[test]"

echo "== ctest =="
cmake -S . -B build/ctest -DSNAKE_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/ctest -j "$(nproc)"
ctest --test-dir build/ctest --output-on-failure --no-tests=error

echo "== ruff =="
"$PYTHON" -m ruff check python tests tools

echo "== import layers (lint-imports, [tool.importlinter] in pyproject.toml) =="
"$PYTHON" -c "import sys; from importlinter.cli import lint_imports_command as c; sys.argv[0] = 'lint-imports'; sys.exit(c())" --no-cache

echo "== pytest =="
"$PYTHON" -m pytest

echo "== fuzz (protocol decoders, C libFuzzer + Python atheris) =="
PYTHON="$PYTHON" RUNS=1000000 bash tools/fuzz.sh
