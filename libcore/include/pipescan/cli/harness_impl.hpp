#pragma once
// Template parts of harness.hpp.
#include <sstream>
#include <type_traits>

#include "pipescan/core/error.hpp"

namespace pipescan::cli {

std::string format_option_value(double v);  // shortest round-trip text

template <class T>
std::string OptionSet::text_of(const T& v) {
  if constexpr (std::is_floating_point_v<T>) {
    return format_option_value(double(v));
  } else if constexpr (std::is_same_v<T, std::string>) {
    return v.empty() ? std::string("\"\"") : v;
  } else {
    std::ostringstream s;
    s << v;
    return s.str();
  }
}

template <class T>
OptionSet& OptionSet::add(const std::string& name, T& value, const std::string& unit, const std::string& help) {
  namespace po = boost::program_options;
  Entry e;
  e.name = name;
  e.unit = unit;
  e.help = help;
  e.default_text = text_of(value);
  if constexpr (std::is_floating_point_v<T>) e.value_name = unit.empty() ? "X" : unit;
  else if constexpr (std::is_integral_v<T>) e.value_name = unit.empty() ? "N" : unit;
  else e.value_name = unit.empty() ? "TEXT" : unit;
  const T* p = &value;
  e.value = [p]() { return nlohmann::json(*p); };
  desc_.add_options()(name.c_str(), po::value<T>(&value)->default_value(value, e.default_text), help.c_str());
  entries_.push_back(std::move(e));
  return *this;
}

template <class T>
OptionSet& OptionSet::add(const std::string& name, T& value, const std::string& unit, const std::string& help,
                          T lo, T hi) {
  add(name, value, unit, help);
  Entry& e = entries_.back();
  e.help += " (" + text_of(lo) + ".." + text_of(hi) + ")";
  const T* p = &value;
  std::string n = name, u = unit;
  e.check = [p, lo, hi, n, u]() {
    if (!(*p >= lo && *p <= hi))
      throw UsageError("--" + n + ": expected a value in [" + text_of(lo) + ", " + text_of(hi) + "]" +
                       (u.empty() ? "" : " " + u) + ", got " + text_of(*p));
  };
  return *this;
}

}  // namespace pipescan::cli
