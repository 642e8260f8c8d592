// The CSV logs of the deployment contract: frames.csv, encoder/laser.csv, cmd.csv,
// reads.csv and tags.csv. Readers and writers share one set of row checks, so a writer
// never publishes a file that the readers would reject.
#include <cctype>
#include <climits>
#include <cmath>
#include <string_view>
#include <unordered_map>

#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::deploy {

namespace {

// Phase written with a few decimals fewer than a double holds (6.2831853072) still means 2 pi.
constexpr double kPhaseSlack = 1e-9;
constexpr long kMaxFrame = 999999;  // frame images are named with 6 digits
constexpr double kMaxSpeed = 10;    // m/s; the robot scans at 0.1-0.5
constexpr double kMinRssi = -150, kMaxRssi = 30;
constexpr double kMinFreqKhz = 100000, kMaxFreqKhz = 10000000;  // 100 MHz .. 10 GHz

const std::vector<std::string> kFramesCols = {"frame", "t_s"};
const std::vector<std::string> kOdomCols = {"t_s", "distance_m"};
const std::vector<std::string> kCmdCols = {"t_s", "speed_mps"};
const std::vector<std::string> kImuCols = {"t_s", "roll_deg", "pitch_deg"};
const std::vector<std::string> kReadsCols = {"t_s", "epc", "antenna", "rssi_dbm", "phase_rad"};
const std::vector<std::string> kReadsColsFreq = {"t_s", "epc", "antenna", "rssi_dbm", "phase_rad", "freq_khz"};
const std::vector<std::string> kTagsCols = {"epc", "chainage_m"};

std::string quote(std::string_view s) {
  constexpr size_t kMax = 60;
  std::string out = "'";
  for (size_t i = 0; i < s.size() && i < kMax; ++i) {
    unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
  }
  if (s.size() > kMax) out += "...";
  return out + "'";
}

// Where a row lives, for error messages. When reading, messages quote the file's own text;
// when writing they quote the value as it would have been written, and say nothing was.
struct Site {
  const std::string& path;
  const std::vector<std::string>& cols;
  const io::CsvReader* reader;  // null when writing
  long line;

  [[noreturn]] void fail(size_t col, const std::string& what) const {
    throw DataError(path, line, cols[col], reader ? what : what + " (nothing written)");
  }
  std::string text(size_t col, double v) const {
    return reader ? std::string(reader->str(col)) : io::format_double(v);
  }
  // Readers get finiteness from CsvReader::number; writers must check it themselves.
  void finite(size_t col, double v) const {
    if (!std::isfinite(v)) fail(col, "expected a finite number, got '" + io::format_double(v) + "'");
  }
};

Site reading(const io::CsvReader& r) { return Site{r.path(), r.header(), &r, r.line()}; }

// t_s must never decrease (equal stamps are fine: several reads can share a clock tick).
class TimeOrder {
 public:
  void check(const Site& s, size_t col, double t) {
    s.finite(col, t);
    if (has_ && t < prev_)
      s.fail(col, "time goes backwards: " + s.cols[col] + " " + s.text(col, t) + " after " +
                      (s.reader ? prev_text_ : io::format_double(prev_)));
    if (!has_) first_ = t;
    if (const std::string why = log_span_problem(first_, t); !why.empty()) s.fail(col, why);
    has_ = true;
    prev_ = t;
    if (s.reader) prev_text_.assign(s.reader->str(col));
  }

 private:
  bool has_ = false;
  double prev_ = 0, first_ = 0;
  std::string prev_text_;
};

// Upper-case hex; EPCs from different readers differ only in case, and tags.csv must match reads.csv.
std::string normalize_epc(const Site& s, size_t col, std::string_view epc) {
  if (epc.empty()) s.fail(col, "empty EPC, expected hex text");
  std::string out(epc);
  for (char& c : out) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) s.fail(col, "expected the EPC as hex text, got " + quote(epc));
    c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return out;
}

class FrameOrder {
 public:
  void check(const Site& s, FrameStamp& f) {
    if (f.frame < 0 || f.frame > kMaxFrame)
      s.fail(0, "frame number must be 0.." + std::to_string(kMaxFrame) + " (6 digits), got " + s.text(0, f.frame));
    if (has_ && f.frame <= prev_)
      s.fail(0, "frame numbers must increase: " + s.text(0, f.frame) + " after " + std::to_string(prev_));
    has_ = true;
    prev_ = f.frame;
    time_.check(s, 1, f.t_s);
  }

 private:
  bool has_ = false;
  long prev_ = 0;
  TimeOrder time_;
};

void check_odom(const Site& s, TimeOrder& time, const OdomSample& o) {
  time.check(s, 0, o.t_s);
  s.finite(1, o.distance_m);
}

