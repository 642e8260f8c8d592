// The report tool on a synthetic raycast output run through heatmap and defects: the page is
// self-contained (no URL, images as data: URIs that decode to the sheets' bytes), escapes a hostile
// pipe_id from deployment.yml, is byte-identical on a rerun and from another folder, says what is
// missing, refuses bad input (exit 1, file named, no page left), and renders in headless Chromium.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <cstring>
#include <chrono>
#include <regex>
#include <thread>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/map/synthetic.hpp"
#include "pipescan/report/summary.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::read_file;
using test::run_shell;
using test::run_tool;
using test::TempDir;
using test::write_file;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

// 1.000 .. 1.600 m, 180 rays, rings every 4 mm: a 25 mm inward bump (severe, 5.6 % of DN 445) at
// 1.30-1.34 m, 80-100 deg and a 4 mm outward dimple at 1.45-1.49 m, 250-270 deg.
const char* kHostileId = "<b>\"x\"&</b>";

struct Derived {
  TempDir t;
  std::string dep, out, html;
  Derived() {
    dep = t.file("dep");
    out = t.file("dep/derived");
    html = out + "/report.html";
    map::SyntheticRings s;
    s.pipe_id = "REP-1";
    s.stage = "post";
    s.date = "2026-05-06";
    s.rays = 180;
    for (int i = 0; i <= 150; ++i) s.ring_chainage_m.push_back(1.0 + 0.004 * i);
    s.radius_mm = [](double ch, double clock) {
      if (ch >= 1.2995 && ch <= 1.3405 && clock >= 80 && clock <= 100) return 197.5;
      if (ch >= 1.4495 && ch <= 1.4905 && clock >= 250 && clock <= 270) return 226.5;
      return 222.5;
    };
    map::write_synthetic_rings(dep, out + "/rings", s);
    // The hostile pipe_id, written as a person would edit deployment.yml (single-quoted YAML).
    std::string yml = read_file(dep + "/deployment.yml");
    yml = std::regex_replace(yml, std::regex("pipe_id: [^\n]*"), std::string("pipe_id: '") + kHostileId + "'");
    write_file(dep + "/deployment.yml", yml);
    auto h = run_tool("heatmap", "--no-exr --no-ply --no-vtk " + q(dep) + " " + q(out + "/rings") + " " + q(out));
    EXPECT_EQ(h.exit_code, 0) << h.err;
    auto d = run_tool("defects", q(dep) + " " + q(out + "/rings") + " " + q(out));
    EXPECT_EQ(d.exit_code, 0) << d.err;
  }
  test::RunResult report(const std::string& args = "") const {
    return run_tool("report", args + " " + q(dep) + " " + q(out) + " " + q(html));
  }
};

}  // namespace

