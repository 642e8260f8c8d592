#pragma once
// Strict CSV for the deployment contract: one header row whose leading columns must be
// exactly the expected names (extra columns allowed after them), '.' decimals, UTF-8 with an
// optional BOM, LF or CRLF line ends. Every error names file, line and column.
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pipescan/io/atomic_file.hpp"

namespace pipescan::io {

class CsvReader {
 public:
  // Opens `path` and checks the header. Throws DataError on a missing/empty file or a header
  // whose first columns are not `required` in that order.
  CsvReader(const std::string& path, std::vector<std::string> required);
  ~CsvReader();
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  // Advances to the next data row; false at end of file. Blank lines are skipped. A row with
  // fewer fields than the required columns (e.g. a truncated last line) throws.
  bool next();

  const std::string& path() const { return path_; }
  long line() const { return line_no_; }                       // 1-based line of the current row
  const std::vector<std::string>& header() const { return header_; }
  int column_index(const std::string& name) const;              // -1 when absent
  size_t num_fields() const { return fields_.size(); }

  std::string_view str(size_t col) const;                       // raw cell text
  double number(size_t col) const;                               // strict finite double
  long long integer(size_t col) const;                           // strict integer
  bool empty_cell(size_t col) const;                             // missing or empty optional cell

  // Throws DataError "<path>:<line>:<column name>: <what>".
  [[noreturn]] void fail(size_t col, const std::string& what) const;
  [[noreturn]] void fail_row(const std::string& what) const;    // names the line only

 private:
  std::string path_;
  std::vector<std::string> required_, header_;
  std::vector<std::string> fields_;
  std::FILE* fp_ = nullptr;
  long line_no_ = 0;
  std::string buf_;
  bool read_line(std::string& out, bool& had_newline);
};

// Shortest text that reads back to the same double ("0.1", "1e-07"); deterministic.
std::string format_double(double v);
// Fixed decimals ("12.300"), for columns where a fixed resolution reads better.
std::string format_fixed(double v, int decimals);

// Writes a CSV atomically: header first, rows, then commit() publishes the file.
// Rows of numbers formatted into one text block, on any thread, without a string per cell;
// CsvWriter::write() appends the block in order. Cells are numbers or checked text, so the
// block needs no quoting. fixed() writes what format_fixed() returns.
class CsvText {
 public:
  explicit CsvText(size_t ncols) : ncols_(ncols) {}
  CsvText& fixed(double v, int decimals);
  CsvText& fixed_or_empty(double v, int decimals);  // empty cell when v is not finite
  CsvText& integer(long long v);
  CsvText& text(std::string_view s);                 // throws on a comma, quote or line break
  void end_row();                                    // throws when the row's cell count is not ncols
  size_t ncols() const { return ncols_; }
  size_t rows() const { return rows_; }
  bool row_open() const { return cells_ != 0; }
  const std::string& str() const { return text_; }
  void reserve(size_t bytes) { text_.reserve(bytes); }

 private:
  size_t ncols_, cells_ = 0, rows_ = 0;
  std::string text_;
  void sep();
};

class CsvWriter {
 public:
  CsvWriter(const std::string& target, const std::vector<std::string>& header, bool sync = true);
  // Cells already formatted as text; count must match the header.
  void row(const std::vector<std::string>& cells);
  // Whole rows made by a CsvText of the same column count.
  void write(const CsvText& rows);
  void commit();

 private:
  AtomicFile file_;
  size_t ncols_;
  std::string line_;
};

}  // namespace pipescan::io
