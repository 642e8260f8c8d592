#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <functional>
#include <random>

#include "pipescan/core/error.hpp"
#include "pipescan/rfid/gp.hpp"
#include "pipescan/rfid/gp_model.hpp"
#include "pipescan/rfid/gp_phase.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::rfid;

namespace {
// A smooth "RSSI" curve with ~5 cm structure plus Gaussian noise, reads at random chainages.
GpData synthetic(int n, double noise, unsigned seed, double lo = 10, double hi = 14) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(lo, hi);
  std::normal_distribution<double> un(0, noise);
  GpData d;
  for (int i = 0; i < n; ++i) {
    const double x = ux(rng);
    d.x.push_back(x);
    d.y.push_back(-65 + 6 * std::sin(x / 0.08) + 3 * std::cos(x / 0.31) + un(rng));
    d.count.push_back(1);
  }
  return d;
}
double truth(double x) { return -65 + 6 * std::sin(x / 0.08) + 3 * std::cos(x / 0.31); }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "<no DataError>";
}
}  // namespace

TEST(Gp, LogMarginalLikelihoodMatchesDenseFormula) {
  GpData d = synthetic(60, 1.0, 1);
  d.count[3] = 4;  // one averaged point: noise sigma_n^2 / 4
  for (double length : {0.07, 0.004, 5.0}) {
  const GpHyper h{5.0, length, 1.3};
  const double mean = -64;
  const int n = static_cast<int>(d.size());
  Eigen::MatrixXd K(n, n);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    y[i] = d.y[i] - mean;
    for (int j = 0; j < n; ++j)
      K(i, j) = 25.0 * std::exp(-0.5 * (d.x[i] - d.x[j]) * (d.x[i] - d.x[j]) / (length * length)) +
                (i == j ? 1.69 / d.count[i] : 0.0);
  }
  const double ref = -0.5 * y.dot(K.inverse() * y) - 0.5 * std::log(K.determinant()) - 0.5 * n * std::log(2 * M_PI);
  EXPECT_NEAR(gp_log_marginal_likelihood(d, mean, h), ref, 1e-8 * std::abs(ref)) << "length " << length;
  const Gp gp(d, mean, h);
  EXPECT_NEAR(gp.log_marginal_likelihood(), ref, 1e-8 * std::abs(ref));
  }
}

TEST(Gp, AnalyticGradientMatchesFiniteDifferences) {
  for (double length : {0.09, 0.01, 3.0}) {  // medium, narrow envelope, everything coupled
    GpData d = synthetic(80, 1.0, 2);
    d.count[5] = 3;
    const GpHyper h{4.0, length, 0.8};
    Eigen::Vector3d g;
    gp_log_marginal_likelihood(d, -65, h, &g);
    const double e = 1e-6;
    for (int k = 0; k < 3; ++k) {
      double lp[3] = {std::log(h.sigma_f), std::log(h.length_m), std::log(h.sigma_n)};
      double lm[3] = {lp[0], lp[1], lp[2]};
      lp[k] += e;
      lm[k] -= e;
      const double fp = gp_log_marginal_likelihood(d, -65, {std::exp(lp[0]), std::exp(lp[1]), std::exp(lp[2])});
      const double fm = gp_log_marginal_likelihood(d, -65, {std::exp(lm[0]), std::exp(lm[1]), std::exp(lm[2])});
      EXPECT_NEAR(g[k], (fp - fm) / (2 * e), 1e-5 * std::max(1.0, std::abs(g[k])))
          << "parameter " << k << " length " << length;
    }
  }
  // Two target vectors on one factorisation: the sum of the two LMLs and gradients.
  GpData a = synthetic(50, 1.0, 9), b = a;
  for (double& v : b.y) v = -v;
  const GpHyper h{3.0, 0.05, 0.9};
  Eigen::Vector3d ga, gb, gm;
  const double la = gp_log_marginal_likelihood(a, -60, h, &ga), lb = gp_log_marginal_likelihood(b, 60, h, &gb);
  const double lm = gp_log_marginal_likelihood_multi(a, {&a.y, &b.y}, {-60, 60}, h, &gm);
  EXPECT_NEAR(lm, la + lb, 1e-9 * std::abs(lm));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(gm[k], ga[k] + gb[k], 1e-8 * std::max(1.0, std::abs(gm[k])));
}

