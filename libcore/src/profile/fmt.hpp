#pragma once
// Fixed-point text for profile's messages and summaries (one definition for its sources).
#include <ios>
#include <sstream>
#include <string>

namespace pipescan::profile {

inline std::string fmt(double v, int prec = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(prec);
  s << v;
  return s.str();
}

}  // namespace pipescan::profile
