// The RFID model must have the statistics the thesis measured (chapter 3): per-antenna and
// per-tag patterns, run-to-run repeatability, ripple, read range and rate, phase behaviour.
// Each statistic is printed so docs/rfid-model.md can quote what was measured.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "pipescan/core/error.hpp"
#include "pipescan/sim/rfid_sim.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::sim;

namespace {

constexpr double kMidBandKhz = 915250;
constexpr double kTwoPi = 6.283185307179586;

std::string epc_of(int i) {
  char b[32];
  std::snprintf(b, sizeof b, "E28011700000%012d", i);
  return b;
}

std::vector<double> offsets(double span_m = 3.0, double step_m = 0.01) {
  std::vector<double> d;
  for (int i = -int(std::lround(span_m / step_m)); i <= int(std::lround(span_m / step_m)); ++i) d.push_back(i * step_m);
  return d;
}

// Noise-free RSSI of one tag against the antenna's offset from it.
std::vector<double> pattern(const RfidModel& m, const RfidModel::Tag& tag, double tag_chainage, int antenna,
                            int facing = 1, double freq_khz = kMidBandKhz, double span_m = 3.0) {
  std::vector<double> out;
  for (double d : offsets(span_m)) out.push_back(m.sample(tag, antenna, tag_chainage + d, facing, freq_khz).rssi_dbm);
  return out;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) { ma += a[i]; mb += b[i]; }
  ma /= a.size();
  mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// Correlation of two patterns as a reader sees them: only where at least one is readable,
// values below the readable floor clipped to it (a reader reports nothing deeper).
double observed_corr(const std::vector<double>& a, const std::vector<double>& b, double floor) {
  std::vector<double> x, y;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i] > floor || b[i] > floor) {
      x.push_back(std::max(a[i], floor));
      y.push_back(std::max(b[i], floor));
    }
  return x.size() > 20 ? pearson(x, y) : 0.0;
}

// Per-point differences where both are readable.
std::vector<double> observed_diff(const std::vector<double>& a, const std::vector<double>& b, double floor) {
  std::vector<double> d;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i] > floor && b[i] > floor) d.push_back(a[i] - b[i]);
  return d;
}

double stddev(const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v) m += x;
  m /= v.size();
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / v.size());
}

// Local maxima that stand at least `prominence_db` above the lowest point on each side
// before the curve rises above them again.
int prominent_peaks(const std::vector<double>& v, double prominence_db) {
  int n = 0;
  for (size_t i = 1; i + 1 < v.size(); ++i) {
    if (!(v[i] > v[i - 1] && v[i] >= v[i + 1])) continue;
    double lo_left = v[i], lo_right = v[i];
    bool left_ok = false, right_ok = false;
    for (size_t j = i; j-- > 0;) {
      if (v[j] > v[i]) break;
      lo_left = std::min(lo_left, v[j]);
    }
    for (size_t j = i + 1; j < v.size(); ++j) {
      if (v[j] > v[i]) break;
      lo_right = std::min(lo_right, v[j]);
    }
    left_ok = v[i] - lo_left >= prominence_db;
    right_ok = v[i] - lo_right >= prominence_db;
    n += left_ok && right_ok;
  }
  return n;
}

double circ_diff(double a, double b) {
  double d = std::fmod(a - b, kTwoPi);
  if (d > kTwoPi / 2) d -= kTwoPi;
  if (d < -kTwoPi / 2) d += kTwoPi;
  return d;
}

struct TagSet {
  std::vector<TagTruth> truth;
  std::vector<std::shared_ptr<const RfidModel::Tag>> prepared;
};
TagSet make_tags(const RfidModel& m, int n, uint64_t run_seed, double spacing_m = 1.0) {
  TagSet s;
  for (int i = 0; i < n; ++i) {
    s.truth.push_back({epc_of(i + 1), 10.0 + spacing_m * i, 90, true});
    s.prepared.push_back(m.prepare(s.truth.back(), run_seed));
  }
  return s;
}

RfidRun constant_speed(double c0_m, double speed_mps, double t1_s, uint64_t seed, int facing = 1) {
  RfidRun r;
  r.t0_s = 0;
  r.t1_s = t1_s;
  r.chainage_m = [c0_m, speed_mps](double t) { return c0_m + speed_mps * t; };
  r.facing = facing;
  r.run_seed = seed;
  return r;
}

}  // namespace

