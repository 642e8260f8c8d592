// Each defect's chainage 1-sigma and encoder-only chainage from rings.csv's pose columns.
#include "pipescan/map/defect_pose.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::map {

RingPoses read_ring_poses(const std::string& rings_csv) {
  RingPoses r;
  io::CsvReader in(rings_csv, {"frame", "t_s", "distance_m", "chainage_m"});
  const int s = in.column_index("chainage_std_m"), e = in.column_index("encoder_chainage_m");
  r.has_std = s >= 0;
  r.has_encoder = e >= 0;
  if (!r.any()) return r;
  while (in.next()) {
    r.t_s.push_back(in.number(1));
    r.chainage_m.push_back(in.number(3));
    if (r.has_std) r.std_m.push_back(in.number(size_t(s)));
    if (r.has_encoder) r.encoder_chainage_m.push_back(in.number(size_t(e)));
  }
  if (r.t_s.empty()) throw DataError(rings_csv, "at least one ring row after the header");
  return r;
}

namespace {

// Linear interpolation of y over x at v, x ascending; clamped outside.
double interp(const std::vector<double>& x, const std::vector<double>& y, double v) {
  if (v <= x.front()) return y.front();
  if (v >= x.back()) return y.back();
  const size_t j = size_t(std::upper_bound(x.begin(), x.end(), v) - x.begin());
  const double w = x[j] == x[j - 1] ? 0.0 : (v - x[j - 1]) / (x[j] - x[j - 1]);
  return y[j - 1] + w * (y[j] - y[j - 1]);
}

}  // namespace

DefectPoses defect_poses(const RingPoses& rings, const std::vector<Defect>& defects) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  DefectPoses res;
  res.has_std = rings.has_std;
  res.has_encoder = rings.has_encoder;
  res.rows.assign(defects.size(), DefectPose{nan, nan});
  std::vector<DefectPose>& out = res.rows;
  if (!rings.any() || rings.t_s.empty()) return res;
  // Chainage -> time over the rings sorted by chainage (a run in either direction).
  std::vector<size_t> order(rings.t_s.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return rings.chainage_m[a] < rings.chainage_m[b]; });
  std::vector<double> ch, t;
  for (size_t i : order) ch.push_back(rings.chainage_m[i]), t.push_back(rings.t_s[i]);
  // Time -> pose over the rings in time order.
  std::vector<size_t> by_t(rings.t_s.size());
  std::iota(by_t.begin(), by_t.end(), size_t(0));
  std::stable_sort(by_t.begin(), by_t.end(), [&](size_t a, size_t b) { return rings.t_s[a] < rings.t_s[b]; });
  std::vector<double> tt, sd, off;
  for (size_t i : by_t) {
    tt.push_back(rings.t_s[i]);
    if (rings.has_std) sd.push_back(rings.std_m[i]);
    if (rings.has_encoder) off.push_back(rings.encoder_chainage_m[i] - rings.chainage_m[i]);
  }
  for (size_t k = 0; k < defects.size(); ++k) {
    const double c = defects[k].centre_chainage_m;
    const double when = interp(ch, t, c);
    if (rings.has_std) out[k].chainage_std_m = interp(tt, sd, when);
    if (rings.has_encoder) out[k].encoder_chainage_m = c + interp(tt, off, when);
  }
  return res;
}

}  // namespace pipescan::map
