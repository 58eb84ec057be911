// Refuses to run a binary built for AEROPILOT_MARCH on a CPU below that level,
// with one clear line instead of a SIGILL somewhere later. Compiled for the
// baseline x86-64 level (CMakeLists.txt) and run as an ELF constructor ahead
// of the project's own static initialisers, so it never executes an
// instruction the CPU lacks. Linked into every binary of the project.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string_view>

#ifndef AEROPILOT_MARCH_LEVEL
#define AEROPILOT_MARCH_LEVEL ""
#endif

namespace {

bool Supports(const char* level) {
  __builtin_cpu_init();
  // The features that define each psABI level (as far as GCC and clang both
  // name them; __builtin_cpu_supports needs literals).
  const std::string_view l = level;
  const bool v2 = __builtin_cpu_supports("sse4.2") && __builtin_cpu_supports("ssse3") &&
                  __builtin_cpu_supports("popcnt");
  const bool v3 = v2 && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                  __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
  const bool v4 = v3 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                  __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
  if (l == "x86-64-v2") return v2;
  if (l == "x86-64-v3") return v3;
  if (l == "x86-64-v4") return v4;
  return true;  // "", "x86-64", "native" (the builder's own CPU): nothing to check
}

__attribute__((constructor(101))) void RequireCpuLevel() {
  if (Supports(AEROPILOT_MARCH_LEVEL)) return;
  std::fprintf(stderr,
               "aeropilot: this binary was built for %s (-march) and this CPU does not support "
               "it; rebuild with -DAEROPILOT_MARCH=<a level this CPU has> (docs/deploy.md)\n",
               AEROPILOT_MARCH_LEVEL);
  std::_Exit(70);  // EX_SOFTWARE: before main, so no usage-error code applies
}

}  // namespace