TEST(SimRfid, ModeSetOfA600mmPipe) {
  RfidConfig cfg;
  RfidModel m(cfg);
  // 600 mm at 915 MHz (lined, metal radius 312 mm): TE11 TM01 TE21 TE01 TM11 TE31 TM21 TE41 TE12 TM02,
  // 17 counting both polarisations.
  EXPECT_EQ(m.propagating_modes(kMidBandKhz), 17);
  cfg.pipe_radius_mm = 150;  // lined: metal radius 162 mm puts TE21's cutoff at 900 MHz
  EXPECT_EQ(RfidModel(cfg).propagating_modes(kMidBandKhz), 5);
  cfg.lining_thickness_mm = 0;  // bare 300 mm pipe: TE11 x2, TM01
  EXPECT_EQ(RfidModel(cfg).propagating_modes(kMidBandKhz), 3);
  EXPECT_EQ(default_channels_khz().size(), 50u);
  EXPECT_DOUBLE_EQ(default_channels_khz().front(), 902750);
  EXPECT_DOUBLE_EQ(default_channels_khz().back(), 927250);
}

TEST(SimRfid, InterAntennaCorrelationAboutHalf) {
  RfidConfig cfg;
  RfidModel m(cfg);
  const double floor = readable_floor_dbm(cfg);
  TagSet tags = make_tags(m, 20, 0);
  double sum = 0, sum_hop = 0;
  for (size_t i = 0; i < tags.truth.size(); ++i) {
    sum += observed_corr(pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 0),
                         pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 1), floor);
    // The same averaged over the hop set (what a frequency-blind model would learn).
    std::vector<double> a(offsets().size(), 0), b(a.size(), 0);
    const auto& ch = m.channels_khz();
    int nch = 0;
    for (size_t c = 0; c < ch.size(); c += 5, ++nch) {
      auto pa = pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 0, 1, ch[c]);
      auto pb = pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 1, 1, ch[c]);
      for (size_t k = 0; k < a.size(); ++k) { a[k] += pa[k]; b[k] += pb[k]; }
    }
    for (size_t k = 0; k < a.size(); ++k) { a[k] /= nch; b[k] /= nch; }
    sum_hop += observed_corr(a, b, floor);
  }
  double c = sum / tags.truth.size(), c_hop = sum_hop / tags.truth.size();
  std::printf("[rfid] inter-antenna correlation over +-3 m, 20 tags: %.3f (hop-averaged %.3f; thesis 0.53)\n", c,
              c_hop);
  EXPECT_GE(c, 0.35);
  EXPECT_LE(c, 0.65);
  EXPECT_GE(c_hop, 0.35);
  EXPECT_LE(c_hop, 0.65);
}

TEST(SimRfid, RunToRunSpreadAboutTwoDb) {
  RfidConfig cfg;
  RfidModel m(cfg);
  const double floor = readable_floor_dbm(cfg);
  TagSet run_a = make_tags(m, 20, 7), run_b = make_tags(m, 20, 8);
  double sd_sum = 0, corr_sum = 0;
  std::vector<double> all;
  for (size_t i = 0; i < run_a.truth.size(); ++i) {
    for (int ant = 0; ant < 2; ++ant) {
      auto a = pattern(m, *run_a.prepared[i], run_a.truth[i].chainage_m, ant);
      auto b = pattern(m, *run_b.prepared[i], run_b.truth[i].chainage_m, ant);
      auto d = observed_diff(a, b, floor);
      sd_sum += stddev(d);
      corr_sum += observed_corr(a, b, floor);
      for (double x : d) all.push_back(std::abs(x));
    }
  }
  std::sort(all.begin(), all.end());
  double sd = sd_sum / 40, corr = corr_sum / 40, p90 = all[all.size() * 9 / 10];
  double within2 = double(std::lower_bound(all.begin(), all.end(), 2.0) - all.begin()) / all.size();
  std::printf("[rfid] run-to-run: per-point difference std %.2f dB, |diff| p90 %.2f dB, %.0f%% within +-2 dB, "
              "correlation %.3f (thesis: +-2 dB, 0.89)\n", sd, p90, 100 * within2, corr);
  EXPECT_GE(sd, 0.8);
  EXPECT_LE(sd, 2.0);
  EXPECT_GE(corr, 0.8);
  EXPECT_GT(within2, 0.75);  // "the majority within +-2 dB"
  // The spread is the configured one: none at run_to_run_db = 0.
  cfg.run_to_run_db = 0;
  RfidModel m0(cfg);
  TagTruth t{epc_of(1), 10, 90, true};
  auto a = pattern(m0, *m0.prepare(t, 7), 10, 0), b = pattern(m0, *m0.prepare(t, 8), 10, 0);
  EXPECT_EQ(a, b);
}

