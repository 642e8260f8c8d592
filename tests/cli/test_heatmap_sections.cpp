// heatmap on a long pipe (docs/heatmap.md, "Sections"): a synthetic 30 m run written per 10 m
// section with an index and an overview, against the same run as single files (--section-m 0).
// Cheap: 90 rays, rings every 20 mm, a 10 mm grid, no sheets or EXR.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pipescan/io/ply.hpp"
#include "pipescan/map/heatmap.hpp"
#include "pipescan/map/synthetic.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::read_file;
using test::run_shell;
using test::run_tool;
using test::TempDir;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

constexpr int kRays = 90;

// 2.000 .. 32.000 m (four 10 m windows: 0-10, 10-20, 20-30, 30-40), a 445 mm pipe with a 5 mm
// inward bump every 5 m at 3 o'clock.
void make_input(const std::string& dep) {
  map::SyntheticRings s;
  s.pipe_id = "LONG-1";
  s.rays = kRays;
  for (int i = 0; i <= 1500; ++i) s.ring_chainage_m.push_back(2.0 + 0.02 * i);
  s.radius_mm = [](double ch, double clock) {
    return std::fmod(ch, 5.0) < 0.2 && clock >= 80 && clock <= 100 ? 217.5 : 222.5;
  };
  map::write_synthetic_rings(dep, dep + "/derived/rings", s);
}

