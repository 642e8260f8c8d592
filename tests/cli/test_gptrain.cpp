// gptrain on a short simulated lab run (lab-rfid-5m, a few seconds): model file, summary, sidecar,
// reproducibility, the scikit-learn peer check, and bad input (exit 1, file named, no output).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/rfid/gp.hpp"
#include "pipescan/rfid/gp_model.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::read_file;
using test::run_tool;
using test::TempDir;

namespace {
std::string q(const std::string& s) { return "'" + s + "'"; }

std::string lab_run(int seed) {
  const std::string scene = read_file(test::source_dir() + "/samples/scenes/lab-rfid-5m.yml");
  return test::cached_simulation("gptrain-lab", scene, "--no-frames --seed " + std::to_string(seed));
}

// A copy of a run we may damage.
std::string copy_run(const std::string& from, const TempDir& dir, const std::string& name) {
  const std::string to = dir.file(name);
  fs::copy(from, to, fs::copy_options::recursive);
  return to;
}

void replace_line(const std::string& path, size_t line_no, const std::string& text) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  in.close();
  lines.at(line_no - 1) = text;
  std::ofstream out(path);
  for (const auto& l : lines) out << l << "\n";
}
}  // namespace

TEST(GptrainCli, TrainsReproduciblyAndSummarises) {
  const std::string r1 = lab_run(1), r2 = lab_run(2);
  ASSERT_FALSE(r1.empty());
  ASSERT_FALSE(r2.empty());
  TempDir dir;
  const std::string m = dir.file("model.json");
  auto r = run_tool("gptrain", q(r1) + " " + q(r2) + " " + q(m));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The table on stderr (a log, not data): a header and one line per channel.
  EXPECT_NE(r.err.find("gptrain: epc "), std::string::npos) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("channels"), std::string::npos) << r.err;
  const rfid::GpModel model = rfid::GpModel::load(m);
  EXPECT_GE(model.channel_count(), 8);  // 5 tags x 2 antennas, minus those read too rarely
  int with_phase = 0;
  for (const auto& f : model.fits()) {
    EXPECT_GT(f.hyper.length_m, 0.005);
    EXPECT_LT(f.rms_residual_db, 3.0) << f.epc;
    EXPECT_TRUE(std::isfinite(f.tag_chainage_m)) << "stray tags are ignored when rfid/tags.csv exists";
    with_phase += f.phase.ok;
  }
  EXPECT_EQ(with_phase, model.channel_count());
  const nlohmann::json side = nlohmann::json::parse(read_file(m + ".meta.json"));
  EXPECT_EQ(side["summary"]["runs"].size(), 2u);
  EXPECT_GT(side["summary"]["runs"][0]["unknown_epc_reads"].get<long>(), 0);  // the scene's stray tag
  // Same inputs, same bytes.
  const std::string m2 = dir.file("model2.json");
  ASSERT_EQ(run_tool("gptrain", q(r1) + " " + q(r2) + " " + q(m2)).exit_code, 0);
  EXPECT_EQ(read_file(m), read_file(m2));
}