TEST(Gp, FitFindsTheMaximumAndPredictsTheCurve) {
  const GpData d = synthetic(300, 1.0, 3);
  double mean = 0;
  for (double v : d.y) mean += v / static_cast<double>(d.size());
  const GpFitResult fit = gp_fit_hyper(d, mean, GpFitOptions{});
  // The noise is recovered; the optimum is a maximum (small steps only lose).
  EXPECT_NEAR(fit.hyper.sigma_n, 1.0, 0.12);
  EXPECT_GT(fit.hyper.length_m, 0.02);
  EXPECT_LT(fit.hyper.length_m, 0.2);
  for (int k = 0; k < 3; ++k)
    for (double s : {-0.02, 0.02}) {
      GpHyper h = fit.hyper;
      (k == 0 ? h.sigma_f : k == 1 ? h.length_m : h.sigma_n) *= std::exp(s);
      EXPECT_LT(gp_log_marginal_likelihood(d, mean, h), fit.lml);
    }
  const Gp gp(d, mean, fit.hyper);
  EXPECT_NEAR(gp.log_marginal_likelihood(), fit.lml, 1e-9 * std::abs(fit.lml));
  double se = 0;
  int n = 0;
  for (double x = 10.2; x < 13.8; x += 0.01, ++n) {
    double m, v;
    gp.predict(x, m, v);
    se += (m - truth(x)) * (m - truth(x));
  }
  EXPECT_LT(std::sqrt(se / n), 0.6);  // well under the 1 dB read noise
}

TEST(Gp, LocalPredictionEqualsDense) {
  const GpData d = synthetic(200, 1.0, 4);
  const Gp gp(d, -65, {5.0, 0.06, 1.0});
  for (double x = 9.5; x < 14.5; x += 0.0137) {
    double m1, v1, m2, v2;
    gp.predict(x, m1, v1);
    gp.predict_local(x, m2, v2);
    EXPECT_NEAR(m1, m2, 1e-9);
    EXPECT_NEAR(v1, v2, 1e-9);
  }
}

TEST(Gp, AveragedPointEqualsItsReads) {
  // c reads at one chainage, or their mean with count c: the same posterior.
  GpData a, b;
  for (int i = 0; i < 5; ++i) {
    a.x.push_back(1.0 + 0.1 * i);
    a.y.push_back(std::sin(i));
    a.count.push_back(1);
  }
  b = a;
  a.x.push_back(1.23);
  a.y.push_back(0.7);
  a.count.push_back(1);
  a.x.push_back(1.23);
  a.y.push_back(1.1);
  a.count.push_back(1);
  b.x.push_back(1.23);
  b.y.push_back(0.9);
  b.count.push_back(2);
  const GpHyper h{1.0, 0.1, 0.3};
  const Gp ga(a, 0, h), gb(b, 0, h);
  for (double x : {0.9, 1.2, 1.25, 1.6}) {
    double m1, v1, m2, v2;
    ga.predict(x, m1, v1);
    gb.predict(x, m2, v2);
    EXPECT_NEAR(m1, m2, 1e-12);
    EXPECT_NEAR(v1, v2, 1e-12);
  }
}

namespace {
ChannelFit synthetic_fit(const std::string& epc, int antenna, unsigned seed) {
  ChannelFit f;
  f.epc = epc;
  f.antenna = antenna;
  f.tag_chainage_m = 12.0;
  f.data = synthetic(150, 1.0, seed);
  f.mean_dbm = -65;
  f.hyper = {5.0, 0.07, 1.0};
  f.lo_m = *std::min_element(f.data.x.begin(), f.data.x.end());
  f.hi_m = *std::max_element(f.data.x.begin(), f.data.x.end());
  f.n_reads = 150;
  return f;
}
}  // namespace

TEST(GpModel, TablesMatchTheGpAndSaveLoadRoundTrips) {
  test::TempDir dir;
  std::vector<ChannelFit> fits = {synthetic_fit("E2001", 1, 5), synthetic_fit("E2001", 2, 6)};
  fits[1].tag_chainage_m = std::nan("");
  const GpModel m = GpModel::from_fits(fits, 0.0025, nlohmann::json::object());
  EXPECT_EQ(m.channel_count(), 2);
  EXPECT_EQ(m.channel("E2001", 2), 1);
  EXPECT_EQ(m.channel("E2001", 3), -1);
  EXPECT_EQ(m.channel("FFFF", 1), -1);
  EXPECT_TRUE(std::isnan(m.tag_chainage_m(1)));
  const Gp gp(fits[0].data, fits[0].mean_dbm, fits[0].hyper);
  double worst = 0;
  for (double x = fits[0].lo_m; x <= fits[0].hi_m; x += 0.00137) {
    const SignalPrediction p = m.predict(0, x, 915250);
    ASSERT_TRUE(p.in_support);
    double mu, v;
    gp.predict(x, mu, v);
    worst = std::max(worst, std::abs(p.rssi_mean_dbm - mu));
    EXPECT_NEAR(p.rssi_var_db2, v + 1.0, 0.02 * (v + 1.0));
    EXPECT_FALSE(p.has_phase);
  }
  EXPECT_LT(worst, 0.02);  // dB: linear interpolation on the 2.5 mm grid
  EXPECT_FALSE(m.predict(0, fits[0].lo_m - 0.01, 915250).in_support);
  EXPECT_FALSE(m.predict(0, fits[0].hi_m + 0.01, 915250).in_support);

  const std::string p = dir.file("model.json");
  m.save(p);
  const GpModel back = GpModel::load(p);
  ASSERT_EQ(back.channel_count(), 2);
  for (double x = fits[0].lo_m; x <= fits[0].hi_m; x += 0.0173) {
    EXPECT_EQ(back.predict(0, x, 915250).rssi_mean_dbm, m.predict(0, x, 915250).rssi_mean_dbm);
    EXPECT_EQ(back.predict(1, x, 0).rssi_var_db2, m.predict(1, x, 0).rssi_var_db2);
  }
  EXPECT_TRUE(std::isnan(back.tag_chainage_m(1)));
  // Same bytes when written again.
  const std::string p2 = dir.file("model2.json");
  back.save(p2);
  EXPECT_EQ(test::read_file(p), test::read_file(p2));
}