struct Bounds {
  std::array<float, 3> lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  void add(const io::PlyData& d) {
    for (const auto& p : d.xyz)
      for (size_t k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
  }
};

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(read_file(path));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream l(line);
    while (std::getline(l, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

// One input, run sectioned (the default) and as single files.
struct LongRun {
  TempDir t;
  std::string dep, single, sect;
  test::RunResult rs, rt;
  LongRun() {
    dep = t.file("dep");
    single = t.file("single");
    sect = t.file("sect");
    make_input(dep);
    const std::string common = " --step-mm 10 --no-png --no-exr " + q(dep) + " " + q(dep + "/derived/rings") + " ";
    rs = run_tool("heatmap", "--section-m 0" + common + q(single));
    rt = run_tool("heatmap", common + q(sect));
  }
};

LongRun& long_run() {  // shared by the tests: the input and both runs once
  static LongRun run;
  return run;
}

}  // namespace

TEST(HeatmapSections, UnionOfSectionsIsTheSingleFile) {
  LongRun& run = long_run();
  ASSERT_EQ(run.rs.exit_code, 0) << run.rs.err;
  ASSERT_EQ(run.rt.exit_code, 0) << run.rt.err;
  // Sectioned: no whole-pipe cloud or mesh; the progress and summary lines on stderr.
  EXPECT_FALSE(fs::exists(run.sect + "/mesh.ply"));
  EXPECT_FALSE(fs::exists(run.sect + "/cloud_heat.ply"));
  EXPECT_NE(run.rt.err.find("heatmap: sections: 4 sections"), std::string::npos) << run.rt.err;
  EXPECT_NE(run.rs.err.find("heatmap: mesh.ply: 3001 rows"), std::string::npos) << run.rs.err;
  const io::PlyData cloud = io::read_ply(run.single + "/cloud_heat.ply");
  const io::PlyData mesh = io::read_ply(run.single + "/mesh.ply");
  ASSERT_EQ(cloud.xyz.size(), 3001u * kRays);
  Bounds whole, cloud_union, mesh_union;
  whole.add(cloud);
  size_t cloud_vertices = 0, mesh_vertices = 0, mesh_faces = 0;
  const auto index = read_csv(run.sect + "/sections/index.csv");
  ASSERT_EQ(index.size(), 5u);
  EXPECT_EQ(index[0], (std::vector<std::string>{"section", "chainage_from_m", "chainage_to_m", "first_row_chainage_m", "rows",
                                                "cloud", "mesh", "vtk", "vertices", "triangles"}));
  const std::vector<std::array<double, 2>> windows = {{0, 10}, {10, 20}, {20, 30}, {30, 40}};
  for (size_t s = 0; s < 4; ++s) {
    const auto& row = index[s + 1];
    ASSERT_EQ(row.size(), 10u);
    EXPECT_EQ(std::stoi(row[0]), int(s + 1));
    EXPECT_DOUBLE_EQ(std::stod(row[1]), windows[s][0]);
    EXPECT_DOUBLE_EQ(std::stod(row[2]), windows[s][1]);
    char name[32];
    std::snprintf(name, sizeof name, "_%03d.", int(s + 1));
    EXPECT_EQ(row[5], "cloud_heat" + std::string(name) + "ply");
    EXPECT_EQ(row[6], "mesh" + std::string(name) + "ply");
    EXPECT_EQ(row[7], "pipe" + std::string(name) + "vtk");
    EXPECT_TRUE(fs::exists(run.sect + "/sections/" + row[7]));
    EXPECT_TRUE(fs::exists(run.sect + "/sections/" + row[7] + ".meta.json"));
    const io::PlyData c = io::read_ply(run.sect + "/sections/" + row[5]);
    const io::PlyData m = io::read_ply(run.sect + "/sections/" + row[6]);
    EXPECT_EQ(std::to_string(c.xyz.size()), row[8]);
    EXPECT_EQ(std::to_string(m.faces.size()), row[9]);
    cloud_union.add(c);
    mesh_union.add(m);
    cloud_vertices += c.xyz.size();
    mesh_vertices += m.xyz.size();
    mesh_faces += m.faces.size();
    // The cloud's chainage within its window; the mesh runs on one row into the next.
    for (const auto& p : c.xyz) {
      ASSERT_GE(p[2], windows[s][0] * 1000 - 1e-3);
      ASSERT_LT(p[2], windows[s][1] * 1000);
    }
    for (const auto& p : m.xyz) ASSERT_LE(p[2], windows[s][1] * 1000 + 10 + 1e-3);
    ASSERT_FALSE(c.comments.empty());
    EXPECT_NE(c.comments.back().find("section " + std::to_string(s + 1) + "/4"), std::string::npos) << c.comments.back();
  }
  // The clouds are a partition; the meshes share the three boundary rows and, joined there, hold
  // every triangle of the single mesh once.
  EXPECT_EQ(cloud_vertices, cloud.xyz.size());
  EXPECT_EQ(mesh_vertices, mesh.xyz.size() + 3u * kRays);
  EXPECT_EQ(mesh_faces, mesh.faces.size());
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(cloud_union.lo[size_t(k)], whole.lo[size_t(k)]) << k;
    EXPECT_EQ(cloud_union.hi[size_t(k)], whole.hi[size_t(k)]) << k;
    EXPECT_EQ(mesh_union.lo[size_t(k)], whole.lo[size_t(k)]) << k;
    EXPECT_EQ(mesh_union.hi[size_t(k)], whole.hi[size_t(k)]) << k;
  }
  // The sidecar's summary states the sections.
  const auto meta = nlohmann::json::parse(read_file(run.sect + "/sections/index.csv.meta.json"));
  EXPECT_EQ(meta["summary"]["sections"], 4);
  EXPECT_EQ(meta["summary"]["vertices"], cloud.xyz.size());
  EXPECT_EQ(meta["summary"]["triangles"], mesh.faces.size());
}

TEST(HeatmapSections, OverviewIsDecimatedAndReadable) {
  LongRun& run = long_run();
  ASSERT_EQ(run.rt.exit_code, 0) << run.rt.err;
  const io::PlyData o = io::read_ply(run.sect + "/mesh_overview.ply");
  // 10 mm rows are already the overview's spacing; 2 deg of 4 deg columns: one column each.
  EXPECT_EQ(o.xyz.size(), 3001u * kRays);
  // A coarser overview: 50 mm x 8 deg -> 601 rows x 45 columns.
  TempDir t;
  const auto r = run_tool("heatmap", "--step-mm 10 --no-png --no-exr --overview-step-mm 50 --overview-clock-deg 8 " +
                                         q(run.dep) + " " + q(run.dep + "/derived/rings") + " " + q(t.file("out")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::PlyData c = io::read_ply(t.file("out/mesh_overview.ply"));
  EXPECT_EQ(c.xyz.size(), 601u * 45);
  EXPECT_EQ(c.faces.size(), 600u * 45 * 2);
  ASSERT_NE(c.scalar("quality"), nullptr);
  // The bumps survive the merge: -5 mm averaged with the wall around it, still clearly inward.
  const auto& dev = c.scalar("quality")->values;
  EXPECT_LT(*std::min_element(dev.begin(), dev.end()), -2.0f);
  Bounds ob, whole;
  ob.add(c);
  whole.add(io::read_ply(run.single + "/cloud_heat.ply"));
  EXPECT_NEAR(ob.lo[2], whole.lo[2], 1e-3);
  EXPECT_NEAR(ob.hi[2], whole.hi[2], 1e-3);
  // pipe.vtk at the overview's resolution, the sections' pipe_NNN.vtk at the grid's.
  EXPECT_LT(fs::file_size(t.file("out/pipe.vtk")), fs::file_size(run.single + "/pipe.vtk") / 4);
}

TEST(HeatmapSections, MeshLabOpensTheOverview) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install meshlab xvfb xauth", "meshlabserver", "xvfb-run", "xauth");
  LongRun& run = long_run();
  ASSERT_EQ(run.rt.exit_code, 0) << run.rt.err;
  const std::string f = run.sect + "/mesh_overview.ply", obj = run.t.file("overview.obj");
  const io::PlyData d = io::read_ply(f);
  auto r = run_shell("env -u QT_QPA_PLATFORM timeout 120 xvfb-run -a -s '-screen 0 640x480x24' meshlabserver -i " + q(f) +
                     " -o " + q(obj) + " -m vc vn");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  size_t v = 0, fc = 0;
  std::istringstream in(read_file(obj));
  std::string line;
  while (std::getline(in, line)) v += line.rfind("v ", 0) == 0, fc += line.rfind("f ", 0) == 0;
  EXPECT_EQ(v, d.xyz.size());
  EXPECT_EQ(fc, d.faces.size());
}

TEST(HeatmapSections, SwitchingModesLeavesNoStaleFiles) {
  LongRun& run = long_run();
  ASSERT_EQ(run.rt.exit_code, 0) << run.rt.err;
  TempDir t;
  const std::string out = t.file("out");
  fs::create_directories(out);
  fs::copy(run.sect, out, fs::copy_options::recursive);
  ASSERT_TRUE(fs::exists(out + "/sections/mesh_004.ply"));
  const std::string args = " --step-mm 10 --no-png --no-exr " + q(run.dep) + " " + q(run.dep + "/derived/rings") + " " + q(out);
  // Longer sections: three of 12 m (0-12, 12-24, 24-36), the earlier run's 4th removed.
  auto r = run_tool("heatmap", "--section-m 12" + args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out + "/sections/mesh_003.ply"));
  EXPECT_FALSE(fs::exists(out + "/sections/mesh_004.ply"));
  EXPECT_FALSE(fs::exists(out + "/sections/mesh_004.ply.meta.json"));
  EXPECT_EQ(read_csv(out + "/sections/index.csv").size(), 4u);
  // One file each: the sections and the overview removed.
  r = run_tool("heatmap", "--section-m 0" + args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out + "/mesh.ply"));
  EXPECT_FALSE(fs::exists(out + "/mesh_overview.ply"));
  EXPECT_FALSE(fs::exists(out + "/sections/index.csv"));
  EXPECT_FALSE(fs::exists(out + "/sections/mesh_001.ply"));
  // And back: the single files removed.
  r = run_tool("heatmap", args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(out + "/mesh.ply"));
  EXPECT_FALSE(fs::exists(out + "/mesh.ply.meta.json"));
  EXPECT_FALSE(fs::exists(out + "/cloud_heat.ply"));
  EXPECT_TRUE(fs::exists(out + "/sections/mesh_004.ply"));
}

