# Env service throughput and latency through gRPC against in-process stepping
# (docs/benchmarks.md "Env service").
#   build/bin/env_grpc_bench [--seconds 3] [--rounds 15] [--only SUBSTRING]
#                            [--target HOST:PORT] [--json out.json]
aeropilot_bench(env_grpc_bench SOURCES ${CMAKE_CURRENT_LIST_DIR}/env_grpc_bench.cc
  LIBS aeropilot_env)
