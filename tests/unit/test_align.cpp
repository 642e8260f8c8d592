// align-scans on synthetic ring profiles (map/synthetic.hpp): exact walls, known shift, roll and
// liner thickness; the guard on a featureless pipe; refused inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/align/align_scans.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/map/synthetic.hpp"
#include "align_scans_fixture.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

using namespace pipescan::test::align_scans;

namespace {

nlohmann::json read_json(const std::string& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

align::AlignOptions base_options(const Pair& p) {
  align::AlignOptions o;
  o.poses_a = p.poses_a;
  o.poses_b = p.poses_b;
  o.no_png = o.no_exr = o.no_ply = o.no_vtk = true;
  return o;
}
}  // namespace

TEST(Align, RecoversShiftRollAndLinerThickness) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true);
  make_scan(p.b, p.poses_b, 1.053, 0.037, 2.0, true, true);
  align::AlignOptions o = base_options(p);
  const std::string out = p.dir.file("out");
  align::run_align_scans(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  // b's poses read 37 mm too far: it must move back by 37 mm; its clock by +2 deg.
  EXPECT_NEAR(j["transform"]["axial_shift_mm"].get<double>(), -37.0, 1.3) << j["correlation"].dump();
  EXPECT_NEAR(j["transform"]["roll_deg"].get<double>(), 2.0, 0.2);
  // The sigma is honest: it covers the error, and is not the old 10-30x optimistic one.
  const double sigma = j["transform"]["axial_sigma_mm"].get<double>();
  EXPECT_LE(std::abs(j["transform"]["axial_shift_mm"].get<double>() + 37.0), 2 * sigma);
  EXPECT_GT(sigma, 0.5);
  EXPECT_LT(sigma, 6.0);
  EXPECT_EQ(j["correlation"]["verdict"], "sharp");
  EXPECT_GT(j["correlation"]["peak"].get<double>(), 0.7);
  EXPECT_EQ(j["a"]["pose_source"], "file");
  EXPECT_NEAR(j["difference"]["median_mm"].get<double>(), 3.0, 0.15);
  // One thin spot at 2.0 m, 6 o'clock, about 100 mm x 105 mm, minimum ~0.5 mm.
  ASSERT_EQ(j["thin_spots"].size(), 1u) << j["thin_spots"].dump();
  const auto& s = j["thin_spots"][0];
  EXPECT_NEAR(s["centre_chainage_m"].get<double>(), 2.0, 0.01);
  EXPECT_NEAR(s["centre_clock_deg"].get<double>(), 180, 3);
  EXPECT_NEAR(s["length_mm"].get<double>(), 100, 15);
  EXPECT_LT(s["min_mm"].get<double>(), 1.0);
  EXPECT_FALSE(j["spec"]["pass"].get<bool>());
  // The bump is in both scans: matched, unchanged.
  bool bump = false;
  for (const auto& c : j["defect_changes"])
    if (std::abs(c["centre_chainage_m"].get<double>() - 1.6) < 0.03 && c["status"] == "unchanged") bump = true;
  EXPECT_TRUE(bump) << j["defect_changes"].dump();
  EXPECT_TRUE(test::read_file(out + "/per_metre.csv").find("from_m,to_m,cells") == 0);
}

TEST(Align, OppositeDirectionsAlign) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true);
  make_scan(p.b, p.poses_b, 2.52, -0.021, 0, true, true, "SYN-A", -1);
  align::AlignOptions o = base_options(p);
  const std::string out = p.dir.file("out");
  align::run_align_scans(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  EXPECT_NEAR(j["transform"]["axial_shift_mm"].get<double>(), 21.0, 1.3) << j["correlation"].dump();
  EXPECT_NEAR(j["transform"]["roll_deg"].get<double>(), 0.0, 0.2);
  EXPECT_NEAR(j["difference"]["median_mm"].get<double>(), 3.0, 0.15);
}

// The ICP check places each cloud point where the grid places its ring: at the pose source's
// camera chainage plus the ring's distance ahead. With the ring 2 m ahead of the camera on a
// 1.5 m scan, leaving that offset out puts every point outside the common range.
TEST(Align, IcpPlacesCloudsWithTheRingAheadOfTheCamera) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true, "SYN-A", 1, 2.0, true);
  make_scan(p.b, p.poses_b, 1.053, 0.037, 0, false, true, "SYN-A", 1, 2.0, true);
  align::AlignOptions o = base_options(p);
  const std::string out = p.dir.file("out");
  align::run_align_scans(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  const nlohmann::json& icp = j["icp"];
  ASSERT_TRUE(icp.contains("verdict")) << icp.dump();
  EXPECT_EQ(icp["verdict"].get<std::string>().rfind("not run", 0), std::string::npos) << icp.dump();
  // The common range is ~1.45 m of 1.5 m: most of each cloud's 54,000 points are in it.
  EXPECT_GT(icp.value("points_a", 0), 40000) << icp.dump();
  EXPECT_GT(icp.value("points_b", 0), 40000) << icp.dump();
  // The correlation already aligned the walls: ICP confirms it, every point with a partner within
  // the sampling (rings 10 mm apart, rays 5.2 mm apart: ~2.3 mm point to point).
  EXPECT_LT(std::abs(icp.value("step_mm", 99.0)), 2.0) << icp.dump();
  EXPECT_LT(icp.value("rms_after_mm", 99.0), 3.0) << icp.dump();
  EXPECT_GT(icp.value("inliers_after", 0.0), 0.95) << icp.dump();
  EXPECT_NEAR(j["transform"]["axial_shift_mm"].get<double>(), -37.0, 1.3) << j["correlation"].dump();
}