TEST(HeatmapSections, ShortGridsAndSectionZeroKeepOneFile) {
  map::Grid g;
  g.step_mm = 5, g.rays = 4, g.chainage0_m = 3.0;
  g.radius_mm.create(4001, 4);  // 3 .. 23 m: 20 m, two sections of 10 m: one file
  EXPECT_TRUE(map::plan_sections(g, 10).empty());
  EXPECT_TRUE(map::plan_sections(g, 0).empty());
  const auto s = map::plan_sections(g, 5);  // 0-5 .. 20-25
  ASSERT_EQ(s.size(), 5u);
  EXPECT_EQ(s[0].row_begin, 0);
  EXPECT_EQ(s[0].row_end, 400);  // rows at 3.000 .. 4.995 m
  EXPECT_EQ(s[4].row_begin, 3400);
  EXPECT_EQ(s[4].row_end, 4001);
  for (size_t k = 1; k < s.size(); ++k) EXPECT_EQ(s[k].row_begin, s[k - 1].row_end);
}

// A section's pipe_NNN.vtk at the grid's resolution (its rows and the next section's first), the
// overview's pipe.vtk at the overview's, both read by VTK's own reader.
TEST(HeatmapSections, VtkSectionsAndOverviewReadBackInPythonVtk) {
  const std::string python = test::python3_with({"vtk"});
  if (python.empty()) GTEST_SKIP() << "no python3 on PATH imports vtk: apt-get install python3-vtk9";
  LongRun& run = long_run();
  ASSERT_EQ(run.rt.exit_code, 0) << run.rt.err;
  auto dims = [&](const std::string& file) {
    const auto r = run_shell("'" + python +
                             "' -c 'import sys, vtk\n"
                             "r = vtk.vtkStructuredGridReader(); r.SetFileName(sys.argv[1]); r.Update()\n"
                             "print(*r.GetOutput().GetDimensions())' " +
                             q(file));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.out;
  };
  // Section 1: 2.00 .. 9.99 m (800 rows at 10 mm) + 10.00 m; section 4: 30.00 .. 32.00 m (201 rows).
  EXPECT_EQ(dims(run.sect + "/sections/pipe_001.vtk"), std::to_string(kRays + 1) + " 801 1\n");
  EXPECT_EQ(dims(run.sect + "/sections/pipe_004.vtk"), std::to_string(kRays + 1) + " 201 1\n");
  EXPECT_EQ(dims(run.sect + "/pipe.vtk"), std::to_string(kRays + 1) + " 3001 1\n");  // 10 mm x 4 deg: one cell a block
}

}}  // namespace PIPESCAN_TEST_UNIT
