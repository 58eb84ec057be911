cmake_minimum_required(VERSION 3.20)
project(aeropilot VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Images shipped to other machines must not assume the builder's CPU: the
# Dockerfile sets AEROPILOT_MARCH=x86-64-v2; local builds default to native.
set(AEROPILOT_MARCH "native" CACHE STRING "Value for -march (empty: compiler default)")
option(AEROPILOT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(AEROPILOT_BUILD_BENCH "Build the benchmarks" ON)
option(AEROPILOT_SANITIZE "Build with ASan and UBSan" OFF)
# libFuzzer targets in fuzz/ (needs clang: CC=clang CXX=clang++; tools/ci/fuzz.sh).
option(AEROPILOT_BUILD_FUZZ "Build the libFuzzer targets" OFF)

if(AEROPILOT_MARCH)
  add_compile_options(-march=${AEROPILOT_MARCH})
endif()
add_compile_options(-Wall -Wextra)
# Eigen with AVX-512 trips GCC 12 false positives.
add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
if(AEROPILOT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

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

add_subdirectory(proto)
add_subdirectory(server/sim)
add_subdirectory(server/protocol)
add_subdirectory(nn)
add_subdirectory(rpc)
add_subdirectory(server/env)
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
