#pragma once
// Small text helpers used across modules (one definition each).
#include <cctype>
#include <string>

namespace pipescan {

// ASCII lower case (locale-independent, as file formats need).
inline std::string lower_ascii(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Without leading and trailing white space.
inline std::string trim_space(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

}  // namespace pipescan
