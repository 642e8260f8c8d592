// align-scans: two scans of one pipe in one frame and their difference (align/align.hpp, docs/align.md).
#include "pipescan/align/align.hpp"
#include "pipescan/core/math.hpp"

#include <algorithm>
#include <array>
#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipescan/align/icp.hpp"
#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/map/defects.hpp"
#include "pipescan/map/heatmap.hpp"

namespace fs = std::filesystem;

namespace pipescan::align {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

double rounded(double v, int dec) {
  const double s = std::pow(10.0, dec);
  return std::round(v * s) / s;
}

// Pose track of one scan in camera chainage, with the name of its source.
struct Scan {
  std::string deployment, derived, rings_dir;
  deploy::DeploymentMeta meta;
  PoseSource pose;
  deploy::PoseTrack track;
  std::map<long, double> file_chainage;  // rings.csv's chainage_m per frame (the cloud's z)
  std::map<long, double> t_of_frame;     // ring times
  std::map<long, double> ahead_of_frame; // rings.csv's ahead_mm (0 when absent)
  deploy::PoseTrack encoder, truth;      // for the chainage-error plot: the encoder's track, truth/pose.csv (simulator)
  double std_max_m = 0, std_mean_m = 0;  // pose uncertainty over the rings
};

Scan open_scan(const std::string& deployment, const std::string& derived_opt, const std::string& poses_opt) {
  Scan s;
  s.deployment = deployment;
  s.derived = derived_opt.empty() ? deployment + "/derived" : derived_opt;
  s.rings_dir = s.derived + "/rings";
  const deploy::Deployment d = deploy::Deployment::open(deployment);
  s.meta = d.meta();
  for (const char* f : {"rings.csv", "profiles.csv"})
    if (!fs::exists(s.rings_dir + "/" + f))
      throw DataError(s.rings_dir + "/" + f,
                      "raycast's ring profiles (run the deployment pipeline first: make -f pipelines/deployment.mk "
                      "DEPLOY=" + deployment + ")");
  s.pose = best_pose_source(deployment, s.derived, poses_opt);
  if (d.has(deploy::Part::Encoder))
    s.encoder.samples = deploy::poses_from_encoder(d.encoder(), s.meta.start_chainage_m, s.meta.direction);
  if (fs::exists(deployment + "/truth/pose.csv")) {
    io::CsvReader t(deployment + "/truth/pose.csv", {"t_s", "chainage_m"});
    while (t.next()) s.truth.samples.push_back({t.number(0), t.number(1), 0});
  }
  if (s.pose.name == "encoder") {
    s.track.samples = deploy::poses_from_encoder(d.encoder(), s.meta.start_chainage_m, s.meta.direction);
    s.track.has_std = true;
    if (s.track.samples.empty()) throw DataError(s.pose.path, "at least one encoder row");
  } else {
    s.track = deploy::read_poses_csv(s.pose.path);
  }
  // Ring times (and rings.csv's own chainage, to move the cloud's points).
  io::CsvReader r(s.rings_dir + "/rings.csv", {"frame", "t_s", "distance_m", "chainage_m"});
  double sum = 0;
  while (r.next()) {
    const long f = long(r.integer(0));
    const double t = r.number(1);
    s.t_of_frame[f] = t;
    s.file_chainage[f] = r.number(3);
    const int ca = r.column_index("ahead_mm");
    s.ahead_of_frame[f] = ca >= 0 && !r.empty_cell(size_t(ca)) ? r.number(size_t(ca)) : 0.0;
    const double sd = s.track.std_at(t);
    s.std_max_m = std::max(s.std_max_m, sd);
    sum += sd;
  }
  if (s.t_of_frame.empty()) throw DataError(s.rings_dir + "/rings.csv", "at least one ring");
  s.std_mean_m = sum / double(s.t_of_frame.size());
  return s;
}

// The ring's chainage by the scan's pose source, plus a correction `shift_m`.
map::RingChainage chainage_fn(const Scan& s, double shift_m) {
  const int dir = s.meta.direction < 0 ? -1 : 1;
  return [&s, dir, shift_m](long, double t_s, double ahead_mm, double) {
    return s.track.chainage_at(t_s) + dir * ahead_mm / 1000.0 + shift_m;
  };
}

map::Grid load(const Scan& s, const AlignOptions& o, double shift_m) {
  return map::load_grid(s.deployment, s.rings_dir, o.grid, {}, chainage_fn(s, shift_m));
}

// Cells of `g` usable for comparison.
bool usable(const map::Grid& g, int i, int j, double min_conf) {
  return std::isfinite(g.radius_mm(i, j)) && g.confidence(i, j) >= min_conf;
}

// Deviation high-passed along chainage (minus its running mean over `window` rows, valid cells
// only) and its mask, as doubles for the FFT.
void highpass(const map::Grid& g, const AlignOptions& o, cv::Mat1d& f, cv::Mat1d& m, const cv::Mat1b& exclude) {
  f = cv::Mat1d(g.rows(), g.rays, 0.0);
  m = cv::Mat1d(g.rows(), g.rays, 0.0);
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j)
      if (usable(g, i, j, o.min_confidence) && std::isfinite(g.deviation_mm(i, j)) &&
          (exclude.empty() || !exclude(i, j))) {
        f(i, j) = g.deviation_mm(i, j);
        m(i, j) = 1;
      }
  const int w = std::max(3, int(std::lround(o.highpass_mm / g.step_mm)) | 1);
  cv::Mat1d sf, sm;
  cv::boxFilter(f, sf, CV_64F, cv::Size(1, w), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  cv::boxFilter(m, sm, CV_64F, cv::Size(1, w), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j)
      if (m(i, j) > 0) f(i, j) -= sf(i, j) / sm(i, j);
  // Low-pass along the pipe: wall structure finer than the ring spacing is aliased, each scan
  // sampling it at its own phase, and would pull the peak (docs/align.md#sampling).
  const double sigma_rows = o.lowpass_mm > 0 ? o.lowpass_mm / g.step_mm
                                               : (o.lowpass_mm < 0 ? -o.lowpass_mm * g.ring_spacing_mm / g.step_mm : 0);
  if (sigma_rows > 0.3) {
    cv::Mat1d lf, lm, fm = f.mul(m);
    cv::GaussianBlur(fm, lf, cv::Size(1, 0), 1e-3, sigma_rows, cv::BORDER_CONSTANT);
    cv::GaussianBlur(m, lm, cv::Size(1, 0), 1e-3, sigma_rows, cv::BORDER_CONSTANT);
    for (int i = 0; i < g.rows(); ++i)
      for (int j = 0; j < g.rays; ++j)
        if (m(i, j) > 0 && lm(i, j) > 1e-6) f(i, j) = lf(i, j) / lm(i, j);
  }
}

// Circular cross-correlation corr(X, Y)(k) = sum_m X(m) Y(m - k) of two equally sized spectra.
cv::Mat1d xcorr(const cv::Mat& FX, const cv::Mat& FY) {
  cv::Mat prod;
  cv::mulSpectrums(FX, FY, prod, 0, true);
  cv::Mat1d out;
  cv::idft(prod, out, cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
  return out;
}

cv::Mat spectrum(const cv::Mat1d& x, int P) {
  cv::Mat1d pad(P, x.cols, 0.0);
  x.copyTo(pad.rowRange(0, x.rows));
  cv::Mat F;
  cv::dft(pad, F);
  return F;
}

// Rows of g within [lo_m, hi_m] (a view copied: the FFT's input only).
map::Grid crop_rows(const map::Grid& g, double lo_m, double hi_m) {
  const int r0 = std::clamp(int(std::floor((lo_m - g.chainage0_m) * 1000 / g.step_mm)), 0, g.rows() - 1);
  const int r1 = std::clamp(int(std::ceil((hi_m - g.chainage0_m) * 1000 / g.step_mm)), r0, g.rows() - 1);
  map::Grid c = g;
  c.radius_mm = g.radius_mm.rowRange(r0, r1 + 1).clone();
  c.deviation_mm = g.deviation_mm.rowRange(r0, r1 + 1).clone();
  c.confidence = g.confidence.rowRange(r0, r1 + 1).clone();
  c.rgb = g.rgb.rowRange(r0, r1 + 1).clone();
  c.chainage0_m = g.chainage_m(r0);
  return c;
}

std::string oclock(double deg) { return map::oclock(std::fmod(std::fmod(deg, 360) + 360, 360)); }

}  // namespace

void AlignOptions::register_options(cli::OptionSet& set) {
  grid.register_options(set);
  set.add("derived-a", derived_a, "", "scan a's derived folder (default <deployment-a>/derived)");
  set.add("derived-b", derived_b, "", "scan b's derived folder (default <deployment-b>/derived)");
  set.add("poses-a", poses_a, "", "pose file for scan a (t_s,chainage_m[,std_m]); default its best pose source");
  set.add("poses-b", poses_b, "", "pose file for scan b; default its best pose source");
  set.add("max-shift-m", max_shift_m, "m", "axial search range of the correlation, +-", 0.0, 1000.0);
  set.add("max-roll-deg", max_roll_deg, "deg", "roll search range of the correlation, +-", 0.0, 180.0);
  set.add("highpass-mm", highpass_mm, "mm",
          "correlation signal: deviation minus its running mean over this chainage window", 10.0, 100000.0);
  set.add("min-overlap-m", min_overlap_m, "m", "shifts leaving less common chainage are not considered", 0.01, 10000.0);
  set.add("min-peak", min_peak, "", "correlation peak below this: the shift and roll are not refined", 0.0, 1.0);
  set.add("max-second-ratio", max_second_ratio, "",
          "a second correlation peak at least this fraction of the first: ambiguous, not refined", 0.0, 1.0);
  set.add("exclusion-mm", exclusion_mm, "mm", "the second peak is sought at least this far from the first", 0.0, 10000.0);
  set.add("lowpass-mm", lowpass_mm, "mm",
          "correlation signal low-passed along the pipe by a Gaussian of this sigma (negative: that many ring spacings; 0: "
          "none)", -100.0, 10000.0);
  set.add("coarse-length-m", coarse_length_m, "m",
          "the FFT correlation uses at most this much of the overlap (its centre); bounds its memory", 0.1, 100000.0);
  set.add("window-m", window_m, "m", "windowed refinement along the pipe: window length (0: one global shift)", 0.0,
          100000.0);
  set.add("window-search-mm", window_search_mm, "mm", "each window searches +- this around its neighbour's shift", 1.0,
          10000.0);
  set.add("sectors", sectors, "", "clock sectors per window for the scans' relative ring tilt (below 4: no tilt)", 0,
          360);
  set.add("outlier-mm", outlier_mm, "mm",
          "second correlation pass without the cells whose difference is this far from its median (0: one pass)", 0.0,
          1000.0);
  set.add("icp", icp, "", "ICP refinement on the clouds: apply, check (run and report, not applied) or off");
  set.add("icp-max-distance-mm", icp_max_distance_mm, "mm", "ICP correspondence distance", 0.1, 1000.0);
  set.add("icp-iterations", icp_iterations, "", "ICP iterations", 1, 1000);
  set.add("icp-max-points", icp_max_points, "points", "points per ICP cloud (subsampled)", 100, 10000000);
  set.add("icp-max-step-mm", icp_max_step_mm, "mm", "largest axial change ICP may make to the correlation's shift",
          0.0, 1000.0);
  set.add("icp-max-roll-deg", icp_max_roll_deg, "deg", "largest roll change ICP may make", 0.0, 180.0);
  set.add("min-confidence", min_confidence, "", "cells below this confidence are not compared", 0.0, 1.0);
  set.add("smooth-sigma-mm", smooth_sigma_mm, "mm",
          "the difference map is smoothed by a Gaussian of this sigma, along and around the pipe (0: raw cells)", 0.0,
          1000.0);
  set.add("min-thickness-mm", min_thickness_mm, "mm",
          "spec: a difference (liner thickness) below this is under spec", -1000.0, 1000.0);
  set.add("min-spot-mm", min_spot_mm, "mm", "thin spots shorter or narrower than this are not listed", 0.0, 10000.0);
  set.add("max-under-pct", max_under_pct, "%", "spec: at most this share of the compared area under --min-thickness-mm",
          0.0, 100.0);
  set.add("match-distance-mm", match_distance_mm, "mm", "defects of a and b whose centres are closer are one defect",
          0.0, 10000.0);
  set.add("grow-area-pct", grow_area_pct, "%", "a matched defect whose area grew by more is grown", 0.0, 10000.0);
  set.add("grow-height-mm", grow_height_mm, "mm", "a matched defect whose height grew by more is grown", 0.0, 1000.0);
  set.add("sheet-length-m", sheet_length_m, "m", "chainage per difference-map PNG sheet", 0.1, 10000.0);
  set.add("range-mm", range_mm, "mm", "PNG colour scale: spec +- this (0: from the data)", 0.0, 1000.0);
  set.flag("force", force, "compare scans of different pipe_id");
  set.flag("no-png", no_png, "skip the PNG sheets");
  set.flag("no-exr", no_exr, "skip difference.exr");
  set.flag("no-ply", no_ply, "skip difference.ply");
  set.flag("no-vtk", no_vtk, "skip difference.vtk");
}

PoseSource best_pose_source(const std::string& deployment, const std::string& derived, const std::string& explicit_file) {
  if (!explicit_file.empty()) {
    if (!fs::exists(explicit_file)) throw DataError(explicit_file, "a pose file (t_s,chainage_m[,std_m])");
    return {"file", explicit_file};
  }
  for (const char* name : {"pf", "slam"}) {
    const std::string p = derived + "/poses/" + name + ".csv";
    if (fs::exists(p)) return {name, p};
  }
  const deploy::Deployment d = deploy::Deployment::open(deployment);
  if (d.has(deploy::Part::Encoder)) return {"encoder", d.path(deploy::Part::Encoder)};
  throw DataError(deployment, "a pose source for its rings: none of " + derived + "/poses/pf.csv, " + derived +
                                  "/poses/slam.csv or " + d.path(deploy::Part::Encoder) +
                                  " exists (give one with --poses-a/--poses-b)");
}

Correlation correlate(const map::Grid& a, const map::Grid& b, const AlignOptions& o, const cv::Mat1b& exclude_a,
                      const cv::Mat1b& exclude_b) {
  if (a.rays != b.rays) throw DataError("align-scans: both scans need the same ray count, got " +
                                        std::to_string(a.rays) + " and " + std::to_string(b.rays));
  if (std::abs(a.step_mm - b.step_mm) > 1e-9) throw UsageError("align-scans: both grids need one step");
  Correlation c;
  const double step = a.step_mm;
  const int C = a.rays;
  cv::Mat1d fa, ma, fb, mb;
  highpass(a, o, fa, ma, exclude_a);
  highpass(b, o, fb, mb, exclude_b);
  const int P = cv::getOptimalDFTSize(a.rows() + b.rows() + 1);
  const cv::Mat FA = spectrum(fa, P), FA2 = spectrum(fa.mul(fa), P), MA = spectrum(ma, P);
  const cv::Mat FB = spectrum(fb, P), FB2 = spectrum(fb.mul(fb), P), MB = spectrum(mb, P);
  const cv::Mat1d n = xcorr(MA, MB), sa = xcorr(FA, MB), sb = xcorr(MA, FB), saa = xcorr(FA2, MB), sbb = xcorr(MA, FB2),
                  sab = xcorr(FA, FB);
  const long ga0 = std::lround(a.chainage0_m * 1000 / step), gb0 = std::lround(b.chainage0_m * 1000 / step);
  const double col_deg = 360.0 / C;
  // The NCC at every shift inside the window (NaN outside or where the overlap is too short).
  cv::Mat1d ncc(P, C, std::numeric_limits<double>::quiet_NaN());
  const long min_rows = long(std::ceil(o.min_overlap_m * 1000 / step));
  auto shift_rows_of = [&](int k) { return ga0 - gb0 + (k <= P / 2 ? k : k - P); };
  double best = -2;
  int bk = -1, bc = -1;
  bool flat_signal = false;
  for (int k = 0; k < P; ++k) {
    const long s = shift_rows_of(k);
    if (std::abs(double(s) * step) > o.max_shift_m * 1000 + 1e-9) continue;
    // Common rows of a [ga0, ga0 + ra) and shifted b [gb0 + s, gb0 + s + rb).
    const long lo = std::max(ga0, gb0 + s), hi = std::min(ga0 + a.rows(), gb0 + s + b.rows());
    if (hi - lo < std::max(1L, min_rows)) continue;
    for (int q = 0; q < C; ++q) {
      const int cc = q <= C / 2 ? q : q - C;
      if (std::abs(cc * col_deg) > o.max_roll_deg + 1e-9) continue;
      const double N = n(k, q);
      if (N < 50) continue;
      const double va = saa(k, q) - sa(k, q) * sa(k, q) / N, vb = sbb(k, q) - sb(k, q) * sb(k, q) / N;
      if (!(va > 1e-9 * N && vb > 1e-9 * N)) {
        flat_signal = true;
        continue;
      }
      const double v = (sab(k, q) - sa(k, q) * sb(k, q) / N) / std::sqrt(va * vb);
      ncc(k, q) = v;
      if (v > best) {
        best = v;
        bk = k;
        bc = q;
      }
    }
  }
  if (bk < 0) {
    c.verdict = flat_signal ? "flat: no wall features to correlate (no variation left after the high-pass)"
                            : "no shift inside the search window leaves " + io::format_double(o.min_overlap_m) +
                                  " m of common chainage";
    c.flat = true;
    return c;
  }
  c.ok = true;
  c.peak = best;
  auto at = [&](int k, int q) {
    k = (k % P + P) % P;
    q = (q % C + C) % C;
    return ncc(k, q);
  };
  // Sub-cell peak by parabolas through the neighbours, and the curvature for the uncertainty.
  auto parabola = [](double m, double z, double p, double& off, double& curv) {
    curv = m - 2 * z + p;  // < 0 at a maximum
    off = (std::isfinite(m) && std::isfinite(p) && curv < 0) ? 0.5 * (m - p) / curv : 0;
    off = std::clamp(off, -0.5, 0.5);
  };
  double ds, curv_s, dr, curv_r;
  parabola(at(bk - 1, bc), best, at(bk + 1, bc), ds, curv_s);
  parabola(at(bk, bc - 1), best, at(bk, bc + 1), dr, curv_r);
  const long s0 = shift_rows_of(bk);
  const int cc0 = bc <= C / 2 ? bc : bc - C;
  c.shift_mm = (double(s0) + ds) * step;
  c.roll_deg = (cc0 + dr) * col_deg;
  c.overlap_cells = long(std::lround(n(bk, bc)));
  {
    const long lo = std::max(ga0, gb0 + s0), hi = std::min(ga0 + a.rows(), gb0 + s0 + b.rows());
    c.overlap_m = double(hi - lo) * step / 1000;
  }
  // Uncertainty (docs/align.md#uncertainty): sigma^2 = (1 - rho) / (rho N_eff kappa), kappa the
  // peak's relative curvature, N_eff the overlap in independent patches of the peak's size.
  const double ks = std::isfinite(curv_s) && curv_s < 0 ? -curv_s / best / (step * step) : 0;           // 1/mm^2
  const double kr = std::isfinite(curv_r) && curv_r < 0 ? -curv_r / best / (col_deg * col_deg) : 0;     // 1/deg^2
  const double ws = ks > 0 ? std::max(1.0, 1 / std::sqrt(ks) / step) : 1, wr = kr > 0 ? std::max(1.0, 1 / std::sqrt(kr) / col_deg) : 1;
  const double neff = std::max(1.0, double(c.overlap_cells) / (ws * wr));
  const double rho = std::clamp(best, 1e-6, 1 - 1e-9);
  c.sigma_shift_mm = ks > 0 ? std::sqrt((1 - rho) / (rho * neff * ks)) : o.max_shift_m * 1000;
  c.sigma_roll_deg = kr > 0 ? std::sqrt((1 - rho) / (rho * neff * kr)) : o.max_roll_deg;
  // The axial profile at the peak's roll; the best local maximum beyond the exclusion.
  std::vector<std::pair<double, double>> prof;
  for (int k = 0; k < P; ++k)
    if (std::isfinite(ncc(k, bc))) prof.emplace_back(double(shift_rows_of(k)) * step, ncc(k, bc));
  std::sort(prof.begin(), prof.end());
  c.second = 0;
  for (size_t i = 0; i < prof.size(); ++i) {
    if (std::abs(prof[i].first - c.shift_mm) < o.exclusion_mm) continue;
    const bool left = i == 0 || prof[i - 1].second <= prof[i].second;
    const bool right = i + 1 == prof.size() || prof[i + 1].second <= prof[i].second;
    if (left && right && prof[i].second > c.second) {
      c.second = prof[i].second;
      c.second_shift_mm = prof[i].first;
    }
  }
  c.profile = prof;
  if (best < o.min_peak) {
    c.flat = true;
    c.verdict = "flat: correlation peak " + io::format_fixed(best, 3) + " below --min-peak " + io::format_double(o.min_peak);
  } else if (c.second >= o.max_second_ratio * best) {
    c.flat = true;
    c.verdict = "ambiguous: a second peak of " + io::format_fixed(c.second, 3) + " at " +
                io::format_fixed(c.second_shift_mm, 1) + " mm against " + io::format_fixed(best, 3) + " at " +
                io::format_fixed(c.shift_mm, 1) + " mm (--max-second-ratio " + io::format_double(o.max_second_ratio) + ")";
  } else {
    c.verdict = "sharp";
  }
  return c;
}

Resampled resample_onto(const map::Grid& a, const map::Grid& b, double roll_deg, const ShiftField* field) {
  Resampled r;
  r.radius_mm = cv::Mat1f(a.rows(), a.rays, kNaN);
  r.deviation_mm = cv::Mat1f(a.rows(), a.rays, kNaN);
  r.confidence = cv::Mat1f(a.rows(), a.rays, 0.f);
  const int C = b.rays;
  // One b cell, rolled (linear in clock): false when b has nothing there.
  auto cell = [&](int ii, int j, float& rad, float& dev, float& conf) {
    const double x = (a.clock_deg(j) - roll_deg) / (360.0 / C);  // a's column j at clock theta holds b's theta - roll
    const double fl = std::floor(x);
    const double f = x - fl;
    const int j0 = ((int(fl) % C) + C) % C, j1 = (j0 + 1) % C;
    const bool ok0 = std::isfinite(b.radius_mm(ii, j0)), ok1 = std::isfinite(b.radius_mm(ii, j1));
    if (ok0 && ok1) {
      rad = float((1 - f) * b.radius_mm(ii, j0) + f * b.radius_mm(ii, j1));
      dev = float((1 - f) * b.deviation_mm(ii, j0) + f * b.deviation_mm(ii, j1));
      conf = std::min(b.confidence(ii, j0), b.confidence(ii, j1));
    } else if (ok0 && f < 0.5) {
      rad = b.radius_mm(ii, j0), dev = b.deviation_mm(ii, j0), conf = b.confidence(ii, j0);
    } else if (ok1 && f >= 0.5) {
      rad = b.radius_mm(ii, j1), dev = b.deviation_mm(ii, j1), conf = b.confidence(ii, j1);
    } else {
      return false;
    }
    return true;
  };
  for (int i = 0; i < a.rows(); ++i) {
    for (int j = 0; j < a.rays; ++j) {
      const double extra_mm = field ? field->at(a.chainage_m(i), a.clock_deg(j)) - field->global_mm : 0.0;
      // b moved by +extra: a's chainage z shows what b had at z - extra.
      const double x = ((a.chainage_m(i) - b.chainage0_m) * 1000 - extra_mm) / b.step_mm;
      const double fl = std::floor(x + 1e-9);
      const double f = std::max(0.0, x - fl);
      const long i0 = long(fl);
      float r0 = 0, d0 = 0, c0 = 0, r1 = 0, d1 = 0, c1 = 0;
      const bool ok0 = i0 >= 0 && i0 < b.rows() && cell(int(i0), j, r0, d0, c0);
      const bool ok1 = f > 1e-6 && i0 + 1 >= 0 && i0 + 1 < b.rows() && cell(int(i0 + 1), j, r1, d1, c1);
      if (ok0 && ok1) {
        r.radius_mm(i, j) = float((1 - f) * r0 + f * r1);
        r.deviation_mm(i, j) = float((1 - f) * d0 + f * d1);
        r.confidence(i, j) = std::min(c0, c1);
      } else if (ok0 && f < 0.5) {
        r.radius_mm(i, j) = r0, r.deviation_mm(i, j) = d0, r.confidence(i, j) = c0;
      } else if (ok1 && f >= 0.5) {
        r.radius_mm(i, j) = r1, r.deviation_mm(i, j) = d1, r.confidence(i, j) = c1;
      }
    }
  }
  return r;
}

// ---- windowed refinement.

double ShiftField::axis_at(double z) const {
  const WindowShift* prev = nullptr;
  for (const WindowShift& w : windows) {
    if (!w.ok) continue;
    if (w.chainage_m >= z) {
      if (!prev) return w.shift_mm;
      const double f = (z - prev->chainage_m) / (w.chainage_m - prev->chainage_m);
      return (1 - f) * prev->shift_mm + f * w.shift_mm;
    }
    prev = &w;
  }
  return prev ? prev->shift_mm : global_mm;
}

double ShiftField::at(double z, double clock_deg) const {
  const WindowShift* prev = nullptr;
  const double t = clock_deg * kPi / 180, sn = std::sin(t), cs = std::cos(t);
  auto v = [&](const WindowShift& w) { return w.shift_mm + w.tilt_sin_mm * sn + w.tilt_cos_mm * cs; };
  for (const WindowShift& w : windows) {
    if (!w.ok) continue;
    if (w.chainage_m >= z) {
      if (!prev) return v(w);
      const double f = (z - prev->chainage_m) / (w.chainage_m - prev->chainage_m);
      return (1 - f) * v(*prev) + f * v(w);
    }
    prev = &w;
  }
  return prev ? v(*prev) : global_mm;
}

int ShiftField::accepted() const {
  int n = 0;
  for (const WindowShift& w : windows) n += w.ok;
  return n;
}

namespace {

// Masked NCC of a's rows [i0, i1) against b moved by k rows, k in [kc - K, kc + K], for all
// columns and per clock sector at once (sums accumulated directly: windows are short, and the
// search range small, so this is cheaper and far smaller than an FFT of the whole pipe).
struct LocalCurve {
  std::vector<double> ncc;  // 2K + 1 values, NaN where the overlap is too small
};
struct LocalPeak {
  bool ok = false;
  double shift_rows = 0, peak = 0, curv = 0;
  long cells = 0;
};
LocalPeak peak_of(const std::vector<double>& ncc, const std::vector<long>& cells, int kc, int K, double min_peak) {
  LocalPeak p;
  int best = -1;
  for (int q = 0; q <= 2 * K; ++q)
    if (std::isfinite(ncc[size_t(q)]) && (best < 0 || ncc[size_t(q)] > ncc[size_t(best)])) best = q;
  if (best < 0) return p;
  p.peak = ncc[size_t(best)];
  p.cells = cells[size_t(best)];
  if (best == 0 || best == 2 * K) return p;  // at the search edge: not a peak
  const double m = ncc[size_t(best - 1)], z = ncc[size_t(best)], pl = ncc[size_t(best + 1)];
  if (!std::isfinite(m) || !std::isfinite(pl)) return p;
  p.curv = m - 2 * z + pl;
  const double off = p.curv < 0 ? std::clamp(0.5 * (m - pl) / p.curv, -0.5, 0.5) : 0.0;
  p.shift_rows = double(kc - K + best) + off;
  p.ok = p.peak >= min_peak && p.curv < 0;
  return p;
}

}  // namespace

ShiftField window_shifts(const map::Grid& a, const map::Grid& b, double global_mm, double roll_deg,
                         const AlignOptions& o, double start_m) {
  ShiftField field;
  field.global_mm = global_mm;
  if (o.window_m <= 0) return field;
  const double step = a.step_mm;
  const int C = a.rays;
  cv::Mat1d fa, ma, fb, mb;
  highpass(a, o, fa, ma, cv::Mat1b());
  highpass(b, o, fb, mb, cv::Mat1b());
  // b row of a's row i with b moved by k rows: i + d0 - k (both grids' rows at multiples of step).
  const long d0 = std::lround((a.chainage0_m - b.chainage0_m) * 1000 / step);
  const int roll_cols = int(std::lround(roll_deg / (360.0 / C)));
  const int S = o.sectors >= 4 ? o.sectors : 1;
  const int K = std::max(2, int(std::ceil(o.window_search_mm / step)));
  const int wrows = std::max(8, int(std::lround(o.window_m * 1000 / step)));
  const int hop = std::max(1, wrows / 2);
  // Windows over a's rows that b covers (at the global shift).
  const long lo = std::max(0L, -d0), hi = std::min(long(a.rows()), long(b.rows()) - d0);
  if (hi - lo < wrows / 2) return field;
  std::vector<int> starts;
  for (long s0 = lo; s0 + wrows <= hi; s0 += hop) starts.push_back(int(s0));
  if (starts.empty() || starts.back() + wrows < hi) starts.push_back(int(std::max(lo, hi - wrows)));
  const size_t W = starts.size();
  field.windows.resize(W);
  // Column -> sector.
  std::vector<int> sector_of(static_cast<size_t>(C));
  for (int j = 0; j < C; ++j) sector_of[size_t(j)] = std::min(S - 1, j * S / C);
  std::vector<double> sec_sin(static_cast<size_t>(S)), sec_cos(static_cast<size_t>(S));
  for (int s = 0; s < S; ++s) {
    const double c = (360.0 * (s + 0.5) / S) * kPi / 180;  // sector centre
    sec_sin[size_t(s)] = std::sin(c);
    sec_cos[size_t(s)] = std::cos(c);
  }
  const long min_cells = 50;
  auto solve = [&](size_t w, int kc) {
    WindowShift& ws = field.windows[w];
    const int i0 = starts[w], i1 = std::min(a.rows(), starts[w] + wrows);
    ws.chainage_m = a.chainage_m(i0) + 0.5 * (i1 - 1 - i0) * step / 1000;
    // sums[(sector + 1) * (2K+1) + q][6]; sector -1 = all columns.
    const size_t Q = size_t(2 * K + 1);
    std::vector<std::array<double, 6>> sums(size_t(S + 1) * Q, std::array<double, 6>{0, 0, 0, 0, 0, 0});
    for (int q = 0; q <= 2 * K; ++q) {
      const int k = kc - K + q;
      for (int i = i0; i < i1; ++i) {
        const long ib = i + d0 - k;
        if (ib < 0 || ib >= b.rows()) continue;
        const double* pa = fa[i];
        const double* qa = ma[i];
        const double* pb = fb[int(ib)];
        const double* qb = mb[int(ib)];
        for (int j = 0; j < C; ++j) {
          if (qa[j] == 0) continue;
          const int jb = ((j - roll_cols) % C + C) % C;
          if (qb[jb] == 0) continue;
          const double x = pa[j], y = pb[jb];
          auto& t = sums[size_t(sector_of[size_t(j)] + 1) * Q + size_t(q)];
          t[0] += 1, t[1] += x, t[2] += y, t[3] += x * x, t[4] += y * y, t[5] += x * y;
        }
      }
    }
    auto curve = [&](int sec, std::vector<double>& ncc, std::vector<long>& cells) {
      ncc.assign(Q, std::numeric_limits<double>::quiet_NaN());
      cells.assign(Q, 0);
      for (size_t q = 0; q < Q; ++q) {
        std::array<double, 6> t{0, 0, 0, 0, 0, 0};
        if (sec >= 0) {
          t = sums[size_t(sec + 1) * Q + q];
        } else {
          for (int s = 0; s < S; ++s)
            for (int m = 0; m < 6; ++m) t[size_t(m)] += sums[size_t(s + 1) * Q + q][size_t(m)];
        }
        const double N = t[0];
        cells[q] = long(N);
        if (N < double(min_cells)) continue;
        const double va = t[3] - t[1] * t[1] / N, vb = t[4] - t[2] * t[2] / N;
        if (!(va > 1e-9 * N && vb > 1e-9 * N)) continue;
        ncc[q] = (t[5] - t[1] * t[2] / N) / std::sqrt(va * vb);
      }
    };
    std::vector<double> ncc;
    std::vector<long> cells;
    curve(-1, ncc, cells);
    const LocalPeak all = peak_of(ncc, cells, kc, K, o.min_peak);
    ws.peak = all.peak;
    ws.all_mm = global_mm + all.shift_rows * step;
    ws.ok = all.ok;
    if (!ws.ok) return;
    // Cramer-Rao-like floor from the peak's curvature (as correlate's), in mm.
    const double kappa = -all.curv / std::max(all.peak, 1e-6) / (step * step);
    const double width = std::max(1.0, 1 / std::sqrt(kappa) / step);
    const double rho = std::clamp(all.peak, 1e-6, 1 - 1e-9);
    const double crb = std::sqrt((1 - rho) / (rho * std::max(1.0, double(all.cells) / (width * 3)) * kappa));
    ws.shift_mm = ws.all_mm;
    ws.sigma_mm = crb;
    ws.sector_mm.assign(size_t(S > 1 ? S : 0), std::numeric_limits<double>::quiet_NaN());
    if (S < 4) return;
    std::vector<int> use;
    for (int s = 0; s < S; ++s) {
      curve(s, ncc, cells);
      const LocalPeak p = peak_of(ncc, cells, kc, K, o.min_peak);
      if (p.ok) {
        ws.sector_mm[size_t(s)] = global_mm + p.shift_rows * step;
        use.push_back(s);
      }
    }
    // s0 + A sin + B cos by least squares; one pass dropping the worst sector beyond 3x the RMS.
    auto fit = [&](const std::vector<int>& u, double& s0, double& A, double& B, double& rss) {
      Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (int s : u) {
        const Eigen::Vector3d x(1, sec_sin[size_t(s)], sec_cos[size_t(s)]);
        M += x * x.transpose();
        v += x * ws.sector_mm[size_t(s)];
      }
      const Eigen::Vector3d c = M.ldlt().solve(v);
      s0 = c[0], A = c[1], B = c[2];
      rss = 0;
      for (int s : u) {
        const double e = ws.sector_mm[size_t(s)] - (s0 + A * sec_sin[size_t(s)] + B * sec_cos[size_t(s)]);
        rss += e * e;
      }
    };
    if (int(use.size()) < std::max(4, (S + 1) / 2)) return;  // too few sectors: all-column shift, no tilt
    double s0, A, B, rss;
    fit(use, s0, A, B, rss);
    if (use.size() > 5) {
      size_t worst = 0;
      double we = -1;
      for (size_t u = 0; u < use.size(); ++u) {
        const int s = use[u];
        const double e = std::abs(ws.sector_mm[size_t(s)] - (s0 + A * sec_sin[size_t(s)] + B * sec_cos[size_t(s)]));
        if (e > we) we = e, worst = u;
      }
      if (we > 3 * std::sqrt(rss / double(use.size() - 3))) {
        use.erase(use.begin() + long(worst));
        fit(use, s0, A, B, rss);
      }
    }
    const int n = int(use.size());
    ws.shift_mm = s0;
    ws.tilt_sin_mm = A;
    ws.tilt_cos_mm = B;
    ws.sectors_used = n;
    // s0's standard error (sectors spread evenly: var = sigma^2 / n), never below the curvature's.
    ws.sigma_mm = std::max(crb, std::sqrt(rss / double(std::max(1, n - 3)) / double(n)));
  };
  // Track from the centre outward, each window searching around its accepted neighbour's shift:
  // the smoothness prior (an encoder's stretch changes the shift slowly) and what bounds the work.
  size_t mid = W / 2;
  if (std::isfinite(start_m)) {  // the window nearest where the global shift was measured
    double best = 1e300;
    for (size_t w = 0; w < W; ++w) {
      const double c = a.chainage_m(starts[w]) + 0.5 * wrows * step / 1000;
      if (std::abs(c - start_m) < best) best = std::abs(c - start_m), mid = w;
    }
  }
  for (int dir : {+1, -1}) {
    double pred_rows = 0;
    bool have = false;
    for (long w = long(mid) + (dir < 0 ? -1 : 0); w >= 0 && w < long(W); w += dir) {
      if (!have && dir < 0 && field.windows[mid].ok) {
        pred_rows = (field.windows[mid].all_mm - global_mm) / step;
        have = true;
      }
      solve(size_t(w), int(std::lround(pred_rows)));
      const WindowShift& ws = field.windows[size_t(w)];
      if (ws.ok) {
        pred_rows = (ws.all_mm - global_mm) / step;
        have = true;
      }
    }
  }
  return field;
}

namespace {

// Ring points of a scan's rings/cloud.ply moved to the pose source's chainage plus shift, rolled,
// subsampled to at most max_points; radial offset dr_mm added (b: the liner's median thickness).
std::vector<Eigen::Vector3f> cloud_points(const Scan& s, double shift_m, double roll_deg, double dr_mm,
                                          const AlignOptions& o, double z_lo_mm, double z_hi_mm) {
  const std::string path = s.rings_dir + "/cloud.ply";
  std::vector<Eigen::Vector3f> out;
  if (!fs::exists(path)) return out;
  const io::PlyData ply = io::read_ply(path);
  const io::PlyScalar* fr = ply.scalar("frame");
  const io::PlyScalar* cf = ply.scalar("confidence");
  if (!fr) throw DataError(path, "a scalar 'frame' per vertex (raycast's cloud.ply)");
  // z offset per frame: the ring's new chainage minus rings.csv's (both add the same
  // direction x ahead offset to the camera's chainage, so it cancels).
  std::map<long, double> dz;
  for (const auto& [f, ch] : s.file_chainage) dz[f] = (s.track.chainage_at(s.t_of_frame.at(f)) + shift_m - ch) * 1000;
  const double rr = roll_deg * kPi / 180, cr = std::cos(rr), sr = std::sin(rr);
  std::vector<Eigen::Vector3f> all;
  all.reserve(ply.xyz.size());
  for (size_t i = 0; i < ply.xyz.size(); ++i) {
    if (cf && cf->values[i] < o.min_confidence) continue;
    auto it = dz.find(long(std::lround(fr->values[i])));
    if (it == dz.end()) continue;
    const double x = ply.xyz[i][0], y = ply.xyz[i][1], z = ply.xyz[i][2] + it->second;
    if (z < z_lo_mm || z > z_hi_mm) continue;
    const double r = std::hypot(x, y);
    if (!(r > 0)) continue;
    const double k = (r + dr_mm) / r;
    all.emplace_back(float(k * (cr * x - sr * y)), float(k * (sr * x + cr * y)), float(z));
  }
  const size_t stride = std::max<size_t>(1, (all.size() + size_t(o.icp_max_points) - 1) / size_t(o.icp_max_points));
  for (size_t i = 0; i < all.size(); i += stride) out.push_back(all[i]);
  return out;
}

struct Stats {
  long cells = 0;
  double mean = 0, min = 0, max = 0, p05 = 0, median = 0, under_pct = 0, rms = 0;
};
Stats stats_of(std::vector<float> v, double spec) {
  Stats s;
  s.cells = long(v.size());
  if (v.empty()) return s;
  double sum = 0, sq = 0;
  long under = 0;
  for (float x : v) {
    sum += x;
    sq += double(x) * x;
    if (x < spec) ++under;
  }
  s.mean = sum / double(v.size());
  s.rms = std::sqrt(sq / double(v.size()));
  s.under_pct = 100.0 * double(under) / double(v.size());
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  s.p05 = v[size_t(0.05 * double(v.size() - 1))];
  s.median = v[v.size() / 2];
  return s;
}

struct ThinSpot {
  int id = 0;
  double ch0 = 0, ch1 = 0, clock0 = 0, clock1 = 0, length_mm = 0, arc_mm = 0, area_mm2 = 0, min_mm = 0, mean_mm = 0;
  double centre_ch = 0, centre_clock = 0;
  int cells = 0;
};

// Clock span of a set of occupied columns: the complement of the largest empty circular gap.
void clock_span(const std::vector<char>& occ, int& first, int& count) {
  const int C = int(occ.size());
  int best_gap = 0, best_end = -1, run = 0;
  // two passes around the circle to catch a gap across the seam
  for (int k = 0; k < 2 * C; ++k) {
    if (!occ[size_t(k % C)]) {
      ++run;
      if (run > best_gap && run <= C) {
        best_gap = run;
        best_end = k % C;
      }
    } else {
      run = 0;
    }
  }
  if (best_gap == 0) {
    first = 0;
    count = C;
    return;
  }
  first = (best_end + 1) % C;
  count = C - best_gap;
}

}  // namespace

AlignResult run_align(const std::string& deployment_a, const std::string& deployment_b, const std::string& out_dir,
                      const AlignOptions& o) {
  if (o.icp != "apply" && o.icp != "check" && o.icp != "off")
    throw UsageError("--icp: expected apply, check or off, got '" + o.icp + "'");
  AlignResult res;
  Scan A = open_scan(deployment_a, o.derived_a, o.poses_a);
  Scan B = open_scan(deployment_b, o.derived_b, o.poses_b);
  if (A.meta.pipe_id != B.meta.pipe_id) {
    if (!o.force)
      throw DataError(deployment_b + "/deployment.yml",
                      "pipe_id '" + A.meta.pipe_id + "' (as " + deployment_a + "), got '" + B.meta.pipe_id +
                          "': two different pipes are not compared (--force to compare anyway)");
    log::warn("pipe_id differs ('" + A.meta.pipe_id + "' and '" + B.meta.pipe_id + "'): compared because of --force");
  }
  res.inputs = {deployment_a + "/deployment.yml", A.rings_dir + "/rings.csv", A.rings_dir + "/profiles.csv",
                deployment_b + "/deployment.yml", B.rings_dir + "/rings.csv", B.rings_dir + "/profiles.csv", A.pose.path,
                B.pose.path};
  log::info("scan a: " + deployment_a + " (" + A.meta.stage + ", " + A.meta.date + "), poses from " + A.pose.name + " (" +
            A.pose.path + ")");
  log::info("scan b: " + deployment_b + " (" + B.meta.stage + ", " + B.meta.date + "), poses from " + B.pose.name + " (" +
            B.pose.path + ")");

  // ---- 1. both grids in the pose sources' chainage.
  const map::Grid ga = load(A, o, 0);
  map::Grid gb0 = load(B, o, 0);
  const double a_lo = ga.chainage_m(0), a_hi = ga.chainage_m(ga.rows() - 1);
  const double b_lo = gb0.chainage_m(0), b_hi = gb0.chainage_m(gb0.rows() - 1);
  const double gap_m = std::max(b_lo - a_hi, a_lo - b_hi);
  if (gap_m + o.min_overlap_m > o.max_shift_m)
    throw DataError(deployment_b, "a chainage range overlapping scan a's by at least --min-overlap-m " +
                                      io::format_double(o.min_overlap_m) + " m within --max-shift-m " +
                                      io::format_double(o.max_shift_m) + " m: scan a covers " +
                                      io::format_fixed(a_lo, 3) + " .. " + io::format_fixed(a_hi, 3) + " m, scan b " +
                                      io::format_fixed(b_lo, 3) + " .. " + io::format_fixed(b_hi, 3) +
                                      " m (disjoint chainage ranges: nothing to compare)");

  // ---- 2. correlation of the deviation grids.
  // The FFT covers every shift of the two grids at once: its memory is ~13 arrays of (rows a +
  // rows b) x rays doubles (2.7 GB for a 50 m pair). It is run on at most --coarse-length-m of a's
  // overlap (its centre) against b's rows within --max-shift-m of it; the windows then follow
  // the shift along the whole pipe.
  // Chunks tried in turn until one gives a sharp peak: --coarse-length-m at the overlap's centre,
  // then two windows' length at its centre, a quarter and three quarters (a stretched pose source,
  // 2.4 % between two encoders, smears a long chunk's peak: 100 mm over 4 m).
  const double ov_lo = std::max(a_lo, b_lo), ov_hi = std::min(a_hi, b_hi);
  std::vector<std::pair<double, double>> chunks = {{0.5 * (ov_lo + ov_hi), o.coarse_length_m}};
  if (o.window_m > 0 && 2 * o.window_m < o.coarse_length_m)
    for (double f : {0.5, 0.25, 0.75}) chunks.push_back({ov_lo + f * (ov_hi - ov_lo), 2 * o.window_m});
  map::Grid gb_full = gb0;
  double chunk_mid_m = NAN;
  map::Grid gac;
  Correlation cor;
  for (size_t k = 0; k < chunks.size(); ++k) {
    const double half = 0.5 * std::max(chunks[k].second, o.min_overlap_m + 0.05), mid = chunks[k].first;
    if (ov_hi - ov_lo <= 2 * half) {
      if (k) break;  // the whole overlap fits the first chunk: nothing shorter to try
      gac = ga;
      gb0 = gb_full;
    } else {
      gac = crop_rows(ga, mid - half, mid + half);
      gb0 = crop_rows(gb_full, gac.chainage_m(0) - o.max_shift_m, gac.chainage_m(gac.rows() - 1) + o.max_shift_m);
      log::info("correlation on " + io::format_fixed(gac.chainage_m(0), 2) + " .. " +
                io::format_fixed(gac.chainage_m(gac.rows() - 1), 2) + " m of scan a");
    }
    cor = correlate(gac, gb0, o);
    chunk_mid_m = 0.5 * (gac.chainage_m(0) + gac.chainage_m(gac.rows() - 1));
    if (!cor.flat) break;
    if (k + 1 < chunks.size()) log::info("correlation " + cor.verdict + ": trying a shorter chunk");
  }
  // Second pass: cells where the scans differ for real (a thin spot, a liner-only defect) are
  // structure only one scan has; they pull the peak, so they are left out and the peak re-found.
  nlohmann::json pass2 = {{"outlier_mm", o.outlier_mm}};
  if (!cor.flat && o.outlier_mm > 0) {
    const map::Grid gb1 = load(B, o, cor.shift_mm / 1000);
    const Resampled r1 = resample_onto(gac, gb1, cor.roll_deg);
    std::vector<float> v;
    cv::Mat1f d1(gac.rows(), gac.rays, kNaN);
    for (int i = 0; i < gac.rows(); ++i)
      for (int j = 0; j < gac.rays; ++j)
        if (usable(gac, i, j, o.min_confidence) && r1.confidence(i, j) >= o.min_confidence &&
            std::isfinite(r1.radius_mm(i, j))) {
          d1(i, j) = gac.radius_mm(i, j) - r1.radius_mm(i, j);
          v.push_back(d1(i, j));
        }
    if (!v.empty()) {
      std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
      const float med = v[v.size() / 2];
      // Smoothed over ~1 cm so single noisy rays are not outliers.
      cv::Mat1f num(d1.size(), 0.f), den(d1.size(), 0.f);
      for (int i = 0; i < d1.rows; ++i)
        for (int j = 0; j < d1.cols; ++j)
          if (std::isfinite(d1(i, j))) {
            num(i, j) = d1(i, j) - med;
            den(i, j) = 1;
          }
      const double sr = 5 / gac.step_mm, sc = 5 / gac.arc_step_mm();
      cv::GaussianBlur(num, num, cv::Size(0, 0), std::max(sc, 0.3), std::max(sr, 0.3));
      cv::GaussianBlur(den, den, cv::Size(0, 0), std::max(sc, 0.3), std::max(sr, 0.3));
      cv::Mat1b ex_a(d1.size(), uint8_t(0));
      for (int i = 0; i < d1.rows; ++i)
        for (int j = 0; j < d1.cols; ++j)
          if (den(i, j) > 0.2 && std::abs(num(i, j) / den(i, j)) > o.outlier_mm) ex_a(i, j) = 1;
      // Grown by ~2 cm: the edges of a thin spot are where the bias comes from.
      const int kr = std::max(1, int(std::lround(20 / gac.step_mm))), kc = std::max(1, int(std::lround(20 / gac.arc_step_mm())));
      cv::dilate(ex_a, ex_a, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * kc + 1, 2 * kr + 1)));
      // The same cells in b's own (unshifted) grid.
      cv::Mat1b ex_b(gb0.rows(), gb0.rays, uint8_t(0));
      for (int i = 0; i < gb0.rows(); ++i) {
        const long ia = std::lround((gb0.chainage_m(i) + cor.shift_mm / 1000 - gac.chainage0_m) * 1000 / gac.step_mm);
        if (ia < 0 || ia >= gac.rows()) continue;
        for (int j = 0; j < gb0.rays; ++j) {
          const int ja = ((int(std::lround((gb0.clock_deg(j) + cor.roll_deg) / gac.clock_step_deg())) % gac.rays) + gac.rays) % gac.rays;
          ex_b(i, j) = ex_a(int(ia), ja);
        }
      }
      const long n_ex = long(cv::countNonZero(ex_a));
      const Correlation c2 = correlate(gac, gb0, o, ex_a, ex_b);
      pass2.update({{"excluded_cells", n_ex},
                    {"excluded_pct", rounded(100.0 * double(n_ex) / double(std::max<size_t>(1, v.size())), 2)},
                    {"first_shift_mm", rounded(cor.shift_mm, 3)},
                    {"first_roll_deg", rounded(cor.roll_deg, 4)},
                    {"shift_mm", rounded(c2.shift_mm, 3)},
                    {"roll_deg", rounded(c2.roll_deg, 4)},
                    {"verdict", c2.verdict}});
      log::info("correlation, second pass without " + std::to_string(n_ex) + " differing cells: shift " +
                io::format_fixed(c2.shift_mm, 2) + " mm (first " + io::format_fixed(cor.shift_mm, 2) + "), roll " +
                io::format_fixed(c2.roll_deg, 3) + " deg: " + c2.verdict);
      if (!c2.flat) cor = c2;
    }
  }
  double shift_mm = 0, roll_deg = 0;
  if (!cor.flat) {
    shift_mm = cor.shift_mm;
    roll_deg = cor.roll_deg;
    log::info("correlation: shift " + io::format_fixed(cor.shift_mm, 2) + " +- " + io::format_fixed(cor.sigma_shift_mm, 2) +
              " mm, roll " + io::format_fixed(cor.roll_deg, 2) + " deg, peak " + io::format_fixed(cor.peak, 3) +
              ", second " + io::format_fixed(cor.second, 3));
  } else {
    log::warn("correlation not applied (" + cor.verdict + "): scan b keeps its pose source's chainage; the axial "
              "alignment is only as good as the poses");
  }
  gb0 = map::Grid();
  gb_full = map::Grid();

  // Scan b on the grid at a shift: ICP's median radius and the difference need the same grid
  // unless ICP moved it, so the last one loaded is kept (a grid load parses all of profiles.csv).
  map::Grid gb_cached;
  double gb_cached_shift_mm = kNaN;
  auto load_b = [&](double at_shift_mm) -> const map::Grid& {
    if (!(gb_cached_shift_mm == at_shift_mm)) {
      gb_cached = load(B, o, at_shift_mm / 1000);
      gb_cached_shift_mm = at_shift_mm;
    }
    return gb_cached;
  };

  // ---- 3. ICP on the clouds, bounded by the correlation.
  nlohmann::json icp_json = {{"mode", o.icp}};
  if (o.icp != "off" && !(fs::exists(A.rings_dir + "/cloud.ply") && fs::exists(B.rings_dir + "/cloud.ply"))) {
    icp_json["verdict"] = "not run: no clouds (rings/cloud.ply)";
  } else if (o.icp != "off") {
    const double lo = std::max(a_lo, b_lo + shift_mm / 1000) * 1000, hi = std::min(a_hi, b_hi + shift_mm / 1000) * 1000;
    // b's median radius brought to a's: a liner's mean thickness is not a registration error.
    std::vector<float> ra, rb;
    const map::Grid& gbs = load_b(shift_mm);
    for (int i = 0; i < ga.rows(); ++i)
      for (int j = 0; j < ga.rays; ++j)
        if (usable(ga, i, j, o.min_confidence)) ra.push_back(ga.radius_mm(i, j));
    for (int i = 0; i < gbs.rows(); ++i)
      for (int j = 0; j < gbs.rays; ++j)
        if (usable(gbs, i, j, o.min_confidence)) rb.push_back(gbs.radius_mm(i, j));
    auto med = [](std::vector<float>& v) {
      if (v.empty()) return 0.0;
      std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
      return double(v[v.size() / 2]);
    };
    const double dr = med(ra) - med(rb);
    const auto pa = cloud_points(A, 0, 0, 0, o, lo, hi);
    const auto pb = cloud_points(B, shift_mm / 1000, roll_deg, dr, o, lo, hi);
    const IcpResult icp = icp_axial_roll(pa, pb, o.icp_max_distance_mm, o.icp_iterations);
    icp_json.update({{"converged", icp.converged},
                     {"points_a", icp.target_points},
                     {"points_b", icp.source_points},
                     {"radial_offset_mm", rounded(dr, 3)},
                     {"step_mm", rounded(icp.tz_mm, 3)},
                     {"roll_step_deg", rounded(icp.roll_deg, 4)},
                     {"rms_before_mm", rounded(icp.rms_before_mm, 4)},
                     {"rms_after_mm", rounded(icp.rms_after_mm, 4)},
                     {"inliers_before", rounded(icp.inliers_before, 4)},
                     {"inliers_after", rounded(icp.inliers_after, 4)}});
    std::string verdict;
    if (icp.target_points < 10 || icp.source_points < 10) verdict = "not run: no clouds (rings/cloud.ply)";
    else if (!icp.converged) verdict = "rejected: did not converge";
    else if (cor.flat) verdict = "rejected: the correlation was flat, ICP would slide along the pipe";
    else if (std::abs(icp.tz_mm) > o.icp_max_step_mm) verdict = "rejected: axial step beyond --icp-max-step-mm";
    else if (std::abs(icp.roll_deg) > o.icp_max_roll_deg) verdict = "rejected: roll step beyond --icp-max-roll-deg";
    else if (icp.rms_after_mm > icp.rms_before_mm) verdict = "rejected: no better fit";
    else verdict = o.icp == "apply" ? "applied" : "checked (not applied: --icp check)";
    icp_json["verdict"] = verdict;
    if (verdict == "applied") {
      shift_mm += icp.tz_mm;
      roll_deg += icp.roll_deg;
    }
    log::info("icp: step " + io::format_fixed(icp.tz_mm, 2) + " mm, roll " + io::format_fixed(icp.roll_deg, 3) +
              " deg, rms " + io::format_fixed(icp.rms_before_mm, 3) + " -> " + io::format_fixed(icp.rms_after_mm, 3) +
              " mm: " + verdict);
  }

  // ---- 4. b in a's frame; the difference.
  const map::Grid& gb = load_b(shift_mm);
  // ---- 3b. windows along the pipe: the shift where it varies (an encoder's stretch) and the
  // two rings' relative tilt around the clock.
  ShiftField field;
  field.global_mm = shift_mm;
  if (!cor.flat) {
    field = window_shifts(ga, gb, shift_mm, roll_deg, o, chunk_mid_m);
    log::info("windows: " + std::to_string(field.accepted()) + " of " + std::to_string(field.windows.size()) +
              " accepted (--window-m " + io::format_double(o.window_m) + ")");
  }
  // The windows replace the one shift only where they see it vary by more than their sampling
  // noise: each window's shift scatters by up to the sampling floor f = d / sqrt(12) (d the
  // coarser ring spacing, at least the grid step) about a constant offset, so the windows are
  // applied when their RMS about the one shift exceeds f (chi^2 per window above 1; at least 3
  // windows), or one of them is off by more than 3 f (a local jump). For a constant offset the
  // whole overlap at once is the better estimate (more features), and a window is noisier.
  bool field_applied = false;
  double window_rms_mm = 0, window_floor_mm = 0;
  {
    const double d_mm = std::max(ga.ring_spacing_mm, gb.ring_spacing_mm);
    window_floor_mm = std::max(d_mm, ga.step_mm) / std::sqrt(12.0);
    int n = 0;
    for (const WindowShift& w : field.windows) {
      if (!w.ok) continue;
      if (std::abs(w.shift_mm - shift_mm) > 3 * window_floor_mm) field_applied = true;
      window_rms_mm += std::pow(w.shift_mm - shift_mm, 2);
      ++n;
    }
    window_rms_mm = n ? std::sqrt(window_rms_mm / n) : 0;
    if (n >= 3 && window_rms_mm > window_floor_mm) field_applied = true;
  }
  const Resampled rb = resample_onto(ga, gb, roll_deg, field_applied ? &field : nullptr);
  // The axial result: the windows' shift at the pipe axis (mean over the accepted windows), its
  // range along the pipe, and an uncertainty from the windows themselves (docs/align.md#uncertainty).
  double axis_mean = shift_mm, axis_min = shift_mm, axis_max = shift_mm, axis_sigma = NAN;
  double tilt_mean_mm = 0;
  {
    std::vector<const WindowShift*> acc;
    for (const WindowShift& w : field.windows)
      if (w.ok) acc.push_back(&w);
    if (!acc.empty() && !field_applied) {
      // One shift applied: the windows' spread about it is its error.
      double s2 = 0;
      for (const WindowShift* w : acc) s2 += std::pow(w->shift_mm - shift_mm, 2) + w->sigma_mm * w->sigma_mm;
      axis_sigma = std::sqrt(s2 / double(acc.size()));
      axis_min = axis_max = shift_mm;
      for (const WindowShift* w : acc) tilt_mean_mm += std::hypot(w->tilt_sin_mm, w->tilt_cos_mm) / double(acc.size());
    } else if (!acc.empty()) {
      double s = 0, s2 = 0, d2 = 0, t = 0;
      axis_min = 1e300, axis_max = -1e300;
      for (size_t k = 0; k < acc.size(); ++k) {
        s += acc[k]->shift_mm;
        s2 += acc[k]->sigma_mm * acc[k]->sigma_mm;
        t += std::hypot(acc[k]->tilt_sin_mm, acc[k]->tilt_cos_mm);
        axis_min = std::min(axis_min, acc[k]->shift_mm);
        axis_max = std::max(axis_max, acc[k]->shift_mm);
        if (k) d2 += std::pow(acc[k]->shift_mm - acc[k - 1]->shift_mm, 2);
      }
      axis_mean = s / double(acc.size());
      tilt_mean_mm = t / double(acc.size());
      // Neighbouring windows share half their rows and the same systematic errors: the typical
      // single window's sigma, not divided by the count; the successive-difference spread (robust
      // to a real trend) when it is larger.
      axis_sigma = std::sqrt(s2 / double(acc.size()));
      if (acc.size() > 1) axis_sigma = std::max(axis_sigma, std::sqrt(d2 / double(acc.size() - 1) / 2));
    }
    // Rings d apart sample the wall at a phase of their own in each scan: wall texture finer than
    // d is aliased and moves the peak by a fraction of d (measured 0.18 d on pipesim truth,
    // docs/align.md#sampling). Floor: the spread of a uniform phase, d / sqrt(12), of the coarser scan.
    const double d_mm = std::max(ga.ring_spacing_mm, gb.ring_spacing_mm);
    if (!cor.flat && d_mm > 0) {
      const double floor_mm = d_mm / std::sqrt(12.0);
      axis_sigma = std::isfinite(axis_sigma) ? std::hypot(axis_sigma, floor_mm) : std::hypot(cor.sigma_shift_mm, floor_mm);
    }
  }
  map::Grid diff = ga;  // a's geometry and metadata; deviation_mm := the difference
  diff.radius_mm = ga.radius_mm.clone();
  diff.deviation_mm = cv::Mat1f(ga.rows(), ga.rays, kNaN);
  diff.confidence = cv::Mat1f(ga.rows(), ga.rays, 0.f);
  diff.rgb = ga.rgb.clone();
  std::vector<float> all;
  for (int i = 0; i < ga.rows(); ++i)
    for (int j = 0; j < ga.rays; ++j) {
      if (!usable(ga, i, j, o.min_confidence) || !(rb.confidence(i, j) >= o.min_confidence) ||
          !std::isfinite(rb.radius_mm(i, j))) {
        diff.radius_mm(i, j) = kNaN;
        continue;
      }
      const float d = ga.radius_mm(i, j) - rb.radius_mm(i, j);
      diff.deviation_mm(i, j) = d;
      diff.confidence(i, j) = std::min(ga.confidence(i, j), rb.confidence(i, j));
      all.push_back(d);
    }
  if (all.empty()) throw DataError(deployment_b, "cells in common with scan a after alignment (none compared)");
  if (o.smooth_sigma_mm > 0) {
    // NaN-aware Gaussian (normalised convolution), wrapping around the clock: each radius is a
    // single ray's, a liner's thickness varies over centimetres.
    const double sr = o.smooth_sigma_mm / diff.step_mm, sc = o.smooth_sigma_mm / diff.arc_step_mm();
    const int pad = int(std::ceil(3 * sc)) + 1;
    cv::Mat1f v(diff.rows(), diff.rays, 0.f), m(diff.rows(), diff.rays, 0.f);
    for (int i = 0; i < diff.rows(); ++i)
      for (int j = 0; j < diff.rays; ++j)
        if (std::isfinite(diff.deviation_mm(i, j))) {
          v(i, j) = diff.deviation_mm(i, j);
          m(i, j) = 1;
        }
    auto blur = [&](const cv::Mat1f& x) {
      cv::Mat1f p, b;
      cv::copyMakeBorder(x, p, 0, 0, std::min(pad, diff.rays), std::min(pad, diff.rays), cv::BORDER_WRAP);
      cv::GaussianBlur(p, b, cv::Size(0, 0), std::max(sc, 1e-3), std::max(sr, 1e-3), cv::BORDER_CONSTANT);
      return cv::Mat1f(b.colRange(std::min(pad, diff.rays), std::min(pad, diff.rays) + diff.rays).clone());
    };
    const cv::Mat1f bv = blur(v), bm = blur(m);
    all.clear();
    for (int i = 0; i < diff.rows(); ++i)
      for (int j = 0; j < diff.rays; ++j)
        if (m(i, j) > 0 && bm(i, j) > 1e-6) {
          diff.deviation_mm(i, j) = bv(i, j) / bm(i, j);
          all.push_back(diff.deviation_mm(i, j));
        }
  }
  // Crop to the compared rows.
  int r0 = 0, r1 = diff.rows() - 1;
  auto row_has = [&](int i) {
    for (int j = 0; j < diff.rays; ++j)
      if (std::isfinite(diff.deviation_mm(i, j))) return true;
    return false;
  };
  while (r0 < r1 && !row_has(r0)) ++r0;
  while (r1 > r0 && !row_has(r1)) --r1;
  {
    const cv::Range keep(r0, r1 + 1);
    diff.radius_mm = diff.radius_mm.rowRange(keep).clone();
    diff.deviation_mm = diff.deviation_mm.rowRange(keep).clone();
    diff.confidence = diff.confidence.rowRange(keep).clone();
    diff.rgb = diff.rgb.rowRange(keep).clone();
    diff.chainage0_m = ga.chainage_m(r0);
  }
  const double cell_mm2 = diff.step_mm * diff.arc_step_mm();
  const Stats tot = stats_of(all, o.min_thickness_mm);
  all.clear();
  all.shrink_to_fit();

  fs::create_directories(out_dir);
  const std::string quantity = (A.meta.stage == "pre" && B.meta.stage == "post") ? "liner thickness (pre - post radius)"
                                                                                 : "radius difference (a - b)";

  // ---- per metre.
  nlohmann::json per_m = nlohmann::json::array();
  {
    const std::string path = out_dir + "/per_metre.csv";
    io::CsvWriter w(path, {"from_m", "to_m", "cells", "coverage_pct", "mean_mm", "min_mm", "p05_mm", "max_mm",
                           "under_spec_pct"});
    const long m0 = long(std::floor(diff.chainage_m(0))), m1 = long(std::floor(diff.chainage_m(diff.rows() - 1)));
    for (long m = m0; m <= m1; ++m) {
      std::vector<float> v;
      long possible = 0;
      for (int i = 0; i < diff.rows(); ++i) {
        const double ch = diff.chainage_m(i);
        if (ch < double(m) || ch >= double(m + 1)) continue;
        possible += diff.rays;
        for (int j = 0; j < diff.rays; ++j)
          if (std::isfinite(diff.deviation_mm(i, j))) v.push_back(diff.deviation_mm(i, j));
      }
      if (v.empty()) continue;
      const Stats s = stats_of(v, o.min_thickness_mm);
      const double cov = 100.0 * double(s.cells) / double(std::max(1L, possible));
      w.row({std::to_string(m), std::to_string(m + 1), std::to_string(s.cells), io::format_fixed(cov, 2),
             io::format_fixed(s.mean, 3), io::format_fixed(s.min, 3), io::format_fixed(s.p05, 3), io::format_fixed(s.max, 3),
             io::format_fixed(s.under_pct, 3)});
      per_m.push_back({{"from_m", m}, {"to_m", m + 1}, {"cells", s.cells}, {"coverage_pct", rounded(cov, 2)},
                       {"mean_mm", rounded(s.mean, 3)}, {"min_mm", rounded(s.min, 3)}, {"p05_mm", rounded(s.p05, 3)},
                       {"max_mm", rounded(s.max, 3)}, {"under_spec_pct", rounded(s.under_pct, 3)},
                       {"pass", s.under_pct <= o.max_under_pct}});
    }
    w.commit();
    res.outputs.push_back(path);
  }

  // ---- along chainage: per row over the clock (the report's plot).
  {
    const std::string path = out_dir + "/along.csv";
    io::CsvWriter w(path, {"chainage_m", "cells", "mean_mm", "min_mm", "max_mm"});
    for (int i = 0; i < diff.rows(); ++i) {
      double sum = 0, mn = 1e30, mx = -1e30;
      int n = 0;
      for (int j = 0; j < diff.rays; ++j) {
        const float v = diff.deviation_mm(i, j);
        if (!std::isfinite(v)) continue;
        sum += v;
        mn = std::min(mn, double(v));
        mx = std::max(mx, double(v));
        ++n;
      }
      if (!n) continue;
      w.row({io::format_fixed(diff.chainage_m(i), 4), std::to_string(n), io::format_fixed(sum / n, 3),
             io::format_fixed(mn, 3), io::format_fixed(mx, 3)});
    }
    w.commit();
    res.outputs.push_back(path);
  }

  // ---- thin spots: connected regions under the spec (wrapping at 12 o'clock).
  std::vector<ThinSpot> spots;
  {
    cv::Mat1b mask(diff.rows(), diff.rays, uint8_t(0));
    for (int i = 0; i < diff.rows(); ++i)
      for (int j = 0; j < diff.rays; ++j)
        if (std::isfinite(diff.deviation_mm(i, j)) && diff.deviation_mm(i, j) < o.min_thickness_mm) mask(i, j) = 1;
    cv::Mat1i labels;
    const int nl = map::label_wrapped(mask, labels);
    struct Acc {
      int rmin = INT32_MAX, rmax = -1, cells = 0;
      double sum = 0, min = 1e30, sx = 0, sy = 0, sch = 0;
      std::vector<char> occ;
    };
    std::vector<Acc> acc(size_t(nl) + 1);
    for (auto& a : acc) a.occ.assign(size_t(diff.rays), 0);
    for (int i = 0; i < diff.rows(); ++i)
      for (int j = 0; j < diff.rays; ++j) {
        const int l = labels(i, j);
        if (l <= 0) continue;
        Acc& a = acc[size_t(l)];
        a.rmin = std::min(a.rmin, i);
        a.rmax = std::max(a.rmax, i);
        ++a.cells;
        const double v = diff.deviation_mm(i, j);
        a.sum += v;
        a.min = std::min(a.min, v);
        a.occ[size_t(j)] = 1;
        a.sx += std::sin(diff.clock_deg(j) * kPi / 180);
        a.sy += std::cos(diff.clock_deg(j) * kPi / 180);
        a.sch += diff.chainage_m(i);
      }
    for (int l = 1; l <= nl; ++l) {
      Acc& a = acc[size_t(l)];
      ThinSpot s;
      int first = 0, count = 0;
      clock_span(a.occ, first, count);
      s.length_mm = (a.rmax - a.rmin + 1) * diff.step_mm;
      s.arc_mm = count * diff.arc_step_mm();
      if (s.length_mm < o.min_spot_mm || s.arc_mm < o.min_spot_mm) continue;
      s.ch0 = diff.chainage_m(a.rmin) - diff.step_mm / 2000;
      s.ch1 = diff.chainage_m(a.rmax) + diff.step_mm / 2000;
      s.clock0 = diff.clock_deg(first) - diff.clock_step_deg() / 2;
      s.clock1 = diff.clock_deg((first + count - 1) % diff.rays) + diff.clock_step_deg() / 2;
      s.clock0 = std::fmod(s.clock0 + 360, 360);
      s.clock1 = std::fmod(s.clock1 + 360, 360);
      s.cells = a.cells;
      s.area_mm2 = a.cells * cell_mm2;
      s.min_mm = a.min;
      s.mean_mm = a.sum / a.cells;
      s.centre_ch = a.sch / a.cells;
      s.centre_clock = std::fmod(std::atan2(a.sx, a.sy) * 180 / kPi + 360, 360);
      spots.push_back(s);
    }
    std::sort(spots.begin(), spots.end(), [](const ThinSpot& x, const ThinSpot& y) { return x.ch0 < y.ch0; });
    for (size_t k = 0; k < spots.size(); ++k) spots[k].id = int(k + 1);
    const std::string path = out_dir + "/thin_spots.csv";
    io::CsvWriter w(path, {"id", "chainage_start_m", "chainage_end_m", "clock_start_deg", "clock_end_deg", "length_mm",
                           "arc_mm", "area_mm2", "min_mm", "mean_mm", "centre_chainage_m", "centre_clock_deg", "centre_clock"});
    for (const ThinSpot& s : spots)
      w.row({std::to_string(s.id), io::format_fixed(s.ch0, 4), io::format_fixed(s.ch1, 4), io::format_fixed(s.clock0, 2),
             io::format_fixed(s.clock1, 2), io::format_fixed(s.length_mm, 1), io::format_fixed(s.arc_mm, 1),
             io::format_fixed(s.area_mm2, 0), io::format_fixed(s.min_mm, 3), io::format_fixed(s.mean_mm, 3),
             io::format_fixed(s.centre_ch, 4), io::format_fixed(s.centre_clock, 2), oclock(s.centre_clock)});
    w.commit();
    res.outputs.push_back(path);
  }

  // ---- defects of both scans in a's frame, matched.
  nlohmann::json changes = nlohmann::json::array();
  const std::string thumbs_dir = out_dir + "/thumbs";
  {
    map::Grid gbr = ga;  // b on a's cells
    gbr.radius_mm = rb.radius_mm;
    gbr.deviation_mm = rb.deviation_mm;
    gbr.confidence = rb.confidence;
    gbr.rgb = cv::Mat3b(ga.rows(), ga.rays, cv::Vec3b(128, 128, 128));
    gbr.stage = B.meta.stage;
    gbr.date = B.meta.date;
    map::DefectOptions dopt;
    dopt.min_confidence = o.min_confidence;
    const map::DefectResult da = map::detect_defects(ga, dopt), db = map::detect_defects(gbr, dopt);
    const double R = ga.reference_radius_mm;
    auto dist = [&](const map::Defect& x, const map::Defect& y) {
      double dc = std::fmod(std::abs(x.centre_clock_deg - y.centre_clock_deg), 360.0);
      dc = std::min(dc, 360 - dc);
      return std::hypot((x.centre_chainage_m - y.centre_chainage_m) * 1000, dc * kPi / 180 * R);
    };
    std::vector<int> a_used(da.defects.size(), 0);
    struct Change {
      std::string status;
      const map::Defect *a = nullptr, *b = nullptr;
    };
    std::vector<Change> list;
    for (const map::Defect& y : db.defects) {
      int best = -1;
      double bd = o.match_distance_mm;
      for (size_t k = 0; k < da.defects.size(); ++k) {
        const map::Defect& x = da.defects[k];
        if (a_used[k] || x.direction != y.direction) continue;
        const double d = dist(x, y);
        if (d <= bd) {
          bd = d;
          best = int(k);
        }
      }
      Change c;
      c.b = &y;
      if (best < 0) {
        c.status = "new";
      } else {
        a_used[size_t(best)] = 1;
        c.a = &da.defects[size_t(best)];
        const bool grown = y.area_mm2 > c.a->area_mm2 * (1 + o.grow_area_pct / 100) ||
                           y.height_mm > c.a->height_mm + o.grow_height_mm;
        c.status = grown ? "grown" : "unchanged";
      }
      list.push_back(c);
    }
    for (size_t k = 0; k < da.defects.size(); ++k)
      if (!a_used[k]) list.push_back({"gone", &da.defects[k], nullptr});
    std::sort(list.begin(), list.end(), [](const Change& x, const Change& y) {
      const double cx = (x.b ? x.b : x.a)->centre_chainage_m, cy = (y.b ? y.b : y.a)->centre_chainage_m;
      return cx < cy;
    });
    // Thumbnails: a's deviation | b's deviation | difference, +-150 mm x +-40 deg around the defect.
    fs::create_directories(thumbs_dir);
    for (const auto& e : fs::directory_iterator(thumbs_dir)) fs::remove(e.path());
    const double dev_range = std::max(1.0, map::auto_range_mm(ga));
    const double diff_range = o.range_mm > 0 ? o.range_mm : std::max(0.5, map::range_ceil(std::abs(tot.median - o.min_thickness_mm) * 2));
    const std::string path = out_dir + "/defect_changes.csv";
    io::CsvWriter w(path, {"id", "status", "type", "direction", "a_id", "b_id", "centre_chainage_m", "centre_clock_deg",
                           "centre_clock", "a_area_mm2", "b_area_mm2", "area_change_mm2", "a_height_mm", "b_height_mm",
                           "height_change_mm", "min_difference_mm", "thumbnail"});
    int id = 0;
    for (const Change& c : list) {
      const map::Defect& d = c.b ? *c.b : *c.a;
      ++id;
      // min difference over the defect's cells (a's or b's labels)
      const map::DefectResult& dr = c.b ? db : da;
      double mind = std::numeric_limits<double>::infinity();
      for (int i = 0; i < ga.rows(); ++i)
        for (int j = 0; j < ga.rays; ++j)
          if (dr.labels(i, j) == d.id) {
            const int ii = i - r0;
            if (ii >= 0 && ii < diff.rows() && std::isfinite(diff.deviation_mm(ii, j)))
              mind = std::min(mind, double(diff.deviation_mm(ii, j)));
          }
      // thumbnail
      const int hr = int(std::lround(150 / ga.step_mm)), hc = int(std::lround(40 / ga.clock_step_deg()));
      const int ci = int(std::lround((d.centre_chainage_m - ga.chainage0_m) * 1000 / ga.step_mm));
      const int cj = int(std::lround(d.centre_clock_deg / ga.clock_step_deg()));
      const int th = 2 * hc + 1, tw = 2 * hr + 1;
      cv::Mat3b img(th, 3 * tw + 4, cv::Vec3b(255, 255, 255));
      for (int p = 0; p < 3; ++p)
        for (int x = 0; x < tw; ++x)
          for (int y = 0; y < th; ++y) {
            const int i = ci - hr + x, j = ((cj - hc + y) % ga.rays + ga.rays) % ga.rays;
            float v = kNaN;
            double range = dev_range, centre = 0;
            if (i >= 0 && i < ga.rows()) {
              if (p == 0) v = usable(ga, i, j, o.min_confidence) ? ga.deviation_mm(i, j) : kNaN;
              if (p == 1) v = rb.confidence(i, j) >= o.min_confidence ? rb.deviation_mm(i, j) : kNaN;
              if (p == 2) {
                const int ii = i - r0;
                v = ii >= 0 && ii < diff.rows() ? diff.deviation_mm(ii, j) : kNaN;
                range = diff_range;
                centre = o.min_thickness_mm;
              }
            }
            const cv::Vec3b col = map::deviation_rgb(std::isfinite(v) ? float(v - centre) : kNaN, range);
            img(y, p * (tw + 2) + x) = cv::Vec3b(col[2], col[1], col[0]);
          }
      cv::Mat3b big;
      cv::resize(img, big, cv::Size(), 2, 2, cv::INTER_NEAREST);
      char name[32];
      std::snprintf(name, sizeof name, "change_%03d.png", id);
      const std::string tpath = thumbs_dir + "/" + name;
      io::write_png(tpath, big);
      res.outputs.push_back(tpath);
      auto num = [](double v, int dec) { return std::isfinite(v) ? io::format_fixed(v, dec) : std::string(); };
      const double aa = c.a ? c.a->area_mm2 : 0, ba = c.b ? c.b->area_mm2 : 0;
      const double ah = c.a ? c.a->height_mm : 0, bh = c.b ? c.b->height_mm : 0;
      w.row({std::to_string(id), c.status, d.type, d.direction, c.a ? std::to_string(c.a->id) : "",
             c.b ? std::to_string(c.b->id) : "", io::format_fixed(d.centre_chainage_m, 4),
             io::format_fixed(d.centre_clock_deg, 2), map::oclock(d.centre_clock_deg), c.a ? num(aa, 0) : "",
             c.b ? num(ba, 0) : "", num(ba - aa, 0), c.a ? num(ah, 2) : "", c.b ? num(bh, 2) : "", num(bh - ah, 2),
             num(mind, 3), std::string("thumbs/") + name});
      changes.push_back({{"id", id},
                         {"status", c.status},
                         {"type", d.type},
                         {"direction", d.direction},
                         {"centre_chainage_m", rounded(d.centre_chainage_m, 4)},
                         {"centre_clock_deg", rounded(d.centre_clock_deg, 2)},
                         {"centre_clock", map::oclock(d.centre_clock_deg)},
                         {"a_area_mm2", c.a ? nlohmann::json(rounded(aa, 0)) : nlohmann::json()},
                         {"b_area_mm2", c.b ? nlohmann::json(rounded(ba, 0)) : nlohmann::json()},
                         {"area_change_mm2", rounded(ba - aa, 0)},
                         {"a_height_mm", c.a ? nlohmann::json(rounded(ah, 2)) : nlohmann::json()},
                         {"b_height_mm", c.b ? nlohmann::json(rounded(bh, 2)) : nlohmann::json()},
                         {"height_change_mm", rounded(bh - ah, 2)},
                         {"min_difference_mm", std::isfinite(mind) ? nlohmann::json(rounded(mind, 3)) : nlohmann::json()},
                         {"thumbnail", std::string("thumbs/") + name}});
    }
    w.commit();
    res.outputs.push_back(path);
  }

  // ---- the difference map: CSV, EXR, PNG sheets, PLY, VTK.
  {
    const std::string path = out_dir + "/difference.csv";
    std::vector<std::string> head = {"chainage_m"};
    for (int j = 0; j < diff.rays; ++j) head.push_back("d_" + io::format_double(rounded(diff.clock_deg(j), 3)));
    io::CsvWriter w(path, head);
    for (int i = 0; i < diff.rows(); ++i) {
      std::vector<std::string> row = {io::format_fixed(diff.chainage_m(i), 4)};
      for (int j = 0; j < diff.rays; ++j) {
        const float v = diff.deviation_mm(i, j);
        row.push_back(std::isfinite(v) ? io::format_fixed(v, 3) : "");
      }
      w.row(row);
    }
    w.commit();
    res.outputs.push_back(path);
  }
  const std::string reference = "difference radius(a) - radius(b) after alignment (" + quantity + ")";
  if (!o.no_exr) {
    map::write_exr(diff, out_dir + "/difference.exr", reference);
    res.outputs.push_back(out_dir + "/difference.exr");
  }
  const double sheet_range =
      o.range_mm > 0 ? o.range_mm : std::max(0.5, map::range_ceil(std::abs(tot.median - o.min_thickness_mm) * 2));
  std::vector<std::string> sheet_paths;
  if (!o.no_png) {
    map::HeatmapOptions ho;
    ho.grid = o.grid;
    ho.sheet_length_m = o.sheet_length_m;
    ho.quantity = quantity + " against spec " + io::format_double(o.min_thickness_mm) + " mm (white)";
    ho.centre_mm = o.min_thickness_mm;
    ho.high_label = "above spec";
    ho.low_label = "under spec";
    map::Grid titled = diff;
    titled.stage = A.meta.stage + " vs " + B.meta.stage;
    titled.date = A.meta.date + " / " + B.meta.date;
    for (const map::Sheet& s : map::write_sheets(titled, out_dir + "/difference", sheet_range, ho)) {
      res.outputs.push_back(s.path);
      sheet_paths.push_back(s.path);
    }
  }
  const double ply_range = std::max(0.5, map::auto_range_mm(diff));
  if (!o.no_ply) {
    map::write_cloud_ply(diff, out_dir + "/difference.ply", ply_range);
    res.outputs.push_back(out_dir + "/difference.ply");
  }
  if (!o.no_vtk) {
    map::write_vtk(diff, out_dir + "/difference.vtk", reference);
    res.outputs.push_back(out_dir + "/difference.vtk");
  }

  // ---- align.json.
  auto scan_json = [&](const Scan& s, const map::Grid* g) {
    nlohmann::json j = {{"deployment", s.deployment},
                        {"derived", s.derived},
                        {"pipe_id", s.meta.pipe_id},
                        {"stage", s.meta.stage},
                        {"date", s.meta.date},
                        {"liner", s.meta.liner},
                        {"nominal_diameter_mm", s.meta.nominal_diameter_mm},
                        {"direction", s.meta.direction},
                        {"start_chainage_m", s.meta.start_chainage_m},
                        {"pose_source", s.pose.name},
                        {"pose_file", s.pose.path},
                        {"pose_std_mean_m", rounded(s.std_mean_m, 4)},
                        {"pose_std_max_m", rounded(s.std_max_m, 4)},
                        {"rings", s.t_of_frame.size()}};
    if (g) j.update({{"chainage_from_m", rounded(g->chainage_m(0), 4)}, {"chainage_to_m", rounded(g->chainage_m(g->rows() - 1), 4)},
                     {"rays", g->rays}});
    return j;
  };
  nlohmann::json profile = nlohmann::json::array();
  for (const auto& [s, v] : cor.profile) profile.push_back({rounded(s, 2), rounded(v, 4)});
  nlohmann::json spots_json = nlohmann::json::array();
  for (const ThinSpot& s : spots)
    spots_json.push_back({{"id", s.id}, {"chainage_start_m", rounded(s.ch0, 4)}, {"chainage_end_m", rounded(s.ch1, 4)},
                          {"clock_start_deg", rounded(s.clock0, 2)}, {"clock_end_deg", rounded(s.clock1, 2)},
                          {"length_mm", rounded(s.length_mm, 1)}, {"arc_mm", rounded(s.arc_mm, 1)},
                          {"area_mm2", rounded(s.area_mm2, 0)}, {"min_mm", rounded(s.min_mm, 3)},
                          {"mean_mm", rounded(s.mean_mm, 3)}, {"centre_chainage_m", rounded(s.centre_ch, 4)},
                          {"centre_clock_deg", rounded(s.centre_clock, 2)}, {"centre_clock", oclock(s.centre_clock)}});
  const bool pass_area = tot.under_pct <= o.max_under_pct;
  const double sigma_pose = std::hypot(A.std_max_m, B.std_max_m) * 1000;
  const double sigma_shift = cor.flat ? sigma_pose : std::isfinite(axis_sigma) ? std::max(axis_sigma, cor.sigma_shift_mm) : cor.sigma_shift_mm;
  // Chainage error along the pipe (thesis Fig. 3.33) at each window: the time each scan's ring
  // was there (by its pose source), and at that time its pose source's, its encoder's and (b)
  // the registered chainage minus the truth, when both deployments have truth/pose.csv.
  const bool have_truth = !A.truth.empty() && !B.truth.empty();
  // Each scan's rings by their pose-source chainage, sorted: the ring nearest a chainage by
  // binary search (the truth diagnostics below ask ~100 000 times on a 50 m pair).
  auto ring_index = [](const Scan& s) {
    const int dir = s.meta.direction < 0 ? -1 : 1;
    std::vector<std::pair<double, double>> v;
    for (const auto& [f, t] : s.t_of_frame) v.emplace_back(s.track.chainage_at(t) + dir * s.ahead_of_frame.at(f) / 1000, t);
    std::sort(v.begin(), v.end());
    return v;
  };
  const std::vector<std::pair<double, double>> rings_a = have_truth ? ring_index(A) : decltype(ring_index(A)){},
                                               rings_b = have_truth ? ring_index(B) : decltype(ring_index(B)){};
  auto ring_time = [&](const Scan& s, double z_m) {
    const auto& v = &s == &A ? rings_a : rings_b;
    auto it = std::lower_bound(v.begin(), v.end(), std::make_pair(z_m, -1e300));
    if (it == v.end()) return v.back().second;
    if (it != v.begin() && std::abs(std::prev(it)->first - z_m) <= std::abs(it->first - z_m)) --it;
    return it->second;
  };
  // A scan's pose error (mm) at time t against its truth, and b - a at a's chainage z (b's rings
  // `applied_mm` further on).
  auto pose_err_mm = [](const Scan& s, double t) { return (s.track.chainage_at(t) - s.truth.chainage_at(t)) * 1000; };
  auto rel_err_mm = [&](double z_m, double applied_mm) {
    return pose_err_mm(B, ring_time(B, z_m - applied_mm / 1000)) - pose_err_mm(A, ring_time(A, z_m));
  };
  // The same along the whole common stretch of rings (every 5 mm, at most 4000 points): the
  // relative pose error b - a before and after registration, whatever the windows' placement.
  nlohmann::json along = nlohmann::json::object();
  if (have_truth && !ga.ring_chainage_mm.empty() && !gb.ring_chainage_mm.empty()) {
    const double lo = std::max(ga.ring_chainage_mm.front(), gb.ring_chainage_mm.front()) / 1000;
    const double hi = std::min(ga.ring_chainage_mm.back(), gb.ring_chainage_mm.back()) / 1000;
    const double dz = std::max(0.005, (hi - lo) / 4000);
    // "inner": between the first and the last accepted window's centre (beyond them the shift is
    // held constant: a pose source's error that changes there is not followed).
    double in_lo = hi, in_hi = lo;
    for (const WindowShift& w : field.windows)
      if (w.ok) in_lo = std::min(in_lo, w.chainage_m), in_hi = std::max(in_hi, w.chainage_m);
    double s2b = 0, s2r = 0, mx = 0, s2i = 0, mxi = 0;
    long n = 0, ni = 0;
    for (double z = lo; z <= hi + 1e-9; z += dz, ++n) {
      const double applied = field_applied ? field.axis_at(z) : shift_mm;
      const double rel = rel_err_mm(z, applied);
      const double e = rel + applied;
      s2b += rel * rel;
      s2r += e * e;
      mx = std::max(mx, std::abs(e));
      if (z >= in_lo && z <= in_hi) s2i += e * e, mxi = std::max(mxi, std::abs(e)), ++ni;
    }
    if (n > 0)
      along = {{"from_m", rounded(lo, 3)}, {"to_m", rounded(hi, 3)}, {"points", n},
               {"b_minus_a_pose_rms_mm", rounded(std::sqrt(s2b / double(n)), 2)},
               {"b_minus_a_registered_rms_mm", rounded(std::sqrt(s2r / double(n)), 2)},
               {"b_minus_a_registered_max_mm", rounded(mx, 2)},
               {"inner_from_m", rounded(in_lo, 3)}, {"inner_to_m", rounded(in_hi, 3)},
               {"inner_registered_rms_mm", ni ? nlohmann::json(rounded(std::sqrt(s2i / double(ni)), 2)) : nlohmann::json()},
               {"inner_registered_max_mm", ni ? nlohmann::json(rounded(mxi, 2)) : nlohmann::json()}};
  }
  nlohmann::json windows_json = nlohmann::json::array();
  for (const WindowShift& w : field.windows) {
    nlohmann::json err = nlohmann::json::object();
    if (have_truth && w.ok) {
      const double applied = field_applied ? w.shift_mm : shift_mm;
      const double ta = ring_time(A, w.chainage_m), tb = ring_time(B, w.chainage_m - applied / 1000);
      const double ea = pose_err_mm(A, ta), eb = pose_err_mm(B, tb);
      err = {{"a_pose_mm", rounded(ea, 2)}, {"b_pose_mm", rounded(eb, 2)}, {"b_registered_mm", rounded(eb + applied, 2)}};
      // The relative pose error b - a over the window's length (every 5 mm of a's chainage): its
      // mean is what one shift per window can correct, its spread about the mean what it cannot
      // (a pose source wandering within a window: docs/align.md, PF poses).
      if (o.window_m > 0) {
        std::vector<double> rel;
        for (double z = w.chainage_m - o.window_m / 2; z <= w.chainage_m + o.window_m / 2 + 1e-9; z += 0.005) {
          rel.push_back(rel_err_mm(z, applied));
        }
        double m = 0, v = 0;
        for (double x : rel) m += x / double(rel.size());
        for (double x : rel) v += (x - m) * (x - m) / double(rel.size());
        err["b_minus_a_window_mean_mm"] = rounded(m, 2);
        err["b_minus_a_window_spread_mm"] = rounded(std::sqrt(v), 2);
      }
      if (!A.encoder.empty()) err["a_encoder_mm"] = rounded((A.encoder.chainage_at(ta) - A.truth.chainage_at(ta)) * 1000, 2);
      if (!B.encoder.empty()) err["b_encoder_mm"] = rounded((B.encoder.chainage_at(tb) - B.truth.chainage_at(tb)) * 1000, 2);
    }
    nlohmann::json sec = nlohmann::json::array();
    for (double v : w.sector_mm) sec.push_back(std::isfinite(v) ? nlohmann::json(rounded(v, 3)) : nlohmann::json());
    windows_json.push_back({{"chainage_m", rounded(w.chainage_m, 4)}, {"ok", w.ok}, {"peak", rounded(w.peak, 4)},
                            {"shift_mm", rounded(w.shift_mm, 3)}, {"sigma_mm", rounded(w.sigma_mm, 3)},
                            {"all_columns_mm", rounded(w.all_mm, 3)}, {"tilt_sin_mm", rounded(w.tilt_sin_mm, 3)},
                            {"tilt_cos_mm", rounded(w.tilt_cos_mm, 3)}, {"sectors_used", w.sectors_used},
                            {"sector_shift_mm", sec}, {"chainage_error", err}});
  }
  nlohmann::json sheets_json = nlohmann::json::array();
  for (const std::string& p : sheet_paths) sheets_json.push_back(fs::path(p).lexically_relative(out_dir).string());
  res.summary = {
      {"a", scan_json(A, &ga)},
      {"b", scan_json(B, &gb)},
      {"quantity", quantity},
      {"method", "pose sources; masked NCC of high-passed deviation grids (FFT) for axial shift and roll; PCL ICP "
                 "(axial + roll) on the ring clouds, bounded by the correlation"},
      {"transform",
       {{"frame", "b moves onto a: chainage_b' = chainage_b(pose source) + shift(z, clock) / 1000 with shift = s0 + "
                  "tilt_sin sin(clock) + tilt_cos cos(clock) interpolated between the windows (axial_shift_mm: mean s0; "
                  "global_shift_mm without windows); clock_b' = clock_b + roll_deg"},
        {"axial_shift_mm", rounded(axis_mean, 3)},
        {"axial_sigma_mm", rounded(sigma_shift, 3)},
        {"axial_shift_min_mm", rounded(axis_min, 3)},
        {"axial_shift_max_mm", rounded(axis_max, 3)},
        {"global_shift_mm", rounded(shift_mm, 3)},
        {"windows_accepted", field.accepted()},
        {"windows_applied", field_applied},
        {"tilt_mean_mm", rounded(tilt_mean_mm, 3)},
        {"roll_deg", rounded(roll_deg, 4)},
        {"roll_sigma_deg", rounded(cor.flat ? o.max_roll_deg : cor.sigma_roll_deg, 4)},
        {"axial_refined", !cor.flat},
        {"pose_sigma_mm", rounded(sigma_pose, 1)}}},
      {"correlation",
       {{"verdict", cor.verdict},
        {"shift_mm", rounded(cor.shift_mm, 3)},
        {"roll_deg", rounded(cor.roll_deg, 4)},
        {"peak", rounded(cor.peak, 4)},
        {"second", rounded(cor.second, 4)},
        {"second_shift_mm", rounded(cor.second_shift_mm, 1)},
        {"sigma_shift_mm", rounded(cor.sigma_shift_mm, 3)},
        {"sigma_roll_deg", rounded(cor.sigma_roll_deg, 4)},
        {"overlap_m", rounded(cor.overlap_m, 3)},
        {"overlap_cells", cor.overlap_cells},
        {"search_shift_m", o.max_shift_m},
        {"search_roll_deg", o.max_roll_deg},
        {"profile", profile}}},
      {"windows",
       {{"window_m", o.window_m}, {"search_mm", o.window_search_mm}, {"sectors", o.sectors}, {"applied", field_applied},
        {"rms_about_global_mm", rounded(window_rms_mm, 3)}, {"sampling_floor_mm", rounded(window_floor_mm, 3)},
        {"truth", have_truth}, {"chainage_error_along", along}, {"list", windows_json}}},
      {"icp", icp_json},
      {"second_pass", pass2},
      {"difference",
       {{"cells", tot.cells},
        {"area_m2", rounded(double(tot.cells) * cell_mm2 / 1e6, 4)},
        {"chainage_from_m", rounded(diff.chainage_m(0), 4)},
        {"chainage_to_m", rounded(diff.chainage_m(diff.rows() - 1), 4)},
        {"mean_mm", rounded(tot.mean, 3)},
        {"median_mm", rounded(tot.median, 3)},
        {"min_mm", rounded(tot.min, 3)},
        {"p05_mm", rounded(tot.p05, 3)},
        {"max_mm", rounded(tot.max, 3)},
        {"under_spec_pct", rounded(tot.under_pct, 3)},
        {"step_mm", diff.step_mm},
        {"clock_step_deg", rounded(diff.clock_step_deg(), 4)},
        {"sheet_range_mm", sheet_range}}},
      {"spec",
       {{"min_thickness_mm", o.min_thickness_mm},
        {"max_under_pct", o.max_under_pct},
        {"min_spot_mm", o.min_spot_mm},
        {"thin_spots", spots.size()},
        {"pass", pass_area && spots.empty()},
        {"pass_area", pass_area}}},
      {"per_metre", per_m},
      {"thin_spots", spots_json},
      {"defect_changes", changes},
      {"sheets", sheets_json}};
  const std::string jpath = out_dir + "/align.json";
  {
    io::AtomicFile f(jpath, false);
    f.write(res.summary.dump(2) + "\n");
    f.commit();
  }
  res.outputs.push_back(jpath);
  log::info("align-scans: b moved " + io::format_fixed(axis_mean, 2) + " mm, rolled " + io::format_fixed(roll_deg, 2) +
            " deg; " + quantity + " median " + io::format_fixed(tot.median, 3) + " mm, min " + io::format_fixed(tot.min, 3) +
            " mm, " + io::format_fixed(tot.under_pct, 2) + " % under " + io::format_double(o.min_thickness_mm) + " mm; " +
            std::to_string(spots.size()) + " thin spots, " + std::to_string(changes.size()) + " defect changes");
  return res;
}

}  // namespace pipescan::align
