// Peer checks: the PLY files pipescan writes must open in the tools engineers actually use.
// MeshLab (meshlabserver converts to OBJ, whose 'v ' / 'f ' lines we count, and re-exports PLY)
// and PCL (pcl_ply2pcd, whose ASCII .pcd states POINTS and FIELDS and carries the values).
// Skipped, naming the Debian package, when the tool is not installed.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "pipescan/io/ply.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using pipescan::io::PlyData;
using pipescan::io::PlyFormat;
using pipescan::io::PlyStreamWriter;
using pipescan::io::read_ply;
using pipescan::io::write_ply;
using pipescan::test::read_file;
using pipescan::test::run_shell;
using pipescan::test::RunResult;
using pipescan::test::TempDir;

namespace {

// A tube segment like the robot sees: rings of vertices, triangulated between rings.
PlyData make_tube(bool with_faces) {
  PlyData d;
  const int rings = 20, per_ring = 36;
  for (int r = 0; r < rings; ++r)
    for (int k = 0; k < per_ring; ++k) {
      const float a = float(k) * 6.2831853f / float(per_ring);
      d.xyz.push_back({150.0f * std::cos(a), 150.0f * std::sin(a), 10.0f * float(r)});
      d.rgb.push_back({uint8_t(r * 12), uint8_t(k * 7), 200});
    }
  pipescan::io::PlyScalar q{"quality", {}};
  for (size_t i = 0; i < d.xyz.size(); ++i) q.values.push_back(float(i % 17) * 0.25f);
  d.scalars.push_back(q);
  if (with_faces)
    for (int r = 0; r + 1 < rings; ++r)
      for (int k = 0; k < per_ring; ++k) {
        const int a = r * per_ring + k, b = r * per_ring + (k + 1) % per_ring;
        d.faces.push_back({a, b, a + per_ring});
        d.faces.push_back({b, b + per_ring, a + per_ring});
      }
  d.comments = {"pipescan peer check"};
  return d;
}

PlyData make_plain_cloud() {
  PlyData d;
  for (int i = 0; i < 1234; ++i) d.xyz.push_back({float(i) * 0.5f, float(i % 10), -float(i) / 3.0f});
  return d;
}

std::string q(const std::string& s) { return "'" + s + "'"; }

size_t count_lines_starting(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  std::string line;
  size_t n = 0;
  while (std::getline(in, line))
    if (line.compare(0, prefix.size(), prefix) == 0) ++n;
  return n;
}

// The value of a .pcd header field (e.g. "POINTS", "FIELDS"), or "" when absent.
std::string pcd_header(const std::string& pcd, const std::string& key) {
  std::istringstream in(pcd);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + " ", 0) == 0) return line.substr(key.size() + 1);
    if (line.rfind("DATA", 0) == 0) break;
  }
  return "";
}

// Macros, so that the skip returns from the test body (test_support.hpp).
#define SKIP_UNLESS_MESHLAB() \
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install meshlab xvfb xauth", "meshlabserver", "xvfb-run", "xauth")
#define SKIP_UNLESS_PCL() PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install pcl-tools", "pcl_ply2pcd")

// meshlabserver aborts without an X display (Qt's xcb plugin; "offscreen" fails GLEW init), so it
// runs under a private Xvfb. QT_QPA_PLATFORM is unset because an inherited value such as
// "minimal" makes it abort even there. `timeout` bounds a hung X server.
RunResult meshlab(const std::string& in, const std::string& out, const std::string& mask) {
  return run_shell("env -u QT_QPA_PLATFORM timeout 120 xvfb-run -a -s '-screen 0 640x480x24' meshlabserver -i " +
                   q(in) + " -o " + q(out) + (mask.empty() ? "" : " -m " + mask));
}

