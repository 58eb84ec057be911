#include "rpc/read_text_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace aeropilot::rpc {

bool ReadTextFile(const std::string& path, const std::string& field, std::string* contents,
                  std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = field + ": cannot read '" + path + "': " + std::strerror(errno);
    return false;
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) {
    *error = field + ": error reading '" + path + "'";
    return false;
  }
  *contents = buffer.str();
  return true;
}

}  // namespace aeropilot::rpc
