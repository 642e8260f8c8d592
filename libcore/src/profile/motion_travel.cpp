#include "pipescan/profile/motion_travel.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::profile {

namespace {
using V3 = Eigen::Vector3d;

// Where the ray from the origin along unit d meets the cylinder (axis point c, unit u, radius
// R) from inside; false when it runs along the axis or the origin is outside.
bool wall_hit(const V3& d, const V3& c, const V3& u, double R, V3& hit) {
  const V3 w = -c;
  const V3 dp = d - d.dot(u) * u, wp = w - w.dot(u) * u;
  const double a = dp.squaredNorm(), b = 2 * wp.dot(dp), cc = wp.squaredNorm() - R * R;
  if (a < 1e-6 || cc >= 0) return false;
  const double lambda = (-b + std::sqrt(b * b - 4 * a * cc)) / (2 * a);
  hit = lambda * d;
  return lambda > 0;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}
}  // namespace

std::vector<TravelStep> pair_travels(const MotionAxes& motion, const std::map<long, WallAtFrame>& walls,
                                     const Eigen::Matrix3d& R3, const Eigen::Vector3d& T3, double max_ahead_radii) {
  std::vector<TravelStep> out;
  for (size_t k = 0; k < motion.pairs.size() && k < motion.tracks.size(); ++k) {
    const MotionPair& p = motion.pairs[k];
    TravelStep s;
    s.frame_a = p.frame_a;
    s.frame_b = p.frame_b;
    s.t_a_s = p.t_a_s;
    s.t_b_s = p.t_b_s;
    const auto wa = walls.find(p.frame_a), wb = walls.find(p.frame_b);
    if (p.ok && wa != walls.end() && wb != walls.end()) {
      // The walls in the colour camera's frame: X_rgb = R3 X_left + T3.
      const V3 ua = (R3 * wa->second.axis).normalized(), ca = R3 * wa->second.centre + T3;
      const V3 ub = (R3 * wb->second.axis).normalized(), cb = R3 * wb->second.centre + T3;
      const V3 u = (ua + ub).normalized();
      std::vector<double> est;
      const MotionTracks& t = motion.tracks[k];
      for (size_t i = 0; i < t.a.size(); ++i) {
        V3 pa, pb;
        if (!wall_hit(V3(t.a[i].x, t.a[i].y, 1).normalized(), ca, ua, wa->second.radius_mm, pa)) continue;
        if (std::abs(pa.dot(ua)) > max_ahead_radii * wa->second.radius_mm) continue;
        if (!wall_hit(V3(t.b[i].x, t.b[i].y, 1).normalized(), cb, ub, wb->second.radius_mm, pb)) continue;
        // The wall point is fixed: camera b sits at pa - pb in camera a's frame.
        est.push_back((pa - pb).dot(u));
      }
      s.tracks = int(est.size());
      if (est.size() >= 20) {
        s.travel_mm = median(est);
        std::vector<double> dev(est.size());
        for (size_t i = 0; i < est.size(); ++i) dev[i] = std::abs(est[i] - s.travel_mm);
        s.std_mm = 1.4826 * median(dev) / std::sqrt(double(est.size()));
        s.ok = std::isfinite(s.travel_mm);
      }
    }
    out.push_back(s);
  }
  return out;
}

