// PLY writer, stream writer and reader: round trips, exact bytes, and exact error messages.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>

#include "pipescan/core/error.hpp"
#include "pipescan/io/ply.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

namespace fs = std::filesystem;
using pipescan::DataError;
using pipescan::io::PlyData;
using pipescan::io::PlyFormat;
using pipescan::io::PlyScalar;
using pipescan::io::PlyStreamWriter;
using pipescan::io::read_ply;
using pipescan::io::write_ply;
using pipescan::test::read_file;
using pipescan::test::TempDir;
using pipescan::test::write_file;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "<no DataError>";
}

std::vector<std::string> dir_entries(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  return out;
}

// Deterministic cloud of n vertices with awkward float values (not exactly representable in decimal).
PlyData make_cloud(size_t n, bool rgb, bool scalars) {
  PlyData d;
  for (size_t i = 0; i < n; ++i) {
    const float f = float(i);
    d.xyz.push_back({f * 0.1f - 3.3f, std::sin(f) * 1000.f, -f / 7.0f});
    if (rgb) d.rgb.push_back({uint8_t(i % 256), uint8_t((i * 7) % 256), uint8_t(255 - i % 256)});
  }
  if (scalars) {
    PlyScalar q{"quality", {}}, c{"confidence", {}};
    for (size_t i = 0; i < n; ++i) {
      q.values.push_back(float(i) * 0.37f + 1e-7f);
      c.values.push_back(1.0f / float(i + 3));
    }
    d.scalars = {q, c};
  }
  return d;
}

PlyData make_mesh() {
  PlyData d = make_cloud(5, true, true);
  d.faces = {{0, 1, 2}, {0, 2, 3}, {3, 4, 0}};
  d.comments = {"made by test_ply", "units mm"};
  return d;
}

void expect_same(const PlyData& a, const PlyData& b) {
  ASSERT_EQ(a.xyz.size(), b.xyz.size());
  for (size_t i = 0; i < a.xyz.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(a.xyz[i][size_t(k)], b.xyz[i][size_t(k)]) << "vertex " << i;
  EXPECT_EQ(a.rgb, b.rgb);
  ASSERT_EQ(a.scalars.size(), b.scalars.size());
  for (size_t s = 0; s < a.scalars.size(); ++s) {
    EXPECT_EQ(a.scalars[s].name, b.scalars[s].name);
    EXPECT_EQ(a.scalars[s].values, b.scalars[s].values) << a.scalars[s].name;
  }
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.comments, b.comments);
}

// Removes the stream writer's padding comment line, leaving what write_ply writes.
std::string strip_padding(const std::string& bytes, size_t* filler = nullptr) {
  const std::string tag = "comment pipescan-header-padding";
  const size_t at = bytes.find(tag);
  if (at == std::string::npos) return bytes;
  const size_t nl = bytes.find('\n', at);
  if (filler) *filler = nl - at - tag.size();
  return bytes.substr(0, at) + bytes.substr(nl + 1);
}

