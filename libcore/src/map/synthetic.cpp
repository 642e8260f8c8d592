#include "pipescan/map/synthetic.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "pipescan/core/math.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/ply.hpp"

namespace pipescan::map {

long write_synthetic_rings(const std::string& deployment, const std::string& rings_dir, const SyntheticRings& spec) {
  deploy::DeploymentMeta meta;
  meta.pipe_id = spec.pipe_id;
  meta.stage = spec.stage;
  meta.date = spec.date;
  meta.nominal_diameter_mm = spec.nominal_diameter_mm;
  meta.direction = spec.direction;
  meta.start_chainage_m = spec.start_chainage_m;
  io::ensure_parent_dir(deployment + "/deployment.yml");
  deploy::write_deployment_yml(deployment + "/deployment.yml", meta);

  std::vector<double> ch = spec.ring_chainage_m;
  if (ch.empty()) {
    const double dx = spec.speed_mps / spec.fps;
    const long n = long(std::floor(spec.length_m / dx + 1e-9)) + 1;
    for (long i = 0; i < n; ++i) ch.push_back(spec.start_chainage_m + spec.direction * double(i) * dx);
  }
  const int N = spec.rays;
  io::ensure_parent_dir(rings_dir + "/rings.csv");
  io::CsvWriter rings(rings_dir + "/rings.csv",
                      {"frame", "t_s", "distance_m", "chainage_m", "centre_x_mm", "centre_y_mm", "mean_radius_mm",
                       "d_min_mm", "d_max_mm", "ovality_pct", "ovality_astm_pct", "valid_rays", "pitch_deg", "yaw_deg",
                       "ahead_mm", "d_mean_mm", "fit_radius_mm"},
                      false);
  io::CsvWriter prof(rings_dir + "/profiles.csv",
                     {"frame", "ray", "clock_deg", "radius_mm", "deviation_mm", "confidence", "axial_mm", "red",
                      "green", "blue"},
                     false);
  std::vector<std::string> clock_text(size_t(N), "");
  for (int j = 0; j < N; ++j) clock_text[size_t(j)] = io::format_fixed(360.0 * j / N, 3);
  const size_t n_rays = size_t(N);
  std::vector<double> r(n_rays), ax(n_rays), conf(n_rays);
  std::vector<char> ok(n_rays);
  std::vector<std::array<unsigned char, 3>> col(n_rays);
  std::vector<double> sorted;
  std::unique_ptr<io::PlyStreamWriter> cloud;
  if (spec.write_cloud)
    cloud = std::make_unique<io::PlyStreamWriter>(rings_dir + "/cloud.ply", true,
                                                  std::vector<std::string>{"confidence", "frame"});
  for (size_t i = 0; i < ch.size(); ++i) {
    const long ring = long(i);
    sorted.clear();
    double sum = 0;
    for (int j = 0; j < N; ++j) {
      const double clock = 360.0 * j / N;
      ok[size_t(j)] = spec.valid ? spec.valid(ring, j) : true;
      ax[size_t(j)] = spec.axial_mm ? spec.axial_mm(ring, clock) : 0.0;
      const double ray_ch = ch[i] + spec.direction * ax[size_t(j)] / 1000.0;
      r[size_t(j)] = spec.radius_mm ? spec.radius_mm(ray_ch, clock) : 222.5;
      if (spec.radius_noise_mm) r[size_t(j)] += spec.radius_noise_mm(ring, j);
      conf[size_t(j)] = spec.confidence ? spec.confidence(ring, j) : 1.0;
      col[size_t(j)] = {100, 110, 120};
      if (spec.rgb) spec.rgb(ray_ch, clock, col[size_t(j)].data());
      if (ok[size_t(j)]) {
        sorted.push_back(r[size_t(j)]);
        sum += r[size_t(j)];
      }
    }
    double fit = 0;
    if (!sorted.empty()) {
      std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
      fit = sorted[sorted.size() / 2];
    }
    const double mean = sorted.empty() ? 0 : sum / double(sorted.size());
    const std::string fr = std::to_string(ring);
    rings.row({fr, io::format_fixed(double(i) / spec.fps, 6), io::format_fixed(std::abs(ch[i] - ch[0]), 6),
               io::format_fixed(ch[i], 6), "0.000", "0.000", io::format_fixed(mean, 3), io::format_fixed(2 * mean, 3),
               io::format_fixed(2 * mean, 3), "0.0000", "0.0000", std::to_string(sorted.size()), "0.0000", "0.0000",
               io::format_fixed(spec.ahead_mm, 3), io::format_fixed(2 * mean, 3), io::format_fixed(fit > 0 ? fit : 1.0, 3)});
    for (int j = 0; j < N && cloud; ++j) {
      const size_t k = size_t(j);
      if (!ok[k]) continue;
      const double c = 2 * kPi * j / N;
      const float sc[2] = {float(conf[k]), float(ring)};
      cloud->add(float(r[k] * std::sin(c)), float(-r[k] * std::cos(c)),
                 float(ch[i] * 1000 + spec.direction * ax[k]), col[k].data(), sc);
    }
    for (int j = 0; j < N; ++j) {
      const size_t k = size_t(j);
      const bool v = ok[k];
      prof.row({fr, std::to_string(j), clock_text[k], v ? io::format_fixed(r[k], 3) : "",
                v ? io::format_fixed(r[k] - fit, 3) : "", v ? io::format_fixed(conf[k], 3) : "0.000",
                v ? io::format_fixed(ax[k], 2) : "", std::to_string(v ? col[k][0] : 128),
                std::to_string(v ? col[k][1] : 128), std::to_string(v ? col[k][2] : 128)});
    }
  }
  prof.commit();
  rings.commit();
  if (cloud) cloud->finish();
  return long(ch.size());
}

}  // namespace pipescan::map