TEST(SimRfid, PatternRipplesWithManyPeaks) {
  RfidConfig cfg;
  RfidModel m(cfg);
  TagSet tags = make_tags(m, 20, 0);
  int min_peaks = 1000;
  double mean_peaks = 0;
  for (size_t i = 0; i < tags.truth.size(); ++i) {
    int p = prominent_peaks(pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 0), 1.0);
    min_peaks = std::min(min_peaks, p);
    mean_peaks += p / 20.0;
  }
  std::printf("[rfid] ripple: local maxima (>= 1 dB prominence) over +-3 m: mean %.1f, min %d\n", mean_peaks,
              min_peaks);
  EXPECT_GE(min_peaks, 3);
}

TEST(SimRfid, DistinctPatternPerTag) {
  RfidConfig cfg;
  RfidModel m(cfg);
  const double floor = readable_floor_dbm(cfg);
  TagSet tags = make_tags(m, 20, 0);
  std::vector<std::vector<double>> p;
  for (size_t i = 0; i < tags.truth.size(); ++i) p.push_back(pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 0));
  double sum = 0, mx = -1;
  int n = 0;
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = i + 1; j < p.size(); ++j) {
      double c = observed_corr(p[i], p[j], floor);
      sum += c;
      mx = std::max(mx, c);
      ++n;
    }
  double mean = sum / n;
  std::printf("[rfid] same-type tags, patterns aligned on the tag: mean correlation %.3f, max %.3f (thesis 0.64)\n",
              mean, mx);
  EXPECT_LT(mean, 0.85);
  EXPECT_GT(mean, 0.3);  // same type of tag in the same pipe: related, not unrelated
  EXPECT_LT(mx, 0.995);  // similar, never the same

  // Moving the same tags to another pipe (lab -> field) perturbs but keeps their signature.
  RfidConfig field = cfg;
  field.world_seed = 99;
  RfidModel mf(field);
  double lab_field = 0;
  for (size_t i = 0; i < tags.truth.size(); ++i)
    lab_field += observed_corr(p[i], pattern(mf, *mf.prepare(tags.truth[i], 0), tags.truth[i].chainage_m, 0), floor);
  lab_field /= tags.truth.size();
  std::printf("[rfid] same tags in another pipe (site_variation %.2f): correlation %.3f\n", cfg.site_variation,
              lab_field);
  EXPECT_GT(lab_field, mean);
  EXPECT_LT(lab_field, 0.999);
}

TEST(SimRfid, FacingMattersTravelDirectionDoesNot) {
  RfidConfig cfg;
  RfidModel m(cfg);
  const double floor = readable_floor_dbm(cfg);
  TagSet tags = make_tags(m, 20, 0);
  double flip = 0;
  for (size_t i = 0; i < tags.truth.size(); ++i)
    flip += observed_corr(pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 0, +1),
                          pattern(m, *tags.prepared[i], tags.truth[i].chainage_m, 0, -1), floor);
  flip /= tags.truth.size();
  std::printf("[rfid] antenna facing the other way: correlation %.3f (thesis 0.047)\n", flip);
  EXPECT_LT(std::abs(flip), 0.3);

  // Forward at 0.1 m/s and backward at 0.3 m/s over the same tag: binned mean RSSI agrees.
  std::vector<TagTruth> one = {{epc_of(1), 10, 90, true}};
  auto fwd = simulate_reads(cfg, one, constant_speed(7, 0.1, 60, 5));
  RfidRun back;
  back.t0_s = 0;
  back.t1_s = 20;
  back.chainage_m = [](double t) { return 13 - 0.3 * t; };
  back.run_seed = 6;  // another day, too
  auto bwd = simulate_reads(cfg, one, back);
  auto binned = [&](const std::vector<deploy::RfidRead>& reads, const std::function<double(double)>& c) {
    std::map<int, std::pair<double, int>> bins;
    for (const auto& r : reads)
      if (r.antenna == 1) {
        int b = int(std::floor((c(r.t_s) + cfg.antennas[0].offset_m - 10) / 0.1));
        bins[b].first += r.rssi_dbm;
        bins[b].second++;
      }
    return bins;
  };
  auto bf = binned(fwd, [](double t) { return 7 + 0.1 * t; });
  auto bb = binned(bwd, back.chainage_m);
  std::vector<double> x, y;
  for (auto& [k, v] : bf)
    if (bb.count(k) && v.second >= 3 && bb[k].second >= 2) {
      x.push_back(v.first / v.second);
      y.push_back(bb[k].first / bb[k].second);
    }
  ASSERT_GT(x.size(), 20u);
  double c = pearson(x, y);
  std::printf("[rfid] forward 0.1 m/s vs backward 0.3 m/s, 10 cm bins of reads: correlation %.3f over %zu bins "
              "(thesis 0.91)\n", c, x.size());
  EXPECT_GT(c, 0.8);
  EXPECT_GT(fwd.size(), bwd.size() * 2);  // slower: denser data (the rate per second is the same)
}

