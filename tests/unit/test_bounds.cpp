// Input bounds and plausibility (docs/layout.md, limits): nesting depth and size of every parsed
// document, image sizes before decoding, time spans, encoder speed and coverage, model sizes,
// the measured diameter against the nominal one, frame files that are not PNGs.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/check.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/io/yaml_text.hpp"
#include "pipescan/report/banner.hpp"
#include "pipescan/report/summary.hpp"
#include "pipescan/rfid/gp_model.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string repeat(const std::string& s, size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) out += s;
  return out;
}

const std::string kMeta =
    "%YAML:1.0\npipe_id: \"T-1\"\nstage: \"pre\"\ndate: \"2026-12-23\"\nnominal_diameter_mm: 445\n"
    "start_chainage_m: 0\ndirection: 1\n";

std::string too_deep(const std::string& path, long line, const char* kinds) {
  return path + ":" + std::to_string(line) + ": at most 64 levels of nesting (" + kinds +
         "), got deeper: not a document pipescan reads (its own files need fewer than 10)";
}
constexpr const char* kYamlKinds = "indentation, keys, '- ' items, '[' and '{'";
constexpr const char* kJsonKinds = "'[' and '{'";

}  // namespace

// ---------- nesting depth and size of YAML and JSON documents ----------

TEST(TextBounds, DeepYamlIsRefusedWithItsLineBeforeOpenCvParsesIt) {
  test::TempDir t;
  const std::string p = t.file("deployment.yml");
  // The 100 KB file of 50 000 '[' that crashed every tool (SIGSEGV in OpenCV's recursive parser).
  test::write_file(p, kMeta + "liner: " + repeat("[", 50000) + "\n");
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8, kYamlKinds));
  // Block sequences on one line and a staircase of indentation: the same limit.
  test::write_file(p, kMeta + "liner: " + repeat("- ", 50000) + "x\n");
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8, kYamlKinds));
  std::string stairs = kMeta + "liner:\n";
  for (int i = 1; i <= 80; ++i) stairs += std::string(size_t(i), ' ') + "k" + std::to_string(i) + ":\n";
  test::write_file(p, stairs);
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8 + 64, kYamlKinds));
  // Across lines, brackets count until they close.
  test::write_file(p, kMeta + "liner:\n" + repeat("  [\n", 70));
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8 + 63, kYamlKinds));
}

TEST(TextBounds, YamlWithinTheLimitReadsAsBefore) {
  // Brackets inside quotes and comments are text, not nesting.
  test::TempDir t;
  const std::string p = t.file("deployment.yml");
  test::write_file(p, kMeta + "liner: \"" + repeat("[", 200) + "\"  # " + repeat("{", 200) + "\n");
  EXPECT_EQ(deploy::read_deployment_yml(p).liner, repeat("[", 200));
  EXPECT_NO_THROW(io::check_yaml_nesting(p, "%YAML:1.0\na: [" + repeat("[", 62) + repeat("]", 63) + "\n"));
  EXPECT_THROW(io::check_yaml_nesting(p, "%YAML:1.0\na: [" + repeat("[", 63) + repeat("]", 64) + "\n"), DataError);
  // Every sample scene and a calibration pass (the limit is far above pipescan's own files).
  for (const auto& e : fs::directory_iterator(test::source_dir() + "/samples/scenes"))
    EXPECT_NO_THROW(sim::load_scene(e.path().string())) << e.path();
  deploy::write_stereo_yml(t.file("stereo.yml"), sim::default_rig(60, 100, 320, 180));
  EXPECT_NO_THROW(deploy::read_stereo_yml(t.file("stereo.yml")));
}

TEST(TextBounds, DeepSceneIsRefused) {
  const std::string text = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  const std::string deep = text + "extra: " + repeat("{a: ", 100) + "\n";
  const long line = long(std::count(text.begin(), text.end(), '\n')) + 1;
  EXPECT_EQ(test::data_error([&] { sim::parse_scene(deep, "scene.yml"); }), too_deep("scene.yml", line, kYamlKinds));
}

