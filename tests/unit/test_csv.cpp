// CsvReader / CsvWriter / number formatting: every rejection is checked by its exact message.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using pipescan::io::CsvReader;
using pipescan::io::CsvWriter;
using pipescan::io::format_double;
using pipescan::io::format_fixed;
using pipescan::test::TempDir;
using pipescan::test::data_error;
using pipescan::test::write_file;

namespace {

const std::vector<std::string> kOdom = {"t_s", "distance_m"};

// Reads every row as two numbers.
std::vector<std::pair<double, double>> read_pairs(const std::string& path) {
  CsvReader r(path, kOdom);
  std::vector<std::pair<double, double>> out;
  while (r.next()) out.emplace_back(r.number(0), r.number(1));
  return out;
}

}  // namespace

TEST(CsvReader, ReadsRowsAndLineNumbers) {
  TempDir d;
  const std::string p = d.file("a.csv");
  write_file(p, "t_s,distance_m\n0,0\n0.5,0.1\n1e1,-2.5\n");
  CsvReader r(p, kOdom);
  EXPECT_EQ(r.path(), p);
  ASSERT_EQ(r.header(), kOdom);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line(), 2);
  EXPECT_EQ(r.number(0), 0.0);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line(), 3);
  EXPECT_EQ(r.number(0), 0.5);
  EXPECT_EQ(r.number(1), 0.1);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.number(0), 10.0);
  EXPECT_EQ(r.number(1), -2.5);
  EXPECT_EQ(r.str(1), "-2.5");
  EXPECT_FALSE(r.next());
  EXPECT_FALSE(r.next());  // stays at end
}

TEST(CsvReader, MissingFile) {
  TempDir d;
  const std::string p = d.file("nope.csv");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }), p + ": cannot open: No such file or directory");
}

TEST(CsvReader, DirectoryIsNotAFile) {
  TempDir d;
  EXPECT_EQ(data_error([&] { read_pairs(d.path()); }), d.path() + ": cannot read: Is a directory");
}

TEST(CsvReader, EmptyFile) {
  TempDir d;
  const std::string p = d.file("e.csv");
  write_file(p, "");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }), p + ": empty file, expected header 't_s,distance_m'");
  // Only a BOM and blank lines is just as empty.
  write_file(p, "\xEF\xBB\xBF\n  \r\n\n");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }), p + ": empty file, expected header 't_s,distance_m'");
}

TEST(CsvReader, HeaderOnlyHasNoRows) {
  TempDir d;
  const std::string p = d.file("h.csv");
  write_file(p, "t_s,distance_m");  // no newline either
  CsvReader r(p, kOdom);
  EXPECT_FALSE(r.next());
}

TEST(CsvReader, HeaderMismatch) {
  TempDir d;
  const std::string p = d.file("h.csv");
  write_file(p, "t,dist\n0,0\n");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }),
            p + ":1: expected header starting with 't_s,distance_m', got 't,dist'");
  // Right names in the wrong order.
  write_file(p, "distance_m,t_s\n");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }),
            p + ":1: expected header starting with 't_s,distance_m', got 'distance_m,t_s'");
  // Too few columns.
  write_file(p, "t_s\n");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }),
            p + ":1: expected header starting with 't_s,distance_m', got 't_s'");
  // Case matters: the contract's names are exact.
  write_file(p, "T_S,distance_m\n");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }),
            p + ":1: expected header starting with 't_s,distance_m', got 'T_S,distance_m'");
}

TEST(CsvReader, HeaderMismatchNamesItsLineAfterBlankLines) {
  TempDir d;
  const std::string p = d.file("h.csv");
  write_file(p, "\n\nt,dist\n");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }),
            p + ":3: expected header starting with 't_s,distance_m', got 't,dist'");
}

