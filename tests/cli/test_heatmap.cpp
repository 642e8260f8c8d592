// The heatmap tool on a synthetic raycast output (map::write_synthetic_rings): every output with
// its sidecar, read back by the programs engineers use (exrheader, VTK's Python reader,
// MeshLab; each skipped naming its Debian package when absent), byte-identical reruns, options,
// and bad input (exit 1, file and line named, no output left) and usage errors (exit 2).
#include <gtest/gtest.h>

#include <ImfChannelList.h>
#include <ImfDoubleAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfStringAttribute.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pipescan/io/ply.hpp"
#include "pipescan/map/heatmap.hpp"
#include "pipescan/map/synthetic.hpp"
#include "test_imgcodecs.hpp"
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

// 1.000 .. 1.600 m, 180 rays, rings every 4 mm; a 5 mm inward bump at 1.300-1.340 m, 80-100 deg,
// a missing sector (no rays at 200-220 deg) at 1.100-1.150 m.
void make_input(const std::string& dir) {
  map::SyntheticRings s;
  s.pipe_id = "CLI-9";
  s.stage = "post";
  s.date = "2026-05-06";
  s.rays = 180;
  for (int i = 0; i <= 150; ++i) s.ring_chainage_m.push_back(1.0 + 0.004 * i);
  s.radius_mm = [](double ch, double clock) {
    return ch >= 1.2995 && ch <= 1.3405 && clock >= 80 && clock <= 100 ? 217.5 : 222.5;
  };
  const std::vector<double> ch = s.ring_chainage_m;
  s.valid = [ch](long ring, int ray) {
    return !(ch[size_t(ring)] >= 1.1 && ch[size_t(ring)] <= 1.15 && ray >= 100 && ray <= 110);
  };
  map::write_synthetic_rings(dir, dir + "/derived/rings", s);
}

struct ToolRun {
  TempDir t;
  std::string dep, out;
  test::RunResult r;
  explicit ToolRun(const std::string& args = "") {
    dep = t.file("dep");
    out = t.file("dep/derived");
    make_input(dep);
    r = run_tool("heatmap", args + " " + q(dep) + " " + q(dep + "/derived/rings") + " " + q(out));
  }
};

const std::vector<std::string> kOutputs = {"heatmap/sheet_001.png", "heatmap/heatmap.exr", "cloud_heat.ply", "mesh.ply",
                                           "pipe.vtk"};

std::string py_vtk_check(const std::string& python, const std::string& vtk) {
  return "'" + python + "' -c '\n"
         "import sys, vtk\n"
         "r = vtk.vtkStructuredGridReader(); r.SetFileName(sys.argv[1]); r.Update(); g = r.GetOutput()\n"
         "pd = g.GetPointData()\n"
         "names = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]\n"
         "print(\"points\", g.GetNumberOfPoints())\n"
         "print(\"dims\", *g.GetDimensions())\n"
         "print(\"arrays\", *names)\n"
         "print(\"rgb_components\", pd.GetArray(\"rgb\").GetNumberOfComponents())\n"
         "d = pd.GetArray(\"deviation_mm\"); dims = g.GetDimensions()\n"
         "print(\"dev_min\", d.GetRange()[0])\n"
         "print(\"visible_cells\", sum(1 for i in range(g.GetNumberOfCells()) if g.IsCellVisible(i)), g.GetNumberOfCells())\n"
         "' " + q(vtk);
}

std::string field(const std::string& text, const std::string& key) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + " ", 0) == 0) return line.substr(key.size() + 1);
  return "";
}

}  // namespace

