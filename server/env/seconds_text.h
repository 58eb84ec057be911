// Seconds as refusal and log messages print them ("%g": 30, 0.5, inf).
#pragma once

#include <cstdio>
#include <string>

namespace aeropilot::env {

inline std::string SecondsText(double s) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

}  // namespace aeropilot::env
