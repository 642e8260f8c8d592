#pragma once
// Error types shared by every tool. The CLI harness maps them to exit codes:
// DataError -> 1 (bad or missing data), UsageError -> 2 (bad command line).
#include <stdexcept>
#include <string>

namespace pipescan {

const char* version_string();  // generated at build time from `git describe`

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Something about the data is wrong. Names the file, and where known the line (1-based)
// and column (1-based, or a column name), so the user can go straight to it.
class DataError : public Error {
 public:
  explicit DataError(const std::string& what) : Error(what) {}
  DataError(const std::string& file, const std::string& what) : Error(format(file, 0, "", what)), file_(file) {}
  DataError(const std::string& file, long line, const std::string& what)
      : Error(format(file, line, "", what)), file_(file), line_(line) {}
  DataError(const std::string& file, long line, const std::string& column, const std::string& what)
      : Error(format(file, line, column, what)), file_(file), line_(line), column_(column) {}

  const std::string& file() const { return file_; }
  long line() const { return line_; }
  const std::string& column() const { return column_; }

  static std::string format(const std::string& file, long line, const std::string& column,
                            const std::string& what);

 private:
  std::string file_;
  long line_ = 0;
  std::string column_;
};

// The command line is wrong (unknown option, missing positional, bad value).
class UsageError : public Error {
 public:
  using Error::Error;
};

}  // namespace pipescan