TEST(TextBounds, OversizedYamlIsRefusedBeforeItIsRead) {
  test::TempDir t;
  const std::string p = t.file("deployment.yml");
  test::write_file(p, kMeta + "liner: \"" + std::string(io::kMaxYamlBytes, 'x') + "\"\n");
  const auto size = fs::file_size(p);
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }),
            p + ": a file of at most 16777216 bytes (a YAML document), got " + std::to_string(size) + " bytes");
  // Text from elsewhere (parse_scene) is held to the same size.
  EXPECT_EQ(test::data_error([&] { io::check_yaml_bounds("s.yml", test::read_file(p)); }),
            "s.yml: a YAML document of at most 16777216 bytes, got " + std::to_string(size));
}

TEST(TextBounds, DeepJsonIsRefusedWithItsLine) {
  test::TempDir t;
  const std::string p = t.file("model.json");
  test::write_file(p, "{\n\"format\": \"pipescan-rfid-gp-model\",\n\"x\": " + repeat("[", 100000) + repeat("]", 100000) + "}\n");
  EXPECT_EQ(test::data_error([&] { rfid::GpModel::load(p); }), too_deep(p, 3, kJsonKinds));
  EXPECT_EQ(test::data_error([&] { report::read_json_object(p); }), too_deep(p, 3, kJsonKinds));
  // Brackets in strings (with escaped quotes) are not nesting.
  EXPECT_NO_THROW(io::check_json_nesting(p, "{\"a\": \"\\\"" + repeat("[", 500) + "\"}"));
  EXPECT_NO_THROW(io::check_json_nesting(p, repeat("[", 64) + repeat("]", 64)));
  EXPECT_THROW(io::check_json_nesting(p, repeat("[", 65) + repeat("]", 65)), DataError);
}

TEST(TextBounds, ReadFileStopsAtTheLimitOnAPipe) {
  // /dev/zero never ends: the limit, not the memory, stops the read.
  EXPECT_EQ(test::data_error([] { io::read_file("/dev/zero", 1000, "a test"); }),
            "/dev/zero: a file of at most 1000 bytes (a test), got more");
}

// ---------- images: sizes before decoding, frame files that are not PNGs ----------

namespace {
// A valid 8-bit grey PNG whose IHDR then claims w x h (pipescan's decoder does not check CRCs).
std::string png_claiming(uint32_t w, uint32_t h) {
  std::vector<uint8_t> b;
  test::imencode(".png", cv::Mat(4, 4, CV_8UC1, cv::Scalar(7)), b);
  for (int i = 0; i < 4; ++i) {
    b[size_t(16 + i)] = uint8_t(w >> (24 - 8 * i));
    b[size_t(20 + i)] = uint8_t(h >> (24 - 8 * i));
  }
  return std::string(b.begin(), b.end());
}
}  // namespace

TEST(ImageBounds, PngHeaderClaimingAHugeImageIsRefusedBeforeDecoding) {
  const std::string big = png_claiming(60000, 60000);
  EXPECT_EQ(test::data_error([&] { io::decode_png(reinterpret_cast<const uint8_t*>(big.data()), big.size(), "f.png"); }),
            "f.png: a PNG of at most 16384 pixels a side and 67108864 in all, got 60000x60000 (refused before decoding)");
  const std::string wide = png_claiming(16384, 8192);  // within the side limit, over the pixel limit
  EXPECT_THROW(io::decode_png(reinterpret_cast<const uint8_t*>(wide.data()), wide.size(), "f.png"), DataError);
  EXPECT_FALSE(io::png_fast_path(reinterpret_cast<const uint8_t*>(big.data()), big.size()));
}

TEST(ImageBounds, CalibrationSizesAreBounded) {
  test::TempDir t;
  deploy::StereoCalib c = sim::default_rig(60, 100, 320, 180);
  const std::string p = t.file("stereo.yml");
  deploy::write_stereo_yml(p, c);
  std::string text = test::read_file(p);
  const size_t at = text.find("image_width: 320");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 16, "image_width: 1000000000");
  test::write_file(p, text);
  EXPECT_EQ(test::data_error([&] { deploy::read_stereo_yml(p); }),
            p + ": key 'image_width': an image size of at most 16384 pixels a side and 67108864 pixels in all, got "
                "1000000000x180");
  c.rgb_width = 20000;
  EXPECT_EQ(test::data_error([&] { deploy::write_stereo_yml(t.file("w.yml"), c); }),
            t.file("w.yml") + ": refusing to write: key 'rgb_width': an image size of at most 16384 pixels a side and "
                              "67108864 pixels in all, got 20000x180");
}

