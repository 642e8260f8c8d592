#include "pipescan/profile/raycast.hpp"
#include "pipescan/core/math.hpp"

#include <opencv2/core/utility.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <condition_variable>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/memory.hpp"
#include "pipescan/core/ordered_parallel.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/profile/circle_fit.hpp"
#include "pipescan/profile/invert.hpp"
#include "pipescan/profile/motion_travel.hpp"
#include "pipescan/profile/raycast_axis.hpp"

namespace fs = std::filesystem;

namespace pipescan::profile {

namespace {

// ---------- streamed reading of triangulate's PLY (binary little-endian), frame by frame ----------
class PlyFrameReader {
 public:
  explicit PlyFrameReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw DataError(path, "a readable PLY file (triangulate's points.ply)");
    std::string line;
    std::getline(in_, line);
    if (line != "ply") throw DataError(path, "a PLY file starting with 'ply'");
    bool in_vertex = false, seen_vertex = false;
    while (std::getline(in_, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      std::istringstream s(line);
      std::string kw;
      s >> kw;
      if (kw == "format") {
        std::string f;
        s >> f;
        if (f != "binary_little_endian")
          throw DataError(path, "binary_little_endian PLY (as triangulate writes), got format " + f);
      } else if (kw == "element") {
        std::string name;
        s >> name;
        in_vertex = name == "vertex";
        if (in_vertex) { s >> count_; seen_vertex = true; }
        else if (!seen_vertex) throw DataError(path, "the vertex element first");
      } else if (kw == "property" && in_vertex) {
        std::string type, name;
        s >> type;
        if (type == "list") throw DataError(path, "scalar vertex properties only");
        s >> name;
        const std::optional<io::PlyType> t = io::parse_ply_type(type);
        if (!t) throw DataError(path, "a known PLY property type, got '" + type + "'");
        Prop p{name, *t, offset_};
        offset_ += io::ply_type_size(*t);
        props_.push_back(p);
      } else if (kw == "end_header") {
        break;
      }
    }
    if (!in_) throw DataError(path, "a PLY header ending in end_header");
    for (const char* n : {"x", "y", "z", "frame", "confidence"})
      if (index(n) < 0) throw DataError(path, std::string("a vertex property '") + n + "' (triangulate's points.ply)");
    ix_ = index("x"); iy_ = index("y"); iz_ = index("z"); ifr_ = index("frame"); ico_ = index("confidence");
    ir_ = index("red"); ig_ = index("green"); ib_ = index("blue");
  }
  size_t count() const { return count_; }

  // The next frame's points; false at the end.
  bool next(RingPoints& ring) {
    ring = RingPoints();
    if (!have_pending_ && !read_one()) return false;
    have_pending_ = false;
    ring.frame = frame_number();
    if (ring.frame < last_frame_) throw DataError(path_, "vertices grouped by increasing frame (vertex " + std::to_string(read_) + ")");
    last_frame_ = ring.frame;
    for (;;) {
      ring.X.emplace_back(value(ix_), value(iy_), value(iz_));
      ring.confidence.push_back(float(value(ico_)));
      std::array<uint8_t, 3> c{128, 128, 128};
      if (ir_ >= 0 && ig_ >= 0 && ib_ >= 0)
        c = {colour(ir_), colour(ig_), colour(ib_)};
      ring.rgb.push_back(c);
      if (!read_one()) break;
      long f = frame_number();
      if (f != ring.frame) {
        if (f < ring.frame) throw DataError(path_, "vertices grouped by increasing frame (vertex " + std::to_string(read_) + ")");
        have_pending_ = true;
        break;
      }
    }
    return true;
  }

