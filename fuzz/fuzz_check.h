// Invariant checks inside fuzz targets: a broken invariant must stop the
// fuzzer with a message and a crash input, like a sanitizer finding does.
#pragma once

#include <cstdio>
#include <cstdlib>

#define AEROPILOT_FUZZ_CHECK(cond, ...)                                      \
  do {                                                                       \
    if (!(cond)) {                                                           \
      std::fprintf(stderr, "%s:%d: invariant failed: %s: ", __FILE__,        \
                   __LINE__, #cond);                                         \
      std::fprintf(stderr, __VA_ARGS__);                                     \
      std::fprintf(stderr, "\n");                                            \
      std::abort();                                                          \
    }                                                                        \
  } while (0)