VoChain chain_travels(const std::vector<TravelStep>& steps,
                      const std::function<double(const TravelStep&)>& fallback_travel_mm, const VoChainOptions& opt) {
  VoChain c;
  std::map<long, const TravelStep*> from;  // the first pair starting at each frame
  for (const TravelStep& s : steps) from.emplace(s.frame_a, &s);
  auto first = std::find_if(steps.begin(), steps.end(), [](const TravelStep& s) { return s.ok; });
  if (first == steps.end()) return c;
  double travel = 0, var = 0;
  // The travel so far, its variance from pairs and bridges and the scale error's share.
  auto row = [&](long frame, double t, bool bridged) {
    const double scale = opt.scale_std * travel;
    c.rows.push_back({frame, t, travel, std::sqrt(var + scale * scale), bridged});
  };
  auto bridge = [&](const TravelStep& gap) {
    const double d = fallback_travel_mm(gap);
    travel += d;
    var += opt.bridge_std * d * opt.bridge_std * d;
    c.bridged_mm += std::abs(d);
    ++c.bridged;
  };
  row(first->frame_a, first->t_a_s, false);
  const TravelStep* s = &*first;
  while (s) {
    if (s->ok) {
      travel += s->travel_mm;
      var += s->std_mm * s->std_mm;
      ++c.links;
    } else {
      bridge(*s);
    }
    row(s->frame_b, s->t_b_s, !s->ok);
    // The next link starts at this one's end, else at the next frame that starts one.
    auto it = from.lower_bound(s->frame_b);
    if (it == from.end()) break;
    if (it->first != s->frame_b) {
      TravelStep gap;
      gap.frame_a = s->frame_b;
      gap.t_a_s = s->t_b_s;
      gap.frame_b = it->first;
      gap.t_b_s = it->second->t_a_s;
      bridge(gap);
      row(gap.frame_b, gap.t_b_s, true);
    }
    s = it->second;
  }
  return c;
}

nlohmann::json write_vo_poses(const std::string& deployment, double start_chainage_m, const MotionAxes& motion,
                              const std::map<long, WallAtFrame>& walls, const std::function<double(double)>& cam_chainage,
                              int dir_sign, const std::string& source, const std::string& path, bool skip_when_none) {
  const std::vector<TravelStep> steps = pair_travels(motion, walls, motion.rgb_from_left_R, motion.rgb_from_left_T);
  const VoChain chain = chain_travels(steps, [&](const TravelStep& s) {
    return 1000.0 * dir_sign * (cam_chainage(s.t_b_s) - cam_chainage(s.t_a_s));
  });
  if (chain.rows.empty()) {
    const std::string why = "no pair of colour frames whose travel the wall scales";
    if (skip_when_none) return skip_vo_poses(path, why);
    throw DataError(deployment, "a pair of colour frames whose travel the wall scales, for --vo-poses");
  }
  io::CsvWriter w(path, {"t_s", "chainage_m", "std_m"});
  const double ch0 = cam_chainage(chain.rows.front().t_s);
  const VoChainOptions vopt;
  const double offset_m = vopt.start_std_m + vopt.source_scale_std * std::abs(ch0 - start_chainage_m);
  io::CsvText rows(3);
  for (const VoChain::Row& r : chain.rows)
    rows.fixed(r.t_s, 6).fixed(ch0 + dir_sign * r.travel_mm / 1000.0, 6).fixed(std::hypot(r.std_mm / 1000.0, offset_m), 6).end_row();
  w.write(rows);
  w.commit();
  const VoChain::Row& last = chain.rows.back();
  const double source_m = dir_sign * (cam_chainage(last.t_s) - ch0);
  log::info("visual odometry: " + io::format_fixed(last.travel_mm / 1000.0, 4) + " m over " +
            std::to_string(chain.links) + " pairs (" + std::to_string(chain.bridged) + " bridged by " + source + " over " +
            io::format_fixed(chain.bridged_mm / 1000.0, 4) + " m, which travelled " + io::format_fixed(source_m, 4) +
            " m in all); 1-sigma at the end " + io::format_fixed(last.std_mm, 1) + " mm");
  return {{"file", path}, {"rows", chain.rows.size()}, {"links", chain.links}, {"bridged", chain.bridged},
          {"bridged_m", chain.bridged_mm / 1000.0}, {"travel_m", last.travel_mm / 1000.0},
          {"std_end_m", last.std_mm / 1000.0}, {"start_std_m", offset_m}, {"source_travel_m", source_m}, {"source", source}};
}

nlohmann::json skip_vo_poses(const std::string& path, const std::string& why) {
  io::CsvWriter w(path, {"t_s", "chainage_m", "std_m"});
  w.commit();
  log::warn("visual odometry skipped (" + why + "): " + path + " has no rows");
  return {{"file", path}, {"rows", 0}, {"skipped", why}};
}

}  // namespace pipescan::profile