// Big-endian byte builders for hand-made binary files.
void be16(std::string& s, uint16_t v) {
  s += char(v >> 8);
  s += char(v & 0xff);
}
void be32(std::string& s, uint32_t v) {
  be16(s, uint16_t(v >> 16));
  be16(s, uint16_t(v & 0xffff));
}
void be_f32(std::string& s, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  be32(s, u);
}
void be_f64(std::string& s, double f) {
  uint64_t u;
  std::memcpy(&u, &f, 8);
  be32(s, uint32_t(u >> 32));
  be32(s, uint32_t(u & 0xffffffffu));
}
void le32(std::string& s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s += char((v >> (8 * k)) & 0xff);
}
void le_f32(std::string& s, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  le32(s, u);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// write_ply / read_ply round trips

TEST(PlyRoundTrip, BinaryMeshWithRgbScalarsFaces) {
  TempDir t;
  const PlyData d = make_mesh();
  write_ply(t.file("m.ply"), d, PlyFormat::BinaryLE);
  expect_same(d, read_ply(t.file("m.ply")));
}

TEST(PlyRoundTrip, AsciiMeshWithRgbScalarsFaces) {
  TempDir t;
  const PlyData d = make_mesh();
  write_ply(t.file("m.ply"), d, PlyFormat::Ascii);
  expect_same(d, read_ply(t.file("m.ply")));  // exact: ASCII floats are shortest round-trip
}

TEST(PlyRoundTrip, AsciiFloatsRoundTripExactly) {
  TempDir t;
  PlyData d;
  const float hard[] = {0.1f, 1e-7f, 3.4028235e38f, -0.0f, 1.17549435e-38f, 1.4e-45f, 16777217.0f, 123.456f,
                        -2.5f};
  for (float f : hard) d.xyz.push_back({f, -f, f / 3});
  write_ply(t.file("a.ply"), d, PlyFormat::Ascii);
  const PlyData r = read_ply(t.file("a.ply"));
  ASSERT_EQ(r.xyz.size(), d.xyz.size());
  for (size_t i = 0; i < d.xyz.size(); ++i)
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(std::memcmp(&r.xyz[i][k], &d.xyz[i][k], 4), 0) << i << "," << k << ": " << d.xyz[i][k];
    }
}

TEST(PlyRoundTrip, PlainCloudAndEmptyCloud) {
  TempDir t;
  for (PlyFormat f : {PlyFormat::BinaryLE, PlyFormat::Ascii}) {
    const PlyData d = make_cloud(1000, false, false);
    write_ply(t.file("c.ply"), d, f);
    expect_same(d, read_ply(t.file("c.ply")));
    write_ply(t.file("e.ply"), PlyData{}, f);
    expect_same(PlyData{}, read_ply(t.file("e.ply")));
  }
}

TEST(PlyWrite, BinaryHeaderAndBodyBytesAreExact) {
  TempDir t;
  PlyData d;
  d.xyz = {{1.0f, 2.0f, 3.0f}};
  d.rgb = {{10, 20, 30}};
  d.scalars = {{"quality", {0.5f}}};
  d.faces = {{0, 0, 0}};
  d.comments = {"hello"};
  write_ply(t.file("b.ply"), d, PlyFormat::BinaryLE);
  std::string expected =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment hello\n"
      "element vertex 1\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "property uchar red\n"
      "property uchar green\n"
      "property uchar blue\n"
      "property float quality\n"
      "element face 1\n"
      "property list uchar int vertex_indices\n"
      "end_header\n";
  le_f32(expected, 1.0f);
  le_f32(expected, 2.0f);
  le_f32(expected, 3.0f);
  expected += std::string("\x0a\x14\x1e", 3);
  le_f32(expected, 0.5f);
  expected += char(3);
  for (int k = 0; k < 3; ++k) le32(expected, 0);
  EXPECT_EQ(read_file(t.file("b.ply")), expected);
}

TEST(PlyWrite, AsciiBytesAreExact) {
  TempDir t;
  PlyData d;
  d.xyz = {{0.1f, -2.5f, 1e-7f}, {3.4028235e38f, 0.0f, -0.0f}, {1.0f, 2.0f, 3.0f}};
  d.rgb = {{0, 128, 255}, {1, 2, 3}, {4, 5, 6}};
  d.scalars = {{"quality", {0.25f, 1e10f, -7.0f}}};
  d.faces = {{0, 1, 2}};
  write_ply(t.file("a.ply"), d, PlyFormat::Ascii);
  EXPECT_EQ(read_file(t.file("a.ply")),
            "ply\n"
            "format ascii 1.0\n"
            "element vertex 3\n"
            "property float x\n"
            "property float y\n"
            "property float z\n"
            "property uchar red\n"
            "property uchar green\n"
            "property uchar blue\n"
            "property float quality\n"
            "element face 1\n"
            "property list uchar int vertex_indices\n"
            "end_header\n"
            "0.1 -2.5 1e-07 0 128 255 0.25\n"
            "3.4028235e+38 0 -0 1 2 3 1e+10\n"
            "1 2 3 4 5 6 -7\n"
            "3 0 1 2\n");
}

