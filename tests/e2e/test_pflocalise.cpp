// pflocalise end to end on the thesis's 50 m experiment (samples/scenes/field-600-50m-rfid.yml:
// 600 mm lined main, tags 1 m apart, two antennas, 0.1 m/s): accuracy against truth/pose.csv
// over seeds, the encoder beside it, and the ablations of docs/rfid-localisation.md.
//
// Models: "gp" = gptrain on training run(s) of the same scene (seeds 101 .. 100 + N: other runs
// of the same pipe), "oracle" = the simulator's noise-free signal (sim/oracle_model.hpp, an upper
// bound). Test runs: seeds 1..N.
// Environment: PIPESCAN_PF_SEEDS (default 3, what CI runs; tests/bench/pf_accuracy.sh sets 20),
// PIPESCAN_PF_TRAIN_RUNS (1 to 5, default 1; the bench script sets 5), PIPESCAN_PF_ABLATION_MODEL (default oracle: the
// ablation's scene variants then need no training), PIPESCAN_PF_ABLATION=1 adds the costly rows
// (tag spacing 0.5/2 m, 3000 particles). Tables and the box plot go to <build>/pf-results/.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <tuple>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/rfid/pf.hpp"
#include "pipescan/rfid/pflocalise.hpp"
#include "pipescan/sim/oracle_model.hpp"
#include "pipescan/plot/chart.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}
int seeds() { return std::max(1, env_int("PIPESCAN_PF_SEEDS", 3)); }
bool full_ablation() { return env_int("PIPESCAN_PF_ABLATION", 0) != 0; }