TEST(CsvReader, DataErrorCarriesFileLineColumn) {
  TempDir d;
  const std::string p = d.file("n.csv");
  write_file(p, "t_s,distance_m\n0,0\n1,abc\n");
  CsvReader r(p, kOdom);
  ASSERT_TRUE(r.next());
  ASSERT_TRUE(r.next());
  try {
    r.number(1);
    FAIL() << "no exception";
  } catch (const pipescan::DataError& e) {
    EXPECT_EQ(e.file(), p);
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.column(), "distance_m");
    EXPECT_EQ(std::string(e.what()), p + ":3:distance_m: expected a number, got 'abc'");
  }
}

TEST(CsvReader, NonNumberCells) {
  TempDir d;
  const std::string p = d.file("n.csv");
  auto first_error = [&](const std::string& cell) {
    write_file(p, "t_s,distance_m\n" + cell + ",0\n");
    return data_error([&] { read_pairs(p); });
  };
  EXPECT_EQ(first_error("abc"), p + ":2:t_s: expected a number, got 'abc'");
  EXPECT_EQ(first_error("1.5x"), p + ":2:t_s: expected a number, got '1.5x'");   // trailing junk
  EXPECT_EQ(first_error("x1.5"), p + ":2:t_s: expected a number, got 'x1.5'");   // leading junk
  EXPECT_EQ(first_error("1 5"), p + ":2:t_s: expected a number, got '1 5'");     // inner space
  EXPECT_EQ(first_error("0x10"), p + ":2:t_s: expected a number, got '0x10'");   // no hex
  EXPECT_EQ(first_error("1.5.2"), p + ":2:t_s: expected a number, got '1.5.2'");
  EXPECT_EQ(first_error("--1"), p + ":2:t_s: expected a number, got '--1'");
  EXPECT_EQ(first_error("+"), p + ":2:t_s: expected a number, got '+'");
  EXPECT_EQ(first_error(""), p + ":2:t_s: expected a number, got an empty cell");
  EXPECT_EQ(first_error("1e999"), p + ":2:t_s: number out of range, got '1e999'");
}

TEST(CsvReader, NanAndInfAreRejected) {
  TempDir d;
  const std::string p = d.file("n.csv");
  for (const std::string cell : {"nan", "NaN", "-nan", "inf", "-inf", "Infinity"}) {
    write_file(p, "t_s,distance_m\n0,0\n1," + cell + "\n");
    EXPECT_EQ(data_error([&] { read_pairs(p); }), p + ":3:distance_m: expected a finite number, got '" + cell + "'")
        << cell;
  }
}

TEST(CsvReader, SurroundingSpacesAndPlusSignAreAccepted) {
  TempDir d;
  const std::string p = d.file("s.csv");
  write_file(p, " t_s , distance_m\n  1.25\t, +3 \n");
  auto rows = read_pairs(p);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].first, 1.25);
  EXPECT_EQ(rows[0].second, 3.0);
}

TEST(CsvReader, Utf8BomIsAccepted) {
  TempDir d;
  const std::string p = d.file("bom.csv");
  write_file(p, "\xEF\xBB\xBFt_s,distance_m\n1,2\n");
  auto rows = read_pairs(p);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].second, 2.0);
}

TEST(CsvReader, Utf16IsRejected) {
  TempDir d;
  const std::string p = d.file("u16.csv");
  write_file(p, std::string("\xFF\xFEt\0_\0s\0", 8));
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }), p + ":1: file is UTF-16, expected UTF-8");
}

TEST(CsvReader, CrlfIsAccepted) {
  TempDir d;
  const std::string p = d.file("crlf.csv");
  write_file(p, "t_s,distance_m\r\n1,2\r\n\r\n3,4\r\n");
  CsvReader r(p, kOdom);
  EXPECT_EQ(r.header(), kOdom);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.str(1), "2");
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line(), 4);
  EXPECT_EQ(r.number(1), 4.0);
  EXPECT_FALSE(r.next());
}

TEST(CsvReader, BareCrLineEndsAreRejected) {
  TempDir d;
  const std::string p = d.file("cr.csv");
  write_file(p, "t_s,distance_m\r1,2\r");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }),
            p + ":1: line ends are bare CR (old Mac style), expected LF or CRLF");
}