void check_cmd(const Site& s, TimeOrder& time, const SpeedCmd& c) {
  time.check(s, 0, c.t_s);
  s.finite(1, c.speed_mps);
  if (!(std::abs(c.speed_mps) < kMaxSpeed))
    s.fail(1, "implausible speed: " + s.text(1, c.speed_mps) + " m/s (expected |speed| < 10)");
}

void check_imu(const Site& s, TimeOrder& time, const ImuSample& m) {
  time.check(s, 0, m.t_s);
  s.finite(1, m.roll_deg);
  s.finite(2, m.pitch_deg);
  if (!(std::abs(m.roll_deg) <= 180)) s.fail(1, "a roll angle in [-180, 180] deg, got " + s.text(1, m.roll_deg));
  if (!(std::abs(m.pitch_deg) <= 90)) s.fail(2, "a pitch angle in [-90, 90] deg, got " + s.text(2, m.pitch_deg));
}

// Checks one read and normalises it: EPC upper case, phase 2 pi (and rounding slack) to 0.
// `freq_col` is the index of freq_khz, or -1 when the file has no such column.
void check_read(const Site& s, TimeOrder& time, RfidRead& r, int freq_col) {
  time.check(s, 0, r.t_s);
  r.epc = normalize_epc(s, 1, r.epc);
  if (r.antenna < 1) s.fail(2, "antenna (reader port) must be >= 1, got " + std::to_string(r.antenna));
  s.finite(3, r.rssi_dbm);
  if (r.rssi_dbm < kMinRssi || r.rssi_dbm > kMaxRssi)
    s.fail(3, "absurd RSSI: " + s.text(3, r.rssi_dbm) + " dBm (expected -150..30)");
  s.finite(4, r.phase_rad);
  if (r.phase_rad < -kPhaseSlack || r.phase_rad > kTwoPi + kPhaseSlack)
    s.fail(4, "phase out of range: " + s.text(4, r.phase_rad) + " rad (expected 0..2*pi)");
  if (!(r.phase_rad > 0) || r.phase_rad >= kTwoPi) r.phase_rad = 0;  // same angle; also turns -0 into +0
  if (freq_col >= 0 && !std::isnan(r.freq_khz)) {
    const size_t c = static_cast<size_t>(freq_col);
    s.finite(c, r.freq_khz);
    if (r.freq_khz < kMinFreqKhz || r.freq_khz > kMaxFreqKhz)
      s.fail(c, "implausible carrier frequency: " + s.text(c, r.freq_khz) +
                    " kHz (expected 100000..10000000 kHz, e.g. 915250)");
  }
}

// Duplicates are looked up after normalisation, so "e200" and "E200" are the same tag.
class TagSet {
 public:
  void check(const Site& s, TagPosition& t) {
    t.epc = normalize_epc(s, 0, t.epc);
    s.finite(1, t.chainage_m);
    auto [it, inserted] = lines_.emplace(t.epc, s.line);
    if (!inserted)
      s.fail(0, "duplicate tag " + t.epc + ", already on line " + std::to_string(it->second));
  }

 private:
  std::unordered_map<std::string, long> lines_;
};

Site writing(const std::string& path, const std::vector<std::string>& cols, size_t row_index) {
  return Site{path, cols, nullptr, static_cast<long>(row_index) + 2};  // line 1 is the header
}

}  // namespace

std::vector<FrameStamp> read_frames_csv(const std::string& path) {
  io::CsvReader r(path, kFramesCols);
  std::vector<FrameStamp> out;
  FrameOrder order;
  while (r.next()) {
    long long frame = r.integer(0);
    if (frame < LONG_MIN || frame > LONG_MAX) r.fail(0, "frame number out of range, got " + std::string(r.str(0)));
    FrameStamp f{static_cast<long>(frame), r.number(1)};
    order.check(reading(r), f);
    out.push_back(f);
  }
  return out;
}

std::vector<OdomSample> read_odometry_csv(const std::string& path) {
  io::CsvReader r(path, kOdomCols);
  std::vector<OdomSample> out;
  TimeOrder time;
  while (r.next()) {
    OdomSample o{r.number(0), r.number(1)};
    check_odom(reading(r), time, o);
    out.push_back(o);
  }
  return out;
}

std::vector<SpeedCmd> read_cmd_csv(const std::string& path) {
  io::CsvReader r(path, kCmdCols);
  std::vector<SpeedCmd> out;
  TimeOrder time;
  while (r.next()) {
    SpeedCmd c{r.number(0), r.number(1)};
    check_cmd(reading(r), time, c);
    out.push_back(c);
  }
  return out;
}

std::vector<ImuSample> read_imu_csv(const std::string& path) {
  io::CsvReader r(path, kImuCols);
  std::vector<ImuSample> out;
  TimeOrder time;
  while (r.next()) {
    ImuSample m{r.number(0), r.number(1), r.number(2)};
    check_imu(reading(r), time, m);
    out.push_back(m);
  }
  return out;
}