TEST(PlyWrite, IsDeterministicAndLeavesNoTempFiles) {
  TempDir t;
  const PlyData d = make_cloud(50000, true, true);
  for (PlyFormat f : {PlyFormat::BinaryLE, PlyFormat::Ascii}) {
    write_ply(t.file("1.ply"), d, f);
    write_ply(t.file("2.ply"), d, f);
    EXPECT_EQ(read_file(t.file("1.ply")), read_file(t.file("2.ply")));
  }
  auto entries = dir_entries(t.path());
  std::sort(entries.begin(), entries.end());
  EXPECT_EQ(entries, (std::vector<std::string>{"1.ply", "2.ply"}));
}

TEST(PlyWrite, CreatesParentDirectories) {
  TempDir t;
  write_ply(t.file("deep/er/c.ply"), make_cloud(3, false, false));
  EXPECT_EQ(read_ply(t.file("deep/er/c.ply")).xyz.size(), 3u);
}

// ---------------------------------------------------------------------------------------------
// write_ply validation: exact messages, and nothing written

TEST(PlyWrite, RejectsNaNCoordinateNamingTheVertex) {
  TempDir t;
  const std::string p = t.file("n.ply");
  PlyData d = make_cloud(4, false, false);
  d.xyz[2][1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": vertex 2: y coordinate is NaN");
  d.xyz[2][1] = 0;
  d.xyz[0][2] = -std::numeric_limits<float>::infinity();
  EXPECT_EQ(error_of([&] { write_ply(p, d, PlyFormat::Ascii); }), p + ": vertex 0: z coordinate is infinite");
  EXPECT_TRUE(dir_entries(t.path()).empty());
}

TEST(PlyWrite, RejectsNaNScalar) {
  TempDir t;
  const std::string p = t.file("n.ply");
  PlyData d = make_cloud(4, false, true);
  d.scalars[1].values[3] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": vertex 3: scalar 'confidence' is NaN");
  EXPECT_TRUE(dir_entries(t.path()).empty());
}

TEST(PlyWrite, RejectsFaceIndexOutOfRange) {
  TempDir t;
  const std::string p = t.file("f.ply");
  PlyData d = make_cloud(4, false, false);
  d.faces = {{0, 1, 2}, {1, 2, 4}};
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": face 1: vertex index 4 is out of range [0, 4)");
  d.faces = {{0, -1, 2}};
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": face 0: vertex index -1 is out of range [0, 4)");
  EXPECT_TRUE(dir_entries(t.path()).empty());
}

TEST(PlyWrite, RejectsInconsistentSizes) {
  TempDir t;
  const std::string p = t.file("s.ply");
  PlyData d = make_cloud(4, true, true);
  d.rgb.pop_back();
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": rgb has 3 entries for 4 vertices");
  d = make_cloud(4, true, true);
  d.scalars[0].values.push_back(1.0f);
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": scalar 'quality' has 5 values for 4 vertices");
  EXPECT_TRUE(dir_entries(t.path()).empty());
}

TEST(PlyWrite, RejectsScalarNamesThatWouldNotReadBack) {
  TempDir t;
  const std::string p = t.file("s.ply");
  PlyData d = make_cloud(2, false, false);
  d.scalars = {{"deviation mm", {1, 2}}};
  EXPECT_EQ(error_of([&] { write_ply(p, d); }),
            p + ": invalid scalar property name 'deviation mm' (must be non-empty, without spaces)");
  d.scalars = {{"red", {1, 2}}};
  EXPECT_EQ(error_of([&] { write_ply(p, d); }),
            p + ": scalar property name 'red' clashes with a position or colour property");
  d.scalars = {{"q", {1, 2}}, {"q", {3, 4}}};
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": duplicate scalar property name 'q'");
  d.scalars.clear();
  d.comments = {"two\nlines"};
  EXPECT_EQ(error_of([&] { write_ply(p, d); }), p + ": comment contains a line break: 'two\nlines'");
}