TEST(ReportCli, SelfContainedEscapedAndDeterministic) {
  Derived d;
  auto r = d.report();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(d.html));
  ASSERT_TRUE(fs::exists(d.html + ".meta.json"));
  const std::string html = read_file(d.html);
  // Nothing loaded from elsewhere.
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("url("), std::string::npos);
  // Every src is a data: URI; the one sheet is embedded byte for byte.
  EXPECT_EQ(count(html, "src=\""), count(html, "src=\"data:image/png;base64,"));
  ASSERT_EQ(count(html, "src=\"data:image/png;base64,"), 2u);  // the heat-map sheet and the true-colour sheet
  EXPECT_NE(html.find("alt=\"true-colour colour_001.png\" src=\"data:image/png;base64,"), std::string::npos);
  const std::string sheet = read_file(d.out + "/heatmap/sheet_001.png");
  EXPECT_NE(html.find("src=\"data:image/png;base64," + report::base64(sheet) + "\""), std::string::npos);
  // The pipe_id from deployment.yml, escaped everywhere it appears (title, heading, table).
  EXPECT_EQ(html.find("<b>"), std::string::npos);
  EXPECT_EQ(html.find("\"x\""), std::string::npos);
  EXPECT_GE(count(html, "&lt;b&gt;&quot;x&quot;&amp;&lt;/b&gt;"), 3u);
  // Content: the defects (severe bump first), the ovality plot, the tools' versions.
  EXPECT_NE(html.find("(defects.json)"), std::string::npos);
  const size_t table = html.find("<h2 id=\"defects\">");
  ASSERT_NE(table, std::string::npos);
  const size_t first_row = html.find("<tr", html.find("<tr", table) + 1);  // after the header row
  EXPECT_EQ(html.compare(first_row, 19, "<tr class=\"severe\">"), 0) << html.substr(first_row, 200);
  EXPECT_NE(html.find("<td>inward</td>", first_row), std::string::npos);
  EXPECT_NE(html.find("<svg class=\"plot\""), std::string::npos);
  EXPECT_GE(count(html, "<polyline"), 2u);
  EXPECT_NE(html.find("per ring, from ovality.csv"), std::string::npos);
  for (const char* out : {"/heatmap/sheet_001.png", "/defects.json"}) {
    const auto side = nlohmann::json::parse(read_file(d.out + out + ".meta.json"));
    EXPECT_NE(html.find("<td>" + side["tool"].get<std::string>() + "</td><td>" + side["version"].get<std::string>() +
                        "</td>"),
              std::string::npos)
        << out;
  }
  EXPECT_NE(html.find("defects.json, ovality.csv"), std::string::npos);  // outputs listed per tool and version
  EXPECT_EQ(html.find(d.t.path()), std::string::npos);                  // no absolute path on the page

  // A rerun (which now sees its own earlier sidecar) and a copy elsewhere give the same bytes.
  ASSERT_EQ(d.report().exit_code, 0);
  EXPECT_EQ(read_file(d.html), html);
  TempDir other;
  fs::copy(d.t.path() + "/dep", other.file("moved"), fs::copy_options::recursive);
  auto moved = run_tool("report", q(other.file("moved")) + " " + q(other.file("moved/derived")) + " " +
                                      q(other.file("page.html")));
  ASSERT_EQ(moved.exit_code, 0) << moved.err;
  EXPECT_EQ(read_file(other.file("page.html")), html);

  const auto meta = nlohmann::json::parse(read_file(d.html + ".meta.json"));
  EXPECT_EQ(meta["tool"], "report");
  EXPECT_EQ(meta["summary"]["sheets"], 1);
  EXPECT_EQ(meta["summary"]["defects_source"], "defects.json");
  EXPECT_GE(meta["summary"]["defects"].get<int>(), 2);
  EXPECT_EQ(meta["summary"]["bytes"].get<size_t>(), html.size());
  EXPECT_NE(r.err.find("report: 1 heat-map sheet(s)"), std::string::npos) << r.err;
}

TEST(ReportCli, TopAndMissingParts) {
  Derived d;
  auto r = d.report("--top 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string html = read_file(d.html);
  const size_t table = html.find("<h2 id=\"defects\">");
  EXPECT_EQ(count(html.substr(table, html.find("</table>", table) - table), "<tr"), 2u);  // header + 1
  EXPECT_NE(html.find("<p>1 of "), std::string::npos);

  // Without the defects tool's outputs: "no defect table", ovality from raycast's rings.csv.
  for (const char* f : {"defects.json", "defects.csv", "ovality.csv", "ovality_per_m.csv"}) fs::remove(d.out + "/" + f);
  r = d.report();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  html = read_file(d.html);
  EXPECT_NE(html.find("no defect table"), std::string::npos);
  EXPECT_NE(html.find("per ring, from rings/rings.csv"), std::string::npos);

  // Without the heat map either.
  fs::remove_all(d.out + "/heatmap");
  r = d.report();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  html = read_file(d.html);
  EXPECT_NE(html.find("no heat map"), std::string::npos);
  EXPECT_EQ(html.find("data:image"), std::string::npos);
}

TEST(ReportCli, BadInputAndUsage) {
  Derived d;
  write_file(d.out + "/defects.json", "{\"defects\": [1, 2");
  auto r = d.report();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("defects.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.html));
  EXPECT_FALSE(fs::exists(d.html + ".meta.json"));

  fs::remove(d.out + "/defects.json");
  write_file(d.out + "/ovality.csv", "frame,chainage_m,ovality_astm_f1216_pct,ovality_dmax_dmin_dn_pct\n0,1.0,x,1\n");
  r = d.report();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("ovality.csv:2"), std::string::npos) << r.err;

  fs::remove(d.out + "/ovality.csv");
  write_file(d.out + "/heatmap/sheet_002.png", "not a png");
  r = d.report();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("sheet_002.png"), std::string::npos) << r.err;
  fs::remove(d.out + "/heatmap/sheet_002.png");

  r = run_tool("report", q(d.dep) + " " + q(d.t.file("nowhere")) + " " + q(d.html));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nowhere"), std::string::npos) << r.err;
  r = run_tool("report", q(d.t.file("nodep")) + " " + q(d.out) + " " + q(d.html));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(fs::exists(d.html));

  EXPECT_EQ(run_tool("report", q(d.dep) + " " + q(d.out)).exit_code, 2);
  EXPECT_EQ(d.report("--top -1").exit_code, 2);
  EXPECT_EQ(d.report("--plot-width-px 10").exit_code, 2);
  EXPECT_EQ(d.report("--no-such-option").exit_code, 2);
  EXPECT_FALSE(fs::exists(d.html));
  EXPECT_EQ(d.report().exit_code, 0);  // the folder itself was fine
}

