// align-scans' truth diagnostics: chainage errors along the pipe (thesis Fig. 3.33) against the
// simulator's truth/pose.csv, when both deployments have one (align/stages.hpp, docs/align.md).
#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>
#include <vector>

#include "pipescan/align/stages.hpp"

namespace pipescan::align {

namespace {

// Each scan's rings by their pose-source chainage, sorted: the ring nearest a chainage by
// binary search (the diagnostics ask ~100 000 times on a 50 m pair).
class RingTimes {
 public:
  RingTimes(const Scan& a, const Scan& b) : a_(a), b_(b), rings_a_(index(a)), rings_b_(index(b)) {}

  // A scan's pose error (mm) at time t against its truth.
  static double pose_err_mm(const Scan& s, double t) { return (s.track.chainage_at(t) - s.truth.chainage_at(t)) * 1000; }
  // The time the scan's ring nearest z_m was taken.
  double ring_time(const Scan& s, double z_m) const {
    const auto& v = &s == &a_ ? rings_a_ : rings_b_;
    auto it = std::lower_bound(v.begin(), v.end(), std::make_pair(z_m, -1e300));
    if (it == v.end()) return v.back().second;
    if (it != v.begin() && std::abs(std::prev(it)->first - z_m) <= std::abs(it->first - z_m)) --it;
    return it->second;
  }
  // b - a at a's chainage z (b's rings `applied_mm` further on).
  double rel_err_mm(double z_m, double applied_mm) const {
    return pose_err_mm(b_, ring_time(b_, z_m - applied_mm / 1000)) - pose_err_mm(a_, ring_time(a_, z_m));
  }

 private:
  static std::vector<std::pair<double, double>> index(const Scan& s) {
    const int dir = s.meta.direction < 0 ? -1 : 1;
    std::vector<std::pair<double, double>> v;
    for (const auto& [f, t] : s.t_of_frame) v.emplace_back(s.track.chainage_at(t) + dir * s.ahead_of_frame.at(f) / 1000, t);
    std::sort(v.begin(), v.end());
    return v;
  }
  const Scan &a_, &b_;
  std::vector<std::pair<double, double>> rings_a_, rings_b_;
};

// The relative pose error b - a along the whole common stretch of rings (every 5 mm, at most
// 4000 points), before and after registration, whatever the windows' placement.
AlongError along_error(const RingTimes& rt, const map::Grid& ga, const map::Grid& gb, const Refinement& r,
                       double shift_mm) {
  AlongError e;
  if (ga.ring_chainage_mm.empty() || gb.ring_chainage_mm.empty()) return e;
  const double lo = std::max(ga.ring_chainage_mm.front(), gb.ring_chainage_mm.front()) / 1000;
  const double hi = std::min(ga.ring_chainage_mm.back(), gb.ring_chainage_mm.back()) / 1000;
  const double dz = std::max(0.005, (hi - lo) / 4000);
  // "inner": between the first and the last accepted window's centre (beyond them the shift is
  // held constant: a pose source's error that changes there is not followed).
  double in_lo = hi, in_hi = lo;
  for (const WindowShift& w : r.field.windows)
    if (w.ok) in_lo = std::min(in_lo, w.chainage_m), in_hi = std::max(in_hi, w.chainage_m);
  double s2b = 0, s2r = 0, mx = 0, s2i = 0, mxi = 0;
  long n = 0, ni = 0;
  for (double z = lo; z <= hi + 1e-9; z += dz, ++n) {
    const double applied = r.applied ? r.field.axis_at(z) : shift_mm;
    const double rel = rt.rel_err_mm(z, applied);
    const double err = rel + applied;
    s2b += rel * rel;
    s2r += err * err;
    mx = std::max(mx, std::abs(err));
    if (z >= in_lo && z <= in_hi) s2i += err * err, mxi = std::max(mxi, std::abs(err)), ++ni;
  }
  if (n <= 0) return e;
  e.have = true;
  e.from_m = lo, e.to_m = hi, e.points = n;
  e.pose_rms_mm = std::sqrt(s2b / double(n));
  e.registered_rms_mm = std::sqrt(s2r / double(n));
  e.registered_max_mm = mx;
  e.inner_from_m = in_lo, e.inner_to_m = in_hi, e.inner_points = ni;
  if (ni) e.inner_rms_mm = std::sqrt(s2i / double(ni)), e.inner_max_mm = mxi;
  return e;
}

// One accepted window's errors: each scan's pose source, b registered, the encoders.
WindowError window_error(const RingTimes& rt, const Scan& A, const Scan& B, const WindowShift& w, const Refinement& r,
                         double shift_mm, const AlignOptions& o) {
  WindowError e;
  e.have = true;
  const double applied = r.applied ? w.shift_mm : shift_mm;
  const double ta = rt.ring_time(A, w.chainage_m), tb = rt.ring_time(B, w.chainage_m - applied / 1000);
  e.a_pose_mm = RingTimes::pose_err_mm(A, ta), e.b_pose_mm = RingTimes::pose_err_mm(B, tb);
  e.b_registered_mm = e.b_pose_mm + applied;
  // The relative pose error b - a over the window's length (every 5 mm of a's chainage): its
  // mean is what one shift per window can correct, its spread about the mean what it cannot
  // (a pose source wandering within a window: docs/align.md, PF poses).
  if (o.window_m > 0) {
    std::vector<double> rel;
    for (double z = w.chainage_m - o.window_m / 2; z <= w.chainage_m + o.window_m / 2 + 1e-9; z += 0.005) {
      rel.push_back(rt.rel_err_mm(z, applied));
    }
    double m = 0, v = 0;
    for (double x : rel) m += x / double(rel.size());
    for (double x : rel) v += (x - m) * (x - m) / double(rel.size());
    e.have_window = true;
    e.window_mean_mm = m;
    e.window_spread_mm = std::sqrt(v);
  }
  e.have_a_encoder = !A.encoder.empty();
  if (e.have_a_encoder) e.a_encoder_mm = (A.encoder.chainage_at(ta) - A.truth.chainage_at(ta)) * 1000;
  e.have_b_encoder = !B.encoder.empty();
  if (e.have_b_encoder) e.b_encoder_mm = (B.encoder.chainage_at(tb) - B.truth.chainage_at(tb)) * 1000;
  return e;
}

}  // namespace

TruthCheck truth_check(const LoadedScans& s, const map::Grid& gb, const Refinement& r, double shift_mm,
                       const AlignOptions& o) {
  TruthCheck t;
  t.windows.resize(r.field.windows.size());
  t.have_truth = !s.a.truth.empty() && !s.b.truth.empty();
  if (!t.have_truth) return t;
  const RingTimes rt(s.a, s.b);
  t.along = along_error(rt, s.grid_a, gb, r, shift_mm);
  for (size_t k = 0; k < r.field.windows.size(); ++k)
    if (r.field.windows[k].ok) t.windows[k] = window_error(rt, s.a, s.b, r.field.windows[k], r, shift_mm, o);
  return t;
}

}  // namespace pipescan::align