std::vector<RfidRead> read_reads_csv(const std::string& path) {
  io::CsvReader r(path, kReadsCols);
  const int freq_col = r.column_index("freq_khz");
  std::vector<RfidRead> out;
  TimeOrder time;
  while (r.next()) {
    RfidRead rd;
    rd.t_s = r.number(0);
    rd.epc = std::string(r.str(1));
    const long long antenna = r.integer(2);
    // Range-check before narrowing to int; check_read repeats the >= 1 test for writers.
    if (antenna < 1) r.fail(2, "antenna (reader port) must be >= 1, got " + std::string(r.str(2)));
    if (antenna > INT_MAX) r.fail(2, "antenna (reader port) out of range, got " + std::string(r.str(2)));
    rd.antenna = static_cast<int>(antenna);
    rd.rssi_dbm = r.number(3);
    rd.phase_rad = r.number(4);
    // An empty freq_khz cell means the reader did not report the channel for that read.
    rd.freq_khz = (freq_col < 0 || r.empty_cell(static_cast<size_t>(freq_col)))
                      ? std::nan("")
                      : r.number(static_cast<size_t>(freq_col));
    check_read(reading(r), time, rd, freq_col);
    out.push_back(std::move(rd));
  }
  return out;
}

std::vector<TagPosition> read_tags_csv(const std::string& path) {
  io::CsvReader r(path, kTagsCols);
  std::vector<TagPosition> out;
  TagSet tags;
  while (r.next()) {
    TagPosition t{std::string(r.str(0)), r.number(1)};
    tags.check(reading(r), t);
    out.push_back(std::move(t));
  }
  return out;
}

void write_frames_csv(const std::string& path, const std::vector<FrameStamp>& rows) {
  io::CsvWriter w(path, kFramesCols);
  FrameOrder order;
  for (size_t i = 0; i < rows.size(); ++i) {
    FrameStamp f = rows[i];
    order.check(writing(path, kFramesCols, i), f);
    w.row({std::to_string(f.frame), io::format_double(f.t_s)});
  }
  w.commit();
}

void write_odometry_csv(const std::string& path, const std::vector<OdomSample>& rows) {
  io::CsvWriter w(path, kOdomCols);
  TimeOrder time;
  for (size_t i = 0; i < rows.size(); ++i) {
    check_odom(writing(path, kOdomCols, i), time, rows[i]);
    w.row({io::format_double(rows[i].t_s), io::format_double(rows[i].distance_m)});
  }
  w.commit();
}

void write_cmd_csv(const std::string& path, const std::vector<SpeedCmd>& rows) {
  io::CsvWriter w(path, kCmdCols);
  TimeOrder time;
  for (size_t i = 0; i < rows.size(); ++i) {
    check_cmd(writing(path, kCmdCols, i), time, rows[i]);
    w.row({io::format_double(rows[i].t_s), io::format_double(rows[i].speed_mps)});
  }
  w.commit();
}

void write_imu_csv(const std::string& path, const std::vector<ImuSample>& rows) {
  io::CsvWriter w(path, kImuCols);
  TimeOrder time;
  for (size_t i = 0; i < rows.size(); ++i) {
    check_imu(writing(path, kImuCols, i), time, rows[i]);
    w.row({io::format_double(rows[i].t_s), io::format_double(rows[i].roll_deg), io::format_double(rows[i].pitch_deg)});
  }
  w.commit();
}

void write_reads_csv(const std::string& path, const std::vector<RfidRead>& rows, bool with_freq) {
  const std::vector<std::string>& cols = with_freq ? kReadsColsFreq : kReadsCols;
  io::CsvWriter w(path, cols);
  TimeOrder time;
  std::vector<std::string> cells;
  for (size_t i = 0; i < rows.size(); ++i) {
    RfidRead r = rows[i];
    check_read(writing(path, cols, i), time, r, with_freq ? 5 : -1);
    cells = {io::format_double(r.t_s), r.epc, std::to_string(r.antenna), io::format_double(r.rssi_dbm),
             io::format_double(r.phase_rad)};
    // NaN (channel unknown) is written as an empty cell, which the reader turns back into NaN.
    if (with_freq) cells.push_back(std::isnan(r.freq_khz) ? "" : io::format_double(r.freq_khz));
    w.row(cells);
  }
  w.commit();
}

void write_tags_csv(const std::string& path, const std::vector<TagPosition>& rows) {
  io::CsvWriter w(path, kTagsCols);
  TagSet tags;
  for (size_t i = 0; i < rows.size(); ++i) {
    TagPosition t = rows[i];
    tags.check(writing(path, kTagsCols, i), t);
    w.row({t.epc, io::format_double(t.chainage_m)});
  }
  w.commit();
}

}  // namespace pipescan::deploy