TEST(ImageBounds, FrameFilesThatAreNotPngsAreSkippedByTheirFirstBytes) {
  test::TempDir t;
  std::vector<uint8_t> jpg, png;
  const cv::Mat img(36, 48, CV_8UC1, cv::Scalar(90));
  test::imencode(".jpg", img, jpg);
  test::imencode(".png", img, png);
  test::write_file(t.file("jpeg.png"), std::string(jpg.begin(), jpg.end()));
  test::write_file(t.file("empty.png"), "");
  test::write_file(t.file("text.png"), "not an image");
  test::write_file(t.file("ok.png"), std::string(png.begin(), png.end()));
  EXPECT_EQ(deploy::frame_file_problem(t.file("jpeg.png")), "JPEG data, not a PNG");
  EXPECT_EQ(deploy::frame_file_problem(t.file("empty.png")), "empty image file");
  EXPECT_EQ(deploy::frame_file_problem(t.file("text.png")), "unreadable image");
  EXPECT_EQ(deploy::frame_file_problem(t.file("ok.png")), "");
  std::string why;
  EXPECT_TRUE(deploy::read_frame_image(t.file("jpeg.png"), 48, 36, why).empty());  // OpenCV would decode it
  EXPECT_EQ(why, "JPEG data, not a PNG");
  EXPECT_TRUE(deploy::read_frame_image(t.file("empty.png"), 48, 36, why).empty());
  EXPECT_EQ(why, "empty image file");
  EXPECT_FALSE(deploy::read_frame_image(t.file("ok.png"), 48, 36, why).empty());
  EXPECT_EQ(why, "");
}

TEST(ImageBounds, NoiseLikeFramesAreToldFromDarkIrFrames) {
  // An IR frame as pipesim renders one: dark, sensor noise, a bright laser ring.
  cv::Mat ir(720, 1280, CV_8UC1);
  cv::randn(ir, 7, 2);
  cv::circle(ir, {640, 360}, 300, cv::Scalar(250), 3);
  EXPECT_FALSE(deploy::noise_like_image(ir));
  cv::Mat ir16;
  ir.convertTo(ir16, CV_16U, 256);
  EXPECT_FALSE(deploy::noise_like_image(ir16));
  cv::Mat noise(720, 1280, CV_8UC1), grey(720, 1280, CV_8UC1), noise16(720, 1280, CV_16UC1);
  cv::randu(noise, 0, 256);
  cv::randn(grey, 128, 40);
  cv::randu(noise16, 0, 4096);  // 12-bit read-out in 16-bit words
  EXPECT_TRUE(deploy::noise_like_image(noise));
  EXPECT_TRUE(deploy::noise_like_image(grey));
  EXPECT_TRUE(deploy::noise_like_image(noise16));
  // Texture with structure (the colour camera's wall) is not noise, nor is a black frame.
  cv::Mat wall(720, 1280, CV_8UC1);
  for (int y = 0; y < wall.rows; ++y)
    for (int x = 0; x < wall.cols; ++x) wall.at<uint8_t>(y, x) = uint8_t(120 + 60 * std::sin(x / 40.0) * std::cos(y / 25.0));
  EXPECT_FALSE(deploy::noise_like_image(wall));
  EXPECT_FALSE(deploy::noise_like_image(cv::Mat::zeros(720, 1280, CV_8UC1)));
}

TEST(ImageBounds, ProgressSummaryCountsNotesBesideSkips) {
  log::Level before = log::level();
  log::set_level(log::Level::Quiet);
  log::Progress p("triangulate", 4, "frames");
  p.tick();
  p.tick();
  p.note("RGB empty image file: grey points");
  p.tick();
  p.skip("JPEG data, not a PNG");
  const std::string s = p.finish();
  log::set_level(before);
  EXPECT_EQ(s.rfind("triangulate: 4 frames, 1 skipped: JPEG data, not a PNG (1); RGB empty image file: grey points (1) in ", 0),
            0u)
      << s;
}

// ---------- time spans, encoder speed and coverage ----------