// What a person sees: headless Chromium renders the page; the screenshot is not blank and shows
// the heat map's blue bump.
TEST(ReportCli, ChromiumScreenshot) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install chromium", "chromium");
  Derived d;
  ASSERT_EQ(d.report().exit_code, 0);
  const std::string png = d.t.file("shot.png");
  auto c = run_shell("timeout 120 chromium --headless --disable-gpu --no-sandbox --hide-scrollbars "
                     "--user-data-dir=" + q(d.t.file("chromium-profile")) + " --screenshot=" + q(png) +
                     " --window-size=1280,2000 " + q("file://" + d.html));
  ASSERT_TRUE(fs::exists(png)) << c.err;
  const cv::Mat3b img = test::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1280);
  EXPECT_EQ(img.rows, 2000);
  cv::Scalar mean, stddev;
  cv::meanStdDev(img, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 30.0) << "a blank page";
  // Saturated blue pixels (the 25 mm inward bump and the colour bar): B high, R low.
  int blue = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img(y, x);
      blue += p[0] > 90 && p[2] < 60 && p[0] > p[2] + 50;
    }
  EXPECT_GT(blue, 500);
}

// --pdf: report.pdf beside the page, checked page by page with poppler: A4 portrait pages with
// the header and "page n of m", the heat-map sheets and the true-colour sheet on landscape pages, every page rendered with
// ink on it, the tables' text present (a hostile pipe_id is text, not markup), the engineering
// pages (--f3080 adds the reference match).
TEST(ReportCli, PdfPagesA4WithHeaderAndLandscapeSheets) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install poppler-utils", "pdfinfo", "pdftotext", "pdftoppm");
  Derived d;
  // Three sheets (0.25 m each over 1.0-1.6 m... at whole multiples: 1.00-1.25, 1.25-1.50, 1.50-1.75).
  auto h = run_tool("heatmap", "--no-exr --no-ply --no-vtk --sheet-length-m 0.25 " + q(d.dep) + " " + q(d.out + "/rings") +
                                   " " + q(d.out));
  ASSERT_EQ(h.exit_code, 0) << h.err;
  auto r = d.report("--pdf --f3080");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string pdf = d.out + "/report.pdf";
  ASSERT_TRUE(fs::exists(pdf));
  ASSERT_TRUE(fs::exists(pdf + ".meta.json"));
  auto info = run_shell("pdfinfo -f 1 -l 99 " + q(pdf));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(info.out, m, std::regex("Pages:\\s+([0-9]+)"))) << info.out;
  const int pages = std::stoi(m[1].str());
  EXPECT_GE(pages, 5) << info.out;  // at least one portrait page, the three sheets and the true-colour sheet
  // Page sizes: portrait A4 first, the last three landscape.
  std::vector<std::pair<double, double>> size;
  const std::regex re("Page\\s+[0-9]+ size:\\s+([0-9.]+) x ([0-9.]+) pts");
  for (auto it = std::sregex_iterator(info.out.begin(), info.out.end(), re); it != std::sregex_iterator(); ++it)
    size.push_back({std::stod((*it)[1].str()), std::stod((*it)[2].str())});
  ASSERT_EQ(int(size.size()), pages) << info.out;
  for (int p = 0; p < pages; ++p) {
    const bool landscape = p >= pages - 4;
    EXPECT_NEAR(size[size_t(p)].first, landscape ? 841.89 : 595.28, 0.5) << "page " << p + 1;
    EXPECT_NEAR(size[size_t(p)].second, landscape ? 595.28 : 841.89, 0.5) << "page " << p + 1;
  }
  // Text: every page's header; the tables.
  for (int p = 1; p <= pages; ++p) {
    auto t = run_shell("pdftotext -f " + std::to_string(p) + " -l " + std::to_string(p) + " " + q(pdf) + " -");
    ASSERT_EQ(t.exit_code, 0) << t.err;
    EXPECT_NE(t.out.find("page " + std::to_string(p) + " of " + std::to_string(pages)), std::string::npos) << t.out;
    EXPECT_NE(t.out.find(kHostileId), std::string::npos) << "page " << p << ": " << t.out;
    EXPECT_NE(t.out.find("2026-05-06"), std::string::npos);
  }
  const std::string all = run_shell("pdftotext " + q(pdf) + " -").out;
  for (const char* s : {"Deployment", "Summary", "Worst defects", "Ovality along chainage", "severe", "Coverage"})
    EXPECT_NE(all.find(s), std::string::npos) << s << "\n" << all;
  // The engineering pages (vectors, so their labels are text): plots, table, limits, sections.
  for (const char* s : {"Engineering", "Diameters along chainage", "Cross-sectional area: capacity loss", "Per-metre table",
                        "Ovality (ASTM F1216) against the limit", "Cross-sections at the major defects",
                        "match to reference image", "FAIL", "ASTM F1216 ovality 5 %", "limit 5.00 %", "DN 445.0 mm"})
    EXPECT_NE(all.find(s), std::string::npos) << s << "\n" << all;
  // Rendered: every page has ink (not blank), the sheets' pages colour.
  const std::string prefix = d.t.file("page");
  auto png = run_shell("pdftoppm -r 30 -png " + q(pdf) + " " + q(prefix));
  ASSERT_EQ(png.exit_code, 0) << png.err;
  int rendered = 0;
  for (const auto& e : fs::directory_iterator(d.t.path())) {
    const std::string n = e.path().filename().string();
    if (n.rfind("page", 0) != 0 || e.path().extension() != ".png") continue;
    ++rendered;
    const cv::Mat3b img = test::imread(e.path().string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << n;
    long ink = 0, colour = 0;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        const cv::Vec3b c = img(y, x);
        ink += c[0] < 200 || c[1] < 200 || c[2] < 200;
        colour += std::abs(int(c[0]) - int(c[2])) > 40;
      }
    EXPECT_GT(ink, 200) << n << " is blank";
    const int page = std::stoi(n.substr(n.find('-') + 1));
    if (img.cols > img.rows && page < pages) EXPECT_GT(colour, 100) << n << ": a sheet page without the heat map";
    if (page == pages) {  // the true-colour sheet: the synthetic wall's (100, 110, 120)
      const cv::Scalar mid = cv::mean(img(cv::Rect(img.cols / 2 - 5, img.rows / 2 - 5, 10, 10)));
      EXPECT_NEAR(mid[0], 120, 8) << n << " blue";
      EXPECT_NEAR(mid[1], 110, 8) << n << " green";
      EXPECT_NEAR(mid[2], 100, 8) << n << " red";
    }
  }
  EXPECT_EQ(rendered, pages);
  // A rerun a second later gives the same bytes (the PDF's dates are the survey's, not the clock's).
  const std::string first = read_file(pdf);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  auto again = d.report("--pdf --f3080");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(read_file(pdf) == first) << "report.pdf differs between two runs";
}

