#!/usr/bin/env bash
# Installs what aeropilot needs from Debian 12's archive (as root); a no-op
# when everything is there already.
set -euo pipefail

PACKAGES=(
  cmake g++ make pkg-config git ccache
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libspdlog-dev libfmt-dev libcli11-dev libyaml-cpp-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-grpcio python3-protobuf python3-numpy python3-matplotlib python3-pytest
  python3-yaml python3-venv
)
# Extra packages for the full test run (sanitizers, fuzzing, deployment test).
if [[ "${1:-}" == "--test" ]]; then
  PACKAGES+=(clang libclang-rt-14-dev openssl)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install_deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
echo "install_deps: installing ${missing[*]}"
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