// MeshLab loads the file with every vertex and face; with colour it exports our colours, and its
// own PLY export carries our 'quality' values back (binary float, so they must match exactly).
void check_meshlab(const std::string& ply, const PlyData& d) {
  const bool rgb = !d.rgb.empty();
  const std::string obj = ply + ".obj";
  auto r = meshlab(ply, obj, rgb ? "vc" : "");
  ASSERT_EQ(r.exit_code, 0) << "meshlabserver failed on " << ply << "\nstdout:\n" << r.out << "\nstderr:\n" << r.err;
  const std::string text = read_file(obj);
  EXPECT_EQ(count_lines_starting(text, "v "), d.xyz.size()) << r.out;
  EXPECT_EQ(count_lines_starting(text, "f "), d.faces.size()) << r.out;
  if (!rgb) return;
  // First vertex: "v x y z r g b" with colour as 0..1 at six decimals.
  std::istringstream v(text.substr(text.find("\nv ") + 3));
  float x, y, z, cr, cg, cb;
  ASSERT_TRUE(v >> x >> y >> z >> cr >> cg >> cb) << "no colour in MeshLab's OBJ";
  EXPECT_NEAR(x, d.xyz[0][0], 1e-4);
  EXPECT_NEAR(cr * 255.0f, d.rgb[0][0], 0.01);
  EXPECT_NEAR(cg * 255.0f, d.rgb[0][1], 0.01);
  EXPECT_NEAR(cb * 255.0f, d.rgb[0][2], 0.01);

  const std::string back = ply + ".meshlab.ply";
  r = meshlab(ply, back, "vc vq");
  ASSERT_EQ(r.exit_code, 0) << "meshlabserver PLY export failed\nstdout:\n" << r.out << "\nstderr:\n" << r.err;
  const PlyData m = read_ply(back);
  EXPECT_EQ(m.xyz, d.xyz);
  EXPECT_EQ(m.rgb, d.rgb);
  EXPECT_EQ(m.faces.size(), d.faces.size());
  ASSERT_NE(m.scalar("quality"), nullptr) << "MeshLab dropped the quality scalar";
  EXPECT_EQ(m.scalar("quality")->values, d.scalar("quality")->values);
}

// PCL loads every vertex, names our fields (colour packed as rgb, then the scalars), and its ASCII
// PCD carries our values: packed 0xRRGGBB exactly, floats to the precision PCL prints.
void check_pcl(const std::string& ply, const PlyData& d) {
  const std::string pcd = ply + ".pcd";
  const auto r = run_shell("timeout 120 pcl_ply2pcd -format 0 " + q(ply) + " " + q(pcd));
  ASSERT_EQ(r.exit_code, 0) << "pcl_ply2pcd failed on " << ply << "\nstdout:\n" << r.out << "\nstderr:\n" << r.err;
  const std::string text = read_file(pcd);
  EXPECT_EQ(pcd_header(text, "POINTS"), std::to_string(d.xyz.size())) << r.out << r.err;
  std::string fields = "x y z";
  if (!d.rgb.empty()) fields += " rgb";
  for (const auto& s : d.scalars) fields += " " + s.name;
  ASSERT_EQ(pcd_header(text, "FIELDS"), fields);
  ASSERT_EQ(pcd_header(text, "DATA"), "ascii");

  std::istringstream in(text.substr(text.find("\nDATA ascii\n") + 12));
  for (size_t i = 0; i < d.xyz.size(); ++i) {
    double x, y, z;
    ASSERT_TRUE(in >> x >> y >> z) << "PCD ends at point " << i;
    ASSERT_NEAR(x, d.xyz[i][0], 1e-3) << "point " << i;
    ASSERT_NEAR(y, d.xyz[i][1], 1e-3) << "point " << i;
    ASSERT_NEAR(z, d.xyz[i][2], 1e-3) << "point " << i;
    if (!d.rgb.empty()) {
      uint32_t packed;
      ASSERT_TRUE(in >> packed);
      ASSERT_EQ(packed, (uint32_t(d.rgb[i][0]) << 16) | (uint32_t(d.rgb[i][1]) << 8) | d.rgb[i][2]) << "point " << i;
    }
    for (const auto& s : d.scalars) {
      double v;
      ASSERT_TRUE(in >> v);
      ASSERT_NEAR(v, s.values[i], 1e-5) << s.name << " at point " << i;
    }
  }
  std::string extra;
  EXPECT_FALSE(in >> extra) << "more points than vertices";
}

}  // namespace

