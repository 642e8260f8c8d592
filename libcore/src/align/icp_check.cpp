// align-scans, step 4 of docs/align.md: ICP on the ring clouds, bounded by the correlation
// (align/stages.hpp; the PCL call is in icp_pcl.cpp).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <vector>

#include "pipescan/align/stages.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/ply.hpp"

namespace fs = std::filesystem;

namespace pipescan::align {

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
  // z offset per frame: the ring's chainage as the grid places it (the pose source's camera
  // chainage + direction x ahead_mm, scan.cpp) minus rings.csv's, which the cloud's z holds.
  // The pose source gives the camera's chainage, not the ring's: without the ahead offset every
  // point lands that far off (all of them outside the common range once ahead exceeds the scan).
  const int dir = s.meta.direction < 0 ? -1 : 1;
  std::map<long, double> dz;
  for (const auto& [f, ch] : s.file_chainage) {
    auto ah = s.ahead_of_frame.find(f);
    const double ahead_m = ah == s.ahead_of_frame.end() ? 0.0 : ah->second / 1000;
    dz[f] = (s.track.chainage_at(s.t_of_frame.at(f)) + dir * ahead_m + shift_m - ch) * 1000;
  }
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

// Median radius of the usable cells of g.
double median_radius(const map::Grid& g, double min_confidence) {
  std::vector<float> v;
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j)
      if (usable(g, i, j, min_confidence)) v.push_back(g.radius_mm(i, j));
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return double(v[v.size() / 2]);
}

std::string icp_verdict(const IcpResult& icp, const Correlation& cor, const AlignOptions& o) {
  if (icp.target_points < 10 || icp.source_points < 10) return "not run: no clouds (rings/cloud.ply)";
  if (!icp.converged) return "rejected: did not converge";
  if (cor.flat) return "rejected: the correlation was flat, ICP would slide along the pipe";
  if (std::abs(icp.tz_mm) > o.icp_max_step_mm) return "rejected: axial step beyond --icp-max-step-mm";
  if (std::abs(icp.roll_deg) > o.icp_max_roll_deg) return "rejected: roll step beyond --icp-max-roll-deg";
  if (icp.rms_after_mm > icp.rms_before_mm) return "rejected: no better fit";
  return o.icp == "apply" ? "applied" : "checked (not applied: --icp check)";
}

}  // namespace

IcpCheck check_icp(const LoadedScans& s, const map::Grid& gbs, const CoarseResult& coarse, const AlignOptions& o) {
  IcpCheck r;
  r.shift_mm = coarse.shift_mm;
  r.roll_deg = coarse.roll_deg;
  if (o.icp == "off") return r;
  const Scan &A = s.a, &B = s.b;
  if (!(fs::exists(A.rings_dir + "/cloud.ply") && fs::exists(B.rings_dir + "/cloud.ply"))) {
    r.verdict = "not run: no clouds (rings/cloud.ply)";
    return r;
  }
  const double shift_mm = coarse.shift_mm, roll_deg = coarse.roll_deg;
  const double lo = std::max(s.a_lo_m, s.b_lo_m + shift_mm / 1000) * 1000,
               hi = std::min(s.a_hi_m, s.b_hi_m + shift_mm / 1000) * 1000;
  // b's median radius brought to a's: a liner's mean thickness is not a registration error.
  const double ra = median_radius(s.grid_a, o.min_confidence);
  const double rb = median_radius(gbs, o.min_confidence);
  const double dr = ra - rb;
  const auto pa = cloud_points(A, 0, 0, 0, o, lo, hi);
  const auto pb = cloud_points(B, shift_mm / 1000, roll_deg, dr, o, lo, hi);
  r.icp = icp_axial_roll(pa, pb, o.icp_max_distance_mm, o.icp_iterations);
  r.ran = true;
  r.radial_offset_mm = dr;
  r.verdict = icp_verdict(r.icp, coarse.correlation, o);
  r.applied = r.verdict == "applied";
  if (r.applied) {
    r.shift_mm += r.icp.tz_mm;
    r.roll_deg += r.icp.roll_deg;
  }
  log::info("icp: step " + io::format_fixed(r.icp.tz_mm, 2) + " mm, roll " + io::format_fixed(r.icp.roll_deg, 3) +
            " deg, rms " + io::format_fixed(r.icp.rms_before_mm, 3) + " -> " + io::format_fixed(r.icp.rms_after_mm, 3) +
            " mm: " + r.verdict);
  return r;
}

}  // namespace pipescan::align
