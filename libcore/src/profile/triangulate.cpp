#include "pipescan/profile/triangulate.hpp"
#include "fmt.hpp"
#include "pipescan/core/math.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/cv_threads.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/memory.hpp"
#include "pipescan/core/ordered_parallel.hpp"
#include "pipescan/deploy/check.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/profile/fitcircle.hpp"
#include "pipescan/profile/mono.hpp"
#include "pipescan/core/threads.hpp"

namespace fs = std::filesystem;

namespace pipescan::profile {

namespace {

constexpr double kPlaneSupportPx = 2.0;     // a right sample this near the plane point's rectified position
constexpr double kOffPlaneConfidence = 0.1; // a demoted point without one: well below any --min-confidence
constexpr double kOffPlaneSearchPx = 80;    // right samples this near the plane point's position on its row
constexpr double kOffPlaneMinMm = 5, kOffPlaneMaxMm = 100;  // light this far off the plane: mirrored


// Bilinear sample of a colour image at (x, y), as RGB 0..255.
bool sample_rgb(const cv::Mat& img, double x, double y, uint8_t out[3]) {
  if (!(x >= 0 && y >= 0 && x <= img.cols - 1 && y <= img.rows - 1)) return false;
  int x0 = std::min(int(x), img.cols - 2), y0 = std::min(int(y), img.rows - 2);
  double fx = x - x0, fy = y - y0;
  const int ch = img.channels();
  const double scale = img.depth() == CV_16U ? 1.0 / 257.0 : 1.0;
  double acc[3] = {0, 0, 0};
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      for (int c = 0; c < 3; ++c) {
        int cc = ch == 1 ? 0 : c;
        double v = img.depth() == CV_16U ? img.ptr<uint16_t>(y0 + dy)[(x0 + dx) * ch + cc]
                                         : img.ptr<uint8_t>(y0 + dy)[(x0 + dx) * ch + cc];
        acc[c] += w * v * scale;
      }
    }
  // OpenCV images are BGR: acc[0] is blue.
  for (int c = 0; c < 3; ++c) {
    double v = ch == 1 ? acc[0] : acc[2 - c];
    out[c] = uint8_t(std::clamp(std::lround(v), 0L, 255L));
  }
  return true;
}
// What the right ring shows, on the left sample's rectified row, about the point where the
// left sample's ray meets the laser plane: a sample at the plane point's disparity (within
// kPlaneSupportPx: the ring is there), or a sample near it (kOffPlaneSearchPx) that pairs with
// the left one into a point 5-100 mm off the plane (light both cameras see off the laser's
// plane: the ring mirrored onto the wall).
struct RightSupport {
  bool plane_point = false, off_plane_light = false;
};
RightSupport right_support(const StereoRig& rig, const Ring& right, const std::vector<cv::Point2d>& rr,
                           const cv::Point2d& left_rect, const cv::Vec3d& plane_point, const Plane& plane) {
  RightSupport out;
  const cv::Vec3d xr = rig.R1 * plane_point;
  if (!(xr[2] > 0)) return out;
  const double x = left_rect.x - rig.f * rig.baseline / xr[2];
  for (size_t j = 0; j < rr.size() && !out.plane_point; ++j) {
    if (!right.samples[j].valid || std::abs(rr[j].y - left_rect.y) >= kPlaneSupportPx) continue;
    const double dx = std::abs(rr[j].x - x);
    if (dx < kPlaneSupportPx) out.plane_point = true;
    if (out.off_plane_light || dx > kOffPlaneSearchPx) continue;
    const double d = left_rect.x - rr[j].x;
    if (!(d > 0)) continue;
    const double off = std::abs(plane.distance(rig.triangulate(left_rect, d)));
    out.off_plane_light = off > kOffPlaneMinMm && off < kOffPlaneMaxMm;
  }
  return out;
}

}  // namespace

