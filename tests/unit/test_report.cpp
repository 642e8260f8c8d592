// report: the HTML escaper, base64, the SVG ovality plot from a small CSV, the readers of the
// defect table and sidecars, and the page's escaping of every input string.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <regex>

#include "pipescan/core/error.hpp"
#include "pipescan/report/html_style.hpp"
#include "pipescan/report/report.hpp"
#include "pipescan/report/summary.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using test::TempDir;
using test::write_file;

namespace {
size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}
}  // namespace

TEST(ReportEscape, EscapesTheFiveSpecialCharacters) {
  EXPECT_EQ(report::html_escape("<script>alert(\"x\")</script>"),
            "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;");
  EXPECT_EQ(report::html_escape("a & b"), "a &amp; b");
  EXPECT_EQ(report::html_escape("it's"), "it&#39;s");
  EXPECT_EQ(report::html_escape("&amp;"), "&amp;amp;");  // escaping is not idempotent: text, not markup
  EXPECT_EQ(report::html_escape("<b>\"x\"&</b>"), "&lt;b&gt;&quot;x&quot;&amp;&lt;/b&gt;");
  EXPECT_EQ(report::html_escape("LAB-SW445 \xc3\xa9"), "LAB-SW445 \xc3\xa9");  // UTF-8 passes through
  EXPECT_EQ(report::html_escape(""), "");
}

