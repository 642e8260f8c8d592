// report/defect_coding: the suggested PACP codes by type, direction, size and the pipe's
// material and lining, the defects that get none (and why), and <report>_defects.csv.
#include <gtest/gtest.h>

#include "pipescan/core/error.hpp"
#include "pipescan/report/defect_coding.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using report::CodingContext;
using report::DefectRow;
using report::pacp_code;

namespace {
DefectRow row(const char* type, const char* direction, double length_mm, double arc_mm, double pct = 2.26) {
  DefectRow d;
  d.id = 3;
  d.type = type;
  d.direction = direction;
  d.severity = "moderate";
  d.length_mm = length_mm;
  d.arc_mm = arc_mm;
  d.height_pct_dn = pct;
  return d;
}
CodingContext ctx(const char* material, bool lined, double wall_mm = 0) {
  CodingContext c;
  c.material = material;
  c.lined = lined;
  c.wall_thickness_mm = wall_mm;
  return c;
}
}  // namespace

TEST(DefectCoding, BulgesWrinklesAndFoldsByMaterialAndLining) {
  // An inward bulge: DFBR with its height as % of DN in a flexible wall or a liner; none in rigid.
  report::DefectCode k = pacp_code(row("bulge", "inward", 60, 60), ctx("flexible", false));
  EXPECT_EQ(k.code, "DFBR");
  EXPECT_EQ(k.value, "2.3 %");
  EXPECT_EQ(pacp_code(row("bulge", "inward", 60, 60), ctx("unknown", true)).code, "DFBR");
  k = pacp_code(row("bulge", "inward", 60, 60), ctx("rigid", false));
  EXPECT_EQ(k.code, "");
  EXPECT_NE(k.note.find("rigid"), std::string::npos);
  EXPECT_NE(pacp_code(row("bulge", "inward", 60, 60), ctx("unknown", false)).note.find("--pipe-material"), std::string::npos);
  // Wrinkles: a liner's are LFW whatever their shape; an outward fold along a flexible pipe DFC.
  EXPECT_EQ(pacp_code(row("wrinkle", "inward", 200, 40), ctx("rigid", true)).code, "LFW");
  EXPECT_EQ(pacp_code(row("wrinkle", "outward", 200, 40), ctx("flexible", false)).code, "DFC");
  EXPECT_EQ(pacp_code(row("wrinkle", "outward", 100, 40), ctx("flexible", false)).code, "");  // not along the pipe
  EXPECT_EQ(pacp_code(row("wrinkle", "inward", 200, 40), ctx("flexible", false)).code, "");
}

TEST(DefectCoding, GroovesAreJointSeparationsSizedByTheWallAndDimplesAreNotCoded) {
  // A circumferential groove of an unlined pipe: JSM up to one wall thickness, JSL beyond.
  EXPECT_EQ(pacp_code(row("ring", "outward", 20, 1400), ctx("rigid", false, 25)).code, "JSM");
  EXPECT_EQ(pacp_code(row("ring", "outward", 20, 1400), ctx("rigid", false, 15)).code, "JSL");
  EXPECT_EQ(pacp_code(row("ring", "outward", 20, 1400), ctx("rigid", false, 15)).value, "20 mm");
  EXPECT_NE(pacp_code(row("ring", "outward", 20, 1400), ctx("rigid", false)).note.find("--wall-thickness-mm"), std::string::npos);
  EXPECT_EQ(pacp_code(row("ring", "outward", 20, 1400), ctx("rigid", true, 25)).code, "");
  EXPECT_EQ(pacp_code(row("ring", "inward", 20, 1400), ctx("rigid", false, 25)).code, "");
  // A dent, a hole or missing surface look alike to the profiler.
  const report::DefectCode k = pacp_code(row("dimple", "outward", 80, 80), ctx("flexible", true, 25));
  EXPECT_EQ(k.code, "");
  EXPECT_NE(k.note.find("hole"), std::string::npos);
}

TEST(DefectCoding, ContextFromTheDeploymentAndTheCsv) {
  deploy::DeploymentMeta m;
  m.stage = "pre";
  EXPECT_FALSE(report::coding_context(m, "unknown", 0).lined);
  m.stage = "post";
  EXPECT_TRUE(report::coding_context(m, "unknown", 0).lined);
  m.stage = "survey";
  m.liner = "CIPP 6 mm";
  EXPECT_TRUE(report::coding_context(m, "rigid", 0).lined);
  EXPECT_THROW(report::coding_context(m, "plastic", 0), UsageError);

  test::TempDir t;
  DefectRow a = row("bulge", "inward", 60, 60), b = row("dimple", "outward", 80, 80);
  a.id = 2, b.id = 1;
  report::write_coded_defects_csv(t.file("d.csv"), {a, b}, ctx("flexible", false));
  const test::CsvTable csv = test::read_csv(t.file("d.csv"));
  ASSERT_EQ(csv.size(), 3u);
  EXPECT_EQ(csv[1][0], "1");  // by id
  EXPECT_EQ(csv[2][size_t(test::csv_col(csv, "code"))], "DFBR");
  EXPECT_EQ(csv[2][size_t(test::csv_col(csv, "scheme"))], "PACP");
  EXPECT_EQ(csv[1][size_t(test::csv_col(csv, "code"))], "");
  EXPECT_FALSE(csv[1][size_t(test::csv_col(csv, "note"))].empty());
}

}}  // namespace PIPESCAN_TEST_UNIT