void TriangulateOptions::register_options(cli::OptionSet& set) {
  set.add("frames-max", frames_max, "frames", "process only the first N frames of frames.csv (0: all)", 0L, 100000000L);
  set.add("angles", angles, "", "ring samples per frame (image angles around the ring centre)", 90, 20000);
  set.add("plane", plane, "", "laser plane for ill-conditioned angles: fit (per frame, calib's as fallback) or calib");
  set.add("min-tangent-deg", min_tangent_deg, "deg", "stereo only where the ring meets the epipolar rows at least this steeply",
          0.0, 90.0);
  set.add("max-depth-std-mm", max_depth_std_mm, "mm", "stereo only where the predicted depth std is below this", 0.01, 100.0);
  set.add("min-snr", min_snr, "", "ring peaks below this height over the noise are rejected", 1.0, 1000.0);
  set.add("good-snr", good_snr, "", "peak height over noise that gives confidence 1", 1.0, 10000.0);
  set.add("search-px", search_px, "px", "half-length of the intensity profile across the ring", 5.0, 500.0);
  set.add("plane-inlier-mm", plane_inlier_mm, "mm", "RANSAC inlier distance of the laser-plane fit", 0.05, 50.0);
  set.add("min-grazing-deg", min_grazing_deg, "deg",
          "mono calibration: ring pixels whose camera ray meets the laser surface at less than this are refused", 0.0, 89.0);
  set.add("threads", threads, "", "frames processed in parallel (0: one per core)", 0, 64);
  set.add("circles", circles, "",
          "also write this circles.csv from the decoded left images, as fitcircle would (empty: none)");
  set.add("circle-methods", circle_methods, "", "--circles: methods, comma separated: dt, points, hough (fitcircle --methods)");
  set.add("circle-threshold", circle_threshold, "grey", "--circles: laser threshold grey level (0: Otsu per frame; fitcircle --threshold)",
          0.0, 65535.0);
}

RingExtractOptions TriangulateOptions::ring_options() const {
  RingExtractOptions r;
  r.angles = angles;
  r.search_px = search_px;
  r.min_snr = min_snr;
  r.good_snr = std::max(good_snr, min_snr + 1);
  return r;
}

Triangulator::Triangulator(const deploy::StereoCalib& calib, const TriangulateOptions& options)
    : calib_(calib), opt_(options), rig_(StereoRig::from_calib(calib)) {
  cv::Mat rv;
  cv::Rodrigues(cv::Mat(calib.R3), rv);
  rvec3_ = cv::Vec3d(rv.at<double>(0), rv.at<double>(1), rv.at<double>(2));
}

