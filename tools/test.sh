#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test: the C++ suite
# (ctest) and the Python suite (pytest, against servers it starts itself).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install_deps.sh --test
bash tools/build.sh
(cd build && ctest --output-on-failure -j"$(nproc)" --timeout 300)
AEROPILOT_BIN_DIR="$PWD/build/bin" PYTHONPATH=client/python \
  /usr/bin/python3 -m pytest -q -p no:cacheprovider tests/python
