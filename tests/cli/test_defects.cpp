// The `defects` tool on synthetic raycast output (map::write_synthetic_rings): outputs and
// sidecars, the summary line, deterministic bytes, bad input (exit 1, file and line named,
// nothing written) and bad options (exit 2).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "pipescan/map/synthetic.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {
// A 445 mm pipe over 0.5 m, rings every 5 mm: a 5 mm cosine bump at 1.25 m, 90 deg (60 x 60 mm);
// rays 100..149 of the rings in 1.40..1.45 m invalid (an unmeasured patch).
void write_input(const test::TempDir& t) {
  map::SyntheticRings s;
  s.start_chainage_m = 1.0;
  s.length_m = 0.5;
  s.speed_mps = 0.15;
  s.fps = 30;
  s.radius_mm = [](double ch, double clock) {
    const double x = (ch - 1.25) * 1000 / 30, y = std::remainder(clock - 90, 360.0) * M_PI / 180 * 222.5 / 30;
    double r = 222.5 + 0.05 * std::sin(ch * 7919 + clock * 13);  // a little deterministic texture
    if (std::abs(x) < 1 && std::abs(y) < 1) r -= 5 * 0.25 * (1 + std::cos(M_PI * x)) * (1 + std::cos(M_PI * y));
    return r;
  };
  std::vector<double> ch;
  for (double c = 1.0; c <= 1.5; c += 0.005) ch.push_back(c);
  s.ring_chainage_m = ch;
  s.valid = [ch](long ring, int ray) { return !(ch[size_t(ring)] > 1.40 && ch[size_t(ring)] < 1.45 && ray >= 100 && ray < 150); };
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
}
}  // namespace

TEST(DefectsTool, WritesTablesSidecarsAndIsDeterministic) {
  test::TempDir t;
  write_input(t);
  auto r = test::run_tool("defects", "'" + t.path() + "' '" + t.file("rings") + "' '" + t.file("out") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("defects: 1 defects (0 severe): 1 bulge, 1 unmeasured areas"), std::string::npos) << r.err;
  for (const char* f : {"defects.csv", "defects.json", "ovality.csv", "ovality_per_m.csv"}) {
    EXPECT_TRUE(fs::exists(t.file(std::string("out/") + f))) << f;
    const std::string meta = test::read_file(t.file(std::string("out/") + f + ".meta.json"));
    EXPECT_NE(meta.find("\"tool\": \"defects\""), std::string::npos) << meta;
    EXPECT_NE(meta.find("\"k-sigma\""), std::string::npos);
    EXPECT_NE(meta.find("\"unmeasured_areas\": 1"), std::string::npos) << meta;
  }
  const std::string csv = test::read_file(t.file("out/defects.csv"));
  EXPECT_NE(csv.find("\n1,bulge,inward,minor,"), std::string::npos) << csv;
  const std::string json = test::read_file(t.file("out/defects.json"));
  EXPECT_NE(json.find("\"threshold_mm\""), std::string::npos);
  EXPECT_NE(json.find("\"noise_sigma_mm\""), std::string::npos);
  EXPECT_NE(json.find("\"peak_clock\": \"3:00\""), std::string::npos) << json;
  const std::string ov = test::read_file(t.file("out/ovality.csv"));
  EXPECT_EQ(ov.substr(0, ov.find('\n')),
            "frame,chainage_m,valid_rays,valid_pairs,d_mean_mm,d_min_mm,clock_d_min_deg,d_max_mm,clock_d_max_deg,d_x_mm,"
            "d_y_mm,ovality_astm_f1216_pct,ovality_dmax_dmin_dn_pct,ellipse_major_mm,ellipse_minor_mm,"
            "ellipse_major_clock_deg,ellipse_ovality_astm_pct,area_mm2,area_change_pct,defect_ids");
  EXPECT_NE(ov.find(",1\n"), std::string::npos) << "rings across the bump name it";
  // Same input, same bytes.
  auto r2 = test::run_tool("defects", "-q '" + t.path() + "' '" + t.file("rings") + "' '" + t.file("out2") + "'");
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(r2.err.empty()) << r2.err;
  for (const char* f : {"defects.csv", "defects.json", "ovality.csv", "ovality_per_m.csv"})
    EXPECT_EQ(test::read_file(t.file(std::string("out/") + f)), test::read_file(t.file(std::string("out2/") + f))) << f;
}

TEST(DefectsTool, BadInputNamesFileAndLineAndWritesNothing) {
  test::TempDir t;
  write_input(t);
  std::string prof = test::read_file(t.file("rings/profiles.csv"));
  const size_t line3 = prof.find('\n', prof.find('\n') + 1) + 1;  // the second data row
  const size_t eol = prof.find('\n', line3);
  std::string row = prof.substr(line3, eol - line3);
  const size_t c3 = [&] { size_t p = 0; for (int k = 0; k < 3; ++k) p = row.find(',', p) + 1; return p; }();
  row.replace(c3, row.find(',', c3) - c3, "abc");  // radius_mm not a number
  prof.replace(line3, eol - line3, row);
  test::write_file(t.file("rings/profiles.csv"), prof);
  auto r = test::run_tool("defects", "'" + t.path() + "' '" + t.file("rings") + "' '" + t.file("out") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("profiles.csv:3:radius_mm"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("out/defects.csv")));
  EXPECT_FALSE(fs::exists(t.file("out/defects.json")));
  // A missing rings folder.
  auto m = test::run_tool("defects", "'" + t.path() + "' '" + t.file("nothing") + "' '" + t.file("out") + "'");
  EXPECT_EQ(m.exit_code, 1);
  EXPECT_NE(m.err.find("rings.csv"), std::string::npos) << m.err;
}

TEST(DefectsTool, BadOptionsAreUsageErrors) {
  test::TempDir t;
  write_input(t);
  const std::string args = " '" + t.path() + "' '" + t.file("rings") + "' '" + t.file("out") + "'";
  for (const char* bad : {"--baseline circle", "--k-sigma 0", "--min-confidence 2", "--moderate-pct 6 --severe-pct 5",
                          "--reference nothing"}) {
    auto r = test::run_tool("defects", std::string(bad) + args);
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists(t.file("out/defects.json")));
}

}}  // namespace PIPESCAN_TEST_UNIT