namespace {
// The per-metre CSV as rows of named cells.
struct PerMetre {
  test::CsvTable t;
  explicit PerMetre(const std::string& path) : t(test::read_csv(path)) {}
  std::string at(size_t row, const std::string& col) const { return t[row][size_t(test::csv_col(t, col))]; }
  size_t rows() const { return t.size() - 1; }
  // The data row whose bin holds chainage_m.
  size_t bin_of(double chainage_m) const {
    for (size_t i = 1; i < t.size(); ++i)
      if (std::stod(at(i, "chainage_from_m")) <= chainage_m && chainage_m < std::stod(at(i, "chainage_to_m"))) return i;
    return 0;
  }
};
}  // namespace

// The engineering sections: the per-metre table's bins, the bump's bin failing on its height, every
// grade flipping at its limit (the limit just below the bin's figure fails, just above passes), a
// cross-section at the severe bump, the limits stated.
TEST(ReportCli, EngineeringTableGradesFlipAtTheLimits) {
  Derived d;
  auto r = d.report("--table-bin-m 0.1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = d.out + "/report_per_m.csv";
  ASSERT_TRUE(fs::exists(csv));
  ASSERT_TRUE(fs::exists(csv + ".meta.json"));
  PerMetre pm(csv);
  ASSERT_GE(pm.rows(), 6u);  // 1.0-1.1 ... 1.5-1.6, and 1.6-1.7 when the last ring's 1.600 m rounds to it
  const size_t bump = pm.bin_of(1.32), clean = pm.bin_of(1.05);
  ASSERT_GT(bump, 0u);
  ASSERT_GT(clean, 0u);
  EXPECT_EQ(pm.at(bump, "defect"), "fail") << "a 25 mm bump against the 10 mm default";
  EXPECT_EQ(pm.at(bump, "overall"), "fail");
  EXPECT_EQ(pm.at(clean, "overall"), "pass");
  EXPECT_NEAR(std::stod(pm.at(bump, "defect_height_max_mm")), 25, 0.5);
  EXPECT_NEAR(std::stod(pm.at(clean, "ovality_max_pct")), 0, 0.01);       // a round pipe
  EXPECT_NEAR(std::stod(pm.at(clean, "capacity_loss_max_pct")), 0, 0.05);  // of DN's area
  const std::string html = read_file(d.html);
  for (const char* s : {"<h2 id=\"engineering\">", "<h3 id=\"diameters\">", "<h3 id=\"capacity\">", "<h3 id=\"ovality-limit\">",
                        "<h3 id=\"per-metre\">", "class=\"fail\">FAIL</td>", "ASTM F1216 ovality 5 %",
                        "<figure class=\"section\">", "defect-height-limit-mm"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  EXPECT_EQ(html.find("match to reference image"), std::string::npos) << "F3080 only with --f3080";
  // The synthetic deployment has no calibration and no colour frames: each listed defect's still says so.
  EXPECT_NE(html.find("<h3 id=\"stills\">"), std::string::npos);
  EXPECT_NE(html.find(": no calibration (calib/stereo.yml)"), std::string::npos);
  EXPECT_EQ(html.find("alt=\"still_defect_"), std::string::npos);
  EXPECT_NE(html.find("severity by height as % of DN"), std::string::npos);

  // Each grade flips at its limit: the bump bin's figure (as the CSV rounds it) +- a little.
  struct Limit {
    std::string figure, grade, option, limit_column;
  };
  const std::vector<Limit> limits = {
      {"ovality_max_pct", "ovality", "--ovality-limit-pct", "ovality_limit_pct"},
      {"diameter_deviation_mm", "diameter", "--diameter-tolerance-mm", "diameter_deviation_limit_mm"},
      {"capacity_loss_max_pct", "capacity", "--capacity-loss-limit-pct", "capacity_loss_limit_pct"},
      {"defect_height_max_mm", "defect", "--defect-height-limit-mm", "defect_height_limit_mm"}};
  for (const Limit& l : limits) {
    const double v = std::fabs(std::stod(pm.at(bump, l.figure)));
    ASSERT_GT(v, 0.01) << l.figure;
    for (const double limit : {v - 0.002, v + 0.002}) {
      const std::string text = report::fixed_text(limit, 4);
      auto again = d.report("--table-bin-m 0.1 " + l.option + " " + text);
      ASSERT_EQ(again.exit_code, 0) << again.err;
      PerMetre p2(csv);
      EXPECT_EQ(p2.at(bump, l.grade), limit < v ? "fail" : "pass") << l.option << " " << text << " against " << v;
      EXPECT_NEAR(std::stod(p2.at(bump, l.limit_column)), std::stod(text), 1e-9);
    }
  }
}

// --f3080: 1080 radial measurements per ring, resampled from the 180 rays (a round 222.5 mm pipe
// away from the bump reads 222.5 everywhere), and the match to reference image on the page and in
// the PDF with the engineering pages.
TEST(ReportCli, F3080ExportAndReferenceMatch) {
  Derived d;
  auto r = d.report("--f3080");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = d.out + "/report_f3080.csv";
  ASSERT_TRUE(fs::exists(csv));
  ASSERT_TRUE(fs::exists(csv + ".meta.json"));
  const test::CsvTable t = test::read_csv(csv);
  ASSERT_EQ(t[0][0], "frame");
  std::map<std::string, int> per_ring;
  for (size_t i = 1; i < t.size(); ++i) ++per_ring[t[i][0]];
  EXPECT_EQ(per_ring.size(), 151u);
  for (const auto& [frame, n] : per_ring) EXPECT_EQ(n, 1080) << "frame " << frame;
  const int c_idx = test::csv_col(t, "index"), c_r = test::csv_col(t, "radius_mm"), c_ch = test::csv_col(t, "chainage_m"),
            c_clock = test::csv_col(t, "clock_deg");
  for (size_t i = 1; i <= 1080; ++i) {  // the first ring, at 1.000 m: round
    EXPECT_EQ(std::stoi(t[i][size_t(c_idx)]), int(i - 1));
    EXPECT_NEAR(std::stod(t[i][size_t(c_clock)]), (i - 1) / 3.0, 1e-3);
    EXPECT_NEAR(std::stod(t[i][size_t(c_r)]), 222.5, 1e-3);
    EXPECT_NEAR(std::stod(t[i][size_t(c_ch)]), 1.0, 1e-3);
  }
  const std::string html = read_file(d.html);
  EXPECT_NE(html.find("<h3 id=\"f3080\">ASTM F3080: match to reference image</h3>"), std::string::npos);
  EXPECT_NE(html.find("report_f3080.csv"), std::string::npos);
  EXPECT_NE(html.find("reference: nominal circle DN 445"), std::string::npos);
  // No profiles: --f3080 says which file it needs, exit 1.
  TempDir bare;
  fs::copy(d.t.path() + "/dep", bare.file("dep"), fs::copy_options::recursive);
  fs::remove(bare.file("dep/derived/rings/profiles.csv"));
  auto none = run_tool("report", "--f3080 " + q(bare.file("dep")) + " " + q(bare.file("dep/derived")) + " " + q(bare.file("r.html")));
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.err.find("profiles.csv"), std::string::npos) << none.err;
  EXPECT_FALSE(fs::exists(bare.file("r.html")));
}

// The RGB still: a colour frame per ring with a red mark where a pinhole colour camera (calib
// K3, R3 = I, T3 = 0) sees the wall at 3 o'clock on the ring 300 mm ahead, the bump's clock: the
// listed severe bump's still is that frame, cropped around the mark, its extent outlined.
TEST(ReportCli, RgbStillAtTheDefectShowsWhereTheCameraSawIt) {
  Derived d;
  deploy::StereoCalib cal;
  cal.image_width = cal.rgb_width = 640;
  cal.image_height = cal.rgb_height = 480;
  cal.K1 = cal.K2 = cal.K3 = cv::Matx33d(200, 0, 320, 0, 200, 240, 0, 0, 1);
  cal.D1 = cal.D2 = cal.D3 = cv::Mat::zeros(1, 5, CV_64F);
  cal.R = cal.R3 = cv::Matx33d::eye();
  cal.T = {-100, 0, 0};
  cal.T3 = {0, 0, 0};
  fs::create_directories(d.dep + "/calib");
  deploy::write_stereo_yml(d.dep + "/calib/stereo.yml", cal);
  fs::create_directories(d.dep + "/frames/rgb");
  const cv::Point mark(320 + int(std::lround(200 * 222.5 / 300)), 240);  // clock 90 deg, r 222.5 mm, z 300 mm
  for (int f = 0; f <= 150; ++f) {
    cv::Mat3b img(480, 640, cv::Vec3b(128, 128, 128));
    cv::circle(img, mark, 6, cv::Scalar(0, 0, 255), cv::FILLED);
    ASSERT_TRUE(test::imwrite(d.dep + "/frames/rgb/" + deploy::frame_file_name(f), img));
  }
  auto r = d.report();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = read_file(d.html);
  std::smatch m;
  const std::string pat = "alt=\"still_defect_([0-9]+)\\.png\" src=\"data:image/png;base64,([^\"]+)\"";
  ASSERT_TRUE(std::regex_search(html, m, std::regex(pat))) << "no still";
  // base64 back to bytes (the page's own encoder is tested elsewhere).
  const std::string b64 = m[2].str();
  std::vector<uchar> bytes;
  int val = 0, bits = 0;
  for (char c : b64) {
    const char* abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* p = std::strchr(abc, c);
    if (!p || c == '\0') continue;
    val = (val << 6) | int(p - abc), bits += 6;
    if (bits >= 8) bytes.push_back(uchar((val >> (bits - 8)) & 255)), bits -= 8;
  }
  const cv::Mat3b still = test::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(still.empty());
  EXPECT_LT(still.cols, 640) << "cropped";
  int red = 0, yellow = 0;
  for (int y = 0; y < still.rows; ++y)
    for (int x = 0; x < still.cols; ++x) {
      const cv::Vec3b c = still(y, x);
      red += c[2] > 200 && c[1] < 60 && c[0] < 60;
      yellow += c[2] > 200 && c[1] > 180 && c[0] < 60;
    }
  EXPECT_GT(red, 30) << "the mark at 3 o'clock is not in the still";
  EXPECT_GT(yellow, 20) << "no outline";
}

// --defect-codes pacp: the defect table's code column and <report>_defects.csv (the fixture's
// stage is post: a lined pipe, so the inward bump is DFBR and the dimple is not coded); without
// the option neither; a bad value is a usage error.
TEST(ReportCli, PacpCodesInTheTableAndTheCsv) {
  Derived d;
  auto r = d.report();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(d.html).find("PACP code"), std::string::npos);
  EXPECT_FALSE(fs::exists(d.out + "/report_defects.csv"));
  r = d.report("--defect-codes pacp");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = read_file(d.html);
  EXPECT_NE(html.find("<th>PACP code (suggested)</th>"), std::string::npos);
  EXPECT_NE(html.find("<b>DFBR</b> Deformed Flexible Bulging Round"), std::string::npos);
  EXPECT_NE(html.find("not coded"), std::string::npos);
  const test::CsvTable csv = test::read_csv(d.out + "/report_defects.csv");
  ASSERT_GE(csv.size(), 3u);
  const int code = test::csv_col(csv, "code"), type = test::csv_col(csv, "type");
  for (size_t i = 1; i < csv.size(); ++i)
    EXPECT_EQ(csv[i][size_t(code)], csv[i][size_t(type)] == "bulge" ? "DFBR" : "") << csv[i][size_t(type)];
  EXPECT_TRUE(fs::exists(d.out + "/report_defects.csv.meta.json"));
  auto bad = d.report("--defect-codes mscc");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--defect-codes"), std::string::npos) << bad.err;
}

// --pdf --defect-codes pacp: the PDF's defect table has the HTML's code column (the code and,
// where none fits, the reason, since a printed page has no hover); without the option it has none.
TEST(ReportCli, PdfDefectTableHasThePacpColumn) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install poppler-utils", "pdftotext");
  Derived d;
  const std::string pdf = d.out + "/report.pdf";
  auto r = d.report("--pdf");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string all = run_shell("pdftotext " + q(pdf) + " -").out;
  ASSERT_NE(all.find("Worst defects"), std::string::npos) << all;
  EXPECT_EQ(all.find("PACP"), std::string::npos) << all;
  r = d.report("--pdf --defect-codes pacp");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  all = run_shell("pdftotext " + q(pdf) + " -").out;
  for (const char* s : {"PACP code", "DFBR", "not coded", "outward dimple", "certified coder"})
    EXPECT_NE(all.find(s), std::string::npos) << s << "\n" << all;
}

}}  // namespace PIPESCAN_TEST_UNIT