 private:
  // The type decoded once from the header: value() runs 9 times a vertex.
  struct Prop { std::string name; io::PlyType type; size_t offset; };
  int index(const std::string& n) const {
    for (size_t i = 0; i < props_.size(); ++i) if (props_[i].name == n) return int(i);
    return -1;
  }
  // Vertices come from a block of up to 8 Ki records, a few frames (one stream read a vertex
  // was a third of the reading time).
  bool read_one() {
    if (read_ >= count_) return false;
    if (block_pos_ >= block_len_) {
      const size_t n = std::min<size_t>(8192, count_ - read_);
      if (!block_) block_ = std::make_unique<char[]>(8192 * offset_);  // not zero-filled
      in_.read(block_.get(), std::streamsize(n * offset_));
      const size_t got = size_t(in_.gcount()) / offset_;
      if (got == 0)
        throw DataError(path_, "vertex " + std::to_string(read_) + " of " + std::to_string(count_) + ": file truncated");
      block_len_ = got;
      block_pos_ = 0;
      in_.clear();
    }
    rec_ = block_.get() + block_pos_ * offset_;
    ++block_pos_;
    ++read_;
    return true;
  }
  // The vertex's frame, stored as a float scalar: a fraction, NaN or a number past the 6 digits of
  // the frame files is not a frame triangulate wrote.
  long frame_number() const {
    const double v = value(ifr_);
    if (!(v >= 0 && v <= 999999 && v == std::floor(v)))
      throw DataError(path_, "an integer frame number 0..999999 (vertex " + std::to_string(read_) + "), got " +
                                 io::format_double(v));
    return long(v);
  }
  // A colour byte; a colour property of another type than uchar is clamped to 0..255 (a cast of
  // a value outside it, or of NaN, would be undefined behaviour).
  uint8_t colour(int i) const {
    const double v = value(i);
    return v >= 0 && v < 256 ? uint8_t(v) : v >= 256 ? uint8_t(255) : uint8_t(0);
  }
  double value(int i) const {
    const Prop& p = props_[size_t(i)];
    const char* b = rec_ + p.offset;
    auto get = [&](auto v) { std::memcpy(&v, b, sizeof v); return double(v); };
    switch (p.type) {
      case io::PlyType::Float32: return get(float());
      case io::PlyType::Float64: return get(double());
      case io::PlyType::UInt8: return get(uint8_t());
      case io::PlyType::Int8: return get(int8_t());
      case io::PlyType::Int16: return get(int16_t());
      case io::PlyType::UInt16: return get(uint16_t());
      case io::PlyType::Int32: return get(int32_t());
      case io::PlyType::UInt32: break;
    }
    return get(uint32_t());
  }
  std::string path_;
  std::ifstream in_;
  std::vector<Prop> props_;
  size_t offset_ = 0, count_ = 0, read_ = 0;
  std::unique_ptr<char[]> block_;
  size_t block_pos_ = 0, block_len_ = 0;
  const char* rec_ = nullptr;
  int ix_, iy_, iz_, ifr_, ico_, ir_, ig_, ib_;
  bool have_pending_ = false;
  long last_frame_ = std::numeric_limits<long>::min();
};

// The encoder gives every frame its chainage: a log that stops before the frames end (or starts
// after them) would clamp those rings to its last distance.
void check_encoder_covers_frames(const deploy::Deployment& d) {
  deploy::check_frames_covered(d.path(deploy::Part::Frames), d.frames(), d.path(deploy::Part::Encoder), d.encoder());
}

// A wrong calibration measures a pipe of another size: refused before any output is published.
void check_measured_diameter(const std::string& points_ply, const std::string& meta_yml, const std::string& calib_yml,
                             double nominal_mm, const std::vector<double>& diameters_mm, double max_pct) {
  const double median = deploy::median_of_finite(diameters_mm);
  if (!std::isfinite(median)) return;
  const double dev = deploy::diameter_deviation_pct(median, nominal_mm);
  if (std::abs(dev) <= max_pct) return;
  throw DataError(points_ply, "rings of the deployment's pipe (nominal_diameter_mm " + io::format_double(nominal_mm) +
                                  " in " + meta_yml + ", +-" + io::format_double(max_pct) +
                                  " %), got a median diameter of " + io::format_fixed(median, 1) + " mm over " +
                                  std::to_string(diameters_mm.size()) + " rings (" + (dev > 0 ? "+" : "") +
                                  io::format_fixed(dev, 1) + " %): a wrong calibration (" + calib_yml +
                                  ") or nominal diameter; --max-diameter-deviation-pct widens the tolerance");
}

// Distance of a point q from the line through c along unit a.
double line_dist(const Eigen::Vector3d& q, const Eigen::Vector3d& c, const Eigen::Vector3d& a) {
  Eigen::Vector3d d = q - c;
  return (d - d.dot(a) * a).norm();
}

double huber_w(double r, double k) { double a = std::abs(r); return a <= k ? 1.0 : k / a; }

// Cylinder fit to one ring: axis a = normalize(n + al e1 + be e2), point c = c0 + ga e1 + de e2,
// radius R; IRLS Gauss-Newton with a Huber loss. Returns the weighted RMS, or -1 on failure.
double fit_cylinder(const std::vector<Eigen::Vector3d>& P, const Eigen::Vector3d& n, const Eigen::Vector3d& e1,
                    const Eigen::Vector3d& e2, const Eigen::Vector3d& c0, Eigen::Matrix<double, 5, 1>& x, double huber,
                    bool fix_axis) {
  auto point_of = [&](const Eigen::Matrix<double, 5, 1>& v) { return Eigen::Vector3d(c0 + v[2] * e1 + v[3] * e2); };
  const int np = fix_axis ? 3 : 5;
  const int first = fix_axis ? 2 : 0;
  double rms = -1;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector3d u = n + x[0] * e1 + x[1] * e2;
    const double inv_u = 1.0 / u.norm();
    const Eigen::Vector3d a = u * inv_u, c = point_of(x);
    // Analytic Jacobian (was forward differences: 5 more distances per point and a noisier J).
    // With d = q - c, p = d - (d.a) a, dist = |p|: d dist / d c = -p / dist, and
    // d dist / d a = -(d.a) p / dist, with d a / d u = (I - a a^T) / |u| and p perpendicular to a.
    // The upper triangle of J^T W J and J^T W r in scalars (the 5x5 outer product per point, with
    // its zero rows for a fixed axis, cost more than the distances).
    double S[5][5] = {}, G[5] = {};
    double ss = 0, sw = 0;
    for (const auto& q : P) {
      const Eigen::Vector3d d = q - c;
      const double da = d.dot(a);
      const Eigen::Vector3d p = d - da * a;
      const double dist = p.norm();
      const double r = dist - x[4];
      const double w = huber_w(r, huber);
      const double inv_d = dist > 0 ? 1.0 / dist : 0.0;
      const double p1 = p.dot(e1) * inv_d, p2 = p.dot(e2) * inv_d;
      const double Jf[5] = {-da * p1 * inv_u, -da * p2 * inv_u, -p1, -p2, -1.0};
      const double* J = Jf + first;
      for (int i = 0; i < np; ++i) {
        const double wj = w * J[i];
        for (int k = i; k < np; ++k) S[i][k] += wj * J[k];
        G[i] += wj * r;
      }
      ss += w * r * r;
      sw += w;
    }
    Eigen::Matrix<double, 5, 5> JtJ = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> Jtr = Eigen::Matrix<double, 5, 1>::Zero();
    for (int i = 0; i < np; ++i) {
      for (int k = i; k < np; ++k) JtJ(i, k) = JtJ(k, i) = S[i][k];
      Jtr[i] = G[i];
    }
    Eigen::VectorXd dx = JtJ.topLeftCorner(np, np).ldlt().solve(-Jtr.head(np));
    if (!dx.allFinite()) return -1;
    for (int k = 0; k < np; ++k) x[first + k] += dx[k];
    rms = std::sqrt(ss / std::max(sw, 1e-12));
    // Converged: the axis to 1e-9 (its tangent), the centre and radius to 1e-6 mm, far below
    // anything written (IRLS converges linearly, ~7x a step: a tighter stop cost 2-3 more
    // passes over the ring's points per fit).
    if ((fix_axis || dx.head(2).norm() < 1e-9) && dx.tail(3).norm() < 1e-6) break;
  }
  return rms;
}

// Linear interpolation in a sorted (t, value) table, clamped at the ends.
double interp(const std::vector<std::pair<double, double>>& tab, double t) {
  if (tab.empty()) return 0;
  if (t <= tab.front().first) return tab.front().second;
  if (t >= tab.back().first) return tab.back().second;
  auto it = std::lower_bound(tab.begin(), tab.end(), std::make_pair(t, -std::numeric_limits<double>::infinity()));
  auto lo = it - 1;
  double span = it->first - lo->first;
  double f = span > 0 ? (t - lo->first) / span : 0;
  return lo->second + f * (it->second - lo->second);
}
}  // namespace