FrameResult Triangulator::process(long frame, const cv::Mat& left, const cv::Mat& right, const cv::Mat& rgb) const {
  FrameResult res;
  res.frame = frame;
  const RingExtractOptions ro = opt_.ring_options();
  Ring L = extract_ring(left, ro), R = extract_ring(right, ro);
  if (!L.rough.ok || !R.rough.ok) {
    res.skipped = true;
    res.skip_reason = "no laser ring found";
    return res;
  }
  auto rect_of = [&](int cam, const Ring& ring) {
    std::vector<cv::Point2d> px;
    std::vector<size_t> idx;
    for (size_t i = 0; i < ring.samples.size(); ++i)
      if (ring.samples[i].valid) { px.emplace_back(ring.samples[i].u, ring.samples[i].v); idx.push_back(i); }
    std::vector<cv::Point2d> r = rig_.rectify(cam, px), out(ring.samples.size(), cv::Point2d(-1e9, -1e9));
    for (size_t k = 0; k < idx.size(); ++k) out[idx[k]] = r[k];
    return out;
  };
  std::vector<cv::Point2d> lr = rect_of(1, L), rr = rect_of(2, R);
  std::vector<StereoMatch> m = match_rings(L, lr, R, rr);

  const size_t N = L.samples.size();
  std::vector<cv::Vec3d> X(N);
  std::vector<char> stereo_ok(N, 0);
  std::vector<double> conf_stereo(N, 0);
  const double k_depth = 1.0 / (rig_.f * rig_.baseline);  // dZ = Z^2 / (f B) dd
  for (size_t i = 0; i < N; ++i) {
    if (!L.samples[i].valid) continue;
    ++res.samples;
    if (!m[i].ok) continue;
    cv::Vec3d p = rig_.triangulate(m[i].left_rect, m[i].disparity);
    if (!(p[2] > 1)) continue;
    double sl = std::max(0.02, L.samples[i].pos_std_px), sr = std::max(0.02, m[i].right_pos_std_px);
    double sin_t = std::sin(std::max(0.5, m[i].tangent_deg) * kPi / 180);
    double sd = std::sqrt(sl * sl + sr * sr) / sin_t;
    double sz = p[2] * p[2] * k_depth * sd;
    X[i] = p;
    if (m[i].tangent_deg >= opt_.min_tangent_deg && sz <= opt_.max_depth_std_mm) {
      stereo_ok[i] = 1;
      double c = std::min(L.samples[i].confidence, m[i].right_confidence);
      conf_stereo[i] = c * std::clamp(1.0 - 0.5 * sz / opt_.max_depth_std_mm, 0.0, 1.0);
    }
  }
  // Laser plane: robust fit to the well-conditioned stereo points.
  std::vector<cv::Vec3d> good;
  for (size_t i = 0; i < N; ++i)
    if (stereo_ok[i] && conf_stereo[i] >= 0.3) good.push_back(X[i]);
  res.fitted = fit_plane_ransac(good, opt_.plane_inlier_mm);
  Plane plane;
  double plane_conf = 0;
  Plane calib_plane;
  if (calib_.laser_plane) {
    cv::Vec4d q = *calib_.laser_plane;
    double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    calib_plane.p = q / n * (q[2] < 0 ? -1 : 1);
    calib_plane.ok = true;
  }
  const bool fit_good = res.fitted.ok && res.fitted.inliers >= 50;
  if (opt_.plane == "calib" && calib_plane.ok) {
    plane = calib_plane;
    plane_conf = 1;
    res.plane_from_calib = true;
  } else if (fit_good) {
    plane = res.fitted;
    plane_conf = std::clamp(res.fitted.inliers / 200.0, 0.5, 1.0);
  } else if (calib_plane.ok) {
    plane = calib_plane;
    plane_conf = 0.8;
    res.plane_from_calib = true;
  }
  if (fit_good && calib_plane.ok) {
    cv::Vec3d a(res.fitted.p[0], res.fitted.p[1], res.fitted.p[2]), b(calib_plane.p[0], calib_plane.p[1], calib_plane.p[2]);
    res.plane_tilt_deg = std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / kPi;
    cv::Vec3d c(0, 0, 0);
    for (auto& g : good) c += g;
    c /= double(good.size());
    res.plane_offset_mm = res.fitted.distance(c) - calib_plane.distance(c);
  }
  // Stereo points far off the plane are mismatches: the ring lies in the laser sheet.
  const double off_tol = plane.ok ? std::max(2.0, 4 * plane.rms_mm) : 1e9;
  res.points.reserve(size_t(res.samples));  // at most one point per valid sample
  for (size_t i = 0; i < N; ++i) {
    if (!L.samples[i].valid) continue;
    RingPoint pt;
    pt.angle_deg = L.samples[i].angle_deg;
    pt.u = L.samples[i].u;
    pt.v = L.samples[i].v;
    bool use_stereo = stereo_ok[i] && (!plane.ok || std::abs(plane.distance(X[i])) <= off_tol);
    if (stereo_ok[i] && !use_stereo) ++res.demoted;
    if (use_stereo) {
      pt.X = X[i];
      pt.method = Method::Stereo;
      pt.confidence = conf_stereo[i];
      ++res.stereo;
    } else {
      if (!plane.ok) continue;
      auto hit = intersect_plane(plane, rig_.left_ray(lr[i]));
      if (!hit) continue;
      pt.X = *hit;
      pt.method = Method::Plane;
      pt.confidence = L.samples[i].confidence * plane_conf * (stereo_ok[i] ? 0.5 : 1.0);
      // A plane point is the wall when the right image has the ring where the plane puts it
      // (a stereo point off the plane is then a mismatch). When it has not, and the sample
      // triangulates off the plane (or pairs on its row with a right sample into a point off
      // it), both cameras saw light off the laser's plane (the ring mirrored onto the wall by
      // a glossy surface): not the wall, so kept as unmeasured (low confidence), never sized.
      // A right image that does not see the place at all, an occlusion, keeps the point, unless
      // the left profile holds a second line: the left camera saw two, and the right confirms
      // neither on the plane (the ring thrown where the plate's own dark ring is: issue 19).
      const RightSupport seen = right_support(rig_, R, rr, lr[i], pt.X, plane);
      if (!seen.plane_point && (stereo_ok[i] || seen.off_plane_light)) {
        pt.confidence *= kOffPlaneConfidence;
        ++res.off_plane;
      } else if (!seen.plane_point && L.samples[i].second_line) {
        pt.confidence *= kOffPlaneConfidence;
        ++res.second_line;
      }
      ++res.plane;
    }
    res.points.push_back(pt);
  }
  // Colour: project into the RGB camera (eq. 2.6 done through K3 D3 R3 T3), bilinear sample.
  if (!rgb.empty() && !res.points.empty()) {
    std::vector<cv::Point3d> obj(res.points.size());
    for (size_t k = 0; k < obj.size(); ++k) obj[k] = cv::Point3d(res.points[k].X[0], res.points[k].X[1], res.points[k].X[2]);
    std::vector<cv::Point2d> img;
    cv::projectPoints(obj, rvec3_, calib_.T3, cv::Mat(calib_.K3), calib_.D3, img);
    for (size_t k = 0; k < obj.size(); ++k) {
      cv::Vec3d xr = calib_.R3 * res.points[k].X + calib_.T3;
      if (!(xr[2] > 0) || !sample_rgb(rgb, img[k].x, img[k].y, res.points[k].rgb)) {
        res.points[k].rgb[0] = res.points[k].rgb[1] = res.points[k].rgb[2] = 128;
        ++res.rgb_outside;
      }
    }
  }
  return res;
}