TEST(HeatmapTool, WritesEveryOutputWithSidecars) {
  ToolRun run;
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  EXPECT_TRUE(run.r.out.empty());
  // Summary lines on stderr: the grid and the outputs.
  EXPECT_NE(run.r.err.find("heatmap: grid: 121 rows x 180 rays over chainage 1.000 .. 1.600 m"), std::string::npos)
      << run.r.err;
  EXPECT_NE(run.r.err.find("colour range +-0.1 mm (99th percentile"), std::string::npos) << run.r.err;
  for (const std::string& f : kOutputs) {
    ASSERT_TRUE(fs::exists(run.out + "/" + f)) << f;
    const auto meta = nlohmann::json::parse(read_file(run.out + "/" + f + ".meta.json"));
    EXPECT_EQ(meta["tool"], "heatmap") << f;
    EXPECT_EQ(meta["output"], run.out + "/" + f);
    EXPECT_EQ(meta["inputs"].size(), 3u);
    EXPECT_EQ(meta["summary"]["rows"], 121);
    EXPECT_EQ(meta["options"]["step-mm"], 5.0);
  }
  // Only the outputs and sidecars: no temp files left behind.
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(run.out))
    if (e.is_regular_file() && e.path().string().find("/rings/") == std::string::npos) ++files;
  EXPECT_EQ(files, 2 * kOutputs.size());
  // The bump in the mesh: -5 mm at 3 o'clock as quality.
  const io::PlyData m = io::read_ply(run.out + "/mesh.ply");
  const auto* qual = m.scalar("quality");
  ASSERT_NE(qual, nullptr);
  float qmin = 0;
  size_t at = 0;
  for (size_t i = 0; i < qual->values.size(); ++i)
    if (qual->values[i] < qmin) { qmin = qual->values[i]; at = i; }
  EXPECT_NEAR(qmin, -5, 1e-3);
  // PIPE frame: x toward 3 o'clock, y toward 6, z chainage (mm).
  const double clock = std::atan2(m.xyz[at][0], -m.xyz[at][1]) * 180 / M_PI;
  EXPECT_NEAR(std::hypot(m.xyz[at][0], m.xyz[at][1]), 217.5, 1e-3);
  EXPECT_GE(clock, 80 - 1e-3);
  EXPECT_LE(clock, 100 + 1e-3);
  EXPECT_NEAR(m.xyz[at][2], 1320, 21);
}