// ---------------------------------------------------------------------------------------------
// PlyStreamWriter

namespace {
void stream(const std::string& path, const PlyData& d, PlyFormat f) {
  std::vector<std::string> names;
  for (const auto& s : d.scalars) names.push_back(s.name);
  PlyStreamWriter w(path, !d.rgb.empty(), names, f, d.comments);
  std::vector<float> row(names.size());
  for (size_t i = 0; i < d.xyz.size(); ++i) {
    for (size_t k = 0; k < names.size(); ++k) row[k] = d.scalars[k].values[i];
    w.add(d.xyz[i][0], d.xyz[i][1], d.xyz[i][2], d.rgb.empty() ? nullptr : d.rgb[i].data(), row.data());
  }
  EXPECT_EQ(w.count(), d.xyz.size());
  w.finish();
}
}  // namespace

TEST(PlyStream, MatchesWritePlyFor0And1And100000Vertices) {
  TempDir t;
  for (PlyFormat f : {PlyFormat::BinaryLE, PlyFormat::Ascii}) {
    for (size_t n : {size_t(0), size_t(1), size_t(100000)}) {
      SCOPED_TRACE("n=" + std::to_string(n) + (f == PlyFormat::Ascii ? " ascii" : " binary"));
      PlyData d = make_cloud(n, true, true);
      d.comments = {"streamed"};
      stream(t.file("s.ply"), d, f);
      write_ply(t.file("w.ply"), d, f);
      const std::string streamed = read_file(t.file("s.ply"));
      EXPECT_NE(strip_padding(streamed), streamed) << "no padding comment";
      // Identical bytes except for the padding comment.
      EXPECT_EQ(strip_padding(streamed), read_file(t.file("w.ply")));
      expect_same(d, read_ply(t.file("s.ply")));  // the padding comment is not reported
    }
  }
  auto entries = dir_entries(t.path());
  std::sort(entries.begin(), entries.end());
  EXPECT_EQ(entries, (std::vector<std::string>{"s.ply", "w.ply"}));
}

TEST(PlyStream, HeaderKeepsItsLengthAndReservesRoomForHugeCounts) {
  TempDir t;
  size_t fill0 = 0, fill_n = 0;
  const size_t n = 123456;
  stream(t.file("0.ply"), make_cloud(0, false, true), PlyFormat::BinaryLE);
  stream(t.file("n.ply"), make_cloud(n, false, true), PlyFormat::BinaryLE);
  const std::string a = read_file(t.file("0.ply")), b = read_file(t.file("n.ply"));
  strip_padding(a, &fill0);
  strip_padding(b, &fill_n);
  EXPECT_EQ(a.find("end_header\n"), b.find("end_header\n"));
  EXPECT_EQ(fill0 - fill_n, std::to_string(n).size() - 1);  // one filler byte per extra digit
  EXPECT_GE(fill0, std::to_string(1000000000000ull).size() - 1) << "no room for a 10^12 count";
  EXPECT_NE(b.find("element vertex 123456\n"), std::string::npos);
  EXPECT_EQ(b.size(), b.find("end_header\n") + 11 + n * 5 * 4);
}

TEST(PlyStream, DestroyedWithoutFinishLeavesNoFileAndNoTemp) {
  TempDir t;
  {
    PlyStreamWriter w(t.file("x.ply"), true, {"quality"});
    const uint8_t rgb[3] = {1, 2, 3};
    const float q = 1.0f;
    for (int i = 0; i < 200000; ++i) w.add(float(i), 0, 0, rgb, &q);  // > 1 MiB: some of it reached disk
    EXPECT_FALSE(dir_entries(t.path()).empty());
  }
  EXPECT_TRUE(dir_entries(t.path()).empty());
}