TEST(SimRfid, ReadRateRangeAndFormat) {
  RfidConfig cfg;
  std::vector<TagTruth> tags;
  for (int i = 0; i <= 30; ++i) tags.push_back({epc_of(i + 1), double(i), i % 2 ? 90.0 : 0.0, true});
  tags.push_back({"DEADBEEF0000000000000001", 15.5, 250, false});  // a stray tag (above the water line)
  RfidRun run = constant_speed(5, 0.1, 200, 3);
  auto reads = simulate_reads(cfg, tags, run);
  double rate = reads.size() / (run.t1_s - run.t0_s);
  std::map<std::string, double> max_range;
  std::map<std::string, double> tag_c;
  for (const auto& t : tags) tag_c[t.epc] = t.chainage_m;
  std::set<double> freqs;
  std::map<int, int> per_port;
  std::map<double, int> rssi_levels;
  double last_t = -1;
  int freq_changes_off_boundary = 0;
  const auto ch = default_channels_khz();
  for (size_t i = 0; i < reads.size(); ++i) {
    const auto& r = reads[i];
    ASSERT_GE(r.t_s, last_t);
    last_t = r.t_s;
    ASSERT_GE(r.phase_rad, 0);
    ASSERT_LT(r.phase_rad, kTwoPi);
    ASSERT_GE(r.rssi_dbm, cfg.sensitivity_dbm);
    ASSERT_LT(r.rssi_dbm, -20);
    ASSERT_NEAR(std::remainder(r.rssi_dbm, cfg.rssi_step_db), 0, 1e-9);
    ASSERT_TRUE(std::find(ch.begin(), ch.end(), r.freq_khz) != ch.end());
    freqs.insert(r.freq_khz);
    per_port[r.antenna]++;
    // Antenna ports alternate every 0.1 s.
    ASSERT_EQ(r.antenna, 1 + int(std::floor(r.t_s / cfg.antenna_dwell_s)) % 2);
    if (i > 0 && r.freq_khz != reads[i - 1].freq_khz &&
        std::floor(r.t_s / cfg.channel_dwell_s) == std::floor(reads[i - 1].t_s / cfg.channel_dwell_s))
      ++freq_changes_off_boundary;
    double z_ant = run.chainage_m(r.t_s) + cfg.antennas[size_t(r.antenna - 1)].offset_m;
    double& mr = max_range[r.epc];
    mr = std::max(mr, std::abs(z_ant - tag_c.at(r.epc)));
  }
  EXPECT_EQ(freq_changes_off_boundary, 0);
  EXPECT_GE(freqs.size(), 45u);  // 200 s = 500 dwells: every channel visited
  EXPECT_NEAR(per_port[1], per_port[2], 0.15 * reads.size());
  std::printf("[rfid] read rate %.1f reads/s (configured %.0f)\n", rate, cfg.reads_per_s);
  EXPECT_NEAR(rate, cfg.reads_per_s, 0.1 * cfg.reads_per_s);
  // Every tag the robot passes is read from a distance of metres, the stray one too.
  double min_range = 1e9, mean_range = 0;
  int n = 0;
  for (const auto& t : tags) {
    if (t.chainage_m < 8 || t.chainage_m > 22) continue;
    ASSERT_TRUE(max_range.count(t.epc)) << t.epc << " never read";
    min_range = std::min(min_range, max_range[t.epc]);
    mean_range += max_range[t.epc];
    ++n;
  }
  std::printf("[rfid] farthest read per tag: min %.2f m, mean %.2f m\n", min_range, mean_range / n);
  EXPECT_GE(min_range, 2.0);
  EXPECT_TRUE(max_range.count("DEADBEEF0000000000000001"));
  // Tags in range at one moment (thesis: at least five).
  std::map<long, std::set<std::string>> per_second;
  for (const auto& r : reads) per_second[long(r.t_s)].insert(r.epc);
  double mean_tags = 0;
  for (auto& [s, e] : per_second) mean_tags += double(e.size()) / per_second.size();
  std::printf("[rfid] distinct tags read per second: %.1f\n", mean_tags);
  EXPECT_GE(mean_tags, 5);
  // Levels span the reader's range.
  std::vector<double> rssi;
  for (const auto& r : reads) rssi.push_back(r.rssi_dbm);
  std::sort(rssi.begin(), rssi.end());
  std::printf("[rfid] RSSI of reads: min %.1f, p1 %.1f, p50 %.1f, p99 %.1f, max %.1f dBm\n", rssi.front(),
              rssi[rssi.size() / 100], rssi[rssi.size() / 2], rssi[rssi.size() * 99 / 100], rssi.back());
  EXPECT_GT(rssi.back(), -55);
  EXPECT_GT(rssi[rssi.size() * 99 / 100], -62);
  EXPECT_LT(rssi[rssi.size() / 100], -74);

  // No tags in range: no reads. Without the freq column: NaN.
  std::vector<TagTruth> far = {{epc_of(1), 500, 90, true}};
  EXPECT_TRUE(simulate_reads(cfg, far, run).empty());
  cfg.write_freq = false;
  auto nofreq = simulate_reads(cfg, tags, constant_speed(5, 0.1, 5, 3));
  ASSERT_FALSE(nofreq.empty());
  EXPECT_TRUE(std::isnan(nofreq[0].freq_khz));
}

