#include "pipescan/core/error.hpp"

namespace pipescan {

std::string DataError::format(const std::string& file, long line, const std::string& column,
                              const std::string& what) {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line);
  if (!column.empty()) s += ":" + column;
  if (!s.empty()) s += ": ";
  return s + what;
}

}  // namespace pipescan