void pitch_yaw_of_axis(const Eigen::Vector3d& axis, double& pitch_deg, double& yaw_deg) {
  Eigen::Vector3d a = axis.normalized();
  yaw_deg = -std::asin(std::clamp(a.x(), -1.0, 1.0)) / kDeg;
  pitch_deg = std::atan2(a.y(), a.z()) / kDeg;
}

RingAxis fit_ring_axis(const RingPoints& ring, const RaycastOptions& opt) {
  RingAxis out;
  std::vector<Eigen::Vector3d> P;
  for (size_t i = 0; i < ring.X.size(); ++i)
    if (ring.confidence[i] >= opt.min_confidence && ring.X[i].allFinite()) P.push_back(ring.X[i]);
  out.used = int(P.size());
  if (int(P.size()) < opt.min_points) return out;
  // Laser plane: PCA.
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (auto& p : P) m += p;
  m /= double(P.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (auto& p : P) C += (p - m) * (p - m).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (n.z() < 0) n = -n;
  Eigen::Vector3d e1 = (Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(n) * n).normalized();
  Eigen::Vector3d e2 = n.cross(e1);
  out.normal = n;
  out.plane_d = n.dot(m);
  // Ellipse in the plane: the starting tilt and its direction.
  std::vector<cv::Point2d> q2;
  q2.reserve(P.size());
  for (auto& p : P) q2.emplace_back((p - m).dot(e1), (p - m).dot(e2));
  PointFitOptions po;
  po.huber_px = std::max(1.0, opt.huber_mm);
  Ellipse el = fit_ellipse_points(q2, po);
  if (!el.ok) return out;
  double A = std::max(el.box.size.width, el.box.size.height) / 2, B = std::min(el.box.size.width, el.box.size.height) / 2;
  double ang = el.box.angle * kDeg + (el.box.size.width >= el.box.size.height ? 0 : kPi / 2);
  Eigen::Vector3d c0 = m + el.box.center.x * e1 + el.box.center.y * e2;
  double t0 = std::acos(std::clamp(B / A, 0.0, 1.0));
  out.ellipse_centre = c0;
  out.ellipse_tilt_deg = t0 / kDeg;
  out.ellipse_major_mm = A;
  out.ellipse_minor_mm = B;
  // Candidates: the two mirror tilts of the planar cut, and no tilt. A planar cut of a circular
  // cylinder cannot tell +t from -t; the robot rides near the pipe's centre, so the candidate
  // whose axis passes nearer the camera's optical centre is taken (also when the ellipse is
  // only the pipe's own ovality: then "no tilt" passes nearest).
  struct Cand { Eigen::Matrix<double, 5, 1> x; double rms; double cam_dist; };
  std::vector<Cand> cands;
  auto add = [&](double al, double be, bool fix) {
    Eigen::Matrix<double, 5, 1> x;
    x << al, be, 0, 0, (A + B) / 2;
    double rms = fit_cylinder(P, n, e1, e2, c0, x, opt.huber_mm, fix);
    if (rms < 0 || !(x[4] > 0)) return;
    Eigen::Vector3d a = (n + x[0] * e1 + x[1] * e2).normalized();
    Eigen::Vector3d c = c0 + x[2] * e1 + x[3] * e2;
    cands.push_back({x, rms, line_dist(Eigen::Vector3d::Zero(), c, a)});
  };
  add(0, 0, true);
  if (opt.orientation != "none" && t0 > 1e-4) {
    double tt = std::tan(t0);
    add(tt * std::cos(ang), tt * std::sin(ang), false);
    add(-tt * std::cos(ang), -tt * std::sin(ang), false);
  }
  if (cands.empty()) return out;
  const Cand* best = &cands[0];
  for (auto& c : cands) if (c.cam_dist < best->cam_dist) best = &c;
  out.axis = (n + best->x[0] * e1 + best->x[1] * e2).normalized();
  if (out.axis.z() < 0) out.axis = -out.axis;
  out.point = c0 + best->x[2] * e1 + best->x[3] * e2;
  out.radius = best->x[4];
  out.rms = best->rms;
  out.ok = true;
  return out;
}

RingProfile cast_rays(const RingPoints& ring, const RingAxis& own, const Eigen::Vector3d& axis_in, int direction,
                      const RaycastOptions& opt, double roll_deg) {
  RingProfile out;
  out.frame = ring.frame;
  const int N = opt.rays;
  out.radius.assign(size_t(N), std::numeric_limits<float>::quiet_NaN());
  out.deviation = out.radius;
  out.confidence.assign(size_t(N), 0.f);
  out.axial = out.radius;
  out.rgb.assign(size_t(N), {128, 128, 128});
  if (!own.ok) return out;
  const Eigen::Vector3d a = axis_in.normalized();
  out.axis = a;
  pitch_yaw_of_axis(a, out.pitch_deg, out.yaw_deg);
  // Cross-section axes perpendicular to the axis: f2 "down" (camera y), f1 = f2 x a (right).
  Eigen::Vector3d f2 = (Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY().dot(a) * a).normalized();
  Eigen::Vector3d f1 = f2.cross(a);
  // Re-cut: every point projected onto the plane perpendicular to the axis.
  std::vector<cv::Point2d> fit_pts;
  std::vector<cv::Point2d> all(ring.X.size());
  for (size_t i = 0; i < ring.X.size(); ++i) {
    all[i] = {ring.X[i].dot(f1), ring.X[i].dot(f2)};
    if (ring.confidence[i] >= opt.min_confidence) fit_pts.push_back(all[i]);
  }
  PointFitOptions po;
  po.huber_px = opt.huber_mm;
  Circle c = fit_circle_points(fit_pts, po);
  if (!c.ok) return out;
  out.centre_x_mm = c.xc;
  out.centre_y_mm = c.yc;
  out.fit_radius_mm = c.r;
  // The ring centre in 3-D: the axis point in the laser plane.
  Eigen::Vector3d cxy = c.xc * f1 + c.yc * f2;
  double na = own.normal.dot(a);
  double s = std::abs(na) > 1e-9 ? (own.plane_d - own.normal.dot(cxy)) / na : 0;
  out.ahead_mm = s;
  Eigen::Vector3d centre3 = cxy + s * a;
  out.centre_camera = centre3;
  // Points by clock angle (pipe frame: x to 3 o'clock, y to 6; direction -1 mirrors x).
  struct P { double clock, r, conf, axial; size_t idx; };
  std::vector<P> pts;
  pts.reserve(ring.X.size());
  out.pipe_xyz.resize(ring.X.size());
  // Roll: clock = camera clock + direction x roll (a mirrored view turns the other way).
  out.roll_deg = roll_deg;
  const double rho = direction * roll_deg * kDeg, cr = std::cos(rho), sr = std::sin(rho);
  for (size_t i = 0; i < ring.X.size(); ++i) {
    const double X0 = (all[i].x - c.xc) * (direction < 0 ? -1 : 1), Y0 = all[i].y - c.yc;
    const double X = X0 * cr - Y0 * sr, Y = Y0 * cr + X0 * sr;
    double ax = (ring.X[i] - centre3).dot(a);
    out.pipe_xyz[i] = {float(X), float(Y), float(ax)};
    double clock = std::atan2(X, -Y) / kDeg;
    if (clock < 0) clock += 360;
    if (!std::isfinite(clock)) continue;
    pts.push_back({clock, std::hypot(X, Y), double(ring.confidence[i]), ax, i});
  }
  if (pts.size() < 2) return out;
  std::sort(pts.begin(), pts.end(), [](const P& l, const P& r) { return l.clock < r.clock || (l.clock == r.clock && l.r < r.r); });
  const size_t M = pts.size();
  double sum = 0;
  int valid = 0;
  size_t hi = 0;  // first point with clock >= theta
  for (int j = 0; j < N; ++j) {
    const double th = 360.0 * j / N;
    while (hi < M && pts[hi].clock < th) ++hi;
    const P& nx = pts[hi % M];
    const P& pv = pts[(hi + M - 1) % M];
    double cn = nx.clock + (hi == M ? 360 : 0), cp = pv.clock - (hi == 0 ? 360 : 0);
    double gap = cn - cp;
    if (!(gap <= opt.max_gap_deg)) continue;
    double f = gap > 0 ? (th - cp) / gap : 0.5;
    out.radius[size_t(j)] = float(pv.r + f * (nx.r - pv.r));
    out.confidence[size_t(j)] = float(pv.conf + f * (nx.conf - pv.conf));
    out.axial[size_t(j)] = float(pv.axial + f * (nx.axial - pv.axial));
    if (!ring.rgb.empty()) out.rgb[size_t(j)] = ring.rgb[(f < 0.5 ? pv : nx).idx];  // nearest: colour edges stay sharp
    sum += out.radius[size_t(j)];
    ++valid;
  }
  out.valid_rays = valid;
  if (!valid) return out;
  out.mean_radius_mm = sum / valid;
  for (int j = 0; j < N; ++j)
    if (std::isfinite(out.radius[size_t(j)])) out.deviation[size_t(j)] = float(out.radius[size_t(j)] - c.r);
  // Diameters: opposite rays (N even), else the nearest opposite ray.
  double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin, dsum = 0;
  int nd = 0;
  for (int j = 0; j < (N + 1) / 2; ++j) {
    int k = (j + (N + 1) / 2) % N;
    float r1 = out.radius[size_t(j)], r2 = out.radius[size_t(k)];
    if (!std::isfinite(r1) || !std::isfinite(r2)) continue;
    double D = double(r1) + r2;
    dmin = std::min(dmin, D);
    dmax = std::max(dmax, D);
    dsum += D;
    ++nd;
  }
  if (nd) {
    out.d_min_mm = dmin;
    out.d_max_mm = dmax;
    out.d_mean_mm = dsum / nd;
    out.ovality_pct = 100 * (dmax - dmin) / out.d_mean_mm;
    out.ovality_astm_pct = 100 * (out.d_mean_mm - dmin) / out.d_mean_mm;
  }
  out.ok = true;
  return out;
}

namespace {

// ---------- run_raycast's stages ----------

using Table = std::vector<std::pair<double, double>>;  // (t_s, value), sorted by time

// Stage 1: what raycast reads besides the points: frame times, the pose source and the roll.
struct RaycastInputs {
  deploy::DeploymentMeta meta;
  std::map<long, double> t_of_frame;
  Table dist_tab, pose_tab, roll_tab;  // encoder distance_m, --poses chainage_m, imu roll_deg
  Table std_tab, enc_tab;              // --poses std_m and encoder_chainage_m, when it has them
  std::string pose_source = "encoder"; // the pose file's, or its sidecar's pose_source
  bool from_trajectory = false;        // pose_source came from the pose file's sidecar
  int dir_sign = 1;
  std::string frames_csv, imu_csv;     // for messages and the summary
  std::string meta_yml, calib_yml;     // for the measured-diameter check's message
};

// A pose file (docs/layout.md#pose-files): chainage, its std_m when given, fuseposes'
// encoder-only chainage when given, and the source its sidecar names (fuseposes' trajectory).
void load_pose_file(const std::string& path, RaycastInputs& in) {
  const deploy::PoseTrack track = deploy::read_poses_csv(path);
  for (const deploy::PoseSample& p : track.samples) {
    in.pose_tab.emplace_back(p.t_s, p.chainage_m);
    if (track.has_std) in.std_tab.emplace_back(p.t_s, p.std_m);
  }
  {
    io::CsvReader r(path, {"t_s", "chainage_m"});
    const int col = r.column_index("encoder_chainage_m");
    if (col >= 0)
      while (r.next()) in.enc_tab.emplace_back(r.number(0), r.number(size_t(col)));
  }
  in.pose_source = path;
  std::ifstream meta(path + ".meta.json");
  if (meta) {
    nlohmann::json j;
    try {
      meta >> j;
    } catch (const std::exception& e) {
      throw DataError(path + ".meta.json", std::string("a JSON sidecar: ") + e.what());
    }
    const nlohmann::json* src = j.contains("summary") ? &j["summary"] : nullptr;
    if (src && src->contains("pose_source") && (*src)["pose_source"].is_string()) {
      in.pose_source = (*src)["pose_source"].get<std::string>();
      in.from_trajectory = true;
    }
  }
}

RaycastInputs load_raycast_inputs(const std::string& dir, const RaycastOptions& opt) {
  RaycastInputs in;
  auto d = deploy::Deployment::open(dir);
  in.meta = d.meta();
  in.meta_yml = d.path(deploy::Part::Meta);
  in.calib_yml = d.path(deploy::Part::Calib);
  d.require(deploy::Part::Frames, "raycast");
  for (auto& f : d.frames()) in.t_of_frame[f.frame] = f.t_s;
  // Pose source: the encoder (distance_m -> chainage via deployment.yml), or a pose file.
  if (opt.poses.empty()) {
    d.require(deploy::Part::Encoder, "raycast (the default pose source; or give --poses)");
    for (auto& s : d.encoder()) in.dist_tab.emplace_back(s.t_s, s.distance_m);
    check_encoder_covers_frames(d);
  } else {
    load_pose_file(opt.poses, in);
    // Outside its span a pose file is clamped: a track that stops early would stack the rest of
    // the rings at its last chainage. Refused like an encoder log that stops early.
    std::vector<double> t;
    for (const auto& f : d.frames()) t.push_back(f.t_s);
    deploy::check_times_within(d.path(deploy::Part::Frames), t, opt.poses, in.pose_tab.front().first,
                               in.pose_tab.back().first, deploy::kFrameCoverageSlackS);
  }
  in.dir_sign = in.meta.direction < 0 ? -1 : 1;
  // Roll to gravity from the inclinometer: without it, clock angles are the camera's (a round
  // wall shows no roll; profiling.md#roll).
  if (opt.roll != "auto" && opt.roll != "imu" && opt.roll != "none")
    throw UsageError("--roll: expected auto, imu or none, got '" + opt.roll + "'");
  if (opt.roll == "imu") d.require(deploy::Part::Imu, "raycast --roll imu");
  if (opt.roll != "none" && d.has(deploy::Part::Imu))
    for (auto& s : d.imu()) in.roll_tab.emplace_back(s.t_s, s.roll_deg);
  if (opt.roll == "imu" && in.roll_tab.empty()) throw DataError(d.path(deploy::Part::Imu), "at least one inclinometer row");
  if (in.roll_tab.empty() && opt.roll == "auto")
    log::info("no inclinometer (odometry/imu.csv): clock angles are relative to the camera's up");
  in.frames_csv = d.path(deploy::Part::Frames);
  in.imu_csv = d.path(deploy::Part::Imu);
  return in;
}

// The outputs, open from the start and streamed ring by ring.
struct RaycastWriters {
  static std::vector<std::string> ring_columns(const RaycastInputs& in) {
    std::vector<std::string> c = {"frame", "t_s", "distance_m", "chainage_m", "centre_x_mm", "centre_y_mm",
                                  "mean_radius_mm", "d_min_mm", "d_max_mm", "ovality_pct", "ovality_astm_pct",
                                  "valid_rays", "pitch_deg", "yaw_deg", "ahead_mm", "d_mean_mm", "fit_radius_mm",
                                  "roll_deg"};
    // Appended only when the pose file has them, so the columns before stay where they were.
    if (!in.std_tab.empty()) c.push_back("chainage_std_m");
    if (!in.enc_tab.empty()) c.push_back("encoder_chainage_m");
    return c;
  }
  RaycastWriters(const std::string& out_dir, const RaycastOptions& opt, const RaycastInputs& in)
      : rings_csv(out_dir + "/rings.csv"),
        prof_csv(out_dir + "/profiles.csv"),
        cloud_ply(out_dir + "/cloud.ply"),
        invert_csv(out_dir + "/invert.csv"),
        rings(rings_csv, ring_columns(in)),
        prof(prof_csv, {"frame", "ray", "clock_deg", "radius_mm", "deviation_mm", "confidence", "axial_mm", "red",
                        "green", "blue"},
             false),
        invert(invert_csv, {"frame", "chainage_m", "kind", "level_mm", "top_mm", "line_rms_mm", "chord_mm",
                            "clock_from_deg", "clock_to_deg", "points", "mirrored_points", "pairs_measured", "pairs",
                            "ovality_pct", "ovality_fit_pct"}) {
    if (!opt.no_cloud)
      cloud = std::make_unique<io::PlyStreamWriter>(
          cloud_ply, true, std::vector<std::string>{"confidence", "frame"}, io::PlyFormat::BinaryLE,
          std::vector<std::string>{
              "pipescan raycast: ring points in the PIPE frame, mm: x to 3 o'clock, y to 6 o'clock, z chainage",
              std::string("pose source: ") + in.pose_source});
  }
  const std::string rings_csv, prof_csv, cloud_ply, invert_csv;
  io::CsvWriter rings, prof, invert;
  std::unique_ptr<io::PlyStreamWriter> cloud;
};

// A ring as read and fitted.
struct Entry {
  RingPoints pts;
  RingAxis axis;
  bool fitted = false;
  InvertRing invert;  // water or a deposit found in the ring, its points taken out of pts
};
// A ring cast and its rows already formatted (on the worker threads: the formatting was a
// fifth of raycast's time when it ran serially between the parallel batches).
struct Cast {
  RingProfile p;
  double chainage_m = 0;
  double std_m = std::numeric_limits<double>::quiet_NaN();  // the pose file's 1-sigma at the ring
  bool motion_axis = false;  // the axis came from the camera's motion
  double axis_sem_deg = 0;   // its window's sem
  bool axis_drift = false;   // with the ring centres' drift taken in
  io::CsvText ring_row{18}, prof_rows{10};
  InvertLevel invert;
};

// Stage 2: the rings read, fitted and cast in parallel, handed over in ring order.
//
// Work item i, on any worker thread: read ring i (in order: one reader, a ticket per item),
// fit its own axis (the cylinder fits: most of the time), then cast ring i - W, whose window
// of axes [i - 2W, i] is then complete or being finished by the other workers (items are
// taken in order, so the lowest unfinished item never waits). The calling thread consumes the
// casts in order while the workers go on. Each fit depends on its ring only and each cast on
// its window only, so the output does not depend on the thread count.
// A ring's slot is free once the casts of every ring within W of it are consumed: ring
// k + cap is read only after item k + cap - ahead is consumed, which needs cap >= ahead + 2W + 1.
class RingPipeline {
 public:
  RingPipeline(PlyFrameReader& reader, const RaycastInputs& in, const RaycastOptions& opt,
               const std::string& points_ply, size_t total, const OrientationSource& axes)
      : reader_(reader),
        in_(in),
        opt_(opt),
        axes_(axes),
        points_ply_(points_ply),
        total_(total),
        W_(opt.orientation == "none" ? 0 : opt.window),
        threads_(std::max(1, cv::getNumThreads())),
        ahead_(size_t(4 * threads_)),  // items done ahead of the consumer
        cap_(ahead_ + size_t(2 * W_) + 1),
        slots_(cap_),
        clock_text_(size_t(opt.rays)) {
    for (int j = 0; j < opt.rays; ++j) clock_text_[size_t(j)] = io::format_fixed(360.0 * j / opt.rays, 3);
  }

  // Runs every item; consume(entry, cast) for each cast ring, in ring order, on this thread.
  template <class Consume>
  void run(Consume&& consume) {
    // Items 0 .. total + W - 1: ring i is read and fitted by item i, cast by item i + W.
    core::ordered_parallel<std::optional<Cast>>(
        total_ + size_t(W_), threads_, ahead_,
        [&](size_t i) {
          std::optional<Cast> c;
          try {
            if (read_ring(i)) fit_ring(i);
            const long j = long(i) - W_;
            if (j >= 0 && !cast_ring(j, c.emplace())) c.reset();
          } catch (...) {
            fail(std::current_exception());
            throw;
          }
          return c;
        },
        [&](size_t i, std::optional<Cast>& c) {
          if (c) consume(slots_[size_t(long(i) - W_) % cap_], *c);
        });
  }

  // Whether the end of the points was reached (every ring read).
  bool at_end() const { return n_rings_ >= 0; }

  DataError unlisted(long frame) const {
    return DataError(points_ply_, "frames that frames.csv lists, but frame " + std::to_string(frame) + " is not in " +
                                      in_.frames_csv);
  }

 private:
  // The first failure of any item: the others stop waiting and throw it.
  void fail(std::exception_ptr e) {
    {
      std::lock_guard<std::mutex> lk(m_);
      if (!failed_) failed_ = e;
    }
    cv_read_.notify_all();
    cv_fit_.notify_all();
  }

  // Ring i read into its slot (false at the end), in item order. The items past the last ring
  // take their turn too: a cast then never finds an older ring's slot, not yet read over.
  bool read_ring(size_t i) {
    std::unique_lock<std::mutex> lk(m_);
    cv_read_.wait(lk, [&] { return read_turn_ == i || failed_; });
    if (failed_) std::rethrow_exception(failed_);
    bool got = false;
    if (n_rings_ < 0 && i < total_) {
      lk.unlock();  // only the item whose turn it is touches the reader
      RingPoints r;
      got = reader_.next(r);  // i < total <= --frames-max
      lk.lock();
      if (got) {
        slots_[i % cap_] = Entry{std::move(r), RingAxis{}, false, InvertRing{}};
      } else {
        n_rings_ = long(i);
      }
    }
    ++read_turn_;
    cv_read_.notify_all();
    if (!got) cv_fit_.notify_all();  // casts waiting for rings past the end go on
    return got;
  }

  void fit_ring(size_t i) {
    Entry& e = slots_[i % cap_];
    if (!opt_.no_invert) {
      InvertOptions io;
      io.min_confidence = opt_.min_confidence;
      e.invert = split_invert(e.pts, io);
    }
    e.axis = fit_ring_axis(e.pts, opt_);
    {
      std::lock_guard<std::mutex> lk(m_);
      e.fitted = true;
    }
    cv_fit_.notify_all();
  }

  // Ring idx's rays (cast_rays: its own data and its window's axes only) and its rows.
  // False when ring idx turns out to be past the end of the points.
  bool cast_ring(long idx, Cast& out) {
    long lo = std::max(0L, idx - W_), hi = idx;
    {
      std::unique_lock<std::mutex> lk(m_);
      bool past_end = false;
      cv_fit_.wait(lk, [&] {
        if (failed_) return true;
        hi = std::min(idx + W_, long(total_) - 1);
        if (n_rings_ >= 0) {
          if (idx >= n_rings_) return past_end = true;
          hi = std::min(hi, n_rings_ - 1);
        }
        for (long k = lo; k <= hi; ++k)
          if (!slots_[size_t(k) % cap_].fitted) return false;
        return true;
      });
      if (failed_) std::rethrow_exception(failed_);
      if (past_end) return false;
    }
    const Entry& e = slots_[size_t(idx) % cap_];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (long k = lo; k <= hi; ++k) {
      const Entry& o = slots_[size_t(k) % cap_];
      if (o.axis.ok) sum += o.axis.axis;
    }
    Eigen::Vector3d axis = sum.norm() > 0 ? sum.normalized() : e.axis.normal;
    if (opt_.orientation == "none") axis = e.axis.normal;
    // A ring whose window has no tracked pair keeps the cylinder fits' axis (counted).
    if (opt_.orientation == "motion") {
      std::vector<AxisPoint> centres;
      for (long k = lo; k <= hi; ++k) {
        const Entry& o = slots_[size_t(k) % cap_];
        const auto d = axes_.motion.distance_mm.find(o.pts.frame);
        if (o.axis.ok && d != axes_.motion.distance_mm.end()) centres.push_back({d->second, o.axis.ellipse_centre});
      }
      const RingMotionAxis m = motion_axis_at(axes_.motion, e.pts.frame, W_, centres);
      if (m.ok) {
        axis = m.axis;
        out.motion_axis = true;
        out.axis_sem_deg = m.sem_deg;
        out.axis_drift = m.drift;
      }
    }
    auto tf = in_.t_of_frame.find(e.pts.frame);
    if (tf == in_.t_of_frame.end()) throw unlisted(e.pts.frame);
    const double t = tf->second;
    out.p = cast_rays(e.pts, e.axis, axis, in_.dir_sign, opt_, in_.roll_tab.empty() ? 0.0 : interp(in_.roll_tab, t));
    // --vo-only keeps only the walls (out.p): no rows, no invert levels.
    if (out.p.ok && !opt_.vo_only) {
      format_rows(t, out);
      out.invert = measure_invert(e.invert, out.p, in_.dir_sign);
    }
    return true;
  }

  // The ring's chainage and its rows of rings.csv and profiles.csv.
  void format_rows(double t, Cast& out) const {
    const RingProfile& p = out.p;
    const int dir_sign = in_.dir_sign;
    const double distance = opt_.poses.empty() ? interp(in_.dist_tab, t) : std::numeric_limits<double>::quiet_NaN();
    const double cam_ch =
        opt_.poses.empty() ? in_.meta.start_chainage_m + dir_sign * distance : interp(in_.pose_tab, t);
    out.chainage_m = cam_ch + dir_sign * p.ahead_mm / 1000.0;
    out.ring_row = io::CsvText(18 + !in_.std_tab.empty() + !in_.enc_tab.empty());
    out.ring_row.integer(p.frame).fixed(t, 6).fixed_or_empty(distance, 6).fixed(out.chainage_m, 6);
    out.ring_row.fixed(p.centre_x_mm, 3).fixed(p.centre_y_mm, 3).fixed(p.mean_radius_mm, 3).fixed(p.d_min_mm, 3);
    out.ring_row.fixed(p.d_max_mm, 3).fixed(p.ovality_pct, 4).fixed(p.ovality_astm_pct, 4).integer(p.valid_rays);
    out.ring_row.fixed(p.pitch_deg, 4).fixed(p.yaw_deg, 4).fixed(p.ahead_mm, 3).fixed(p.d_mean_mm, 3);
    out.ring_row.fixed(p.fit_radius_mm, 3).fixed(p.roll_deg, 3);
    if (!in_.std_tab.empty()) {
      out.std_m = interp(in_.std_tab, t);
      out.ring_row.fixed(out.std_m, 6);
    }
    // The encoder-only chainage of the ring, with the same offset ahead of the camera.
    if (!in_.enc_tab.empty()) out.ring_row.fixed(interp(in_.enc_tab, t) + dir_sign * p.ahead_mm / 1000.0, 6);
    out.ring_row.end_row();
    io::CsvText& pr = out.prof_rows;
    pr.reserve(size_t(opt_.rays) * 48);
    for (int j = 0; j < opt_.rays; ++j) {
      const size_t k = size_t(j);
      pr.integer(p.frame).integer(j).text(clock_text_[k]).fixed_or_empty(p.radius[k], 3).fixed_or_empty(p.deviation[k], 3);
      pr.fixed(p.confidence[k], 3).fixed_or_empty(p.axial[k], 2).integer(p.rgb[k][0]).integer(p.rgb[k][1]).integer(p.rgb[k][2]);
      pr.end_row();
    }
  }

  PlyFrameReader& reader_;
  const RaycastInputs& in_;
  const RaycastOptions& opt_;
  const OrientationSource& axes_;
  const std::string& points_ply_;
  const size_t total_;  // rings to cast at most (frames.csv's count, or --frames-max)
  const long W_;        // axis window: +-W rings
  const int threads_;
  const size_t ahead_, cap_;
  std::vector<Entry> slots_;  // ring i in slots_[i % cap_]
  std::vector<std::string> clock_text_;
  std::mutex m_;
  std::condition_variable cv_fit_, cv_read_;
  size_t read_turn_ = 0;
  long n_rings_ = -1;          // known once the end of the points is read
  std::exception_ptr failed_;
};

// What the written rings add up to (the closing line and the summary).
struct RaycastTally {
  size_t rings_ok = 0, skipped = 0, rays_valid = 0, rays_total = 0, invert_water = 0, invert_deposit = 0;
  std::vector<double> pitches, yaws, diameters, std_m;
  double max_tilt_deg = 0;
  OrientationTally orient;
  std::map<long, WallAtFrame> walls;  // per frame, for --vo-poses
};

// A cast ring's rows of rings.csv, profiles.csv, invert.csv and cloud.ply.
void write_rows(RaycastWriters& out, const Entry& e, const Cast& c, int dir_sign, RaycastTally& tally) {
  const RingProfile& p = c.p;
  out.rings.write(c.ring_row);
  out.prof.write(c.prof_rows);
  if (c.invert.found) {
    const InvertLevel& v = c.invert;
    out.invert.row({std::to_string(p.frame), io::format_fixed(c.chainage_m, 6), invert_kind_name(v.kind),
                    io::format_fixed(v.level_mm, 3), io::format_fixed(v.top_mm, 3), io::format_fixed(v.rms_mm, 3),
                    io::format_fixed(v.chord_mm, 1), io::format_fixed(v.clock_from_deg, 2),
                    io::format_fixed(v.clock_to_deg, 2), std::to_string(v.points), std::to_string(v.mirrored),
                    std::to_string(v.pairs_measured), std::to_string(v.pairs), io::format_fixed(v.ovality_pct, 4),
                    std::isfinite(v.ovality_fit_pct) ? io::format_fixed(v.ovality_fit_pct, 4) : ""});
    ++(v.kind == InvertRing::Kind::Water ? tally.invert_water : tally.invert_deposit);
  }
  if (out.cloud)
    for (size_t i = 0; i < p.pipe_xyz.size(); ++i) {
      const auto& q = p.pipe_xyz[i];
      float s[2] = {e.pts.confidence[i], float(p.frame)};
      out.cloud->add(q[0], q[1], float(c.chainage_m * 1000.0 + dir_sign * q[2]), e.pts.rgb[i].data(), s);
    }
}

// Stage 3: one cast ring into the outputs (a ring with too few points: a warning); without
// writers (--vo-only) into the tally only.
void write_ring(RaycastWriters* out, const Entry& e, const Cast& c, int dir_sign, int rays, log::Progress& progress,
                RaycastTally& tally) {
  const RingProfile& p = c.p;
  progress.tick();
  if (!p.ok) {
    ++tally.skipped;
    progress.skip("too few ring points");
    log::warn("frame " + std::to_string(e.pts.frame) + ": skipped (" + std::to_string(e.axis.used) + " usable points)");
    return;
  }
  if (out) write_rows(*out, e, c, dir_sign, tally);
  ++tally.rings_ok;
  tally.rays_valid += size_t(p.valid_rays);
  tally.rays_total += size_t(rays);
  tally.pitches.push_back(p.pitch_deg);
  tally.yaws.push_back(p.yaw_deg);
  tally.diameters.push_back(p.d_mean_mm);
  if (std::isfinite(c.std_m)) tally.std_m.push_back(c.std_m);
  tally.orient.ovality_pct.push_back(p.ovality_pct);
  tally.walls[p.frame] = WallAtFrame{p.axis, p.centre_camera, p.mean_radius_mm};
  if (c.motion_axis) {
    ++tally.orient.motion_rings;
    tally.orient.drift_rings += c.axis_drift;
    tally.orient.axis_sem_deg.push_back(c.axis_sem_deg);
    return;
  }
  const OvalityRange r = ovality_range(e.axis.ellipse_major_mm, e.axis.ellipse_minor_mm, tally.max_tilt_deg);
  tally.orient.ovality_lo_pct.push_back(r.lo_pct);
  tally.orient.ovality_hi_pct.push_back(r.hi_pct);
  tally.orient.ellipse_ovality_pct.push_back(r.ellipse_ovality_pct);
  tally.orient.round_tilt_deg.push_back(r.round_tilt_deg);
}

// Stage 4: the closing line and the sidecar's summary.
nlohmann::json raycast_summary(const RaycastTally& t, const RaycastInputs& in, const RaycastWriters& out,
                               const RaycastOptions& opt, const OrientationSource& axes) {
  auto median = median_upper;
  log::info(std::to_string(t.rings_ok) + " rings, " + std::to_string(t.skipped) + " skipped; rays valid " +
            io::format_fixed(t.rays_total ? 100.0 * double(t.rays_valid) / double(t.rays_total) : 0, 2) +
            " %; median pitch " + io::format_fixed(median(t.pitches), 3) + " deg, yaw " +
            io::format_fixed(median(t.yaws), 3) + " deg");
  nlohmann::json j = {{"rings", t.rings_ok}, {"skipped", t.skipped}, {"rays", opt.rays},
                      {"valid_ray_fraction", t.rays_total ? double(t.rays_valid) / double(t.rays_total) : 0.0},
                      {"median_pitch_deg", median(t.pitches)}, {"median_yaw_deg", median(t.yaws)},
                      {"pose_source", in.pose_source}, {"cloud", out.cloud ? out.cloud_ply : ""},
                      {"roll_source", in.roll_tab.empty() ? "none (camera up)" : in.imu_csv}};
  if (in.from_trajectory) j["pose_file"] = opt.poses;
  j["invert"] = {{"csv", out.invert_csv}, {"water_rings", t.invert_water}, {"deposit_rings", t.invert_deposit}};
  // The pose file's 1-sigma along the run, over the rings' times.
  if (!t.std_m.empty())
    j["chainage_std_m"] = {{"median", median(t.std_m)}, {"max", *std::max_element(t.std_m.begin(), t.std_m.end())}};
  orientation_summary(t.orient, t.rings_ok, axes, opt.max_tilt_deg, opt.orientation, j);
  return j;
}

}  // namespace

nlohmann::json run_raycast(const std::string& dir, const std::string& points_ply, const std::string& out_dir,
                           const RaycastOptions& opt_in) {
  if (opt_in.orientation != "motion" && opt_in.orientation != "cylinder" && opt_in.orientation != "none")
    throw UsageError("--orientation: expected motion, cylinder or none, got '" + opt_in.orientation + "'");
  if (opt_in.vo_only && opt_in.vo_poses.empty()) throw UsageError("--vo-only: expected --vo-poses FILE");
  core::reuse_frame_buffers();
  const RaycastInputs in = load_raycast_inputs(dir, opt_in);
  PlyFrameReader reader(points_ply);  // a bad points.ply is refused before the colour frames are tracked
  const OrientationSource axes =
      resolve_orientation(dir, opt_in.orientation, opt_in.frames_max, opt_in.window, !opt_in.vo_poses.empty());
  const std::string no_vo = axes.used == "motion" ? "" : axes.fallback_why.empty() ? "--orientation " + axes.used : axes.fallback_why;
  if (opt_in.vo_only && !no_vo.empty()) return {{"orientation", axes.used}, {"vo_poses", skip_vo_poses(opt_in.vo_poses, no_vo)}};
  if (!opt_in.vo_poses.empty() && !no_vo.empty())
    throw DataError(dir, "colour frames to track for --vo-poses (the camera's motion), got " + no_vo);
  RaycastOptions opt = opt_in;
  opt.orientation = axes.used;
  std::optional<RaycastWriters> out;
  if (!opt.vo_only) {
    fs::create_directories(out_dir);
    out.emplace(out_dir, opt, in);
  }

  const size_t n = in.t_of_frame.size();
  const size_t total = opt.frames_max > 0 ? std::min(size_t(opt.frames_max), n) : n;
  log::Progress progress("raycast", total, "rings");
  RaycastTally tally;
  tally.max_tilt_deg = opt.max_tilt_deg;
  RingPipeline rings(reader, in, opt, points_ply, total, axes);
  rings.run([&](const Entry& e, const Cast& c) { write_ring(out ? &*out : nullptr, e, c, in.dir_sign, opt.rays, progress, tally); });
  if (!rings.at_end() && (opt.frames_max <= 0 || long(total) < opt.frames_max)) {
    RingPoints extra;
    if (reader.next(extra)) throw rings.unlisted(extra.frame);
  }
  progress.finish();
  if (!tally.rings_ok)
    throw DataError(points_ply, "at least one ring with " + std::to_string(opt.min_points) + " usable points");
  check_measured_diameter(points_ply, in.meta_yml, in.calib_yml, in.meta.nominal_diameter_mm, tally.diameters,
                          opt.max_diameter_deviation_pct);
  // rings.csv last: the pipeline's target, so a run killed in between is redone.
  if (out) {
    out->prof.commit();
    out->invert.commit();
    if (out->cloud) out->cloud->finish();
  }
  nlohmann::json vo;
  if (!opt.vo_poses.empty())
    vo = write_vo_poses(dir, in.meta.start_chainage_m, axes.motion, tally.walls, [&](double ts) {
      return in.pose_tab.empty() ? in.meta.start_chainage_m + in.dir_sign * interp(in.dist_tab, ts) : interp(in.pose_tab, ts);
    }, in.dir_sign, in.pose_source, opt.vo_poses, opt.vo_only);
  if (!out) return {{"rings", tally.rings_ok}, {"orientation", axes.used}, {"vo_poses", vo}};
  out->rings.commit();
  nlohmann::json j = raycast_summary(tally, in, *out, opt, axes);
  if (!vo.is_null()) j["vo_poses"] = vo;
  return j;
}

}  // namespace pipescan::profile