TEST(SimRfid, PhaseWrapsAndDependsOnCarrier) {
  RfidConfig cfg;
  RfidModel m(cfg);
  TagTruth t{epc_of(3), 10, 90, true};
  auto tag = m.prepare(t, 0);
  // Along the pipe: in [0, 2 pi) and wrapping many times (round trip: ~2 beta per metre).
  int wraps = 0;
  double prev = m.sample(*tag, 0, 7, 1, kMidBandKhz).phase_rad;
  for (double d = -3 + 0.002; d <= 3; d += 0.002) {
    double ph = m.sample(*tag, 0, 10 + d, 1, kMidBandKhz).phase_rad;
    ASSERT_GE(ph, 0);
    ASSERT_LT(ph, kTwoPi);
    if (std::abs(ph - prev) > kTwoPi / 2) ++wraps;
    prev = ph;
  }
  std::printf("[rfid] phase wraps over 6 m of travel: %d\n", wraps);
  EXPECT_GT(wraps, 20);
  // Against the carrier, at a fixed position 2 m from the tag: the channels disagree.
  double spread = 0;
  const auto& ch = m.channels_khz();
  double p0 = m.sample(*tag, 0, 12, 1, ch.front()).phase_rad;
  double p1 = m.sample(*tag, 0, 12, 1, ch.back()).phase_rad;
  for (size_t c = 1; c < ch.size(); ++c)
    spread += std::abs(circ_diff(m.sample(*tag, 0, 12, 1, ch[c]).phase_rad, m.sample(*tag, 0, 12, 1, ch[c - 1]).phase_rad));
  spread /= ch.size() - 1;
  std::printf("[rfid] phase step between adjacent channels at 2 m: %.3f rad; across the band %.3f rad\n", spread,
              std::abs(circ_diff(p1, p0)));
  EXPECT_GT(spread, 0.02);
  EXPECT_GT(std::abs(circ_diff(p1, p0)), 0.3);
  // The model answers for any carrier, not only the hop set, and continuously.
  double a = m.sample(*tag, 0, 12, 1, 915000).phase_rad, b = m.sample(*tag, 0, 12, 1, 915001).phase_rad;
  EXPECT_LT(std::abs(circ_diff(a, b)), 0.01);
  // The convenience wrapper gives the same as the model.
  auto s = signal_model(cfg, t, 0, 11.3, 1, kMidBandKhz, 0);
  auto s2 = m.sample(*tag, 0, 11.3, 1, kMidBandKhz);
  EXPECT_DOUBLE_EQ(s.rssi_dbm, s2.rssi_dbm);
  EXPECT_DOUBLE_EQ(s.phase_rad, s2.phase_rad);
}