TEST(ReportBase64, Rfc4648Vectors) {
  EXPECT_EQ(report::base64(""), "");
  EXPECT_EQ(report::base64("f"), "Zg==");
  EXPECT_EQ(report::base64("fo"), "Zm8=");
  EXPECT_EQ(report::base64("foo"), "Zm9v");
  EXPECT_EQ(report::base64("foob"), "Zm9vYg==");
  EXPECT_EQ(report::base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(report::base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(report::base64(std::string("\xff\x00\xfe", 3)), "/wD+");
}

// ovality.csv as the defects tool writes it (leading columns), five rings, one without figures.
const char* kOvalityCsv =
    "frame,chainage_m,valid_rays,valid_pairs,d_mean_mm,d_min_mm,clock_d_min_deg,d_max_mm,clock_d_max_deg,d_x_mm,d_y_mm,"
    "ovality_astm_f1216_pct,ovality_dmax_dmin_dn_pct\n"
    "0,1.0000,1000,500,445,444,0,446,90,445,445,0.5000,1.0000\n"
    "1,1.5000,1000,500,445,444,0,446,90,445,445,1.0000,2.0000\n"
    "2,2.0000,10,2,,,,,,,,,\n"
    "3,2.5000,1000,500,445,444,0,446,90,445,445,0.2500,0.5000\n"
    "4,3.0000,1000,500,445,444,0,446,90,445,445,0.7500,1.5000\n";

TEST(ReportOvality, ReadsOvalityCsvWithGaps) {
  TempDir t;
  write_file(t.file("ovality.csv"), kOvalityCsv);
  const report::OvalityData d = report::read_ovality(t.path());
  EXPECT_EQ(d.source, "ovality.csv");
  ASSERT_EQ(d.series.size(), 2u);
  ASSERT_EQ(d.series[0].x.size(), 5u);
  EXPECT_DOUBLE_EQ(d.series[0].x[4], 3.0);
  EXPECT_DOUBLE_EQ(d.series[0].y[1], 1.0);
  EXPECT_DOUBLE_EQ(d.series[1].y[1], 2.0);
  EXPECT_TRUE(std::isnan(d.series[0].y[2]));
  EXPECT_TRUE(std::isnan(d.series[1].y[2]));
}

TEST(ReportOvality, FallsBackToRingsCsvAndSaysWhichFileIsBad) {
  TempDir t;
  EXPECT_EQ(report::read_ovality(t.path()).source, "");  // neither file: no data, no error
  write_file(t.file("rings/rings.csv"),
             "frame,t_s,distance_m,chainage_m,centre_x_mm,centre_y_mm,mean_radius_mm,d_min_mm,d_max_mm,ovality_pct,"
             "ovality_astm_pct\n"
             "0,0,0,0.4,0,0,222.5,444,446,0.45,0.22\n"
             "1,0.1,0.01,0.41,0,0,222.5,444,446,0.90,0.44\n");
  const report::OvalityData d = report::read_ovality(t.path());
  EXPECT_EQ(d.source, "rings/rings.csv");
  ASSERT_EQ(d.series.size(), 2u);
  EXPECT_DOUBLE_EQ(d.series[0].y[1], 0.44);  // ASTM first
  EXPECT_DOUBLE_EQ(d.series[1].y[1], 0.90);

  write_file(t.file("ovality.csv"), "frame,chainage_m\n0,1.0\n");
  try {
    report::read_ovality(t.path());
    FAIL() << "expected a DataError for a missing column";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("ovality.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ovality_astm_f1216_pct"), std::string::npos) << e.what();
  }
  write_file(t.file("ovality.csv"), std::string(kOvalityCsv) + "5,abc,1,1,,,,,,,,1,1\n");
  try {
    report::read_ovality(t.path());
    FAIL() << "expected a DataError for a bad number";
  } catch (const DataError& e) {
    EXPECT_EQ(e.line(), 7);
    EXPECT_NE(std::string(e.what()).find("chainage_m"), std::string::npos) << e.what();
  }
}

TEST(ReportPlot, SvgFromSmallCsv) {
  TempDir t;
  write_file(t.file("ovality.csv"), kOvalityCsv);
  report::OvalityData d = report::read_ovality(t.path());
  d.series[0].label = "<b>\"astm\"&</b>";
  report::PlotOptions o;
  o.width_px = 400;
  o.height_px = 200;  // plot area 320 x 120 at (64, 34)
  const std::string svg = report::svg_line_plot(d.series, {{2.4, 2.6, "defect <1>"}}, o);
  EXPECT_EQ(svg.rfind("<svg class=\"plot\" width=\"400\" height=\"200\"", 0), 0u);
  EXPECT_EQ(svg.find("http"), std::string::npos);
  EXPECT_EQ(svg.substr(svg.size() - 6), "</svg>");
  // Series 0 breaks at the empty ring: two polylines; series 1 too: four in all.
  EXPECT_EQ(count(svg, "<polyline"), 4u);
  // y: 0 .. 2 (max 2.0, ticks every 0.5), x: 1 .. 3 m. Ring 0 of series 0 (1.0 m, 0.5 %) sits at
  // x = 64, y = 34 + 120 * (2 - 0.5) / 2 = 124; ring 4 of series 1 (3.0 m, 1.5 %) at x = 384, y = 64.
  EXPECT_NE(svg.find("points=\"64.0,124.0 144.0,94.0\""), std::string::npos) << svg;
  EXPECT_NE(svg.find("points=\"304.0,139.0 384.0,109.0\""), std::string::npos) << svg;  // after the gap
  EXPECT_NE(svg.find("points=\"304.0,124.0 384.0,64.0\""), std::string::npos) << svg;
  for (const char* tick : {">0.0<", ">0.5<", ">1.0<", ">1.5<", ">2.0<", ">2.5<", ">3.0<"})
    EXPECT_NE(svg.find(tick), std::string::npos) << tick;
  // The band 2.4 .. 2.6 m: x 288 .. 320.
  EXPECT_NE(svg.find("<rect class=\"band\" x=\"288.0\" y=\"34.0\" width=\"32.0\" height=\"120.0\""), std::string::npos);
  // Every input string escaped.
  EXPECT_EQ(svg.find("<b>"), std::string::npos);
  EXPECT_NE(svg.find("&lt;b&gt;&quot;astm&quot;&amp;&lt;/b&gt;"), std::string::npos);
  EXPECT_NE(svg.find("defect &lt;1&gt;"), std::string::npos);
  EXPECT_EQ(svg, report::svg_line_plot(d.series, {{2.4, 2.6, "defect <1>"}}, o));  // deterministic
}

TEST(ReportPlot, NoDataAndThinning) {
  report::PlotOptions o;
  EXPECT_NE(report::svg_line_plot({}, {}, o).find("no data"), std::string::npos);
  // 20000 points over a 880 px plot: thinned to at most 4 per pixel column, the spike kept.
  report::PlotSeries s{"s", "#000000", {}, {}};
  for (int i = 0; i < 20000; ++i) {
    s.x.push_back(i * 0.001);
    s.y.push_back(i == 12345 ? 9.0 : 1.0);
  }
  const std::string svg = report::svg_line_plot({s}, {}, o);
  const size_t points = count(svg, ",");
  EXPECT_LE(points, 4u * 880u + 10u);
  EXPECT_GT(points, 880u);
  // The 9 % spike survives: y = 34 + 220 (10 - 9) / 10 = 56 on the 0 .. 10 axis.
  EXPECT_NE(svg.find(",56.0"), std::string::npos);
}

TEST(ReportDefects, JsonCsvAbsentAndOrder) {
  TempDir t;
  EXPECT_EQ(report::read_defects(t.path()).source, "");
  write_file(t.file("defects.csv"),
             "id,type,direction,severity,chainage_start_m,chainage_end_m,clock_start_deg,clock_end_deg,clock_start,"
             "clock_end,length_mm,arc_mm,area_mm2,footprint_length_mm,footprint_width_mm,footprint_mm2,peak_mm,"
             "height_mm,height_pct_dn,peak_chainage_m,peak_clock_deg,peak_clock,volume_mm3,cells,parts,coverage_pct,"
             "touches_unmeasured\n"
             "1,bulge,inward,minor,1.0,1.1,10,20,12:20,12:40,100,50,4000,100,50,5000,-3.0,3.0,0.67,1.05,15,12:30,1,1,1,"
             "2,0\n"
             "2,dimple,outward,severe,2.0,2.1,10,20,12:20,12:40,100,50,4000,100,50,5000,25.0,25.0,5.6,2.05,15,12:30,"
             "1,1,1,2,1\n"
             "3,<script>,outward,moderate,3.0,3.1,10,20,12:20,12:40,100,50,4000,100,50,5000,10.0,10.0,2.2,3.05,15,"
             "12:30,1,1,1,2,0\n"
             "4,bulge,inward,minor,4.0,4.1,10,20,12:20,12:40,100,50,4000,100,50,5000,-4.0,4.0,0.9,4.05,15,12:30,1,1,1,"
             "2,0\n");
  report::DefectTable csv = report::read_defects(t.path());
  EXPECT_EQ(csv.source, "defects.csv");
  ASSERT_EQ(csv.defects.size(), 4u);
  EXPECT_TRUE(csv.defects[1].touches_unmeasured);
  EXPECT_DOUBLE_EQ(csv.defects[0].peak_mm, -3.0);
  const auto worst = report::worst_defects(csv.defects, 3);
  ASSERT_EQ(worst.size(), 3u);
  EXPECT_EQ(worst[0].id, 2);  // severe
  EXPECT_EQ(worst[1].id, 3);  // moderate
  EXPECT_EQ(worst[2].id, 4);  // minor, 4 mm before 3 mm

  write_file(t.file("defects.json"),
             R"({"threshold_mm": 1.5, "noise_sigma_mm": 0.2, "summary": {"defects": 1, "unmeasured_areas": 2},
                 "defects": [{"id": 7, "type": "wrinkle", "direction": "inward", "severity": "moderate",
                   "extent": {"chainage_start_m": 5.0, "chainage_end_m": 5.5, "length_mm": 500, "arc_mm": 40},
                   "area_mm2": 9000, "peak_mm": -12.5, "height_mm": 12.5, "height_pct_dn": 2.8,
                   "peak_chainage_m": 5.2, "peak_clock": "3:00", "touches_unmeasured": false}]})");
  report::DefectTable js = report::read_defects(t.path());  // json wins over csv
  EXPECT_EQ(js.source, "defects.json");
  ASSERT_EQ(js.defects.size(), 1u);
  EXPECT_EQ(js.defects[0].id, 7);
  EXPECT_EQ(js.defects[0].peak_clock, "3:00");
  EXPECT_DOUBLE_EQ(js.defects[0].arc_mm, 40);
  EXPECT_DOUBLE_EQ(js.info["threshold_mm"].get<double>(), 1.5);

  write_file(t.file("defects.json"), R"({"defects": [{"id": 1}]})");
  try {
    report::read_defects(t.path());
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("defects.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("defects[0]"), std::string::npos) << e.what();
  }
  write_file(t.file("defects.json"), "{\"defects\": [");
  EXPECT_THROW(report::read_defects(t.path()), DataError);
}

TEST(ReportSidecars, SortedWithoutOwnHiddenOrLogs) {
  TempDir t;
  write_file(t.file("points.ply.meta.json"), R"({"tool": "triangulate", "version": "1"})");
  write_file(t.file("rings/rings.csv.meta.json"), R"({"tool": "raycast", "version": "1"})");
  write_file(t.file("report.html.meta.json"), R"({"tool": "report", "version": "1"})");
  write_file(t.file(".x.meta.tmp1_0.json"), "{");
  write_file(t.file("logs/x.meta.json"), "{");
  const auto s = report::read_sidecars(t.path());
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].output, "points.ply");
  EXPECT_EQ(s[1].output, "rings/rings.csv");
  write_file(t.file("bad.meta.json"), "[1, 2]");
  EXPECT_THROW(report::read_sidecars(t.path()), DataError);
}

