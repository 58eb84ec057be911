# Eval service performance (issue 3 targets: 1000 robustness samples <= 2 s,
# margins at three heights <= 2 s), in-process and through gRPC.
#   build/bin/eval_bench [--benchmark_format=json]   (docs/benchmarks.md, "## Eval service")
aeropilot_bench(eval_bench SOURCES ${CMAKE_CURRENT_LIST_DIR}/eval_bench.cc
  LIBS aeropilot_eval_service)
target_compile_definitions(eval_bench PRIVATE
  AEROPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