TEST(PlyStream, RejectsNaNAndMisuse) {
  TempDir t;
  const std::string p = t.file("x.ply");
  {
    PlyStreamWriter w(p, false, {"quality"});
    const float ok = 1.0f, nan = std::numeric_limits<float>::quiet_NaN();
    w.add(0, 0, 0, nullptr, &ok);
    EXPECT_EQ(error_of([&] { w.add(nan, 0, 0, nullptr, &ok); }), p + ": vertex 1: x coordinate is NaN");
    EXPECT_EQ(error_of([&] { w.add(0, 0, 0, nullptr, &nan); }), p + ": vertex 1: scalar 'quality' is NaN");
    EXPECT_EQ(error_of([&] { w.add(0, 0, 0, nullptr, nullptr); }), p + ": vertex 1: scalars missing");
    EXPECT_EQ(w.count(), 1u);
  }
  EXPECT_TRUE(dir_entries(t.path()).empty());
  EXPECT_EQ(error_of([&] { PlyStreamWriter w(p, false, {"a b"}); }),
            p + ": invalid scalar property name 'a b' (must be non-empty, without spaces)");
  EXPECT_TRUE(dir_entries(t.path()).empty());

  PlyStreamWriter w(p, true, {});
  const uint8_t rgb[3] = {9, 8, 7};
  EXPECT_EQ(error_of([&] { w.add(0, 0, 0, nullptr, nullptr); }), p + ": vertex 0: rgb missing");
  w.add(1, 2, 3, rgb, nullptr);
  w.finish();
  EXPECT_EQ(error_of([&] { w.add(1, 2, 3, rgb, nullptr); }), p + ": add() after finish()");
  const PlyData r = read_ply(p);
  ASSERT_EQ(r.xyz.size(), 1u);
  EXPECT_EQ(r.rgb[0], (std::array<uint8_t, 3>{9, 8, 7}));
}

// ---------------------------------------------------------------------------------------------
// read_ply: formats, types, foreign layouts

TEST(PlyRead, BigEndianWithTypeAliasesListsAndPolygons) {
  TempDir t;
  std::string s =
      "ply\n"
      "format binary_big_endian 1.0\n"
      "comment from elsewhere\n"
      "obj_info ignored\n"
      "element vertex 4\n"
      "property float64 x\n"
      "property float32 y\n"
      "property int16 z\n"
      "property uint8 r\n"
      "property uint8 g\n"
      "property uint8 b\n"
      "property uint32 label\n"
      "property list uint8 int32 neighbours\n"
      "element face 1\n"
      "property list int32 uint16 vertex_indices\n"
      "property uchar flags\n"
      "element edge 1\n"
      "property list ushort char corners\n"
      "property int vertex1\n"
      "end_header\n";
  for (int i = 0; i < 4; ++i) {
    be_f64(s, 0.5 * i);
    be_f32(s, -1.25f * float(i));
    be16(s, uint16_t(int16_t(-300 + i)));
    s += char(10 * i);
    s += char(20 * i);
    s += char(255 - i);
    be32(s, 4000000000u + uint32_t(i));
    s += char(i);  // list of i neighbours
    for (int k = 0; k < i; ++k) be32(s, uint32_t(k));
  }
  be32(s, 4);  // quad
  for (uint16_t v : {0, 1, 2, 3}) be16(s, v);
  s += char(7);
  be16(s, 2);  // edge: list of 2 chars, then an int
  s += "\x01\x02";
  be32(s, 99);
  write_file(t.file("be.ply"), s);

  const PlyData d = read_ply(t.file("be.ply"));
  ASSERT_EQ(d.xyz.size(), 4u);
  EXPECT_EQ(d.xyz[3], (std::array<float, 3>{1.5f, -3.75f, -297.0f}));
  EXPECT_EQ(d.rgb[2], (std::array<uint8_t, 3>{20, 40, 253}));
  ASSERT_EQ(d.scalars.size(), 1u);
  EXPECT_EQ(d.scalars[0].name, "label");
  EXPECT_EQ(d.scalars[0].values[1], float(4000000001u));
  EXPECT_EQ(d.faces, (std::vector<std::array<int32_t, 3>>{{0, 1, 2}, {0, 2, 3}}));
  EXPECT_EQ(d.comments, (std::vector<std::string>{"from elsewhere"}));
}