TEST(SimRfid, DeterministicPerSeed) {
  RfidConfig cfg;
  std::vector<TagTruth> tags;
  for (int i = 0; i < 8; ++i) tags.push_back({epc_of(i + 1), 2.0 + i, 90, true});
  auto a = simulate_reads(cfg, tags, constant_speed(0, 0.2, 30, 11));
  auto b = simulate_reads(cfg, tags, constant_speed(0, 0.2, 30, 11));
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 1000u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].t_s, b[i].t_s);
    EXPECT_EQ(a[i].epc, b[i].epc);
    EXPECT_EQ(a[i].antenna, b[i].antenna);
    EXPECT_EQ(a[i].rssi_dbm, b[i].rssi_dbm);
    EXPECT_EQ(a[i].phase_rad, b[i].phase_rad);
    EXPECT_EQ(a[i].freq_khz, b[i].freq_khz);
  }
  auto c = simulate_reads(cfg, tags, constant_speed(0, 0.2, 30, 12));
  bool differs = c.size() != a.size();
  for (size_t i = 0; !differs && i < a.size(); ++i) differs = a[i].t_s != c[i].t_s || a[i].rssi_dbm != c[i].rssi_dbm;
  EXPECT_TRUE(differs);
  // Same pipe, another run: the noise-free pattern is not the same run-to-run, but the pipe is.
  RfidConfig other = cfg;
  other.world_seed = 2;
  auto s1 = signal_model(cfg, tags[0], 0, 3, 1, kMidBandKhz, 0);
  auto s2 = signal_model(other, tags[0], 0, 3, 1, kMidBandKhz, 0);
  EXPECT_NE(s1.rssi_dbm, s2.rssi_dbm);
}

TEST(SimRfid, SubmergedTagIsSilentAndWaterShortensRange) {
  RfidConfig cfg;
  RfidModel m(cfg);
  // 35 mm of water in a 600 mm pipe covers the wall within ~28 deg of the invert.
  RfidConfig dry = cfg;
  dry.water_depth_frac = 0;
  RfidModel md(dry);
  TagTruth bottom{epc_of(1), 10, 180, true};
  double wet = m.sample(*m.prepare(bottom, 0), 0, 10.5, 1, kMidBandKhz).tag_power_dbm;
  double dried = md.sample(*md.prepare(bottom, 0), 0, 10.5, 1, kMidBandKhz).tag_power_dbm;
  EXPECT_LT(wet, dried - 25);
  EXPECT_LT(wet, cfg.tag_sensitivity_dbm - 10);
  // Guided-mode loss with and without the water: TE11 is the longest-reaching mode.
  auto tw = m.prepare({epc_of(2), 10, 90, true}, 0), td = md.prepare({epc_of(2), 10, 90, true}, 0);
  auto level = [](const RfidModel& mm, const RfidModel::Tag& t, double d0, double d1) {
    double acc = 0;
    int n = 0;
    for (double d = d0; d < d1; d += 0.01, ++n) acc += std::pow(10.0, mm.sample(t, 0, 10 - d, 1, kMidBandKhz).rssi_dbm / 10);
    return 10 * std::log10(acc / n);
  };
  double wet_drop = level(m, *tw, 1, 2) - level(m, *tw, 6, 7), dry_drop = level(md, *td, 1, 2) - level(md, *td, 6, 7);
  std::printf("[rfid] mean RSSI drop from 1-2 m to 6-7 m ahead: %.1f dB with %.0f mm of water, %.1f dB dry\n",
              wet_drop, cfg.water_depth_frac * 2 * cfg.pipe_radius_mm, dry_drop);
  EXPECT_GT(wet_drop, dry_drop + 5);
}

TEST(SimRfid, BadConfigurationIsRejected) {
  RfidConfig cfg;
  cfg.pipe_radius_mm = -3;
  EXPECT_THROW(RfidModel{cfg}, DataError);
  cfg = RfidConfig{};
  cfg.antennas.clear();
  EXPECT_THROW(RfidModel{cfg}, DataError);
  cfg = RfidConfig{};
  cfg.channels_khz = {915.25};  // MHz given where kHz is expected
  EXPECT_THROW(RfidModel{cfg}, DataError);
  cfg = RfidConfig{};
  RfidModel m(cfg);
  auto t = m.prepare({epc_of(1), 0, 90, true}, 0);
  EXPECT_THROW(m.sample(*t, 2, 0, 1, kMidBandKhz), DataError);
  RfidRun run;
  run.t1_s = 1;
  EXPECT_THROW(simulate_reads(cfg, {}, run), DataError);  // no trajectory
}

}}  // namespace PIPESCAN_TEST_UNIT