namespace {
// A frame triangulated without its colour: counted in the closing summary and named at the end.
void note_rgb_problem(log::Progress& progress, deploy::SkippedFrames& no_colour, long frame, const std::string& why) {
  if (why.empty()) return;
  progress.note("RGB " + why + ": grey points");
  no_colour.add(frame, why);
}
}  // namespace

nlohmann::json run_triangulate(const std::string& dir, const std::string& out_ply, const TriangulateOptions& opt) {
  using deploy::Camera;
  using deploy::Part;
  if (opt.plane != "fit" && opt.plane != "calib")
    throw UsageError("--plane: expected fit or calib, got '" + opt.plane + "'");
  core::reuse_frame_buffers();
  auto d = deploy::Deployment::open(dir);
  d.require(Part::Calib, "triangulate");
  d.require(Part::Frames, "triangulate");
  const deploy::StereoCalib calib = d.calib();
  const bool have_rgb = fs::is_directory(d.camera_dir(Camera::Rgb));
  // frames.csv against frames/ and the image sizes, before any output (shared with undistort).
  const std::vector<deploy::FrameStamp> frames = deploy::frames_to_process(d, calib, opt.frames_max, true);
  if (!have_rgb && !calib.mono) log::warn(d.camera_dir(Camera::Rgb) + ": missing: every point is grey 128 (no colour camera)");
  if (!have_rgb && calib.mono)
    log::info(d.camera_dir(Camera::Rgb) + ": missing: points coloured by colour frames themselves, grey 128 on grey ones");

  // A mono calibration: one camera and its laser surface (mono.hpp); stereo otherwise.
  std::unique_ptr<Triangulator> tri;
  std::unique_ptr<MonoTriangulator> mono;
  if (calib.mono) mono = std::make_unique<MonoTriangulator>(calib, opt, d.path(Part::Calib));
  else tri = std::make_unique<Triangulator>(calib, opt);
  const std::vector<std::string> circle_methods =
      opt.circles.empty() ? std::vector<std::string>{} : parse_circle_methods(opt.circle_methods, "--circle-methods");
  std::unique_ptr<CirclesCsv> circles;
  if (!opt.circles.empty()) circles = std::make_unique<CirclesCsv>(opt.circles);
  size_t frames_with_circles = 0;
  io::PlyStreamWriter ply(out_ply, true, {"frame", "angle_deg", "method", "confidence", "u", "v"}, io::PlyFormat::BinaryLE,
                          {"pipescan triangulate: laser-ring points, x y z in mm in the LEFT IR camera frame of each frame",
                           calib.mono ? "mono camera: method 1 laser-plane, 2 laser-cone intersection; confidence in [0,1]; u v pixel"
                                      : "method 0 stereo, 1 laser-plane intersection; confidence in [0,1]; u v left pixel"});
  const int threads = core::worker_threads(opt.threads);
  log::Progress progress("triangulate", frames.size(), "frames");
  deploy::SkippedFrames skipped, no_colour;
  size_t n_stereo = 0, n_plane = 0, n_samples = 0, n_demoted = 0, n_off_plane = 0, n_second_line = 0, frames_calib_plane = 0,
         rgb_outside = 0;
  size_t n_missed = 0, n_grazing = 0;  // mono
  std::vector<double> tilts, offsets, rms;
  const size_t expected_angles = size_t(opt.angles);
  size_t frames_ok = 0;
  // One frame's work: its points and (with --circles) its ring circles; empty circles: the
  // left image was unreadable.
  struct Done {
    FrameResult res;
    std::vector<Circle> circles;
    std::string rgb_problem;  // why the frame has no colour ("" with its RGB image or without frames/rgb)
  };
  auto work = [&](size_t i) {
    Done out;
    const long fr = frames[i].frame;
    FrameResult& res = out.res;
    res.frame = fr;
    const std::string pl = d.frame_path(Camera::Left, fr), pr = d.frame_path(Camera::Right, fr);
    std::string why;
    cv::Mat L = deploy::read_frame_image(pl, calib.image_width, calib.image_height, why);
    cv::Mat L_colour;  // mono: a colour frame (red laser), kept for the points' colour
    if (mono && why.empty() && L.channels() >= 3) {
      L_colour = L;
      L = red_laser_channel(L);
    }
    if (why.empty() && deploy::noise_like_image(L)) why = "noise-like IR image";
    if (why.empty()) to_grey(L);
    // As fitcircle: every readable left image, whether or not the frame triangulates.
    if (circles && why.empty()) out.circles = fit_frame_circles(L, circle_methods, opt.circle_threshold);
    cv::Mat R = why.empty() && !mono ? deploy::read_frame_image(pr, calib.image_width, calib.image_height, why) : cv::Mat();
    if (why.empty() && !mono && deploy::noise_like_image(R)) why = "noise-like IR image";
    if (!why.empty()) {
      res.skipped = true;
      res.skip_reason = why;
      return out;
    }
    if (!mono) to_grey(R);
    cv::Mat C;
    if (have_rgb) {
      const std::string pc = d.frame_path(Camera::Rgb, fr);
      out.rgb_problem = fs::exists(pc) ? deploy::frame_file_problem(pc) : "missing image";
      if (out.rgb_problem.empty()) try {
          C = io::read_image(pc);
        } catch (const DataError& e) {
          log::debug(e.what());  // an unreadable RGB frame: grey points, as without one
          out.rgb_problem = "unreadable image";
        }
    }
    out.res = mono ? mono->process(fr, L, L_colour.empty() ? L : L_colour, C) : tri->process(fr, L, R, C);
    return out;
  };
  auto consume = [&](size_t i, Done& done) {
    if (circles && !done.circles.empty()) {
      circles->add(frames[i].frame, frames[i].t_s, circle_methods, done.circles);
      ++frames_with_circles;
    }
    FrameResult& res = done.res;
    if (res.skipped) {
      progress.skip(res.skip_reason);
      skipped.add(res.frame, res.skip_reason);
      return;
    }
    ++frames_ok;
    note_rgb_problem(progress, no_colour, res.frame, done.rgb_problem);
    for (const RingPoint& p : res.points) {
      float s[6] = {float(res.frame), float(p.angle_deg), float(int(p.method)), float(p.confidence), float(p.u),
                    float(p.v)};
      ply.add(float(p.X[0]), float(p.X[1]), float(p.X[2]), p.rgb, s);
    }
    n_samples += size_t(res.samples);
    n_stereo += size_t(res.stereo);
    n_plane += size_t(res.plane);
    n_demoted += size_t(res.demoted);
    n_off_plane += size_t(res.off_plane);
    n_second_line += size_t(res.second_line);
    rgb_outside += size_t(res.rgb_outside);
    n_missed += size_t(res.missed);
    n_grazing += size_t(res.grazing);
    if (res.plane_from_calib) ++frames_calib_plane;
    if (res.fitted.ok) rms.push_back(res.fitted.rms_mm);
    if (res.plane_tilt_deg >= 0) {
      tilts.push_back(res.plane_tilt_deg);
      offsets.push_back(std::abs(res.plane_offset_mm));
      log::debug("frame " + std::to_string(res.frame) + ": fitted laser plane vs calib: tilt " +
                 fmt(res.plane_tilt_deg, 4) + " deg, offset " + fmt(res.plane_offset_mm, 3) + " mm, rms " +
                 fmt(res.fitted.rms_mm, 3) + " mm, " + std::to_string(res.fitted.inliers) + " inliers");
    }
    progress.tick();
  };
  {
    // The frames are the parallelism: OpenCV's own threads inside a frame would only compete.
    core::CvThreadScope no_opencv_threads(1);
    core::ordered_parallel<Done>(frames.size(), threads, size_t(4 * threads), work, consume);
  }
  if (circles && frames_with_circles == 0)  // fitcircle's rule: nothing published
    throw DataError(d.path(Part::Frames),
                    "at least one readable left image for --circles (all " + std::to_string(frames.size()) + " frames skipped)");
  if (mono && n_stereo + n_plane == 0 && n_samples > 0)  // nothing published
    throw DataError(d.path(Part::Calib),
                    std::string("key '") + mono->surface().key() + "': the laser surface misses the pipe: of " +
                        std::to_string(n_samples) + " ring pixels' camera rays " + std::to_string(n_missed) +
                        " never meet it ahead of the camera and " + std::to_string(n_grazing) + " meet it at less than " +
                        fmt(opt.min_grazing_deg, 1) + " deg (--min-grazing-deg)");
  ply.finish();
  if (circles) circles->commit();
  progress.finish();
  skipped.warn();
  no_colour.warn("without colour (an RGB image unusable: points grey 128)");
  const size_t pts = n_stereo + n_plane;
  log::info(std::to_string(pts) + " points from " + std::to_string(frames_ok) + " frames: " + std::to_string(n_stereo) +
            " stereo, " + std::to_string(n_plane) + " laser plane (" + std::to_string(n_demoted) +
            " stereo points off the plane replaced); " +
            fmt(frames_ok ? 100.0 * double(pts) / double(frames_ok * expected_angles) : 0, 2) + " % of angles valid");
  if (!tilts.empty())
    log::info("fitted laser plane vs calib/stereo.yml laser_plane: median tilt " + fmt(median_upper(tilts), 4) +
              " deg (max " + fmt(*std::max_element(tilts.begin(), tilts.end()), 4) + "), median offset " +
              fmt(median_upper(offsets), 3) + " mm (max " + fmt(*std::max_element(offsets.begin(), offsets.end()), 3) + ")");
  if (rgb_outside) log::info(std::to_string(rgb_outside) + " points outside the RGB image: grey 128");
  if (mono)
    log::info(std::string("mono: ") + mono->surface().key() + " intersections; " + std::to_string(n_missed) +
              " ring pixels' rays miss the surface, " + std::to_string(n_grazing) + " meet it below " +
              fmt(opt.min_grazing_deg, 1) + " deg (refused)");
  nlohmann::json summary = {{"frames", frames.size()},
                            {"frames_ok", frames_ok},
                            {"skipped", skipped.names},
                            {"points", pts},
                            {"stereo", n_stereo},
                            {"plane", n_plane},
                            {"stereo_off_plane", n_demoted},
                            {"off_plane_light", n_off_plane},
                            {"unconfirmed_second_line", n_second_line},
                            {"frames_with_calib_plane", frames_calib_plane},
                            {"rgb", have_rgb},
                            {"rgb_outside", rgb_outside},
                            {"valid_angle_fraction",
                             frames_ok ? double(pts) / double(frames_ok * expected_angles) : 0.0}};
  if (!tilts.empty()) {
    summary["plane_vs_calib_median_tilt_deg"] = median_upper(tilts);
    summary["plane_vs_calib_median_offset_mm"] = median_upper(offsets);
  }
  if (!rms.empty()) summary["plane_fit_median_rms_mm"] = median_upper(rms);
  if (mono) {
    summary["mono"] = true;
    summary["laser_surface"] = mono->surface().key();
    summary["rays_missing_surface"] = n_missed;
    summary["rays_grazing"] = n_grazing;
  }
  if (!no_colour.names.empty()) summary["rgb_unusable"] = no_colour.names;
  return summary;
}

}  // namespace pipescan::profile