TEST(PlyRead, BinaryLittleEndianSkipsUnknownElementsWithLists) {
  TempDir t;
  std::string s =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "element material 2\n"
      "property list uchar float coeffs\n"
      "property double shininess\n"
      "element vertex 3\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "element face 1\n"
      "property uchar flags\n"
      "property list uchar int vertex_index\n"
      "element trailer 1\n"
      "property list int uint values\n"
      "end_header\n";
  for (int m = 0; m < 2; ++m) {
    s += char(3);
    for (int k = 0; k < 3; ++k) le_f32(s, 9.0f);
    s += std::string(8, '\x7f');
  }
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) le_f32(s, float(i * 3 + k));
  s += char(1);
  s += char(3);
  for (uint32_t v : {2u, 1u, 0u}) le32(s, v);
  le32(s, 2);
  le32(s, 5);
  le32(s, 6);
  write_file(t.file("le.ply"), s);

  const PlyData d = read_ply(t.file("le.ply"));
  ASSERT_EQ(d.xyz.size(), 3u);
  EXPECT_EQ(d.xyz[2], (std::array<float, 3>{6, 7, 8}));
  EXPECT_TRUE(d.rgb.empty());
  EXPECT_TRUE(d.scalars.empty());
  EXPECT_EQ(d.faces, (std::vector<std::array<int32_t, 3>>{{2, 1, 0}}));

  // The trailing element is really parsed: cutting into it is a truncation.
  write_file(t.file("cut.ply"), s.substr(0, s.size() - 2));
  EXPECT_EQ(error_of([&] { read_ply(t.file("cut.ply")); }),
            t.file("cut.ply") + ": truncated body: expected 1 'trailer' elements, got 0");
}

TEST(PlyRead, AsciiCrlfAllTypesDiffuseColourAndPolygons) {
  TempDir t;
  const std::string s =
      "ply\r\n"
      "format ascii 1.0\r\n"
      "comment crlf file\r\n"
      "element camera 1\r\n"
      "property float view_px\r\n"
      "property list uchar float stuff\r\n"
      "element vertex 5\r\n"
      "property float x\r\n"
      "property float y\r\n"
      "property float z\r\n"
      "property uchar diffuse_red\r\n"
      "property uchar diffuse_green\r\n"
      "property uchar diffuse_blue\r\n"
      "property char c\r\n"
      "property short s\r\n"
      "property ushort us\r\n"
      "property int i\r\n"
      "property uint ui\r\n"
      "property double d\r\n"
      "property uint8 u8\r\n"
      "element face 1\r\n"
      "property list uchar int vertex_indices\r\n"
      "element edge 2\r\n"
      "property list uchar int vertices\r\n"
      "end_header\r\n"
      "1.5 3 1 2 3\r\n"
      "0 0 0 1 2 3 -128 -32768 65535 -2147483648 4294967295 0.125 255\r\n"
      "1 0 0 4 5 6 127 32767 0 2147483647 0 1e300 0\r\n"
      "+1 1 0 7 8 9 0 0 0 0 0 -0.5 1\r\n"
      "0 1 0 10 11 12 0 0 0 0 0 2 2\r\n"
      "0.5\t0.5   1e1 13 14 15 0 0 0 0 0 3 3\r\n"
      "5 0 1 2 3 4\r\n"
      "2 0 1\r\n"
      "3 1 2 3\r\n";
  write_file(t.file("a.ply"), s);
  const PlyData d = read_ply(t.file("a.ply"));
  ASSERT_EQ(d.xyz.size(), 5u);
  EXPECT_EQ(d.xyz[4], (std::array<float, 3>{0.5f, 0.5f, 10.0f}));
  EXPECT_EQ(d.xyz[2][0], 1.0f);
  ASSERT_EQ(d.rgb.size(), 5u);
  EXPECT_EQ(d.rgb[4], (std::array<uint8_t, 3>{13, 14, 15}));
  std::vector<std::string> names;
  for (const auto& sc : d.scalars) names.push_back(sc.name);
  EXPECT_EQ(names, (std::vector<std::string>{"c", "s", "us", "i", "ui", "d", "u8"}));
  EXPECT_EQ(d.scalar("c")->values[0], -128.0f);
  EXPECT_EQ(d.scalar("s")->values[1], 32767.0f);
  EXPECT_EQ(d.scalar("us")->values[0], 65535.0f);
  EXPECT_EQ(d.scalar("i")->values[0], -2147483648.0f);
  EXPECT_EQ(d.scalar("ui")->values[0], 4294967295.0f);
  EXPECT_EQ(d.scalar("d")->values[1], std::numeric_limits<float>::infinity());  // narrowed from 1e300
  EXPECT_EQ(d.scalar("d")->values[2], -0.5f);
  EXPECT_EQ(d.scalar("u8")->values[0], 255.0f);
  EXPECT_EQ(d.scalar("nope"), nullptr);
  EXPECT_EQ(d.faces, (std::vector<std::array<int32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}}));
  EXPECT_EQ(d.comments, (std::vector<std::string>{"crlf file"}));
}