// -q: nothing on stdout or stderr when all goes well (the table and the summary are info logs),
// and the model the same as without it.
TEST(GptrainCli, QuietPrintsNothing) {
  const std::string r1 = lab_run(1);
  ASSERT_FALSE(r1.empty());
  TempDir dir;
  auto r = run_tool("gptrain", "-q --max-points 100 " + q(r1) + " " + q(dir.file("q.json")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "");
  auto v = run_tool("gptrain", "--max-points 100 " + q(r1) + " " + q(dir.file("v.json")));
  ASSERT_EQ(v.exit_code, 0) << v.err;
  EXPECT_EQ(v.out, "");
  EXPECT_NE(v.err.find("gptrain: epc "), std::string::npos) << v.err;
  EXPECT_EQ(read_file(dir.file("q.json")), read_file(dir.file("v.json")));
}

TEST(GptrainCli, MatchesScikitLearn) {
  const std::string r1 = lab_run(1);
  ASSERT_FALSE(r1.empty());
  TempDir dir;
  const std::string m = dir.file("model.json");
  // --max-points 100 makes most channels binned (counts > 1), exercising the alpha path too.
  auto r = run_tool("gptrain", "--no-phase --max-points 100 " + q(r1) + " " + q(m));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const rfid::GpModel model = rfid::GpModel::load(m);
  // Exact (dense) predictions of pipescan's GP at points between and beyond the training data.
  const std::string pred = dir.file("pred.csv");
  {
    std::FILE* f = std::fopen(pred.c_str(), "w");
    std::fprintf(f, "channel,x_m,mean_dbm,var_db2\n");
    for (int c = 0; c < model.channel_count(); ++c) {
      const auto& fit = model.fits()[static_cast<size_t>(c)];
      const rfid::Gp gp(fit.data, fit.mean_dbm, fit.hyper);
      for (int k = 0; k <= 40; ++k) {
        const double x = fit.lo_m - 0.2 + (fit.hi_m - fit.lo_m + 0.4) * k / 40.0;
        double mu, v;
        gp.predict(x, mu, v);
        std::fprintf(f, "%d,%.17g,%.17g,%.17g\n", c, x, mu, v + fit.hyper.sigma_n * fit.hyper.sigma_n);
      }
    }
    std::fclose(f);
  }
  const std::string python = test::python3_with({"numpy", "sklearn"});
  if (python.empty()) GTEST_SKIP() << "no python3 on PATH imports sklearn: apt-get install python3-sklearn python3-numpy";
  const auto p = test::run_shell(q(python) + " " + q(test::source_dir() + "/tests/peer/gp_peer.py") + " check " +
                                 q(m) + " " + q(pred));
  EXPECT_EQ(p.exit_code, 0) << p.out << p.err;
  EXPECT_NE(p.out.find(": ok"), std::string::npos) << p.out;
  std::printf("%s", p.out.c_str());  // the worst relative differences, for docs/benchmarks.md
}

TEST(GptrainCli, BadInput) {
  const std::string r1 = lab_run(1);
  ASSERT_FALSE(r1.empty());
  TempDir dir;
  const std::string m = dir.file("model.json");

  // No laser meter: the file is named.
  const std::string nolaser = copy_run(r1, dir, "nolaser");
  fs::remove(nolaser + "/odometry/laser.csv");
  auto r = run_tool("gptrain", q(nolaser) + " " + q(m));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("odometry/laser.csv"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(m));

  // NaN RSSI, absurd RSSI, time going backwards: file, line and what was expected.
  const std::string bad = copy_run(r1, dir, "bad");
  const std::string reads = bad + "/rfid/reads.csv";
  const std::string orig = read_file(reads);
  replace_line(reads, 3, "0.05,E28011606000020000000001,1,nan,1.0,915250");
  r = run_tool("gptrain", q(bad) + " " + q(m));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(reads + ":3"), std::string::npos) << r.err;
  replace_line(reads, 3, "0.05,E28011606000020000000001,1,-500,1.0,915250");
  r = run_tool("gptrain", q(bad) + " " + q(m));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("absurd RSSI"), std::string::npos) << r.err;
  test::write_file(reads, orig);
  replace_line(reads, 5, "0.0001,E28011606000020000000001,1,-60,1.0,915250");
  r = run_tool("gptrain", q(bad) + " " + q(m));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(reads + ":5"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(m));

  // A tag read only a few times: no GP, and said so; unknown EPCs are counted.
  const std::string few = copy_run(r1, dir, "few");
  {
    std::string text = read_file(few + "/rfid/tags.csv");
    text += "E2AAAA00000000000000FFFF,3.3\n";
    test::write_file(few + "/rfid/tags.csv", text);
    // Two reads in the middle of the run turned into reads of the new tag (time order kept).
    const std::string reads_path = few + "/rfid/reads.csv";
    const test::CsvTable t = test::read_csv(reads_path);
    for (size_t line : {200, 201}) {
      std::vector<std::string> row = t.at(line - 1);
      row[1] = "E2AAAA00000000000000FFFF";
      row[2] = "1";
      std::string joined;
      for (size_t k = 0; k < row.size(); ++k) joined += (k ? "," : "") + row[k];
      replace_line(reads_path, line, joined);
    }
  }
  r = run_tool("gptrain", "--no-phase --max-points 60 " + q(few) + " " + q(m));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("no GP for E2AAAA00000000000000FFFF antenna 1: only 2 reads"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not in rfid/tags.csv ignored"), std::string::npos) << r.err;
  EXPECT_EQ(rfid::GpModel::load(m).channel("E2AAAA00000000000000FFFF", 1), -1);

  // A model file of another version: a clear error when loaded.
  nlohmann::json j = nlohmann::json::parse(read_file(m));
  j["version"] = 99;
  const std::string other = dir.file("other.json");
  test::write_file(other, j.dump());
  try {
    rfid::GpModel::load(other);
    ADD_FAILURE() << "no error for version 99";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("got version 99"), std::string::npos) << e.what();
  }

  // Usage: no output given.
  EXPECT_EQ(run_tool("gptrain", q(r1)).exit_code, 2);
}

}}  // namespace PIPESCAN_TEST_UNIT
