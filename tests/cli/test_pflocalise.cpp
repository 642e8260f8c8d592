// pflocalise through the executable: outputs, sidecars, determinism, and every bad input
// ending in exit 1 with one clear message (docs/tools.md#pflocalise).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// The 5 m lab run (RFID only, ~1 s to simulate): it is both the test deployment and, through
// its truth/, the oracle model.
std::string lab_run() {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-rfid-5m.yml");
  return test::cached_simulation("pf-lab5", scene, "--seed 3");
}

// A writable copy of the run (the cache is shared).
std::string copy_run(const test::TempDir& tmp, const std::string& src) {
  const std::string dst = tmp.file("dep");
  fs::copy(src, dst, fs::copy_options::recursive);
  return dst;
}

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  auto p = t.rfind('\n');
  return p == std::string::npos ? t : t.substr(p + 1);
}

// Rewrites line `line_no` (1-based) of a text file.
void replace_line(const std::string& path, int line_no, const std::string& text) {
  std::ifstream in(path);
  std::string all, l;
  int n = 0;
  while (std::getline(in, l)) all += (++n == line_no ? text : l) + "\n";
  test::write_file(path, all);
}

}  // namespace

TEST(PflocaliseCli, WritesPosesEncoderTrackAndSidecarsDeterministically) {
  const std::string run = lab_run();
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  const std::string out = tmp.file("poses/pf.csv");
  auto r = test::run_tool("pflocalise", "'" + run + "' '" + run + "' '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(last_line(r.err).find("reads used"), std::string::npos) << r.err;
  const auto poses = deploy::read_poses_csv(out);
  ASSERT_GT(poses.samples.size(), 400u);  // 46 s at 0.1 s
  EXPECT_TRUE(poses.has_std);
  EXPECT_NEAR(poses.samples[1].t_s - poses.samples[0].t_s, 0.1, 1e-9);
  // Encoder-only track beside it, both with sidecars naming their source.
  ASSERT_TRUE(fs::exists(tmp.file("poses/encoder.csv")));
  const auto enc = deploy::read_poses_csv(tmp.file("poses/encoder.csv"));
  EXPECT_GT(enc.samples.size(), 100u);
  auto side = nlohmann::json::parse(test::read_file(out + ".meta.json"));
  EXPECT_EQ(side["summary"]["source"], "pf");
  EXPECT_EQ(side["summary"]["motion"], "encoder");  // auto: the encoder's speed when there is one
  EXPECT_EQ(side["summary"]["smooth"], "rts");
  EXPECT_GT(side["summary"]["reads_used"].get<long>(), 1000);
  EXPECT_GT(side["summary"]["reads_unknown_epc"].get<long>(), 0);  // the scene's stray tag
  EXPECT_EQ(nlohmann::json::parse(test::read_file(tmp.file("poses/encoder.csv.meta.json")))["summary"]["source"],
            "encoder");
  // Same bytes again, and with two threads.
  auto r2 = test::run_tool("pflocalise", "--threads 2 --encoder-out - '" + run + "' '" + run + "' '" + tmp.file("b.csv") + "'");
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_EQ(test::read_file(out), test::read_file(tmp.file("b.csv")));
  EXPECT_FALSE(fs::exists(tmp.file("encoder.csv")));
  // Another seed gives other bytes (the seed is used).
  auto r3 = test::run_tool("pflocalise", "--seed 2 --encoder-out - '" + run + "' '" + run + "' '" + tmp.file("c.csv") + "'");
  ASSERT_EQ(r3.exit_code, 0) << r3.err;
  EXPECT_NE(test::read_file(out), test::read_file(tmp.file("c.csv")));
}

TEST(PflocaliseCli, UnknownEpcsAreIgnoredAndCounted) {
  const std::string run = lab_run();
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  const std::string dep = copy_run(tmp, run);
  auto reads = deploy::read_reads_csv(dep + "/rfid/reads.csv");
  long stray = 0;
  for (size_t i = 0; i < reads.size(); i += 10) reads[i].epc = "DEADBEEF0000000000000001";
  for (size_t i = 0; i < reads.size(); i += 10) ++stray;
  deploy::write_reads_csv(dep + "/rfid/reads.csv", reads, true);
  auto r = test::run_tool("pflocalise", "--encoder-out - '" + dep + "' '" + run + "' '" + tmp.file("pf.csv") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto side = nlohmann::json::parse(test::read_file(tmp.file("pf.csv.meta.json")));
  EXPECT_GE(side["summary"]["reads_unknown_epc"].get<long>(), stray);
  EXPECT_EQ(side["summary"]["reads"].get<long>(), long(reads.size()));
  EXPECT_EQ(side["summary"]["reads_used"].get<long>() + side["summary"]["reads_unknown_epc"].get<long>(),
            long(reads.size()));
}

TEST(PflocaliseCli, BadReadsFailWithFileLineAndWhat) {
  const std::string run = lab_run();
  ASSERT_FALSE(run.empty());
  struct Case {
    std::string line, expect;
  };
  // Line 10 of reads.csv (the 9th read) replaced; the reader names the file, line and column.
  const std::vector<Case> cases = {
      {"0.0001,E28011606000020000000001,1,-60,1.0,902750", "reads.csv:10"},  // time going backwards
      {"30,E28011606000020000000001,1,nan,1.0,902750", "reads.csv:10"},      // NaN RSSI
      {"30,E28011606000020000000001,1,45,1.0,902750", "reads.csv:10"},       // absurd RSSI (+45 dBm)
      {"30,E28011606000020000000001,1,-60,9.5,902750", "reads.csv:10"},      // phase outside [0, 2 pi)
  };
  for (const Case& c : cases) {
    test::TempDir tmp;
    const std::string dep = copy_run(tmp, run);
    replace_line(dep + "/rfid/reads.csv", 10, c.line);
    auto r = test::run_tool("pflocalise", "'" + dep + "' '" + run + "' '" + tmp.file("pf.csv") + "'");
    EXPECT_EQ(r.exit_code, 1) << c.line << "\n" << r.err;
    EXPECT_NE(last_line(r.err).find(c.expect), std::string::npos) << c.line << "\n" << r.err;
    EXPECT_FALSE(fs::exists(tmp.file("pf.csv"))) << c.line;
  }
}

TEST(PflocaliseCli, DeploymentWithoutReadsOrWithAnEmptyReadsFileFails) {
  const std::string run = lab_run();
  ASSERT_FALSE(run.empty());
  {
    test::TempDir tmp;
    const std::string dep = copy_run(tmp, run);
    fs::remove(dep + "/rfid/reads.csv");
    auto r = test::run_tool("pflocalise", "'" + dep + "' '" + run + "' '" + tmp.file("pf.csv") + "'");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(last_line(r.err).find("reads.csv"), std::string::npos) << r.err;
    EXPECT_NE(last_line(r.err).find("pflocalise"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp.file("pf.csv")));
  }
  {
    test::TempDir tmp;
    const std::string dep = copy_run(tmp, run);
    test::write_file(dep + "/rfid/reads.csv", "t_s,epc,antenna,rssi_dbm,phase_rad,freq_khz\n");
    auto r = test::run_tool("pflocalise", "'" + dep + "' '" + run + "' '" + tmp.file("pf.csv") + "'");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(last_line(r.err).find("no reads"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp.file("pf.csv")));
  }
}

TEST(PflocaliseCli, ModelThatIsNotAModelFails) {
  const std::string run = lab_run();
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  test::write_file(tmp.file("model.json"), "{\"hello\": 1}\n");
  test::write_file(tmp.file("empty/x.txt"), "");
  test::write_file(tmp.file("v99.json"), "{\"format\": \"pipescan-rfid-gp-model\", \"version\": 99, \"channels\": []}\n");
  test::write_file(tmp.file("text.gpm"), "not json at all\n");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {tmp.file("model.json"), "format"},  {tmp.file("missing.gpm"), "no such model file"},
      {tmp.file("empty"), "not a model"},  {tmp.file("v99.json"), "got version 99"},
      {tmp.file("text.gpm"), "JSON object"}};
  for (const auto& [model, expect] : cases) {
    auto r = test::run_tool("pflocalise", "'" + run + "' '" + model + "' '" + tmp.file("pf.csv") + "'");
    EXPECT_EQ(r.exit_code, 1) << model << "\n" << r.err;
    EXPECT_NE(last_line(r.err).find(model), std::string::npos) << r.err;
    EXPECT_NE(last_line(r.err).find(expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp.file("pf.csv")));
  }
}

// --smooth rts (default) against off on the same run: same times, the smoothed track's error
// changes less over 0.25 m of travel than the filter's; without odometry/encoder.csv the rows are
// written as they are (and said so), --motion encoder then fails clearly.
TEST(PflocaliseCli, SmoothAndEncoderMotionOptions) {
  const std::string run = lab_run();
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  auto a = test::run_tool("pflocalise", "-q --encoder-out - '" + run + "' '" + run + "' '" + tmp.file("rts.csv") + "'");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  auto b = test::run_tool("pflocalise", "-q --smooth off --encoder-out - '" + run + "' '" + run + "' '" + tmp.file("off.csv") + "'");
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto rts = deploy::read_poses_csv(tmp.file("rts.csv")), off = deploy::read_poses_csv(tmp.file("off.csv"));
  ASSERT_EQ(rts.samples.size(), off.samples.size());
  deploy::PoseTrack truth;
  {
    const test::CsvTable t = test::read_csv(run + "/truth/pose.csv");
    for (size_t i = 1; i < t.size(); ++i) truth.samples.push_back({std::stod(t[i][0]), std::stod(t[i][1]), 0});
  }
  // Wander: RMS change of the error between rows 2.5 s apart (0.25 m at the lab run's 0.1 m/s).
  auto wander = [&](const deploy::PoseTrack& p) {
    double s2 = 0;
    long n = 0;
    for (size_t k = 25; k < p.samples.size(); ++k) {
      const auto &x = p.samples[k], &y = p.samples[k - 25];
      const double d = (x.chainage_m - truth.chainage_at(x.t_s)) - (y.chainage_m - truth.chainage_at(y.t_s));
      s2 += d * d;
      ++n;
    }
    return std::sqrt(s2 / double(n));
  };
  for (size_t k = 0; k < rts.samples.size(); ++k) EXPECT_EQ(rts.samples[k].t_s, off.samples[k].t_s);
  EXPECT_LT(wander(rts), 0.5 * wander(off)) << wander(off);
  auto side = nlohmann::json::parse(test::read_file(tmp.file("rts.csv.meta.json")));
  EXPECT_EQ(side["summary"]["smooth"], "rts");
  EXPECT_TRUE(side["summary"]["smooth_encoder_scale_end"].is_number());
  EXPECT_EQ(nlohmann::json::parse(test::read_file(tmp.file("off.csv.meta.json")))["summary"]["smooth"], "off");
  // --motion cmd gives other bytes than the default (encoder) motion.
  auto c = test::run_tool("pflocalise", "-q --motion cmd --smooth off --encoder-out - '" + run + "' '" + run + "' '" + tmp.file("cmd.csv") + "'");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_NE(test::read_file(tmp.file("cmd.csv")), test::read_file(tmp.file("off.csv")));
  // Without the encoder: not smoothed, the reason in the sidecar; --motion encoder fails.
  const std::string dep = copy_run(tmp, run);
  fs::remove(dep + "/odometry/encoder.csv");
  auto d = test::run_tool("pflocalise", "'" + dep + "' '" + run + "' '" + tmp.file("noenc.csv") + "'");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  EXPECT_NE(d.err.find("not smoothed"), std::string::npos) << d.err;
  side = nlohmann::json::parse(test::read_file(tmp.file("noenc.csv.meta.json")));
  EXPECT_EQ(side["summary"]["smooth"], "off");
  EXPECT_EQ(side["summary"]["motion"], "cmd");
  EXPECT_NE(side["summary"]["smooth_reason"].get<std::string>().find("encoder.csv"), std::string::npos);
  auto e = test::run_tool("pflocalise", "--motion encoder '" + dep + "' '" + run + "' '" + tmp.file("e.csv") + "'");
  EXPECT_EQ(e.exit_code, 1) << e.err;
  EXPECT_NE(last_line(e.err).find("encoder"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(tmp.file("e.csv")));
}

TEST(PflocaliseCli, UsageErrors) {
  test::TempDir tmp;
  auto r = test::run_tool("pflocalise", "--smooth spline a b c");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--smooth"), std::string::npos) << r.err;
  r = test::run_tool("pflocalise", "--motion warp a b c");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--motion"), std::string::npos) << r.err;
  r = test::run_tool("pflocalise", "--gamma 0 a b c");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = test::run_tool("pflocalise", "a b");
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

// --tag-map: a gptrain model moved onto listed tag positions. The run's own truth/tags.csv moves
// nothing (the same pf.csv bytes); bad tag maps name the file and line; a deployment folder as the
// model (the oracle) is a usage error.
TEST(PflocaliseCli, TagMapMovesTheModelAndBadMapsFail) {
  const std::string run = lab_run();
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  const std::string model = tmp.file("model.json");
  auto g = test::run_tool("gptrain", "-q --max-points 100 '" + run + "' '" + model + "'");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const std::string base = "'" + run + "' '" + model + "' ";
  auto r = test::run_tool("pflocalise", "-q " + base + "'" + tmp.file("a.csv") + "' --encoder-out -");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_tool("pflocalise", "-q " + base + "'" + tmp.file("b.csv") + "' --encoder-out - --tag-map '" + run +
                                       "/truth/tags.csv'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(test::read_file(tmp.file("a.csv")), test::read_file(tmp.file("b.csv")));

  test::write_file(tmp.file("dup.csv"), "epc,chainage_m\nE1,1.0\ne1,2.0\n");
  test::write_file(tmp.file("nan.csv"), "epc,chainage_m\nE1,abc\n");
  test::write_file(tmp.file("cols.csv"), "epc,x\nE1,1\n");
  test::write_file(tmp.file("other.csv"), "epc,chainage_m\nFFFF0000,1.0\n");
  const std::vector<std::pair<std::string, std::string>> cases = {{"dup.csv", ":3:epc: duplicate tag E1"},
                                                                  {"nan.csv", ":2:chainage_m: expected a number"},
                                                                  {"cols.csv", "chainage_m"},
                                                                  {"other.csv", "none of its tags is listed"}};
  for (const auto& [file, expect] : cases) {
    r = test::run_tool("pflocalise", base + "'" + tmp.file("c.csv") + "' --tag-map '" + tmp.file(file) + "'");
    EXPECT_EQ(r.exit_code, 1) << file << "\n" << r.err;
    EXPECT_NE(last_line(r.err).find(tmp.file(file)), std::string::npos) << r.err;
    EXPECT_NE(last_line(r.err).find(expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp.file("c.csv")));
  }
  r = test::run_tool("pflocalise", "'" + run + "' '" + run + "' '" + tmp.file("c.csv") + "' --tag-map '" + run +
                                       "/truth/tags.csv'");
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