namespace {
void write_dep(const test::TempDir& t, const std::string& encoder, const std::string& frames = "",
               const std::string& reads = "") {
  test::write_file(t.file("d/deployment.yml"), kMeta);
  test::write_file(t.file("d/odometry/encoder.csv"), encoder);
  if (!frames.empty()) {
    test::write_file(t.file("d/frames/frames.csv"), frames);
    fs::create_directories(t.file("d/frames/left"));
    fs::create_directories(t.file("d/frames/right"));
  }
  if (!reads.empty()) test::write_file(t.file("d/rfid/reads.csv"), reads);
}
const std::string kEncoder = "t_s,distance_m\n0,0\n1,0.2\n2,0.4\n3,0.6\n";
}  // namespace

TEST(TimeBounds, OneBadTimeStampPastADayIsRefusedAtItsLine) {
  test::TempDir t;
  const std::string p = t.file("reads.csv");
  const std::string head = "t_s,epc,antenna,rssi_dbm,phase_rad\n0.5,E2,1,-60,1\n1.5,E2,1,-60,1\n";
  test::write_file(p, head + "1e308,E2,1,-60,1\n");
  EXPECT_EQ(test::data_error([&] { deploy::read_reads_csv(p); }),
            p + ":4:t_s: a time within 86400 s (one day) of the log's first row (0.5 s), got 1e+308 s: a clock jump or a "
                "bad time stamp");
  // A Unix epoch time among run times.
  test::write_file(p, head + "\n1767000000,E2,1,-60,1\n1768000000,E2,1,-60,1\n");
  EXPECT_NE(test::data_error([&] { deploy::read_reads_csv(p); }).find(p + ":5:t_s: a time within 86400 s"),
            std::string::npos);
  // An absolute clock is fine: the span counts, not the values.
  test::write_file(p, "t_s,epc,antenna,rssi_dbm,phase_rad\n1767000000,E2,1,-60,1\n1767003600,E2,1,-60,1\n");
  EXPECT_EQ(deploy::read_reads_csv(p).size(), 2u);
  // Writers refuse what readers would.
  EXPECT_THROW(deploy::write_odometry_csv(t.file("e.csv"), {{0, 0}, {1e6, 1}}), DataError);
}

TEST(TimeBounds, EncoderJumpsAndEmptyLogsAreRefused) {
  test::TempDir t;
  write_dep(t, "t_s,distance_m\n0,0\n0.02,0.004\n\n0.04,100000\n0.06,100000.004\n");
  const auto d = deploy::Deployment::open(t.file("d"));
  const std::string enc = t.file("d/odometry/encoder.csv");
  EXPECT_EQ(test::data_error([&] { d.encoder(); }),
            enc + ":5:distance_m: a travel of at most 2 m/s between rows (+0.05 m), got 99999.996 m in 0.02 s after line 3: "
                  "a jump in the encoder log");
  write_dep(t, "t_s,distance_m\n");
  EXPECT_EQ(test::data_error([&] { d.encoder(); }),
            enc + ": at least one encoder row (t_s,distance_m), got only the header: no chainage for any frame");
  // Quantised distance at equal stamps and a brisk 1.9 m/s are fine.
  write_dep(t, "t_s,distance_m\n0,0\n0,0.01\n1,1.91\n");
  EXPECT_EQ(d.encoder().size(), 3u);
}

TEST(TimeBounds, FramesOutsideTheEncoderSpanAreRefused) {
  test::TempDir t;
  write_dep(t, kEncoder, "frame,t_s\n0,0\n1,2\n2,3.9\n3,4.5\n");
  const auto d = deploy::Deployment::open(t.file("d"));
  const std::string frames = t.file("d/frames/frames.csv"), enc = t.file("d/odometry/encoder.csv");
  EXPECT_EQ(test::data_error([&] {
              deploy::check_frames_covered(frames, d.frames(), enc, d.encoder());
            }),
            frames + ":5:t_s: a time within " + enc + "'s span 0..3 s (+-1 s), got 4.5 s: the logs do not cover the same "
                     "run (" + enc + " stops early?)");
  const std::vector<std::string> problems = deploy::time_span_problems(d);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].rfind(frames + ":5:t_s:", 0), 0u) << problems[0];
  // Reads past the run by more than a minute.
  write_dep(t, kEncoder, "frame,t_s\n0,0\n1,2\n",
            "t_s,epc,antenna,rssi_dbm,phase_rad\n0.5,E2,1,-60,1\n70,E2,1,-60,1\n");
  const std::vector<std::string> reads = deploy::time_span_problems(d);
  ASSERT_EQ(reads.size(), 1u);
  EXPECT_EQ(reads[0], t.file("d/rfid/reads.csv") + ":3:t_s: a time within " + enc +
                          "'s span 0..3 s (+-60 s), got 70 s: the logs do not cover the same run (" + enc + " stops early?)");
}