TEST(GpModel, RejectsOtherFormatsAndVersions) {
  test::TempDir dir;
  const GpModel m = GpModel::from_fits({synthetic_fit("E2001", 1, 7)}, 0.0025, nlohmann::json::object());
  nlohmann::json j = m.to_json();
  const std::string p = dir.file("m.json");
  j["version"] = 2;
  test::write_file(p, j.dump());
  EXPECT_EQ(error_of([&] { GpModel::load(p); }),
            p + ": pipescan-rfid-gp-model version 1 (this build reads only that), got version 2: retrain with this "
                "gptrain");
  j["version"] = 1;
  j["format"] = "something-else";
  test::write_file(p, j.dump());
  EXPECT_EQ(error_of([&] { GpModel::load(p); }), p + ": format 'pipescan-rfid-gp-model', got 'something-else'");
  j["format"] = "pipescan-rfid-gp-model";
  j["channels"][0]["rssi"]["count"].erase(0);
  test::write_file(p, j.dump());
  EXPECT_EQ(error_of([&] { GpModel::load(p); }),
            p + ": channels[0].rssi: x_m, y_dbm and count must have the same length");
  j = m.to_json();
  j["channels"][0]["rssi"].erase("length_m");
  test::write_file(p, j.dump());
  EXPECT_EQ(error_of([&] { GpModel::load(p); }),
            p + ": channels[0].rssi: missing key 'length_m' (a pipescan-rfid-gp-model file)");
  test::write_file(p, "{not json");
  EXPECT_EQ(error_of([&] { GpModel::load(p); }),
            p + ": a JSON object (a pipescan-rfid-gp-model file written by gptrain)");
}

