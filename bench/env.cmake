# Env service throughput and latency through gRPC vs in-process stepping.
#   build/bin/env_grpc_bench [--seconds 2] [--target HOST:PORT] [--json out.json]
aeropilot_bench(env_grpc_bench SOURCES ${CMAKE_CURRENT_LIST_DIR}/env_grpc_bench.cc
  LIBS aeropilot_env)