TEST(TimeBounds, GeneratedRowsAreBounded) {
  EXPECT_NO_THROW(deploy::check_generated_rows("r.csv", 0, 3600, 0.1, "--output-dt-s"));
  EXPECT_EQ(test::data_error([] { deploy::check_generated_rows("r.csv", 0, 86400, 0.001, "--output-dt-s"); }),
            "r.csv: times spanning at most 10000000 rows of --output-dt-s 0.001 s, got 0..86400 s (86400000 rows): a "
            "bad time stamp, or a larger --output-dt-s");
}

TEST(TimeBounds, CsvRowLineSkipsTheHeaderAndBlankLines) {
  test::TempDir t;
  test::write_file(t.file("a.csv"), "\nt_s\n1\n\n2\n3\n");
  EXPECT_EQ(deploy::csv_row_line(t.file("a.csv"), 0), 3);
  EXPECT_EQ(deploy::csv_row_line(t.file("a.csv"), 1), 5);
  EXPECT_EQ(deploy::csv_row_line(t.file("a.csv"), 2), 6);
  EXPECT_EQ(deploy::csv_row_line(t.file("a.csv"), 3), 0);
}

// ---------- model files: what load() may build ----------

TEST(ModelBounds, SupportAndPointCountsAreBounded) {
  test::TempDir t;
  auto model = [&](const std::string& support, size_t points) {
    std::string x, y, c;
    for (size_t i = 0; i < points; ++i) {
      x += (i ? "," : "") + std::to_string(0.001 * double(i));
      y += (i ? "," : "") + std::string("-60");
      c += (i ? "," : "") + std::string("1");
    }
    test::write_file(t.file("m.json"),
                     "{\"format\":\"pipescan-rfid-gp-model\",\"version\":1,\"grid_step_m\":0.001,\"channels\":[{\"epc\":"
                     "\"E2\",\"antenna\":1,\"tag_chainage_m\":1,\"support_m\":" + support +
                         ",\"rssi\":{\"x_m\":[" + x + "],\"y_dbm\":[" + y + "],\"count\":[" + c +
                         "],\"mean_dbm\":-60,\"sigma_f_db\":1,\"length_m\":0.5,\"sigma_n_db\":1}}]}");
    return t.file("m.json");
  };
  const std::string p = model("[0, 1e300]", 3);
  EXPECT_EQ(test::data_error([&] { rfid::GpModel::load(p); }),
            p + ": channels[0].support_m: a support of at most 10000000 grid steps, got [0, 1e+300] m at grid_step_m 0.001");
  const std::string q = model("[0, 2]", 5001);
  EXPECT_EQ(test::data_error([&] { rfid::GpModel::load(q); }),
            q + ": channels[0].rssi: at most 5000 training points (gptrain's --max-points limit), got 5001");
}

// ---------- the measured diameter against the nominal ----------

TEST(DiameterBounds, MedianAndBanner) {
  EXPECT_EQ(deploy::median_of_finite({3, std::nan(""), 1, 2}), 2);
  EXPECT_EQ(deploy::median_of_finite({4, 1, 3, 2}), 2.5);
  EXPECT_TRUE(std::isnan(deploy::median_of_finite({std::nan("")})));
  EXPECT_EQ(report::diameter_banner_html(440, 445, 75), "");  // -1.1 %
  EXPECT_EQ(report::diameter_banner_html(401, 445, 75), "");  // -9.9 %
  const std::string b = report::diameter_banner_html(124.3, 445, 75);
  EXPECT_NE(b.find("role=\"alert\""), std::string::npos);
  EXPECT_NE(b.find("median ring diameter is 124.3 mm over 75 rings, -72.1 % from the nominal 445 mm (more than 10 %)"),
            std::string::npos)
      << b;
  EXPECT_NE(report::diameter_banner_html(694, 445, 3).find("+56.0 %"), std::string::npos);
}

}}  // namespace PIPESCAN_TEST_UNIT
