#pragma once
// Reading align.json's values for compare-report's sources (libcore/src/report/compare_*.cpp).
#include <nlohmann/json.hpp>
#include <string>

#include "pipescan/report/summary.hpp"

namespace pipescan::report::compare {

// Escaped text of a JSON value: strings as they are, numbers with `d` decimals, else "n/a".
inline std::string jt(const nlohmann::json& j, const std::string& key, int d = -1) {
  if (!j.is_object()) return "n/a";
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return "n/a";
  if (it->is_string()) return html_escape(it->get<std::string>());
  if (it->is_boolean()) return it->get<bool>() ? "yes" : "no";
  if (it->is_number_integer() && d < 0) return std::to_string(it->get<long long>());
  if (it->is_number()) return fixed_text(it->get<double>(), d < 0 ? 3 : d);
  return "n/a";
}
// A number of a JSON object, else dflt.
inline double jd(const nlohmann::json& j, const std::string& key, double dflt = 0) {
  if (!j.is_object()) return dflt;
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : dflt;
}

}  // namespace pipescan::report::compare