TEST(GpPhase, RecoversTheDemodulationAndPredictsHeldOutReads) {
  // Reads every ~2.5 cm on both sides of a tag, carriers hopping over 50 channels, phase built
  // from the model the map assumes plus a slow residual and 0.1 rad noise.
  const double kappa = 1.45, x0 = 20.3, a = 0.09, b = 0.06, f0 = 915000, c = 299792458.0;
  const double k0 = 2 * M_PI * f0 * 1e3 / c;
  auto truth_phase = [&](double x, double f) {
    const double d = std::abs(x - x0), df = (f - f0) * 1e-3;
    return kappa * k0 * d + df * (a + b * d) + 0.8 * std::sin(x / 0.4) + 1.0;
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(16, 23);
  std::uniform_int_distribution<int> uch(0, 49);
  std::normal_distribution<double> un(0, 0.1);
  std::vector<double> x, ph, fr, xt, pt, ft;
  for (int i = 0; i < 700; ++i) {
    const double xi = ux(rng), fi = 902750 + 500.0 * uch(rng);
    const double p = std::fmod(truth_phase(xi, fi) + un(rng) + 100 * M_PI, 2 * M_PI);
    (i % 5 == 4 ? xt : x).push_back(xi);
    (i % 5 == 4 ? pt : ph).push_back(p);
    (i % 5 == 4 ? ft : fr).push_back(fi);
  }
  const std::vector<char> keep(x.size(), 1);
  const PhaseFit pf = fit_phase(x, ph, fr, keep, 20.5, 400, GpFitOptions{});
  ASSERT_TRUE(pf.ok);
  EXPECT_GT(pf.pair_coherence, 0.95);
  EXPECT_LT(pf.circ_rms_rad, 0.15);
  // Held-out reads through the model's tables.
  ChannelFit f;
  f.epc = "E2";
  f.antenna = 1;
  f.data = synthetic(50, 1.0, 12, 16, 23);
  f.mean_dbm = -65;
  f.hyper = {5.0, 0.1, 1.0};
  f.lo_m = 16;
  f.hi_m = 23;
  f.phase = pf;
  const GpModel m = GpModel::from_fits({f}, 0.0025, nlohmann::json::object());
  double se = 0;
  int n = 0;
  for (size_t i = 0; i < xt.size(); ++i) {
    const SignalPrediction p = m.predict(0, xt[i], ft[i]);
    if (!p.has_phase) continue;
    const double e = std::remainder(pt[i] - p.phase_mean_rad, 2 * M_PI);
    se += e * e;
    ++n;
  }
  EXPECT_GT(n, static_cast<int>(xt.size()) * 9 / 10);
  EXPECT_LT(std::sqrt(se / n), 0.2);
  EXPECT_FALSE(m.predict(0, 20.0, 0).has_phase);  // no carrier, no phase
  // Round trip through the file keeps the phase prediction.
  test::TempDir dir;
  m.save(dir.file("m.json"));
  const GpModel back = GpModel::load(dir.file("m.json"));
  EXPECT_EQ(back.predict(0, 19.1234, 910250).phase_mean_rad, m.predict(0, 19.1234, 910250).phase_mean_rad);
}

// A lab model moved onto other tag positions (rfidslam's hand-over, pflocalise --tag-map): every
// chainage of a listed channel moves by (listed - trained tag chainage), so RSSI and phase are
// predicted at x + d as they were at x; unlisted EPCs and channels without a tag are dropped.
TEST(GpModel, MovedOntoTagsShiftsEveryChainageAndDropsTheUnlisted) {
  const double kappa = 1.45, x0 = 12.1, f0 = 915000, c = 299792458.0, k0 = 2 * M_PI * f0 * 1e3 / c;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(10, 14);
  std::uniform_int_distribution<int> uch(0, 49);
  std::vector<double> x, ph, fr;
  for (int i = 0; i < 400; ++i) {
    const double xi = ux(rng), fi = 902750 + 500.0 * uch(rng);
    x.push_back(xi);
    ph.push_back(std::fmod(kappa * k0 * std::abs(xi - x0) + 0.5 * std::sin(xi / 0.3) + 100 * M_PI, 2 * M_PI));
    fr.push_back(fi);
  }
  std::vector<ChannelFit> fits = {synthetic_fit("e2001", 1, 5), synthetic_fit("E2001", 2, 6), synthetic_fit("E3001", 1, 7)};
  fits[0].phase = fit_phase(x, ph, fr, std::vector<char>(x.size(), 1), 12.0, 400, GpFitOptions{});
  ASSERT_TRUE(fits[0].phase.ok);
  fits[1].tag_chainage_m = std::nan("");
  const GpModel m = GpModel::from_fits(fits, 0.0025, nlohmann::json{{"trained_on", "lab"}});
  const double d = 3.5;
  const GpModel moved = m.moved_onto_tags({{"E2001", 12.0 + d}, {"E9999", 1.0}}, "tags.csv");
  ASSERT_EQ(moved.channel_count(), 1);
  EXPECT_EQ(moved.channel_epc(0), "e2001");
  EXPECT_DOUBLE_EQ(moved.tag_chainage_m(0), 12.0 + d);
  EXPECT_NEAR(moved.support_m(0).first, m.support_m(0).first + d, 1e-12);
  EXPECT_NEAR(moved.support_m(0).second, m.support_m(0).second + d, 1e-12);
  int phased = 0;
  for (double xi = m.support_m(0).first; xi <= m.support_m(0).second; xi += 0.0371) {
    const SignalPrediction a = m.predict(0, xi, 915750), b = moved.predict(0, xi + d, 915750);
    ASSERT_EQ(a.in_support, b.in_support);
    EXPECT_NEAR(a.rssi_mean_dbm, b.rssi_mean_dbm, 0.02);  // table grid offset only
    ASSERT_EQ(a.has_phase, b.has_phase);
    if (!a.has_phase) continue;
    ++phased;
    EXPECT_NEAR(std::remainder(a.phase_mean_rad - b.phase_mean_rad, 2 * M_PI), 0.0, 0.02);
  }
  EXPECT_GT(phased, 50);
  const nlohmann::json j = moved.to_json();
  EXPECT_EQ(j["provenance"]["trained_on"], "lab");
  EXPECT_EQ(j["provenance"]["moved_onto_tags"], "tags.csv");
  EXPECT_EQ(m.moved_onto_tags({{"E7777", 1.0}}, "none").channel_count(), 0);
}

}}  // namespace PIPESCAN_TEST_UNIT