TEST(HeatmapTool, ExrReadsBackAndPassesExrheader) {
  ToolRun run;
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  const std::string exr = run.out + "/heatmap/heatmap.exr";
  Imf::InputFile in(exr.c_str());
  const Imf::Header& h = in.header();
  const Imath::Box2i dw = h.dataWindow();
  const int W = dw.max.x - dw.min.x + 1, H = dw.max.y - dw.min.y + 1;
  EXPECT_EQ(W, 180);
  EXPECT_EQ(H, 121);  // 1.000 .. 1.600 m at 5 mm
  EXPECT_DOUBLE_EQ(h.typedAttribute<Imf::DoubleAttribute>("chainage0_m").value(), 1.0);
  EXPECT_DOUBLE_EQ(h.typedAttribute<Imf::DoubleAttribute>("chainage_step_mm").value(), 5);
  EXPECT_DOUBLE_EQ(h.typedAttribute<Imf::DoubleAttribute>("clock_step_deg").value(), 2);
  EXPECT_EQ(h.typedAttribute<Imf::StringAttribute>("pipe_id").value(), "CLI-9");
  EXPECT_EQ(h.typedAttribute<Imf::StringAttribute>("stage").value(), "post");
  cv::Mat1f dev(H, W), conf(H, W);
  Imf::FrameBuffer fb;
  fb.insert("deviation_mm", Imf::Slice(Imf::FLOAT, (char*)dev.ptr<float>(0), 4, dev.step[0]));
  fb.insert("confidence", Imf::Slice(Imf::FLOAT, (char*)conf.ptr<float>(0), 4, conf.step[0]));
  in.setFrameBuffer(fb);
  in.readPixels(dw.min.y, dw.max.y);
  // The bump: rows 1.300-1.340 m (60-68), columns 80-100 deg (40-50).
  EXPECT_NEAR(dev(64, 45), -5, 1e-3);
  EXPECT_NEAR(dev(64, 35), 0, 1e-3);
  EXPECT_NEAR(dev(56, 45), 0, 1e-3);
  // The missing sector at 200-220 deg: its neighbouring rings (1.096 and 1.152 m) are 56 mm
  // apart, more than --max-gap-mm 50, so the rows between stay without data.
  EXPECT_TRUE(std::isnan(dev(25, 105)));
  EXPECT_EQ(conf(25, 105), 0.f);
  EXPECT_FALSE(std::isnan(dev(25, 95)));
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install openexr", "exrheader");
  auto r = run_shell("exrheader " + q(exr));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* s : {"chainage0_m (type double): 1", "chainage_step_mm (type double): 5",
                        "clock_step_deg (type double): 2", "pipe_id (type string): \"CLI-9\"", "stage (type string): \"post\"",
                        "units (type string)", "deviation_mm, 32-bit floating-point", "radius_mm, 32-bit floating-point",
                        "confidence, 32-bit floating-point"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
}

TEST(HeatmapTool, VtkReadsBackInPythonVtk) {
  ToolRun run;
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  const std::string python = test::python3_with({"vtk"});
  if (python.empty()) GTEST_SKIP() << "no python3 on PATH imports vtk: apt-get install python3-vtk9";
  auto r = run_shell(py_vtk_check(python, run.out + "/pipe.vtk"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(field(r.out, "points"), std::to_string(121 * 181)) << r.out;  // the seam column repeated
  EXPECT_EQ(field(r.out, "dims"), "181 121 1");
  const std::string arrays = " " + field(r.out, "arrays") + " ";
  for (const char* a : {" deviation_mm ", " radius_mm ", " confidence ", " rgb "})
    EXPECT_NE(arrays.find(a), std::string::npos) << a << " in " << arrays;
  EXPECT_EQ(field(r.out, "rgb_components"), "3");
  EXPECT_NEAR(std::stod(field(r.out, "dev_min")), -5, 1e-3);
  // Blanked: the cells touching the unmeasured points are hidden.
  std::istringstream vis(field(r.out, "visible_cells"));
  long visible = 0, cells = 0;
  vis >> visible >> cells;
  EXPECT_EQ(cells, 120 * 180);
  EXPECT_LT(visible, cells);
  EXPECT_GT(visible, cells - 200);
}

TEST(HeatmapTool, MeshLabOpensMeshAndCloud) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install meshlab xvfb xauth", "meshlabserver", "xvfb-run", "xauth");
  ToolRun run;
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  for (const std::string f : {"mesh.ply", "cloud_heat.ply"}) {
    const io::PlyData d = io::read_ply(run.out + "/" + f);
    const std::string obj = run.t.file(f + ".obj");
    // As in test_ply_peers: a private Xvfb, QT_QPA_PLATFORM unset, bounded by timeout.
    auto r = run_shell("env -u QT_QPA_PLATFORM timeout 120 xvfb-run -a -s '-screen 0 640x480x24' meshlabserver -i " +
                       q(run.out + "/" + f) + " -o " + q(obj) + " -m vc vn");
    ASSERT_EQ(r.exit_code, 0) << f << "\n" << r.out << r.err;
    const std::string text = read_file(obj);
    size_t v = 0, fc = 0, vn = 0;
    std::istringstream in(text);
    std::string line, first_vn;
    while (std::getline(in, line)) {
      v += line.rfind("v ", 0) == 0;
      fc += line.rfind("f ", 0) == 0;
      if (line.rfind("vn ", 0) == 0 && !vn++) first_vn = line;
    }
    EXPECT_EQ(v, d.xyz.size()) << f;
    EXPECT_EQ(fc, d.faces.size()) << f;
    // MeshLab takes our normals (it would otherwise compute its own for the mesh, none for the cloud).
    EXPECT_EQ(vn, d.xyz.size()) << f << ": MeshLab exported no normal per vertex";
    std::istringstream nv(first_vn.substr(first_vn.empty() ? 0 : 3));
    float nx = 0, ny = 0, nz = 0;
    ASSERT_TRUE(nv >> nx >> ny >> nz) << first_vn;
    EXPECT_NEAR(nx, d.scalar("nx")->values[0], 1e-4) << f;
    EXPECT_NEAR(ny, d.scalar("ny")->values[0], 1e-4) << f;
    EXPECT_NEAR(nz, d.scalar("nz")->values[0], 1e-4) << f;
    if (f == "mesh.ply") EXPECT_GT(fc, 40000u);
  }
}

// PCL keeps the normals and every scalar field (CloudCompare's `scalar_*` names among them).
TEST(HeatmapTool, PclReadsNormalsAndScalarFieldsOfTheCloud) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install pcl-tools", "pcl_ply2pcd");
  ToolRun run;
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  for (const std::string f : {"cloud_heat.ply", "mesh.ply"}) {
    const std::string pcd = run.t.file(f + ".pcd");
    auto r = run_shell("timeout 120 pcl_ply2pcd -format 0 " + q(run.out + "/" + f) + " " + q(pcd));
    ASSERT_EQ(r.exit_code, 0) << f << "\n" << r.out << r.err;
    const std::string text = read_file(pcd);
    const size_t at = text.find("\nFIELDS ");
    ASSERT_NE(at, std::string::npos) << text.substr(0, 400);
    const std::string fields = " " + text.substr(at + 8, text.find('\n', at + 1) - at - 8) + " ";
    for (const char* name : {" normal_x normal_y normal_z ", " scalar_deviation_mm ", " quality "})
      EXPECT_NE(fields.find(name), std::string::npos) << f << ": " << name << " not in" << fields;
    if (f == "cloud_heat.ply")
      for (const char* name : {" scalar_radius_mm ", " scalar_confidence "})
        EXPECT_NE(fields.find(name), std::string::npos) << f << ": " << name << " not in" << fields;
  }
}

// VTK's PLY reader (ParaView's) takes colour and normals from the PLY files; the scalars it
// reads from pipe.vtk (VtkReadsBackInPythonVtk).
TEST(HeatmapTool, VtkPlyReaderTakesColourAndNormals) {
  ToolRun run;
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  const std::string python = test::python3_with({"vtk"});
  if (python.empty()) GTEST_SKIP() << "no python3 on PATH imports vtk: apt-get install python3-vtk9";
  for (const std::string f : {"cloud_heat.ply", "mesh.ply"}) {
    const io::PlyData d = io::read_ply(run.out + "/" + f);
    const std::string script = "import vtk\nr = vtk.vtkPLYReader()\nr.SetFileName('" + run.out + "/" + f +
                               "')\nr.Update()\no = r.GetOutput()\npd = o.GetPointData()\n"
                               "n = pd.GetNormals()\nprint(o.GetNumberOfPoints(), o.GetNumberOfCells(), "
                               "n.GetNumberOfTuples() if n else -1, '%.5f' % n.GetTuple3(0)[1] if n else 'none', "
                               "1 if pd.GetArray('RGB') else 0)\n";
    const std::string py = run.t.file(f + ".py");
    test::write_file(py, script);
    auto r = run_shell(q(python) + " " + q(py));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::istringstream in(r.out);
    long points = 0, cells = 0, normals = 0, rgb = 0;
    double ny = 0;
    ASSERT_TRUE(in >> points >> cells >> normals >> ny >> rgb) << r.out;
    EXPECT_EQ(points, long(d.xyz.size())) << f;
    if (f == "mesh.ply") EXPECT_EQ(cells, long(d.faces.size()));
    EXPECT_EQ(normals, points) << f;
    EXPECT_NEAR(ny, d.scalar("ny")->values[0], 1e-4) << f;
    EXPECT_EQ(rgb, 1) << f;
  }
}

// --defects outlines the defects (the sheet differs only by them), --range-percentile tightens
// the automatic range, --mesh-colour deviation gives mesh.ply the sheets' colours.
TEST(HeatmapTool, DefectOutlinesTighterRangeAndSheetColouredMesh) {
  ToolRun plain("--no-vtk --no-exr --range-percentile 99.9");
  ASSERT_EQ(plain.r.exit_code, 0) << plain.r.err;
  const std::string defects = plain.t.file("defects.json");
  test::write_file(defects, R"({"defects":[{"id":4,"extent":{"chainage_start_m":1.30,"chainage_end_m":1.34,)"
                            R"("clock_start_deg":80,"clock_end_deg":100}}]})");
  ToolRun dressed("--no-vtk --no-exr --defects " + q(defects) + " --range-percentile 90 --mesh-colour deviation");
  ASSERT_EQ(dressed.r.exit_code, 0) << dressed.r.err;
  const auto meta_a = nlohmann::json::parse(read_file(plain.out + "/heatmap/sheet_001.png.meta.json"))["summary"];
  const auto meta_b = nlohmann::json::parse(read_file(dressed.out + "/heatmap/sheet_001.png.meta.json"))["summary"];
  EXPECT_EQ(meta_b["outlined_defects"], 1);
  // The 5 mm bump is 0.45 % of the cells: the 99.9th percentile is in it (range 5 mm), the 90th
  // on the flat wall (the 0.1 mm floor).
  EXPECT_DOUBLE_EQ(meta_a["range_mm"].get<double>(), 5.0);
  EXPECT_LT(meta_b["range_mm"].get<double>(), 1.0);
  ToolRun outlined("--no-vtk --no-exr --no-ply --range-percentile 99.9 --defects " + q(defects));
  ASSERT_EQ(outlined.r.exit_code, 0) << outlined.r.err;
  const cv::Mat3b a = test::imread(plain.out + "/heatmap/sheet_001.png"), b = test::imread(outlined.out + "/heatmap/sheet_001.png");
  ASSERT_EQ(a.size(), b.size());
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  cv::Mat1b changed;
  cv::cvtColor(diff, changed, cv::COLOR_BGR2GRAY);
  const cv::Rect box = cv::boundingRect(changed > 0);
  // The plot spans 0.9975-1.6025 m over 2000 px from x = 90; the box is 1.30-1.34 m, 80-100 deg.
  const double px_per_m = 2000 / 0.605;
  EXPECT_NEAR(box.x, 90 + (1.30 - 0.9975) * px_per_m, 6) << box;
  EXPECT_NEAR(box.x + box.width, 90 + (1.34 - 0.9975) * px_per_m, 6) << box;
  EXPECT_NEAR(box.y + box.height, 74 + 100.0 / 360 * 720, 6) << box;
  EXPECT_LT(box.y, 74 + 80.0 / 360 * 720 - 5) << "no id above the box: " << box;
  // mesh.ply in the sheets' colours: the bump's vertices dark blue (inward), like the sheet.
  const io::PlyData m = io::read_ply(dressed.out + "/mesh.ply");
  const auto* dev = m.scalar("scalar_deviation_mm");
  ASSERT_NE(dev, nullptr);
  const double range = meta_b["range_mm"].get<double>();
  for (size_t i = 0; i < m.xyz.size(); i += 97) {
    const cv::Vec3b c = map::deviation_rgb(dev->values[i], range);
    ASSERT_EQ(m.rgb[i], (std::array<uint8_t, 3>{c[0], c[1], c[2]})) << i;
  }
  // A bad defects file or colour name is refused, naming it.
  test::write_file(defects, "{\"defects\": 3}");
  ToolRun bad("--defects " + q(defects));
  EXPECT_EQ(bad.r.exit_code, 1);
  EXPECT_NE(bad.r.err.find("defects.json"), std::string::npos) << bad.r.err;
  ToolRun bad_colour("--mesh-colour quality");
  EXPECT_EQ(bad_colour.r.exit_code, 2);
  EXPECT_NE(bad_colour.r.err.find("--mesh-colour"), std::string::npos) << bad_colour.r.err;
}

TEST(HeatmapTool, RerunIsByteIdenticalAndOptionsApply) {
  ToolRun a, b("--range-mm 2.5 --no-ply --no-vtk --sheet-length-m 0.25 --step-mm 10 --reference nominal");
  ASSERT_EQ(a.r.exit_code, 0) << a.r.err;
  ASSERT_EQ(b.r.exit_code, 0) << b.r.err;
  // Same input in another folder: the same bytes (the sidecars name their paths, so differ).
  TempDir t2;
  const std::string dep2 = t2.file("dep");
  make_input(dep2);
  auto r2 = run_tool("heatmap", q(dep2) + " " + q(dep2 + "/derived/rings") + " " + q(dep2 + "/derived"));
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  for (const std::string& f : kOutputs)
    EXPECT_TRUE(read_file(a.out + "/" + f) == read_file(dep2 + "/derived/" + f)) << f << " differs between runs";
  // b: no PLY, no VTK; sheets of 0.25 m at whole multiples: 1.00-1.25, 1.25-1.50, 1.50-1.75.
  EXPECT_FALSE(fs::exists(b.out + "/mesh.ply"));
  EXPECT_FALSE(fs::exists(b.out + "/cloud_heat.ply"));
  EXPECT_FALSE(fs::exists(b.out + "/pipe.vtk"));
  for (int k = 1; k <= 3; ++k) EXPECT_TRUE(fs::exists(b.out + "/heatmap/sheet_00" + std::to_string(k) + ".png")) << k;
  EXPECT_FALSE(fs::exists(b.out + "/heatmap/sheet_004.png"));
  const auto meta = nlohmann::json::parse(read_file(b.out + "/heatmap/heatmap.exr.meta.json"));
  EXPECT_EQ(meta["summary"]["range_mm"], 2.5);
  EXPECT_EQ(meta["summary"]["rows"], 61);
  EXPECT_EQ(meta["summary"]["reference"], "nominal");
  EXPECT_EQ(meta["summary"]["sheets"], 3);
}

TEST(HeatmapTool, BadInputExitsOneNamingFileAndLineAndWritesNothing) {
  TempDir t;
  const std::string dep = t.file("dep");
  make_input(dep);
  const std::string prof = dep + "/derived/rings/profiles.csv";
  std::string text = read_file(prof);
  // Line 5: frame 0, ray 3.
  size_t p = 0;
  for (int i = 1; i < 5; ++i) p = text.find('\n', p) + 1;
  text.replace(p, text.find('\n', p) - p, "0,3,6.000,222.5,x,1.000,0.00,100,110,120");
  test::write_file(prof, text);
  const std::string out = t.file("out");
  auto r = run_tool("heatmap", q(dep) + " " + q(dep + "/derived/rings") + " " + q(out));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "heatmap: error: " + prof + ":5:deviation_mm: expected a number, got 'x'\n");
  EXPECT_FALSE(fs::exists(out) && !fs::is_empty(out));
  // Missing rings folder.
  r = run_tool("heatmap", q(dep) + " " + q(t.file("nowhere")) + " " + q(out));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(t.file("nowhere") + "/rings.csv"), std::string::npos) << r.err;
}

TEST(HeatmapTool, UsageErrorsExitTwo) {
  EXPECT_EQ(run_tool("heatmap", "a b").exit_code, 2);
  EXPECT_EQ(run_tool("heatmap", "--step-mm 0 a b c").exit_code, 2);
  EXPECT_EQ(run_tool("heatmap", "--sheet-length-m 0 a b c").exit_code, 2);
  TempDir t;
  make_input(t.file("dep"));
  auto r = run_tool("heatmap", "--reference circle " + q(t.file("dep")) + " " + q(t.file("dep/derived/rings")) + " " +
                                   q(t.file("out")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--reference: expected ring, nominal or median, got 'circle'"), std::string::npos) << r.err;
  auto h = run_tool("heatmap", "--help");
  EXPECT_EQ(h.exit_code, 0);
  for (const char* o : {"--step-mm", "--max-gap-mm", "--reference", "--range-mm", "--sheet-length-m", "--no-ply", "--no-vtk"})
    EXPECT_NE(h.out.find(o), std::string::npos) << o;
}

}}  // namespace PIPESCAN_TEST_UNIT