TEST(Align, FeaturelessPipeIsNotSlid) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, false);
  make_scan(p.b, p.poses_b, 1.05, 0.04, 0, false, false);
  align::AlignOptions o = base_options(p);
  const std::string out = p.dir.file("out");
  align::run_align_scans(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  EXPECT_FALSE(j["transform"]["axial_refined"].get<bool>()) << j["correlation"].dump();
  EXPECT_EQ(j["transform"]["axial_shift_mm"].get<double>(), 0.0);
  EXPECT_NE(j["correlation"]["verdict"].get<std::string>().find("flat"), std::string::npos);
}

TEST(Align, RefusesOtherPipeAndDisjointRanges) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true);
  make_scan(p.b, p.poses_b, 1.05, 0, 0, true, true, "SYN-OTHER");
  align::AlignOptions o = base_options(p);
  try {
    align::run_align_scans(p.a, p.b, p.dir.file("out"), o);
    FAIL() << "different pipe_id accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  o.force = true;
  EXPECT_NO_THROW(align::run_align_scans(p.a, p.b, p.dir.file("out"), o));

  Pair q;
  q.a = q.dir.file("a");
  q.b = q.dir.file("b");
  q.poses_a = q.dir.file("pa.csv");
  q.poses_b = q.dir.file("pb.csv");
  make_scan(q.a, q.poses_a, 1.0, 0, 0, false, true);
  make_scan(q.b, q.poses_b, 5.0, 0, 0, true, true);
  try {
    align::run_align_scans(q.a, q.b, q.dir.file("out"), base_options(q));
    FAIL() << "disjoint ranges accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("disjoint"), std::string::npos) << e.what();
  }
}

// b's pose source stretched by 2 % (an encoder's scale error): one shift cannot fit the whole
// overlap; the windows follow it along the pipe, and the reported sigma covers the truth.
TEST(Align, WindowsFollowAStretchedPoseSource) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true);
  make_scan(p.b, p.poses_b, 1.053, 0, 0, true, true);
  deploy::PoseTrack t = deploy::read_poses_csv(p.poses_b);
  const double z0 = t.samples.front().chainage_m;
  for (auto& s : t.samples) s.chainage_m = z0 + 1.02 * (s.chainage_m - z0);
  deploy::write_poses_csv(p.poses_b, t.samples);
  align::AlignOptions o = base_options(p);
  o.window_m = 0.4;
  const std::string out = p.dir.file("out");
  align::run_align_scans(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  // b's ring at true chainage z reads z0 + 0.3 + 1.02 (z - z0 - 0.3): it must move by -0.02 (z - z0 - 0.3).
  int n = 0;
  for (const auto& w : j["windows"]["list"]) {
    if (!w["ok"].get<bool>()) continue;
    const double z = w["chainage_m"].get<double>();
    const double truth_mm = -20 * (z - z0 - 0.3);
    EXPECT_NEAR(w["shift_mm"].get<double>(), truth_mm, 1.5) << "window at " << z;
    ++n;
  }
  EXPECT_GE(n, 4) << j["windows"].dump();
  const double lo = j["transform"]["axial_shift_min_mm"].get<double>(), hi = j["transform"]["axial_shift_max_mm"].get<double>();
  EXPECT_GT(hi - lo, 15) << "the shift must vary along the pipe";
  EXPECT_NEAR(j["difference"]["median_mm"].get<double>(), 3.0, 0.15);
  // Without windows the ends are ~15 mm off: the thickness error grows (the texture no longer cancels).
  auto rms = [](const std::string& dir) {
    const test::CsvTable d = test::read_csv(dir + "/difference.csv");
    const size_t nc = d[0].size() - 1;
    double s2 = 0;
    long n = 0;
    for (size_t i = 1; i < d.size(); ++i)
      for (size_t c = 0; c < nc; ++c) {
        if (d[i][c + 1].empty()) continue;
        const double e = std::stod(d[i][c + 1]) - liner(std::stod(d[i][0]), 360.0 * double(c) / double(nc));
        s2 += e * e;
        ++n;
      }
    return n ? std::sqrt(s2 / double(n)) : 1e9;
  };
  const double rms_windows = rms(out);
  o.window_m = 0;
  o.no_png = true;
  align::run_align_scans(p.a, p.b, p.dir.file("global"), o);
  const double rms_global = rms(p.dir.file("global"));
  std::printf("thickness RMS error: windows %.3f mm, one global shift %.3f mm\n", rms_windows, rms_global);
  EXPECT_LT(rms_windows, 0.8 * rms_global);
  // The mean shift's sigma covers its truth (the mean of -20 (z - z0 - 0.3) over the windows).
  double sum = 0;
  for (const auto& w : j["windows"]["list"])
    if (w["ok"].get<bool>()) sum += -20 * (w["chainage_m"].get<double>() - z0 - 0.3);
  const double sigma = j["transform"]["axial_sigma_mm"].get<double>();
  EXPECT_LE(std::abs(j["transform"]["axial_shift_mm"].get<double>() - sum / n), 2 * sigma);
  EXPECT_LT(sigma, 6.0);
}

}}  // namespace PIPESCAN_TEST_UNIT
