// A reader's CSV export (ingest/reader_csv.hpp).
#include "pipescan/core/text.hpp"
#include "pipescan/ingest/reader_csv.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <fstream>

#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"

namespace pipescan::ingest {
namespace {


// Comma-separated cells; a cell in double quotes keeps its commas ("" is a quote).
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') out.back() += '"', ++i;
      else if (c == '"') quoted = false;
      else out.back() += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else if (c != '\r') {
      out.back() += c;
    }
  }
  for (std::string& s : out) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.erase(s.begin());
  }
  return out;
}

double number(const std::string& path, long line, const std::string& col, const std::string& cell) {
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  if (cell.empty() || *end != '\0' || !std::isfinite(v)) throw DataError(path, line, col, "a finite number, got '" + cell + "'");
  return v;
}

}  // namespace

std::vector<std::pair<int64_t, deploy::RfidRead>> read_reader_csv(const std::string& path, const TopicMap& map,
                                                                  bool* with_freq) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "cannot open the reader's CSV export");
  std::string text;
  long line_no = 1;
  if (!std::getline(in, text)) throw DataError(path, "an empty file, not a reader's CSV export");
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text = text.substr(3);
  const std::vector<std::string> head = cells(text);
  auto column = [&](const std::string& name, bool required) -> long {
    for (size_t i = 0; i < head.size(); ++i)
      if (lower_ascii(head[i]) == lower_ascii(name)) return long(i);
    if (required) throw DataError(path, 1, name, "a column " + name + " in the header (rfid_fields / rfid_csv_time of the topic map)");
    return -1;
  };
  const long c_time = column(map.rfid_csv_time, true), c_epc = column(map.rfid_fields.at("epc"), true);
  const long c_ant = column(map.rfid_fields.at("antenna"), true), c_rssi = column(map.rfid_fields.at("rssi"), true);
  const long c_phase = column(map.rfid_fields.at("phase"), true), c_freq = column(map.rfid_fields.at("frequency"), false);
  const double to_ns = map.rfid_csv_time_unit == "s" ? 1e9 : map.rfid_csv_time_unit == "ms" ? 1e6
                       : map.rfid_csv_time_unit == "us" ? 1e3 : 1.0;
  const double freq_scale = map.rfid_frequency_unit == "Hz" ? 1e-3 : map.rfid_frequency_unit == "MHz" ? 1e3 : 1.0;
  std::vector<std::pair<int64_t, deploy::RfidRead>> out;
  while (std::getline(in, text)) {
    ++line_no;
    if (text.empty() || text == "\r") continue;
    const std::vector<std::string> c = cells(text);
    if (long(c.size()) < long(head.size()))
      throw DataError(path, line_no, std::to_string(head.size()) + " cells, got " + std::to_string(c.size()));
    auto num = [&](long col) { return number(path, line_no, head[size_t(col)], c[size_t(col)]); };
    deploy::RfidRead r;
    std::string epc;
    for (char ch : c[size_t(c_epc)])
      if (!std::isspace(static_cast<unsigned char>(ch))) epc += char(std::toupper(static_cast<unsigned char>(ch)));
    if (epc.rfind("0X", 0) == 0) epc = epc.substr(2);
    if (epc.empty() || !std::all_of(epc.begin(), epc.end(), [](char ch) { return std::isxdigit(static_cast<unsigned char>(ch)); }))
      throw DataError(path, line_no, head[size_t(c_epc)], "an EPC of hex digits, got '" + c[size_t(c_epc)] + "'");
    r.epc = epc;
    const double ant = num(c_ant);
    if (ant < 1 || ant > 1e6 || ant != std::floor(ant))
      throw DataError(path, line_no, head[size_t(c_ant)], "an antenna (reader port) number >= 1, got " + c[size_t(c_ant)]);
    r.antenna = int(ant);
    r.rssi_dbm = num(c_rssi);
    r.phase_rad = num(c_phase) * (map.rfid_phase_unit == "deg" ? kPi / 180 : 1.0);
    if (r.phase_rad < 0 || r.phase_rad >= 2 * kPi) r.phase_rad -= 2 * kPi * std::floor(r.phase_rad / (2 * kPi));
    r.freq_khz = std::nan("");
    if (c_freq >= 0 && !c[size_t(c_freq)].empty()) {
      r.freq_khz = num(c_freq) * freq_scale;
      *with_freq = true;
    }
    const std::string& tc = c[size_t(c_time)];
    // Integer stamps (ns, us) exactly; fractions through a double.
    int64_t ns;
    const bool digits =
        !tc.empty() && tc.size() <= 19 &&
        std::all_of(tc.begin(), tc.end(), [](char ch) { return std::isdigit(static_cast<unsigned char>(ch)); });
    errno = 0;
    const long long whole = digits ? std::strtoll(tc.c_str(), nullptr, 10) : 0;
    if (digits && errno == 0 && whole <= INT64_MAX / int64_t(to_ns)) {
      ns = whole * int64_t(to_ns);
    } else {
      const double t = number(path, line_no, head[size_t(c_time)], tc) * to_ns;
      if (!(t >= 0 && t < 9e18)) throw DataError(path, line_no, head[size_t(c_time)], "a Unix time, got " + tc);
      ns = int64_t(std::llround(t));
    }
    out.push_back({ns, std::move(r)});
  }
  return out;
}

}  // namespace pipescan::ingest
