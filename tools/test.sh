#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test: the C++ suite
# and the Python suite (pytest), both through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install_deps.sh --test
bash tools/build.sh
# ctest runs the C++ tests and, one entry per file, the pytest suite
# (tests/python/CMakeLists.txt) with the venv install_deps.sh made (.venv, the
# build keeps the package installed in it fresh), each against servers it
# starts itself.
(cd build && ctest --output-on-failure -j"$(nproc)" --timeout 300)
