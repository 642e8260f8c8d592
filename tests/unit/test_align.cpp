// align-scans on synthetic ring profiles (map/synthetic.hpp): exact walls, known shift, roll and
// liner thickness; the guard on a featureless pipe; refused inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/align/align.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/map/synthetic.hpp"
#include "align_scans_fixture.hpp"
#include "test_support.hpp"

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
  align::run_align(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  // b's poses read 37 mm too far: it must move back by 37 mm; its clock by +2 deg.
  EXPECT_NEAR(j["transform"]["axial_shift_mm"].get<double>(), -37.0, 1.3) << j["correlation"].dump();
  EXPECT_NEAR(j["transform"]["roll_deg"].get<double>(), 2.0, 0.2);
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
  align::run_align(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  EXPECT_NEAR(j["transform"]["axial_shift_mm"].get<double>(), 21.0, 1.3) << j["correlation"].dump();
  EXPECT_NEAR(j["transform"]["roll_deg"].get<double>(), 0.0, 0.2);
  EXPECT_NEAR(j["difference"]["median_mm"].get<double>(), 3.0, 0.15);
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
  align::run_align(p.a, p.b, out, o);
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
    align::run_align(p.a, p.b, p.dir.file("out"), o);
    FAIL() << "different pipe_id accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  o.force = true;
  EXPECT_NO_THROW(align::run_align(p.a, p.b, p.dir.file("out"), o));

  Pair q;
  q.a = q.dir.file("a");
  q.b = q.dir.file("b");
  q.poses_a = q.dir.file("pa.csv");
  q.poses_b = q.dir.file("pb.csv");
  make_scan(q.a, q.poses_a, 1.0, 0, 0, false, true);
  make_scan(q.b, q.poses_b, 5.0, 0, 0, true, true);
  try {
    align::run_align(q.a, q.b, q.dir.file("out"), base_options(q));
    FAIL() << "disjoint ranges accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("disjoint"), std::string::npos) << e.what();
  }
}