TEST(ReportPage, EscapesEveryInputStringAndSaysWhatIsMissing) {
  report::ReportInputs in;
  in.meta.pipe_id = "<b>\"x\"&</b>";
  in.meta.date = "2026-01-02";
  in.meta.stage = "post";
  in.meta.nominal_diameter_mm = 445;
  in.meta.liner = "<script>alert('liner')</script>";
  in.sidecars.push_back({"a<b>.ply", nlohmann::json{{"tool", "raycast"},
                                                    {"version", "<i>1</i>"},
                                                    {"summary", {{"pose_source", "<img src=x>"}, {"rings", 3}}}}});
  const std::string html = report::render_html(in, report::ReportOptions{});
  EXPECT_EQ(html.find("<b>"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<i>"), std::string::npos);
  EXPECT_EQ(html.find("<img src=x"), std::string::npos);
  EXPECT_NE(html.find("&lt;b&gt;&quot;x&quot;&amp;&lt;/b&gt;"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(&#39;liner&#39;)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(html.find("a&lt;b&gt;.ply"), std::string::npos);
  EXPECT_NE(html.find("no defect table"), std::string::npos);
  EXPECT_NE(html.find("no heat map"), std::string::npos);
  EXPECT_NE(html.find("no ovality data"), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html, report::render_html(in, report::ReportOptions{}));
}

// The pages' frame: the report's style sheet byte for byte (its page bytes must not move), a
// page's own rules in their places, the head's no-network policy and the footer.
TEST(ReportPage, SharedStyleHeadAndFoot) {
  const std::string report_css =
      "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}h1{font-size:1.5em;margin-bottom:0.2em}"
      "h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:2px;margin-top:1.6em}p.sub{color:#555;"
      "margin-top:0}table{border-collapse:collapse;font-size:0.9em}th,td{border:1px solid #ccc;padding:3px 8px;"
      "text-align:left}table.kv th{background:#f3f3f3;font-weight:normal;width:14em}table.list th{background:#f3f3f3}"
      "td.num{text-align:right;font-variant-numeric:tabular-nums}tr.severe td{background:#fbe3e1}tr.moderate "
      "td{background:#fdf1dc}td.fail{background:#fbe3e1;color:#8b0000;font-weight:bold}td.pass{color:#1a6a1a}"
      "td.unmeasured{color:#777}figure.section{display:inline-block;vertical-align:top;width:330px;"
      "margin:0.4em 0.6em 0.4em 0}h3{font-size:1em;margin-top:1.2em}figure{margin:0.6em 0}figcaption{color:#555;font-size:0.85em}img.sheet{max-width:100%;"
      "height:auto;border:1px solid #ccc}svg.plot{max-width:100%;height:auto;font-size:12px;font-family:sans-serif}"
      ".none{color:#777;font-style:italic}footer{margin-top:2em;color:#777;font-size:0.8em}";
  EXPECT_EQ(report::page_style("tr.severe td{background:#fbe3e1}tr.moderate td{background:#fdf1dc}td.fail{background:"
                               "#fbe3e1;color:#8b0000;font-weight:bold}td.pass{color:#1a6a1a}td.unmeasured{color:#777}"
                               "figure.section{display:inline-block;vertical-align:top;width:330px;margin:0.4em 0.6em "
                               "0.4em 0}h3{font-size:1em;margin-top:1.2em}"),
            report_css);
  const std::string css = report::page_style("ROWS", "IMAGES");
  EXPECT_NE(css.find("tabular-nums}ROWS"), std::string::npos);
  EXPECT_NE(css.find("border:1px solid #ccc}IMAGES"), std::string::npos);

  report::ReportInputs in;
  in.meta.pipe_id = "P<1>";
  in.meta.date = "2026-01-02";
  const std::string html = report::render_html(in, report::ReportOptions{});
  EXPECT_EQ(html.rfind(report::page_head("pipescan report: P&lt;1&gt; 2026-01-02", report_css), 0), 0u);
  EXPECT_NE(html.find("content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'\""), std::string::npos);
  const std::string foot = report::page_foot("report");
  EXPECT_EQ(foot.rfind("<footer>pipescan report ", 0), 0u);
  ASSERT_GE(html.size(), foot.size());
  EXPECT_EQ(html.compare(html.size() - foot.size(), foot.size(), foot), 0);
  EXPECT_EQ(foot.substr(foot.size() - 16), "</body>\n</html>\n");
}

TEST(ReportPage, PathsInsideTheFoldersAreShownRelative) {
  TempDir t;
  report::ReportInputs in;
  in.deployment_dir = std::filesystem::weakly_canonical(t.file("dep")).string();  // as gather_inputs
  in.derived_dir = std::filesystem::weakly_canonical(t.file("dep/derived")).string();
  EXPECT_EQ(report::display_path(t.file("dep/odometry/imu.csv"), in), "odometry/imu.csv");
  EXPECT_EQ(report::display_path(t.file("dep/derived/poses/rfid.csv"), in), "derived/poses/rfid.csv");
  EXPECT_EQ(report::display_path(t.file("dep/./odometry/../odometry/imu.csv"), in), "odometry/imu.csv");
  EXPECT_EQ(report::display_path(t.file("dep2/x.csv"), in), t.file("dep2/x.csv"));  // not inside: as given
  EXPECT_EQ(report::display_path("none (camera up)", in), "none (camera up)");
  EXPECT_EQ(report::display_path("encoder", in), "encoder");
}

// A trajectory's pose source and 1-sigma, and where the encoder alone would have put a defect:
// "short of" at a lower chainage, "beyond" at a higher one.
TEST(ReportPage, PoseSourceSigmaAndEncoderOnlyChainage) {
  report::ReportInputs in;
  in.meta.pipe_id = "P";
  in.meta.date = "2026-01-02";
  in.sidecars.push_back({"rings/rings.csv", nlohmann::json{{"tool", "raycast"},
                                                           {"version", "1"},
                                                           {"summary",
                                                            {{"pose_source", "pf"},
                                                             {"pose_file", "poses/trajectory.csv"},
                                                             {"chainage_std_m", {{"median", 0.0009}, {"max", 0.0021}}}}}}});
  in.defects.source = "defects.json";
  report::DefectRow a, b;
  a.id = 1, a.severity = "severe", a.height_mm = 8, a.centre_chainage_m = 39.941, a.chainage_std_m = 0.0009;
  a.encoder_chainage_m = 39.311;
  b.id = 2, b.severity = "minor", b.height_mm = 1, b.centre_chainage_m = 5.0, b.encoder_chainage_m = 5.25;
  in.defects.defects = {a, b};
  const std::string html = report::render_html(in, report::ReportOptions{});
  EXPECT_NE(html.find("pflocalise (pf: RFID, known tags), fused by fuseposes (poses/trajectory.csv); chainage "
                      "1-sigma 0.9 mm median, 2.1 mm max along the run"),
            std::string::npos);
  EXPECT_NE(html.find("defect 1 at chainage 39.941 m (1-sigma 0.9 mm): encoder alone would have put it 0.63 m "
                      "short of that, at 39.311 m"),
            std::string::npos);
  EXPECT_NE(html.find("defect 2 at chainage 5.000 m: encoder alone would have put it 0.25 m beyond that, at 5.250 m"),
            std::string::npos);
  // Without the keys: no such line.
  in.defects.defects[0].encoder_chainage_m = std::numeric_limits<double>::quiet_NaN();
  in.defects.defects.pop_back();
  EXPECT_EQ(report::render_html(in, report::ReportOptions{}).find("encoder alone"), std::string::npos);
}

// One low-confidence rule: the heat map's extremes over confident cells with the low-confidence
// cells counted apart, one coverage figure with its definition, the unmeasured areas listed with
// what was read there, and the rings crossing them out of the ovality maximum.
TEST(ReportPage, LowConfidenceAreasListedAndKeptOutOfTheSummary) {
  report::ReportInputs in;
  in.meta.pipe_id = "P";
  in.meta.date = "2026-01-02";
  in.sidecars.push_back({"pipe.vtk", nlohmann::json{{"tool", "heatmap"},
                                                    {"version", "1"},
                                                    {"summary",
                                                     {{"reference", "ring"},
                                                      {"range_mm", 15},
                                                      {"deviation_min_mm", -13.1},
                                                      {"deviation_max_mm", 4.2},
                                                      {"min_confidence", 0.3},
                                                      {"low_confidence_cells", 310},
                                                      {"low_confidence_deviation_min_mm", -29.29},
                                                      {"low_confidence_deviation_max_mm", 27.09},
                                                      {"cells_measured", 370},
                                                      {"cells_total", 1000},
                                                      {"coverage_pct", 97.23},
                                                      {"coverage_definition", "cells with data of confidence >= 0.3"}}}}});
  in.defects.source = "defects.json";
  in.defects.info = {{"min_confidence", 0.3}, {"coverage_pct", 97.4}, {"measured_fraction", 0.972},
                     {"summary", {{"unmeasured_areas", 2}}}};
  report::UnmeasuredRow plate;
  plate.id = 1, plate.chainage_start_m = 0.79, plate.chainage_end_m = 0.85, plate.clock_start = "3:45",
  plate.clock_end = "5:15", plate.length_mm = 60, plate.arc_mm = 118, plate.area_mm2 = 7080, plate.cells = 400;
  plate.cells_with_data = 380, plate.read_min_mm = -29.29, plate.read_median_mm = -21.5, plate.read_max_mm = 3.1;
  plate.confidence_median = 0.05;
  report::UnmeasuredRow hole = plate;
  hole.id = 2, hole.chainage_start_m = 1.2, hole.chainage_end_m = 1.21, hole.cells_with_data = 0;
  hole.read_min_mm = hole.read_median_mm = hole.read_max_mm = hole.confidence_median = NAN;
  in.defects.unmeasured = {plate, hole};
  report::PlotSeries ov{"astm", "#000", {0.70, 0.80, 0.82, 0.90}, {1.1, 3.06, 2.9, 1.4}};
  in.ovality.source = "ovality.csv";
  in.ovality.series = {ov};
  const std::string html = report::render_html(in, report::ReportOptions{});
  EXPECT_NE(html.find("deviation -13.10 &ndash; 4.20 mm over the cells of confidence &ge; 0.3; 310 low-confidence "
                      "cells hatched on the sheets (read -29.29 &ndash; 27.09 mm there, not counted)"),
            std::string::npos)
      << html;
  // One coverage figure, the heat map's, with its definition; neither of the old two.
  EXPECT_NE(html.find("<th>Coverage</th><td>97.2 % of the wall <span class=\"sub\">(cells with data of confidence "
                      "&gt;= 0.3)</span>"),
            std::string::npos);
  EXPECT_EQ(html.find("% of cells measured"), std::string::npos);
  EXPECT_EQ(html.find("% of the wall measured"), std::string::npos);
  EXPECT_EQ(html.find("97.4"), std::string::npos);
  // The areas listed: chainage, clock, size, what was read; the unseen one says so.
  EXPECT_NE(html.find("id=\"lowconf\""), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">0.790 &ndash; 0.850</td><td>3:45 &ndash; 5:15</td><td class=\"num\">60</td>"
                      "<td class=\"num\">118</td><td class=\"num\">7080</td><td class=\"num\">95 %</td>"
                      "<td class=\"num\">-21.50</td><td class=\"num\">-29.29 &ndash; 3.10</td><td class=\"num\">0.05</td>"),
            std::string::npos)
      << html;
  EXPECT_NE(html.find("0 % (unseen)"), std::string::npos);
  // Ovality: 0.80 and 0.82 m cross the plate: the maximum is 1.40 % at 0.900 m, the plate's flagged.
  EXPECT_NE(html.find("median 1.40 %, max 1.40 % at 0.900 m (2 rings); 2 rings crossing low-confidence or unseen "
                      "areas left out (up to 3.06 % at 0.800 m, not reliable)"),
            std::string::npos)
      << html;
}

// Each defect's clock extent beside its peak clock, and the severity limits the grades came from.
TEST(ReportPage, DefectClockExtentAndSeverityLimits) {
  report::ReportInputs in;
  in.meta.pipe_id = "P";
  in.defects.source = "defects.json";
  in.defects.info = {{"severity_limits_pct_dn", {{"moderate", 2}, {"severe", 5}}}};
  report::DefectRow d;
  d.id = 1, d.severity = "severe", d.peak_clock = "4:30", d.clock_start = "3:59", d.clock_end = "5:01";
  in.defects.defects = {d};
  const std::string html = report::render_html(in, report::ReportOptions{});
  EXPECT_NE(html.find("<td>4:30</td><td>3:59 &ndash; 5:01</td>"), std::string::npos) << html;
  EXPECT_NE(html.find("severity by height as % of DN: minor below 2, moderate below 5, severe from 5"), std::string::npos);
}

}}  // namespace PIPESCAN_TEST_UNIT