TEST(PlyPeers, MeshLabOpensBinaryMesh) {
  SKIP_UNLESS_MESHLAB();
  TempDir t;
  const PlyData d = make_tube(true);
  write_ply(t.file("mesh_bin.ply"), d, PlyFormat::BinaryLE);
  check_meshlab(t.file("mesh_bin.ply"), d);
}

TEST(PlyPeers, MeshLabOpensAsciiMesh) {
  SKIP_UNLESS_MESHLAB();
  TempDir t;
  const PlyData d = make_tube(true);
  write_ply(t.file("mesh_ascii.ply"), d, PlyFormat::Ascii);
  check_meshlab(t.file("mesh_ascii.ply"), d);
}

TEST(PlyPeers, MeshLabOpensPlainClouds) {
  SKIP_UNLESS_MESHLAB();
  TempDir t;
  const PlyData d = make_plain_cloud();
  write_ply(t.file("cloud_bin.ply"), d, PlyFormat::BinaryLE);
  check_meshlab(t.file("cloud_bin.ply"), d);
  write_ply(t.file("cloud_ascii.ply"), d, PlyFormat::Ascii);
  check_meshlab(t.file("cloud_ascii.ply"), d);
}

TEST(PlyPeers, MeshLabOpensStreamedCloudWithPaddedHeader) {
  SKIP_UNLESS_MESHLAB();
  TempDir t;
  const PlyData d = make_tube(false);
  {
    PlyStreamWriter w(t.file("stream.ply"), true, {"quality"});
    for (size_t i = 0; i < d.xyz.size(); ++i)
      w.add(d.xyz[i][0], d.xyz[i][1], d.xyz[i][2], d.rgb[i].data(), &d.scalars[0].values[i]);
    w.finish();
  }
  check_meshlab(t.file("stream.ply"), d);
}

TEST(PlyPeers, PclOpensBinaryAndAsciiMeshes) {
  SKIP_UNLESS_PCL();
  TempDir t;
  const PlyData d = make_tube(true);
  write_ply(t.file("mesh_bin.ply"), d, PlyFormat::BinaryLE);
  check_pcl(t.file("mesh_bin.ply"), d);
  write_ply(t.file("mesh_ascii.ply"), d, PlyFormat::Ascii);
  check_pcl(t.file("mesh_ascii.ply"), d);
}

TEST(PlyPeers, PclOpensPlainClouds) {
  SKIP_UNLESS_PCL();
  TempDir t;
  const PlyData d = make_plain_cloud();
  write_ply(t.file("cloud_bin.ply"), d, PlyFormat::BinaryLE);
  check_pcl(t.file("cloud_bin.ply"), d);
  write_ply(t.file("cloud_ascii.ply"), d, PlyFormat::Ascii);
  check_pcl(t.file("cloud_ascii.ply"), d);
}

TEST(PlyPeers, PclOpensStreamedCloudWithPaddedHeader) {
  SKIP_UNLESS_PCL();
  TempDir t;
  const PlyData d = make_tube(false);
  {
    PlyStreamWriter w(t.file("stream.ply"), true, {"quality"}, PlyFormat::Ascii);
    for (size_t i = 0; i < d.xyz.size(); ++i)
      w.add(d.xyz[i][0], d.xyz[i][1], d.xyz[i][2], d.rgb[i].data(), &d.scalars[0].values[i]);
    w.finish();
  }
  check_pcl(t.file("stream.ply"), d);
}

}}  // namespace PIPESCAN_TEST_UNIT
