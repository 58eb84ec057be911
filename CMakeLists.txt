cmake_minimum_required(VERSION 3.20)
project(aeropilot VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Numerics independent of the build host: every build, local or image, uses
# one fixed x86-64 psABI level (x86-64-v3: AVX2 + FMA, Haswell / Zen 1 and
# later), so the same seed gives the same policy on any CPU of that level;
# "native" would let the compiler and Eigen pick other vector code (AVX-512)
# per host. Binaries refuse to start on a CPU below the level
# (util/cpu_level_check.cc). docs/benchmarks.md measures what it costs.
set(AEROPILOT_MARCH "x86-64-v3" CACHE STRING "Value for -march (empty: compiler default)")
option(AEROPILOT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(AEROPILOT_BUILD_BENCH "Build the benchmarks" ON)
option(AEROPILOT_SANITIZE "Build with ASan and UBSan" OFF)
# libFuzzer targets in fuzz/ (needs clang: CC=clang CXX=clang++; tools/ci/fuzz.sh).
option(AEROPILOT_BUILD_FUZZ "Build the libFuzzer targets" OFF)

if(AEROPILOT_MARCH)
  add_compile_options(-march=${AEROPILOT_MARCH})
endif()
# Floating-point contraction chosen explicitly, not left to the compiler's
# default: no a*b+c is fused behind the code's back (Eigen's own kernels use
# FMA explicitly where the level has it). No -ffast-math anywhere.
add_compile_options(-ffp-contract=off)
add_compile_options(-Wall -Wextra)
# Eigen with AVX-512 trips GCC 12 false positives.
add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
if(AEROPILOT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Every binary checks at start that the CPU has the level it was built for.
# The check itself is compiled for the baseline level (the last -march wins).
add_library(aeropilot_cpu_level_check OBJECT util/cpu_level_check.cc)
target_compile_definitions(aeropilot_cpu_level_check PRIVATE
  AEROPILOT_MARCH_LEVEL="${AEROPILOT_MARCH}")
target_compile_options(aeropilot_cpu_level_check PRIVATE -march=x86-64)
link_libraries(aeropilot_cpu_level_check)

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
# absl::Status / absl::StatusOr: the one error convention across library
# boundaries (Debian ships abseil with gRPC).
find_package(absl CONFIG REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)

enable_testing()

# The project's Python: the venv tools/install_deps.sh makes at <repo>/.venv
# (the client and its tests; the dm_env_rpc descriptors are read from it).
set(AEROPILOT_PYTHON ${PROJECT_SOURCE_DIR}/.venv/bin/python CACHE FILEPATH
    "The project's Python (a venv made by tools/install_deps.sh) for the client and its tests")
if(AEROPILOT_PYTHON STREQUAL "/usr/bin/python3")
  # A build directory configured before the venv existed cached Debian's
  # interpreter (the old default), which has no Gymnasium.
  set(AEROPILOT_PYTHON ${PROJECT_SOURCE_DIR}/.venv/bin/python CACHE FILEPATH
      "The project's Python (a venv made by tools/install_deps.sh) for the client and its tests"
      FORCE)
endif()

add_subdirectory(proto)
add_subdirectory(proto/dm_env_rpc)
add_subdirectory(server/sim)
add_subdirectory(server/protocol)
add_subdirectory(nn)
add_subdirectory(rpc)
add_subdirectory(metrics)
add_subdirectory(server/env)
add_subdirectory(server/dm_env_rpc)
add_subdirectory(server/eval)
add_subdirectory(trainer)
add_subdirectory(client/python)
add_subdirectory(tools/gainfit)
add_subdirectory(deploy/probes)
if(AEROPILOT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(AEROPILOT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(AEROPILOT_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
