#!/usr/bin/env bash
# Installs what aeropilot needs: Debian 12 packages (as root) for the C++ build,
# then the Python virtual environment <repo>/.venv with the client package and
# its test extras from PyPI (python_venv below). A no-op where everything is
# there already.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  cmake g++ make pkg-config git ccache
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libspdlog-dev libfmt-dev libcli11-dev libyaml-cpp-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  prometheus-cpp-dev libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0
  python3 python3-grpcio python3-protobuf python3-numpy python3-matplotlib python3-pytest
  python3-yaml python3-venv python3-setuptools
)
# Extra packages for the full test run (sanitizers, fuzzing, deployment test;
# a real Prometheus and promtool for tests/metrics and deploy/prometheus).
if [[ "${1:-}" == "--test" ]]; then
  PACKAGES+=(clang libclang-rt-14-dev openssl prometheus)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install_deps: all ${#PACKAGES[@]} Debian packages present"
else
  echo "install_deps: installing ${missing[*]}"
  SUDO=""
  [[ $(id -u) -ne 0 ]] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The project's Python: a venv at .venv (CMake's AEROPILOT_PYTHON) made from
# Debian's /usr/bin/python3, which python3-venv above guarantees on any Debian 12
# machine (a pyenv python3 first on PATH is a property of one image, not of
# Debian). It sees Debian's site packages for grpcio: python3-grpcio 1.51
# steps faster than PyPI's current grpcio (bench/python_grpc_compare.py,
# docs/benchmarks.md "Python client"). DeepMind's dm-env-rpc client refuses
# grpcio < 1.70 at import, so its compliance suite (tests/python/
# dm_env_rpc_test.py) runs with PyPI's grpcio from the side folder
# .venv/grpcio-pypi on its PYTHONPATH (tests/python/CMakeLists.txt).
# Everything else the package and its test, plot and docs extras need comes
# from PyPI. The package is built
# without build isolation: its stubs then come from the system protoc and
# grpc_python_plugin (setup.py), and no grpcio-tools (which would pull PyPI's
# grpcio over Debian's) enters the venv. The CMake build reinstalls the
# package the same way whenever client/python or proto/ changes. Made anew
# when its stamp differs from this script, pyproject.toml and setup.py.
python_venv() {
  local venv=.venv stamp=.venv/aeropilot-deps.sha256 want
  want=$(cat tools/install_deps.sh client/python/pyproject.toml client/python/setup.py |
         sha256sum | cut -d' ' -f1)
  if [[ -x $venv/bin/python && -f $stamp && $(cat "$stamp") == "$want" ]]; then
    echo "install_deps: $venv up to date"
    return
  fi
  local start=$SECONDS
  rm -rf "$venv"
  /usr/bin/python3 -m venv --system-site-packages "$venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip
  "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation \
    "./client/python[test,plots,docs]"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-deps \
    --target "$venv/grpcio-pypi" "grpcio>=1.70"
  # A raw HTTP/2 client for the hostile-client tests (tests/hostile: a client
  # that never opens its flow-control window, stream floods).
  "$venv/bin/python" -m pip install -q --disable-pip-version-check "h2>=4,<5"
  echo "$want" >"$stamp"
  echo "install_deps: $venv ready in $((SECONDS - start)) s ($("$venv/bin/python" -c \
    'import grpc, google.protobuf as p, gymnasium as g; print(f"grpcio {grpc.__version__}, protobuf {p.__version__}, gymnasium {g.__version__}")'))"
}
python_venv