TEST(PlyRead, ShortAndFloatColourNames) {
  TempDir t;
  write_file(t.file("c.ply"),
             "ply\nformat ascii 1.0\nelement vertex 2\n"
             "property float x\nproperty float y\nproperty float z\n"
             "property float r\nproperty float g\nproperty float b\nproperty float alpha\n"
             "end_header\n"
             "0 0 0 1 0.5 0 1\n"
             "0 0 0 2 -1 0.2 0\n");
  const PlyData d = read_ply(t.file("c.ply"));
  ASSERT_EQ(d.rgb.size(), 2u);
  EXPECT_EQ(d.rgb[0], (std::array<uint8_t, 3>{255, 128, 0}));  // float colours are 0..1
  EXPECT_EQ(d.rgb[1], (std::array<uint8_t, 3>{255, 0, 51}));
  ASSERT_EQ(d.scalars.size(), 1u);
  EXPECT_EQ(d.scalars[0].name, "alpha");
}

// ---------------------------------------------------------------------------------------------
// read_ply: bad files, exact messages

TEST(PlyRead, MissingMagic) {
  TempDir t;
  const std::string p = t.file("bad.ply");
  write_file(p, "solid cube\nfacet normal 0 0 1\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": not a PLY file (missing 'ply' magic)");
  write_file(p, "");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": not a PLY file (missing 'ply' magic)");
  write_file(p, std::string(200000, '\x01'));  // binary junk without any newline
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": not a PLY file (missing 'ply' magic)");
}

TEST(PlyRead, MissingFile) {
  TempDir t;
  const std::string p = t.file("none.ply");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": cannot open: No such file or directory");
}

TEST(PlyRead, TruncatedAsciiBody) {
  TempDir t;
  const std::string p = t.file("tr.ply");
  std::string s = "ply\nformat ascii 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\n"
                  "end_header\n";
  for (int i = 0; i < 37; ++i) s += std::to_string(i) + " 0 0\n";
  s += "1 2\n";  // a cut last line
  write_file(p, s);
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": truncated body: expected 100 vertices, got 37");
}

TEST(PlyRead, TruncatedBinaryBody) {
  TempDir t;
  const std::string p = t.file("tr.ply");
  write_ply(p, make_cloud(100, false, false));
  std::string s = read_file(p);
  const size_t body = s.find("end_header\n") + 11;
  write_file(p, s.substr(0, body + 37 * 12 + 5));
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": truncated body: expected 100 vertices, got 37");

  PlyData m = make_mesh();
  write_ply(p, m);
  s = read_file(p);
  write_file(p, s.substr(0, s.size() - 1));
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": truncated body: expected 3 faces, got 2");
}