std::string results_dir() {
  const std::string d = test::bin_dir() + "/../pf-results";
  fs::create_directories(d);
  return d;
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << "scene text has no '" << from << "'";
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

// Scene variants, written at test time from the sample.
struct Variant {
  std::string name, text;
};
Variant field(const std::string& spacing = "1.0", bool single_antenna = false) {
  std::string t = test::read_file(test::source_dir() + "/samples/scenes/field-600-50m-rfid.yml");
  if (spacing != "1.0") t = replace_once(t, "spacing_m: 1.0", "spacing_m: " + spacing);
  if (single_antenna) t = replace_once(t, "    - { offset_m: -0.15, clock_deg: 0 }\n", "");
  return {"pf-field-" + spacing + (single_antenna ? "-single" : ""), t};
}

// Test runs use seeds 1..N; training runs (for a trained model) use 101, 102, ... A training run
// carries its gptrain model (derived/gp.json), made once with the cached simulation.
std::string run_of(const Variant& v, int seed) {
  return test::cached_simulation(v.name, v.text, "--seed " + std::to_string(seed));
}
std::string training_run_of(const Variant& v, int seed) {
  if (seed == 101 && v.text == field().text) return test::field_training_run();
  if (seed != 101) return test::cached_simulation(v.name + "-train", v.text, "--seed " + std::to_string(seed));
  return test::trained_run(v.name + "-train", v.text, "--seed " + std::to_string(seed));
}
int train_runs() { return std::clamp(env_int("PIPESCAN_PF_TRAIN_RUNS", 1), 1, 5); }

// The measurement model of a variant: "oracle" (the same for every run of a scene: built from a
// run's truth/) or "gp" (gptrain over the training runs, merged).
std::map<std::string, std::shared_ptr<rfid::SignalModel>>& model_cache() {
  static std::map<std::string, std::shared_ptr<rfid::SignalModel>> m;
  return m;
}
std::shared_ptr<rfid::SignalModel> model_of(const Variant& v, const std::string& kind) {
  auto& cache = model_cache();
  const std::string key = v.name + "/" + kind;
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  std::shared_ptr<rfid::SignalModel> m;
  if (kind == "oracle") {
    const std::string run = run_of(v, 1);
    if (run.empty()) return nullptr;
    m = sim::OracleModel::from_deployment(run);
  } else {
    const std::string a = training_run_of(v, 101);
    if (a.empty()) return nullptr;
    std::string model_file = a + "/derived/gp.json";
    if (train_runs() > 1) {
      std::string runs = "'" + a + "'";
      for (int k = 2; k <= train_runs(); ++k) {
        const std::string b = training_run_of(v, 100 + k);
        if (b.empty()) return nullptr;
        runs += " '" + b + "'";
      }
      model_file = test::bin_dir() + "/../pf-results/" + v.name + "-gp" + std::to_string(train_runs()) + ".json";
      if (!fs::exists(model_file)) {
        auto r = test::run_tool("gptrain", "-q " + runs + " '" + model_file + "'");
        if (r.exit_code != 0) {
          ADD_FAILURE() << "gptrain: " << r.err;
          return nullptr;
        }
      }
    }
    m = rfid::load_signal_model(model_file);
  }
  cache[key] = m;
  return m;
}
std::string ablation_model() {
  const char* v = std::getenv("PIPESCAN_PF_ABLATION_MODEL");
  return v && *v ? v : "oracle";
}

struct RunError {
  rfid::PoseError pf, encoder;
  std::vector<double> abs_err_m;  // per truth row, for the box plot
};

// RMS of e(c + lag) - e(c) over the true chainage c: the local wander of a track's error, what
// align-scans' per-window registration cannot follow (docs/rfid-localisation.md#smoother).
double wander_m(const std::vector<deploy::PoseSample>& est, const std::string& truth_pose_csv, double lag_m) {
  deploy::PoseTrack track;
  track.samples = est;
  std::vector<std::pair<double, double>> ce;  // (true chainage, error)
  io::CsvReader r(truth_pose_csv, {"t_s", "chainage_m"});
  while (r.next()) {
    const double t = r.number(0);
    if (t < est.front().t_s || t > est.back().t_s) continue;
    ce.push_back({r.number(1), track.chainage_at(t) - r.number(1)});
  }
  double s2 = 0;
  long n = 0;
  size_t j = 0;
  for (size_t i = 0; i < ce.size(); ++i) {
    while (j < ce.size() && ce[j].first < ce[i].first + lag_m) ++j;
    if (j >= ce.size()) break;
    s2 += (ce[j].second - ce[i].second) * (ce[j].second - ce[i].second);
    ++n;
  }
  return n ? std::sqrt(s2 / double(n)) : 0.0;
}

RunError localise_run(const rfid::SignalModel& model, const std::string& dir, const rfid::PfOptions& opt) {
  RunError out;
  const auto d = deploy::Deployment::open(dir);
  const auto meta = d.meta();
  const auto res = rfid::localise(model, d.reads(), d.cmd(), meta.start_chainage_m, meta.direction, opt);
  out.pf = rfid::pose_error(res.poses, dir + "/truth/pose.csv");
  const auto enc = deploy::poses_from_encoder(d.encoder(), meta.start_chainage_m, meta.direction);
  out.encoder = rfid::pose_error(enc, dir + "/truth/pose.csv");
  deploy::PoseTrack track;
  track.samples = res.poses;
  io::CsvReader r(dir + "/truth/pose.csv", {"t_s", "chainage_m"});
  while (r.next()) {
    const double t = r.number(0);
    if (t < res.poses.front().t_s || t > res.poses.back().t_s) continue;
    out.abs_err_m.push_back(std::abs(track.chainage_at(t) - r.number(1)));
  }
  return out;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return 0;
  const double pos = q * double(v.size() - 1);
  const size_t i = size_t(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace

// The must-show: MAE against truth over the seeds (20 in the bench script), with the trained GP
// model and, beside it, the oracle; a box plot of |error| per run (thesis fig. 3.31).
TEST(PflocaliseE2E, FieldRunMillimetreAccuracyOverSeeds) {
  const Variant v = field();
  const int n = seeds();
  std::ofstream csv(results_dir() + "/accuracy.csv");
  csv << "model,seed,mae_mm,rmse_mm,max_mm,p5_mm,p25_mm,p50_mm,p75_mm,p95_mm,encoder_mae_m,encoder_end_m\n";
  std::map<std::string, double> mean_of;
  for (const std::string kind : {"gp", "oracle"}) {
    auto model = model_of(v, kind);
    ASSERT_TRUE(model) << kind;
    rfid::PfOptions opt;  // defaults: 300 particles, RSSI + phase, both antennas
    double sum = 0, sum2 = 0, enc_end = 0, enc_mae = 0;
    std::vector<plot::BoxGroup> boxes;
    for (int s = 1; s <= n; ++s) {
      const std::string dir = run_of(v, s);
      ASSERT_FALSE(dir.empty());
      const RunError e = localise_run(*model, dir, opt);
      ASSERT_GT(e.pf.n, 10000);  // 30 truth rows a second over ~495 s
      const auto& a = e.abs_err_m;
      csv << kind << ',' << s << ',' << e.pf.mae_m * 1e3 << ',' << e.pf.rmse_m * 1e3 << ',' << e.pf.max_m * 1e3 << ','
          << quantile(a, 0.05) * 1e3 << ',' << quantile(a, 0.25) * 1e3 << ',' << quantile(a, 0.5) * 1e3 << ','
          << quantile(a, 0.75) * 1e3 << ',' << quantile(a, 0.95) * 1e3 << ',' << e.encoder.mae_m << ','
          << e.encoder.end_m << "\n";
      std::printf("%s seed %2d: pf MAE %.2f mm (max %.1f mm); encoder MAE %.3f m, at the end %.3f m\n", kind.c_str(), s,
                  e.pf.mae_m * 1e3, e.pf.max_m * 1e3, e.encoder.mae_m, e.encoder.end_m);
      EXPECT_LT(e.pf.mae_m, kind == "gp" ? 0.006 : 0.003) << kind << " seed " << s;
      EXPECT_LT(e.pf.max_m, 0.3) << kind << " seed " << s;  // never lost for long
      sum += e.pf.mae_m;
      sum2 += e.pf.mae_m * e.pf.mae_m;
      enc_end += std::abs(e.encoder.end_m);
      enc_mae += e.encoder.mae_m;
      plot::BoxGroup g{std::to_string(s), {}};
      for (size_t i = 0; i < a.size(); i += 3) g.values.push_back(a[i] * 1e3);  // 10 per second
      boxes.push_back(std::move(g));
    }
    const double mean = sum / n, sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
    mean_of[kind] = mean;
    std::printf("%s model, %d seeds: MAE mean %.2f mm, std over seeds %.2f mm; encoder MAE %.3f m, |error| at 49.4 m %.3f m\n",
                kind.c_str(), n, mean * 1e3, sd * 1e3, enc_mae / n, enc_end / n);
    EXPECT_GT(enc_end / n, 0.5);  // the encoder drifts (thesis: 0.82 m after 50 m)
    plot::ChartSpec spec;
    spec.title = "pflocalise |error| per run, field-600-50m-rfid, " + kind + " model (mean MAE " +
                 io::format_fixed(mean * 1e3, 2) + " mm)";
    spec.x_label = "test run (pipesim --seed)";
    spec.y_label = "|chainage error| (mm)";
    spec.y_min = 0;
    spec.ref_lines = {{2.0, "2 mm", 7}};
    plot::write_box_plot(results_dir() + "/accuracy_boxplot_" + kind + ".png", spec, boxes);
  }
  EXPECT_LE(mean_of["oracle"], 0.002);
  EXPECT_LE(mean_of["gp"], 0.004);
  // The target (20 runs, the GP trained on 5 others): MAE <= 2 mm.
  if (n >= 20 && train_runs() >= 5) EXPECT_LE(mean_of["gp"], 0.002);
}

// What the tool does by default (rfid::localise_deployment: the encoder's speed as the motion,
// then the encoder smoother) against the filter alone as above (commanded speed, no smoother):
// MAE and the local wander of the error over 0.25 m and 1 m, GP model.
TEST(PflocaliseE2E, FieldRunSmoothedWithTheEncoder) {
  const Variant v = field();
  const int n = seeds();
  auto model = model_of(v, "gp");
  ASSERT_TRUE(model);
  double raw_mae = 0, mae = 0, raw_w25 = 0, w25 = 0, raw_w1 = 0, w1 = 0;
  for (int s = 1; s <= n; ++s) {
    const std::string dir = run_of(v, s);
    ASSERT_FALSE(dir.empty());
    const auto d = deploy::Deployment::open(dir);
    const auto meta = d.meta();
    rfid::PfOptions opt;
    const auto raw = rfid::localise(*model, d.reads(), d.cmd(), meta.start_chainage_m, meta.direction, opt);
    const auto run = rfid::localise_deployment(*model, d, opt);
    ASSERT_TRUE(run.smooth.applied) << run.smooth.reason;
    EXPECT_EQ(run.pf.stats.motion, "encoder");
    ASSERT_EQ(run.pf.poses.size(), run.raw.size());
    const std::string truth = dir + "/truth/pose.csv";
    const auto er = rfid::pose_error(raw.poses, truth), es = rfid::pose_error(run.pf.poses, truth);
    const double r25 = wander_m(raw.poses, truth, 0.25), s25 = wander_m(run.pf.poses, truth, 0.25);
    const double r1 = wander_m(raw.poses, truth, 1.0), s1 = wander_m(run.pf.poses, truth, 1.0);
    std::printf("seed %2d: filter alone MAE %.2f mm (max %.1f), wander 0.25 m %.2f, 1 m %.2f mm; smoothed MAE %.2f mm "
                "(max %.1f), wander %.2f, %.2f mm; encoder scale %.4f\n",
                s, er.mae_m * 1e3, er.max_m * 1e3, r25 * 1e3, r1 * 1e3, es.mae_m * 1e3, es.max_m * 1e3, s25 * 1e3,
                s1 * 1e3, run.smooth.scale_end);
    EXPECT_LT(es.max_m, 0.05) << "seed " << s;
    raw_mae += er.mae_m / n;
    mae += es.mae_m / n;
    raw_w25 += r25 / n;
    w25 += s25 / n;
    raw_w1 += r1 / n;
    w1 += s1 / n;
  }
  std::printf("%d seeds, GP on %d runs: MAE %.2f -> %.2f mm, wander 0.25 m %.2f -> %.2f mm, 1 m %.2f -> %.2f mm\n", n,
              train_runs(), raw_mae * 1e3, mae * 1e3, raw_w25 * 1e3, w25 * 1e3, raw_w1 * 1e3, w1 * 1e3);
  // Measured: 3 seeds, GP on 1 run (CI): MAE 2.37 -> 1.14 mm, wander 4.06 -> 0.46 and 4.04 -> 1.38 mm;
  // 20 seeds, GP on 5 runs: 1.55 -> 0.83 mm, 2.44 -> 0.37 and 2.51 -> 1.02 mm.
  EXPECT_LT(mae, 0.8 * raw_mae);
  EXPECT_LT(w25, 0.4 * raw_w25);
  EXPECT_LT(w1, 0.7 * raw_w1);
  EXPECT_LT(mae, 0.003);
}

// The tool end to end on one run: same accuracy through the command line, encoder file beside.
TEST(PflocaliseE2E, ToolOnTheFieldRun) {
  const Variant v = field();
  const std::string dir = run_of(v, 1), training = training_run_of(v, 101);
  ASSERT_FALSE(dir.empty());
  ASSERT_FALSE(training.empty());
  test::TempDir tmp;
  auto r = test::run_tool("pflocalise", "'" + dir + "' '" + training + "/derived/gp.json' '" + tmp.file("poses/pf.csv") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto pf = deploy::read_poses_csv(tmp.file("poses/pf.csv"));
  const auto enc = deploy::read_poses_csv(tmp.file("poses/encoder.csv"));
  const auto e = rfid::pose_error(pf.samples, dir + "/truth/pose.csv");
  const auto ee = rfid::pose_error(enc.samples, dir + "/truth/pose.csv");
  std::printf("pflocalise seed 1: MAE %.2f mm; encoder MAE %.3f m\n", e.mae_m * 1e3, ee.mae_m);
  EXPECT_LT(e.mae_m, 0.006);
  EXPECT_GT(ee.mae_m, 0.1);
  // The reported std is of the right size (a few mm), not zero and not metres.
  double mean_std = 0;
  for (const auto& p : pf.samples) mean_std += p.std_m;
  mean_std /= double(pf.samples.size());
  EXPECT_GT(mean_std, 0.0005);
  EXPECT_LT(mean_std, 0.02);
}

// Ablations as the thesis reported them (ratios of mean MAE); CI runs the cheap rows.
TEST(PflocaliseE2E, Ablations) {
  const int n = seeds();
  struct Row {
    std::string name;
    Variant v;
    std::function<void(rfid::PfOptions&)> set;
  };
  std::vector<Row> rows = {
      {"twin antenna, RSSI+phase, 300 particles (default)", field(), [](rfid::PfOptions&) {}},
      {"twin antenna, RSSI only", field(), [](rfid::PfOptions& o) { o.no_phase = true; }},
      {"single antenna, RSSI+phase", field("1.0", true), [](rfid::PfOptions&) {}},
      {"single antenna, RSSI only", field("1.0", true), [](rfid::PfOptions& o) { o.no_phase = true; }},
      {"100 particles", field(), [](rfid::PfOptions& o) { o.particles = 100; }},
      {"1000 particles", field(), [](rfid::PfOptions& o) { o.particles = 1000; }},
      {"no stretch state (stretch-std 0)", field(), [](rfid::PfOptions& o) { o.stretch_std = 0; }},
      {"constant-velocity motion (no cmd.csv)", field(), [](rfid::PfOptions& o) { o.motion = "cv"; }},
  };
  if (full_ablation()) {
    rows.push_back({"3000 particles", field(), [](rfid::PfOptions& o) { o.particles = 3000; }});
    rows.push_back({"tags 0.5 m apart", field("0.5"), [](rfid::PfOptions&) {}});
    rows.push_back({"tags 2 m apart", field("2.0"), [](rfid::PfOptions&) {}});
  }
  std::ofstream md(results_dir() + "/ablation.md");
  md << "model: " << ablation_model() << (ablation_model() == "gp" ? " trained on " + std::to_string(train_runs()) + " runs" : "") << "\n\n| configuration | seeds | MAE mean (mm) | MAE std over seeds (mm) | worst max error (mm) |\n| --- | --- | --- | --- | --- |\n";
  std::map<std::string, double> mean_of;
  for (const Row& row : rows) {
    auto model = model_of(row.v, ablation_model());
    ASSERT_TRUE(model) << row.name;
    rfid::PfOptions opt;
    row.set(opt);
    double sum = 0, sum2 = 0, worst = 0;
    for (int s = 1; s <= n; ++s) {
      const std::string dir = run_of(row.v, s);
      ASSERT_FALSE(dir.empty());
      const RunError e = localise_run(*model, dir, opt);
      sum += e.pf.mae_m;
      sum2 += e.pf.mae_m * e.pf.mae_m;
      worst = std::max(worst, e.pf.max_m);
    }
    const double mean = sum / n, sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
    mean_of[row.name] = mean;
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %d | %.2f | %.2f | %.1f |\n", row.name.c_str(), n, mean * 1e3, sd * 1e3,
                  worst * 1e3);
    md << line;
    std::printf("%s", line);
    std::fflush(stdout);
  }
  const double base = mean_of["twin antenna, RSSI+phase, 300 particles (default)"];
  std::printf("ratios: RSSI-only / RSSI+phase %.1fx; single / twin antenna %.1fx\n",
              mean_of["twin antenna, RSSI only"] / base, mean_of["single antenna, RSSI+phase"] / base);
  // The directions the thesis found (its factors were ~10x and ~20x).
  EXPECT_GT(mean_of["twin antenna, RSSI only"], 2 * base);
  EXPECT_GT(mean_of["single antenna, RSSI+phase"], 1.2 * base);
  EXPECT_LT(base, ablation_model() == "gp" ? 0.006 : 0.003);
}

// issue 8's short runs (docs/rfid-localisation.md#short-runs): 1.3 m of pipe-600 at 0.2 m/s
// without idle time, RFID only, as AlignE2E.PrePostWithPfPoses: the pre scan (seed 1, from
// 1.5 m) and the post scan (seed 2, from 1.55 m: it runs 5 cm past the training runs), GP on two
// pre runs (seeds 21, 22, from 1.5 m), 3000 particles. The start/stop ramps are 20 % of such a
// run: the filter with the commanded speed alone is centimetres off; the default (encoder
// motion, the coverage rule, the smoother) is a few millimetres and locally consistent.
TEST(PflocaliseE2E, ShortCutsOfPipe600) {
  std::string text = test::read_file(test::source_dir() + "/samples/scenes/pipe-600-pre.yml");
  const std::string old = "robot:\n  start_chainage_m: 0.3\n  speed_mps: 0.2\n  travel_m: 9.4\n";
  ASSERT_NE(text.find(old), std::string::npos) << "samples/scenes/pipe-600-pre.yml's robot section changed";
  auto cut = [&](const std::string& start, bool post) {
    std::string s = text;
    s.replace(s.find(old), old.size(),
              "robot:\n  start_chainage_m: " + start + "\n  speed_mps: 0.2\n  travel_m: 1.3\n  idle_start_s: 0\n  idle_end_s: 0\n");
    if (post) s.replace(s.find("stage: \"pre\""), 12, "stage: \"post\"");
    return s;
  };
  std::string runs;
  for (int seed : {21, 22}) {
    const std::string d = test::cached_simulation("pf-cut-train", cut("1.5", false), "--no-frames --seed " + std::to_string(seed));
    ASSERT_FALSE(d.empty());
    runs += " '" + d + "'";
  }
  test::TempDir tmp;
  auto g = test::run_tool("gptrain", "-q" + runs + " '" + tmp.file("model.json") + "'");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const auto model = rfid::load_signal_model(tmp.file("model.json"));
  for (const auto& [start, seed, post] : {std::make_tuple("1.5", 1, false), std::make_tuple("1.55", 2, true)}) {
    const std::string dir =
        test::cached_simulation(post ? "pf-cut-post" : "pf-cut-pre", cut(start, post), "--no-frames --seed " + std::to_string(seed));
    ASSERT_FALSE(dir.empty());
    const auto d = deploy::Deployment::open(dir);
    rfid::PfOptions opt;
    opt.particles = 3000;
    const auto run = rfid::localise_deployment(*model, d, opt);
    rfid::PfOptions old_opt = opt;
    old_opt.motion = "cmd";
    old_opt.smooth.method = "off";
    const auto before = rfid::localise_deployment(*model, d, old_opt);
    const std::string truth = dir + "/truth/pose.csv";
    const auto e = rfid::pose_error(run.pf.poses, truth), eb = rfid::pose_error(before.pf.poses, truth);
    const double w = wander_m(run.pf.poses, truth, 0.25), wb = wander_m(before.pf.poses, truth, 0.25);
    std::printf("%s seed %d: cmd motion, no smoother MAE %.1f mm (max %.1f), wander 0.25 m %.1f mm; default MAE %.2f mm "
                "(max %.1f), wander %.2f mm\n",
                post ? "post" : "pre", seed, eb.mae_m * 1e3, eb.max_m * 1e3, wb * 1e3, e.mae_m * 1e3, e.max_m * 1e3, w * 1e3);
    // Measured (MAE, max, wander): pre 5.6 / 72 / 8.1 mm -> 3.8 / 5.9 / 0.8 mm, post 11.8 / 86 /
    // 10.8 -> 1.7 / 4.8 / 1.1 mm; with cmd motion and no coverage rule 24.4 and 13.6 mm MAE.
    EXPECT_LT(e.mae_m, 0.008);
    EXPECT_LT(e.max_m, 0.015);
    EXPECT_LT(w, 0.003);
    EXPECT_LT(e.mae_m, 0.8 * eb.mae_m);
    EXPECT_LT(e.max_m, 0.3 * eb.max_m);
    EXPECT_LT(w, 0.3 * wb);
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
