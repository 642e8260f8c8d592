// The common pose file: t_s,chainage_m,std_m (deploy/poses.hpp).
#include "pipescan/deploy/poses.hpp"

#include <algorithm>
#include <cmath>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::deploy {

namespace {
const std::vector<std::string> kPoseCols = {"t_s", "chainage_m", "std_m"};

// Interpolates column `get` of the track at t (clamped at the ends).
template <class Get>
double interp(const std::vector<PoseSample>& s, double t, Get get) {
  if (s.empty()) return std::nan("");
  if (t <= s.front().t_s) return get(s.front());
  if (t >= s.back().t_s) return get(s.back());
  auto it = std::upper_bound(s.begin(), s.end(), t, [](double v, const PoseSample& p) { return v < p.t_s; });
  const PoseSample& b = *it;
  const PoseSample& a = *(it - 1);
  if (b.t_s <= a.t_s) return get(b);
  const double w = (t - a.t_s) / (b.t_s - a.t_s);
  return get(a) + w * (get(b) - get(a));
}
}  // namespace

double PoseTrack::chainage_at(double t_s) const {
  return interp(samples, t_s, [](const PoseSample& p) { return p.chainage_m; });
}
double PoseTrack::std_at(double t_s) const {
  return interp(samples, t_s, [](const PoseSample& p) { return p.std_m; });
}

PoseTrack read_poses_csv(const std::string& path) {
  io::CsvReader r(path, {"t_s", "chainage_m"});
  PoseTrack track;
  const int std_col = r.column_index("std_m");
  track.has_std = std_col >= 0;
  double last = -INFINITY;
  while (r.next()) {
    PoseSample p;
    p.t_s = r.number(0);
    if (p.t_s < last) r.fail(0, "time goes backwards: t_s " + std::string(r.str(0)) + " after " + io::format_double(last));
    last = p.t_s;
    p.chainage_m = r.number(1);
    if (std_col >= 0) {
      p.std_m = r.number(static_cast<size_t>(std_col));
      if (p.std_m < 0) r.fail(static_cast<size_t>(std_col), "expected std_m >= 0, got " + std::string(r.str(std_col)));
    }
    track.samples.push_back(p);
  }
  if (track.samples.empty()) throw DataError(path, "at least one pose row after the header");
  return track;
}

void write_poses_csv(const std::string& path, const std::vector<PoseSample>& rows) {
  double last = -INFINITY;
  for (size_t i = 0; i < rows.size(); ++i) {
    const PoseSample& p = rows[i];
    const long line = static_cast<long>(i) + 2;
    if (!std::isfinite(p.t_s) || !std::isfinite(p.chainage_m) || !std::isfinite(p.std_m))
      throw DataError(path, line, "t_s/chainage_m/std_m", "expected finite numbers (nothing written)");
    if (p.t_s < last) throw DataError(path, line, "t_s", "time goes backwards (nothing written)");
    if (p.std_m < 0) throw DataError(path, line, "std_m", "expected std_m >= 0 (nothing written)");
    last = p.t_s;
  }
  if (rows.empty()) throw DataError(path, "at least one pose row (nothing written)");
  io::CsvWriter w(path, kPoseCols);
  for (const PoseSample& p : rows)
    w.row({io::format_double(p.t_s), io::format_double(p.chainage_m), io::format_double(p.std_m)});
  w.commit();
}

double distance_at(const std::vector<OdomSample>& od, double t) {
  if (t <= od.front().t_s) return od.front().distance_m;
  if (t >= od.back().t_s) return od.back().distance_m;
  auto it = std::upper_bound(od.begin(), od.end(), t, [](double v, const OdomSample& s) { return v < s.t_s; });
  const OdomSample& b = *it;
  const OdomSample& a = *(it - 1);
  const double f = b.t_s > a.t_s ? (t - a.t_s) / (b.t_s - a.t_s) : 0;
  return a.distance_m + f * (b.distance_m - a.distance_m);
}

std::vector<PoseSample> poses_from_encoder(const std::vector<OdomSample>& encoder, double start_chainage_m,
                                           int direction, double drift_frac) {
  std::vector<PoseSample> out;
  out.reserve(encoder.size());
  const double dir = direction < 0 ? -1.0 : 1.0;
  double travelled = 0, prev = encoder.empty() ? 0 : encoder.front().distance_m;
  for (const OdomSample& o : encoder) {
    travelled += std::abs(o.distance_m - prev);
    prev = o.distance_m;
    out.push_back({o.t_s, start_chainage_m + dir * o.distance_m, drift_frac * travelled});
  }
  return out;
}

}  // namespace pipescan::deploy