TEST(PlyRead, BadHeaders) {
  TempDir t;
  const std::string p = t.file("h.ply");
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  write_file(p, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty foo y\nend_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":5: unsupported property type 'foo'");
  write_file(p, "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int128 vertex_indices\nend_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":4: unsupported property type 'int128'");
  write_file(p, "ply\nformat binary_middle_endian 1.0\nend_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":2: unsupported format 'binary_middle_endian'");
  write_file(p, "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz);
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": truncated header (no end_header line)");
  write_file(p, "ply\nformat ascii 1.0\nelement vertex many\n" + xyz + "end_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":3: bad element line 'element vertex many'");
  write_file(p, "ply\nformat ascii 1.0\nproperty float x\nend_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":3: property before any element");
  write_file(p, "ply\nformat ascii 1.0\nelement vertex 0\n" + xyz + "colour red\nend_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":7: unexpected header line 'colour red'");
  write_file(p, "ply\nelement vertex 0\n" + xyz + "end_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": header has no format line");
  write_file(p, "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float z\nend_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": vertex element lacks property 'y'");
  write_file(p, "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ": no vertex element");
}

TEST(PlyRead, BadAsciiValuesAndFaceIndices) {
  TempDir t;
  const std::string p = t.file("v.ply");
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  write_file(p, head + "0 0 0\n0 abc 0\n3 0 1 1\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":11: bad value 'abc' for property 'y'");
  write_file(p, head + "0 0 0\n0 0 0\n3 0 1 2\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":12: face 0: vertex index 2 is out of range [0, 2)");
  write_file(p, head + "0 0 0\n0 0 0\n3 0 1 -1\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":12: face 0: vertex index -1 is out of range [0, 2)");
  write_file(p, head + "0 0 0\n0 0 0\n3 0 1.5 1\n");
  EXPECT_EQ(error_of([&] { read_ply(p); }), p + ":12: bad value '1.5' for integer property 'vertex_indices'");
}

TEST(PlyStream, StreamedMeshMatchesWritePly) {
  TempDir t;
  for (PlyFormat f : {PlyFormat::BinaryLE, PlyFormat::Ascii}) {
    PlyData d = make_cloud(300, true, true);
    for (int32_t i = 0; i + 2 < 300; i += 3) d.faces.push_back({i, i + 1, i + 2});
    d.comments = {"streamed mesh"};
    {
      std::vector<std::string> names;
      for (const auto& s : d.scalars) names.push_back(s.name);
      PlyStreamWriter w(t.file("s.ply"), true, names, f, d.comments, true);
      std::vector<float> row(names.size());
      for (size_t i = 0; i < d.xyz.size(); ++i) {
        for (size_t k = 0; k < names.size(); ++k) row[k] = d.scalars[k].values[i];
        w.add(d.xyz[i][0], d.xyz[i][1], d.xyz[i][2], d.rgb[i].data(), row.data());
      }
      EXPECT_EQ(error_of([&] { w.add_face(0, 1, 300); }),
                t.file("s.ply") + ": face 0: vertex index 300 out of range (300 vertices)");
      for (const auto& fc : d.faces) w.add_face(fc[0], fc[1], fc[2]);
      EXPECT_EQ(error_of([&] { w.add(0, 0, 0, d.rgb[0].data(), row.data()); }),
                t.file("s.ply") + ": add() after add_face(): vertices come first");
      EXPECT_EQ(w.face_count(), 100u);
      w.finish();
    }
    write_ply(t.file("w.ply"), d, f);
    EXPECT_EQ(strip_padding(read_file(t.file("s.ply"))), read_file(t.file("w.ply")));
    const PlyData back = read_ply(t.file("s.ply"));
    EXPECT_EQ(back.faces, d.faces);
  }
  PlyStreamWriter w(t.file("x.ply"), false, {});
  w.add(0, 0, 0, nullptr, nullptr);
  EXPECT_EQ(error_of([&] { w.add_face(0, 0, 0); }), t.file("x.ply") + ": add_face() on a writer made without faces");
}

}}  // namespace PIPESCAN_TEST_UNIT
