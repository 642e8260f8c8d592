#include "pipescan/io/csv.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include "pipescan/core/error.hpp"

namespace pipescan::io {

namespace {

std::string_view trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return s.substr(b, e - b);
}

bool is_blank(std::string_view s) { return trim(s).empty(); }

// Cell text for messages: quoted, control bytes escaped, long text cut, so a binary or
// garbled file still gives a one-line readable error.
std::string quote(std::string_view s) {
  constexpr size_t kMax = 60;
  std::string out = "'";
  for (size_t i = 0; i < s.size() && i < kMax; ++i) {
    unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (s.size() > kMax) out += "...";
  return out + "'";
}

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? "," : "") + names[i];
  return s;
}

// Splits on ',' into `out`, reusing its strings (rows are read in a loop). Cells are trimmed.
void split(const std::string& line, std::vector<std::string>& out) {
  size_t n = 0, start = 0;
  std::string_view all(line);
  for (;;) {
    size_t comma = all.find(',', start);
    size_t end = comma == std::string_view::npos ? all.size() : comma;
    if (n == out.size()) out.emplace_back();
    out[n++].assign(trim(all.substr(start, end - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  out.resize(n);
}

// from_chars accepts no leading '+'; writers such as printf("%+f") emit one, so allow a
// single '+' before a digit or '.'.
const char* skip_plus(const char* b, const char* e) {
  if (e - b >= 2 && *b == '+' && (std::isdigit(static_cast<unsigned char>(b[1])) || b[1] == '.')) return b + 1;
  return b;
}

}  // namespace

CsvReader::CsvReader(const std::string& path, std::vector<std::string> required)
    : path_(path), required_(std::move(required)) {
  fp_ = std::fopen(path_.c_str(), "rb");
  if (!fp_) throw DataError(path_, std::string("cannot open: ") + std::strerror(errno));
  // The destructor does not run when the constructor throws: close here.
  try {
    const std::string expected = join(required_);
    bool newline = false;
    for (;;) {
      if (!read_line(buf_, newline)) throw DataError(path_, "empty file, expected header '" + expected + "'");
      ++line_no_;
      if (line_no_ == 1) {
        if (buf_.compare(0, 3, "\xEF\xBB\xBF") == 0) buf_.erase(0, 3);
        if (buf_.compare(0, 2, "\xFF\xFE") == 0 || buf_.compare(0, 2, "\xFE\xFF") == 0)
          throw DataError(path_, 1, "file is UTF-16, expected UTF-8");
      }
      if (!is_blank(buf_)) break;
    }
    if (buf_.find('\r') != std::string::npos)
      throw DataError(path_, line_no_, "line ends are bare CR (old Mac style), expected LF or CRLF");
    split(buf_, header_);
    bool ok = header_.size() >= required_.size() && std::equal(required_.begin(), required_.end(), header_.begin());
    if (!ok)
      throw DataError(path_, line_no_, "expected header starting with '" + expected + "', got " + quote(buf_));
  } catch (...) {
    std::fclose(fp_);
    fp_ = nullptr;
    throw;
  }
}

CsvReader::~CsvReader() {
  if (fp_) std::fclose(fp_);
}

// One physical line without its LF (and CR before it), of any length. False at end of file.
bool CsvReader::read_line(std::string& out, bool& had_newline) {
  out.clear();
  had_newline = false;
  int c;
  while ((c = getc_unlocked(fp_)) != EOF) {
    if (c == '\n') {
      had_newline = true;
      break;
    }
    out.push_back(static_cast<char>(c));
  }
  // Reading a directory, an I/O error: say so instead of treating it as end of file.
  if (c == EOF && std::ferror(fp_)) throw DataError(path_, std::string("cannot read: ") + std::strerror(errno));
  if (!had_newline && out.empty()) return false;
  if (!out.empty() && out.back() == '\r') out.pop_back();
  return true;
}

bool CsvReader::next() {
  bool newline = false;
  while (read_line(buf_, newline)) {
    ++line_no_;
    if (is_blank(buf_)) continue;
    // A crash while writing often leaves a block of zero bytes at the end of the file.
    if (buf_.find('\0') != std::string::npos) fail_row("line contains NUL bytes (corrupted or binary file?)");
    // The contract has no quoting; splitting a quoted cell on ',' would silently shift columns.
    if (buf_.find('"') != std::string::npos) fail_row("quoted fields are not supported: " + quote(buf_));
    split(buf_, fields_);
    if (fields_.size() < required_.size()) {
      std::string what = "expected " + std::to_string(required_.size()) + " fields, got " + std::to_string(fields_.size());
      fail_row(newline ? what : "truncated line: " + what);
    }
    // More cells than header names usually means a decimal comma ("1,5"): refuse to guess.
    if (fields_.size() > header_.size())
      fail_row("expected at most " + std::to_string(header_.size()) + " fields (as in the header), got " +
               std::to_string(fields_.size()));
    return true;
  }
  fields_.clear();
  return false;
}

int CsvReader::column_index(const std::string& name) const {
  auto it = std::find(header_.begin(), header_.end(), name);
  return it == header_.end() ? -1 : static_cast<int>(it - header_.begin());
}

std::string_view CsvReader::str(size_t col) const {
  return col < fields_.size() ? std::string_view(fields_[col]) : std::string_view();
}

bool CsvReader::empty_cell(size_t col) const { return col >= fields_.size() || fields_[col].empty(); }

double CsvReader::number(size_t col) const {
  std::string_view s = str(col);
  if (s.empty()) fail(col, "expected a number, got an empty cell");
  const char* e = s.data() + s.size();
  const char* b = skip_plus(s.data(), e);
  double v = 0;
  auto [p, ec] = std::from_chars(b, e, v, std::chars_format::general);
  if (ec == std::errc::result_out_of_range && p == e) fail(col, "number out of range, got " + quote(s));
  if (ec != std::errc() || p != e) fail(col, "expected a number, got " + quote(s));
  if (!std::isfinite(v)) fail(col, "expected a finite number, got " + quote(s));
  return v;
}

long long CsvReader::integer(size_t col) const {
  std::string_view s = str(col);
  if (s.empty()) fail(col, "expected an integer, got an empty cell");
  const char* e = s.data() + s.size();
  const char* b = skip_plus(s.data(), e);
  long long v = 0;
  auto [p, ec] = std::from_chars(b, e, v, 10);
  if (ec == std::errc::result_out_of_range && p == e) fail(col, "integer out of range, got " + quote(s));
  if (ec != std::errc() || p != e) fail(col, "expected an integer, got " + quote(s));
  return v;
}

void CsvReader::fail(size_t col, const std::string& what) const {
  std::string name = col < header_.size() ? header_[col] : "column " + std::to_string(col + 1);
  throw DataError(path_, line_no_, name, what);
}

void CsvReader::fail_row(const std::string& what) const { throw DataError(path_, line_no_, what); }

std::string format_double(double v) {
  if (std::isnan(v)) return "nan";  // one spelling whatever the sign or payload
  char buf[64];                     // the longest shortest form is 24 characters
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

namespace {
// format_fixed's text appended to `out` (CsvText writes it into its block without a string).
void append_fixed(std::string& out, double v, int decimals) {
  if (decimals < 0) throw std::invalid_argument("format_fixed: negative number of decimals");
  if (std::isnan(v)) {
    out += "nan";
    return;
  }
  char small[128];
  auto r = std::to_chars(small, small + sizeof small, v, std::chars_format::fixed, decimals);
  if (r.ec == std::errc()) {
    out.append(small, r.ptr);
    return;
  }
  // Huge magnitudes or many decimals: 1e308 alone has 309 integer digits.
  std::string big(330 + static_cast<size_t>(decimals), '\0');
  r = std::to_chars(big.data(), big.data() + big.size(), v, std::chars_format::fixed, decimals);
  out.append(big.data(), r.ptr);
}

// The reader has no quoting: a cell with these would shift or split columns when read back.
bool splits_columns(std::string_view cell) { return cell.find_first_of(",\"\r\n") != std::string_view::npos; }
}  // namespace

std::string format_fixed(double v, int decimals) {
  std::string s;
  append_fixed(s, v, decimals);
  return s;
}

CsvWriter::CsvWriter(const std::string& target, const std::vector<std::string>& header, bool sync)
    : file_(target, true, sync), ncols_(header.size()) {
  if (ncols_ == 0) throw std::invalid_argument("CsvWriter: empty header for " + target);
  row(header);
}

void CsvWriter::row(const std::vector<std::string>& cells) {
  if (cells.size() != ncols_)
    throw std::invalid_argument(file_.target() + ": CSV row has " + std::to_string(cells.size()) +
                                " cells, header has " + std::to_string(ncols_));
  line_.clear();
  for (size_t i = 0; i < cells.size(); ++i) {
    if (splits_columns(cells[i]))
      throw DataError(file_.target(), "cannot write cell " + quote(cells[i]) + ": contains a comma, quote or line break");
    if (i) line_ += ',';
    line_ += cells[i];
  }
  line_ += '\n';
  file_.write(line_);
}

void CsvText::sep() {
  if (cells_ == ncols_) throw std::invalid_argument("CsvText: more than " + std::to_string(ncols_) + " cells in a row");
  if (cells_++) text_ += ',';
}

CsvText& CsvText::fixed(double v, int decimals) {
  sep();
  append_fixed(text_, v, decimals);
  return *this;
}

CsvText& CsvText::fixed_or_empty(double v, int decimals) {
  if (std::isfinite(v)) return fixed(v, decimals);
  sep();
  return *this;
}

CsvText& CsvText::integer(long long v) {
  sep();
  char b[24];
  auto r = std::to_chars(b, b + sizeof b, v);
  text_.append(b, r.ptr);
  return *this;
}

CsvText& CsvText::text(std::string_view s) {
  if (splits_columns(s))
    throw std::invalid_argument("CsvText: cell " + std::string(s) + " contains a comma, quote or line break");
  sep();
  text_ += s;
  return *this;
}

void CsvText::end_row() {
  if (cells_ != ncols_)
    throw std::invalid_argument("CsvText: row has " + std::to_string(cells_) + " cells, expected " + std::to_string(ncols_));
  text_ += '\n';
  cells_ = 0;
  ++rows_;
}

void CsvWriter::write(const CsvText& rows) {
  if (rows.ncols() != ncols_)
    throw std::invalid_argument(file_.target() + ": CSV rows have " + std::to_string(rows.ncols()) + " cells, header has " +
                                std::to_string(ncols_));
  if (rows.row_open()) throw std::invalid_argument(file_.target() + ": CSV rows end in an unfinished row");
  file_.write(rows.str());
}

void CsvWriter::commit() { file_.commit(); }

}  // namespace pipescan::io