TEST(CsvReader, BlankLinesAreSkippedAndCounted) {
  TempDir d;
  const std::string p = d.file("b.csv");
  write_file(p, "t_s,distance_m\n\n1,2\n   \n\t\n3,x\n");
  CsvReader r(p, kOdom);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line(), 3);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line(), 6);
  EXPECT_EQ(data_error([&] { r.number(1); }), p + ":6:distance_m: expected a number, got 'x'");
}

TEST(CsvReader, ExtraColumnsAreAccepted) {
  TempDir d;
  const std::string p = d.file("x.csv");
  write_file(p, "t_s,distance_m,quality,note\n1,2,0.9,ok\n3,4\n5,6,0.5,\n");
  CsvReader r(p, kOdom);
  EXPECT_EQ(r.header().size(), 4u);
  EXPECT_EQ(r.column_index("quality"), 2);
  EXPECT_EQ(r.column_index("distance_m"), 1);
  EXPECT_EQ(r.column_index("missing"), -1);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.num_fields(), 4u);
  EXPECT_EQ(r.number(2), 0.9);
  EXPECT_EQ(r.str(3), "ok");
  EXPECT_FALSE(r.empty_cell(3));
  ASSERT_TRUE(r.next());  // optional cells may be left off entirely
  EXPECT_EQ(r.num_fields(), 2u);
  EXPECT_TRUE(r.empty_cell(2));
  EXPECT_EQ(r.str(2), "");
  ASSERT_TRUE(r.next());
  EXPECT_TRUE(r.empty_cell(3));
  EXPECT_FALSE(r.next());
}

TEST(CsvReader, TooFewFields) {
  TempDir d;
  const std::string p = d.file("f.csv");
  write_file(p, "t_s,distance_m\n1,2\n3\n5,6\n");
  EXPECT_EQ(data_error([&] { read_pairs(p); }), p + ":3: expected 2 fields, got 1");
}

TEST(CsvReader, TruncatedLastLine) {
  TempDir d;
  const std::string p = d.file("t.csv");
  write_file(p, "t_s,distance_m\n1,2\n3");
  EXPECT_EQ(data_error([&] { read_pairs(p); }), p + ":3: truncated line: expected 2 fields, got 1");
}

TEST(CsvReader, LastLineWithoutNewlineIsFineWhenComplete) {
  TempDir d;
  const std::string p = d.file("t.csv");
  write_file(p, "t_s,distance_m\n1,2\n3,4");
  auto rows = read_pairs(p);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].second, 4.0);
}

TEST(CsvReader, MoreFieldsThanHeader) {
  TempDir d;
  const std::string p = d.file("m.csv");
  write_file(p, "t_s,distance_m\n1,2,5\n");  // decimal comma: 2,5
  EXPECT_EQ(data_error([&] { read_pairs(p); }), p + ":2: expected at most 2 fields (as in the header), got 3");
}

TEST(CsvReader, QuotesAreRejected) {
  TempDir d;
  const std::string p = d.file("q.csv");
  write_file(p, "t_s,distance_m\n\"1\",2\n");
  EXPECT_EQ(data_error([&] { read_pairs(p); }), p + ":2: quoted fields are not supported: '\"1\",2'");
}

TEST(CsvReader, NulBytesAreRejected) {
  TempDir d;
  const std::string p = d.file("z.csv");
  write_file(p, std::string("t_s,distance_m\n1,2\n\0\0\0\0", 23));
  EXPECT_EQ(data_error([&] { read_pairs(p); }), p + ":3: line contains NUL bytes (corrupted or binary file?)");
}

TEST(CsvReader, Integers) {
  TempDir d;
  const std::string p = d.file("i.csv");
  write_file(p, "frame,t_s\n12,0\n-3,0\n+4,0\n1.5,0\n99999999999999999999,0\n,0\n7x,0\n");
  CsvReader r(p, {"frame", "t_s"});
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.integer(0), 12);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.integer(0), -3);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.integer(0), 4);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(data_error([&] { r.integer(0); }), p + ":5:frame: expected an integer, got '1.5'");
  ASSERT_TRUE(r.next());
  EXPECT_EQ(data_error([&] { r.integer(0); }), p + ":6:frame: integer out of range, got '99999999999999999999'");
  ASSERT_TRUE(r.next());
  EXPECT_EQ(data_error([&] { r.integer(0); }), p + ":7:frame: expected an integer, got an empty cell");
  ASSERT_TRUE(r.next());
  EXPECT_EQ(data_error([&] { r.integer(0); }), p + ":8:frame: expected an integer, got '7x'");
}

TEST(CsvReader, FailNamesColumn) {
  TempDir d;
  const std::string p = d.file("f.csv");
  write_file(p, "t_s,distance_m\n1,2\n");
  CsvReader r(p, kOdom);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(data_error([&] { r.fail(1, "too far"); }), p + ":2:distance_m: too far");
  EXPECT_EQ(data_error([&] { r.fail_row("bad row"); }), p + ":2: bad row");
}

TEST(CsvReader, VeryLongLines) {
  TempDir d;
  const std::string p = d.file("long.csv");
  const std::string note(1 << 20, 'a');  // 1 MiB cell: no line length limit
  write_file(p, "t_s,distance_m,note\n1,2," + note + "\n3,4,b\n");
  CsvReader r(p, kOdom);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.str(2).size(), note.size());
  EXPECT_EQ(r.number(1), 2.0);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line(), 3);
  EXPECT_EQ(r.str(2), "b");
}

TEST(CsvReader, LongGarbageIsCutInMessages) {
  TempDir d;
  const std::string p = d.file("g.csv");
  write_file(p, std::string(100, 'x') + "\x01\n");
  EXPECT_EQ(data_error([&] { CsvReader r(p, kOdom); }),
            p + ":1: expected header starting with 't_s,distance_m', got '" + std::string(60, 'x') + "...'");
}

TEST(CsvFormat, ShortestRoundTrip) {
  EXPECT_EQ(format_double(0.1), "0.1");
  EXPECT_EQ(format_double(1e-7), "1e-07");
  EXPECT_EQ(format_double(0), "0");
  EXPECT_EQ(format_double(-2.5), "-2.5");
  EXPECT_EQ(format_double(123.456), "123.456");
  EXPECT_EQ(format_double(1.0 / 3.0), "0.3333333333333333");
  EXPECT_EQ(format_double(915250), "915250");
  EXPECT_EQ(format_double(std::nan("")), "nan");
  EXPECT_EQ(format_double(-std::nan("")), "nan");
  EXPECT_EQ(format_double(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(format_double(-std::numeric_limits<double>::infinity()), "-inf");
}

TEST(CsvFormat, RandomDoublesRoundTripExactly) {
  std::mt19937_64 rng(12345);
  int checked = 0;
  for (int i = 0; i < 20000; ++i) {
    uint64_t bits = rng();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    if (!std::isfinite(v)) continue;
    const std::string s = format_double(v);
    double back = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), back);
    ASSERT_EQ(ec, std::errc()) << s;
    ASSERT_EQ(p, s.data() + s.size()) << s;
    uint64_t back_bits;
    std::memcpy(&back_bits, &back, sizeof back);
    ASSERT_EQ(back_bits, bits) << s;
    ++checked;
  }
  EXPECT_GT(checked, 19000);
}

TEST(CsvFormat, Fixed) {
  EXPECT_EQ(format_fixed(12.3, 3), "12.300");
  EXPECT_EQ(format_fixed(2.5, 0), "2");  // round half to even, as to_chars does
  EXPECT_EQ(format_fixed(-0.125, 2), "-0.12");
  EXPECT_EQ(format_fixed(1e20, 1), "100000000000000000000.0");
  EXPECT_EQ(format_fixed(1e300, 2).size(), 301u + 3u);
  EXPECT_EQ(format_fixed(std::nan(""), 2), "nan");
  EXPECT_THROW(format_fixed(1, -1), std::invalid_argument);
}

TEST(CsvWriter, WritesHeaderAndRows) {
  TempDir d;
  const std::string p = d.file("sub/dir/w.csv");  // parent folders are created
  CsvWriter w(p, kOdom, false);
  w.row({"0", "0.5"});
  w.row({format_double(1.25), format_fixed(3, 2)});
  EXPECT_FALSE(std::filesystem::exists(p));  // nothing visible before commit
  w.commit();
  EXPECT_EQ(pipescan::test::read_file(p), "t_s,distance_m\n0,0.5\n1.25,3.00\n");
}

TEST(CsvWriter, UncommittedWriterLeavesNoFile) {
  TempDir d;
  const std::string p = d.file("w.csv");
  {
    CsvWriter w(p, kOdom, false);
    w.row({"1", "2"});
  }
  EXPECT_FALSE(std::filesystem::exists(p));
  EXPECT_TRUE(std::filesystem::is_empty(d.path()));  // temp file removed as well
}

TEST(CsvWriter, CellCountMustMatchHeader) {
  TempDir d;
  const std::string p = d.file("w.csv");
  CsvWriter w(p, kOdom, false);
  try {
    w.row({"1"});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), p + ": CSV row has 1 cells, header has 2");
  }
  EXPECT_THROW(w.row({"1", "2", "3"}), std::invalid_argument);
}

TEST(CsvWriter, RefusesCellsTheReaderCouldNotSplit) {
  TempDir d;
  const std::string p = d.file("w.csv");
  CsvWriter w(p, kOdom, false);
  EXPECT_EQ(data_error([&] { w.row({"1,5", "2"}); }),
            p + ": cannot write cell '1,5': contains a comma, quote or line break");
  EXPECT_EQ(data_error([&] { w.row({"1", "a\nb"}); }),
            p + ": cannot write cell 'a\\x0ab': contains a comma, quote or line break");
}

TEST(CsvWriter, RoundTripThroughReader) {
  TempDir d;
  const std::string p = d.file("rt.csv");
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  std::vector<std::pair<double, double>> rows;
  for (int i = 0; i < 500; ++i) rows.emplace_back(u(rng), u(rng) * 1e-9);
  {
    CsvWriter w(p, kOdom, false);
    for (auto& [a, b] : rows) w.row({format_double(a), format_double(b)});
    w.commit();
  }
  EXPECT_EQ(read_pairs(p), rows);  // bit-exact
}

TEST(CsvText, SameBytesAsRowAndChecked) {
  TempDir t;
  const std::string a = t.file("a.csv"), b = t.file("b.csv");
  {
    pipescan::io::CsvWriter w(a, {"n", "x", "y", "s"});
    w.row({"7", pipescan::io::format_fixed(1.23456, 3), "", "abc"});
    w.row({"-3", pipescan::io::format_fixed(std::nan(""), 2), pipescan::io::format_fixed(1e300, 1), "d"});
    w.commit();
  }
  {
    pipescan::io::CsvWriter w(b, {"n", "x", "y", "s"});
    pipescan::io::CsvText rows(4);
    rows.integer(7).fixed(1.23456, 3).fixed_or_empty(std::nan(""), 2).text("abc").end_row();
    rows.integer(-3).fixed(std::nan(""), 2).fixed(1e300, 1).text("d").end_row();
    EXPECT_EQ(rows.rows(), 2u);
    w.write(rows);
    pipescan::io::CsvText wrong(3);
    EXPECT_THROW(w.write(wrong), std::invalid_argument);
    pipescan::io::CsvText open(4);
    open.integer(1);
    EXPECT_THROW(w.write(open), std::invalid_argument);
    w.commit();
  }
  EXPECT_EQ(pipescan::test::read_file(a), pipescan::test::read_file(b));
  pipescan::io::CsvText r(2);
  EXPECT_THROW(r.text("a,b"), std::invalid_argument);
  EXPECT_THROW(r.integer(1).integer(2).integer(3), std::invalid_argument);
  pipescan::io::CsvText r2(2);
  r2.integer(1);
  EXPECT_THROW(r2.end_row(), std::invalid_argument);
}

}}  // namespace PIPESCAN_TEST_UNIT
