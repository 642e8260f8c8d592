#include "pipescan/profile/undistort.hpp"
#include "fmt.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <exception>
#include <filesystem>
#include <sstream>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/cv_threads.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/check.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/core/threads.hpp"

namespace fs = std::filesystem;

namespace pipescan::profile {

namespace {

using deploy::Camera;
using deploy::Part;


std::string roi_text(const cv::Rect& r) {
  return "[" + std::to_string(r.x) + ", " + std::to_string(r.y) + ", " + std::to_string(r.width) + ", " +
         std::to_string(r.height) + "]";
}

// OpenCV's writer leaves simple strings unquoted and passes "..." through verbatim.
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

const char* camera_name(int cam) { return cam == 1 ? "left" : cam == 2 ? "right" : "rgb"; }

struct FrameJob {
  long frame = 0;
  std::string skip_reason;
};

}  // namespace

void UndistortOptions::register_options(cli::OptionSet& set) {
  set.flag("images", images, "also write the rectified IR pair to <out-dir>/left/ and right/ (NNNNNN.png)");
  set.flag("rgb", rgb, "also write undistorted RGB frames (K3 D3, camera matrix K3 kept) to <out-dir>/rgb/; implies --images");
  set.add("frames-max", frames_max, "frames", "rectify only the first N frames of frames.csv (0: all)", 0L, 100000000L);
  set.add("alpha", alpha, "", "stereoRectify's free scaling: 0 only valid pixels, 1 every source pixel, -1 OpenCV's default",
          -1.0, 1.0);
  set.add("points", points, "", "CSV camera,u,v (camera left|right|rgb) to map into <out-dir>/points_rectified.csv");
  set.add("threads", threads, "", "frames processed in parallel (0: one per core)", 0, 64);
  set.add("png-compression", png_compression, "", "deflate level of the written PNGs (0 none .. 9 smallest)", 0, 9);
}

void UndistortOptions::check() const {
  if (alpha != -1 && alpha < 0) throw UsageError("--alpha: expected -1 or a value in [0, 1], got " + fmt(alpha, 6));
}

std::vector<cv::Point2d> undistort_rgb(const deploy::StereoCalib& calib, const std::vector<cv::Point2d>& px) {
  std::vector<cv::Point2d> n = undistort_normalized(px, calib.K3, calib.D3);
  const cv::Matx33d& K = calib.K3;
  for (auto& p : n) p = cv::Point2d(K(0, 0) * p.x + K(0, 1) * p.y + K(0, 2), K(1, 1) * p.y + K(1, 2));
  return n;
}

std::vector<PixelQuery> read_pixel_queries(const std::string& path, const deploy::StereoCalib& calib) {
  io::CsvReader r(path, {"camera", "u", "v"});
  std::vector<PixelQuery> out;
  while (r.next()) {
    PixelQuery q;
    const std::string_view cam = r.str(0);
    if (cam == "left") q.camera = 1;
    else if (cam == "right") q.camera = 2;
    else if (cam == "rgb") q.camera = 3;
    else r.fail(0, "expected left, right or rgb, got '" + std::string(cam) + "'");
    q.u = r.number(1);
    q.v = r.number(2);
    const int w = q.camera == 3 ? calib.rgb_width : calib.image_width;
    const int h = q.camera == 3 ? calib.rgb_height : calib.image_height;
    // Pixel centres are integers (OpenCV's convention): the image spans [-0.5, size - 0.5].
    if (!(q.u >= -0.5 && q.u <= w - 0.5))
      r.fail(1, "expected a pixel of the " + std::string(camera_name(q.camera)) + " image, -0.5 <= u <= " +
                    fmt(w - 0.5, 1) + ", got " + std::string(r.str(1)));
    if (!(q.v >= -0.5 && q.v <= h - 0.5))
      r.fail(2, "expected a pixel of the " + std::string(camera_name(q.camera)) + " image, -0.5 <= v <= " +
                    fmt(h - 0.5, 1) + ", got " + std::string(r.str(2)));
    out.push_back(q);
  }
  return out;
}

void write_rectification_yml(const std::string& path, const StereoRig& rig, const deploy::StereoCalib& calib,
                             const std::string& source) {
  // Built in memory, then written through AtomicFile: every write and the close are checked.
  std::string text;
  try {
    cv::FileStorage out(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!out.isOpened()) throw DataError(path, "cannot open for writing");
    out.writeComment("pipescan undistort: cv::stereoRectify (CALIB_ZERO_DISPARITY) of the calibration below", false);
    out << "source" << quoted(source);
    out << "image_width" << rig.size.width << "image_height" << rig.size.height;
    out << "alpha" << rig.alpha;
    out.writeComment("X_rect = R1 X_left, X_rect = R2 X_right; rectified pixel ~ P (X_rect, 1)", false);
    out << "R1" << cv::Mat(rig.R1) << "R2" << cv::Mat(rig.R2);
    out << "P1" << cv::Mat(rig.P1) << "P2" << cv::Mat(rig.P2);
    out.writeComment("(u, v, disparity, 1) -> homogeneous point in the rectified left frame, mm", false);
    out << "Q" << cv::Mat(rig.Q);
    out << "baseline_mm" << rig.baseline << "focal_px" << rig.f;
    out.writeComment("valid pixels of the rectified images: x, y, width, height", false);
    out << "valid_roi_left" << rig.roi1 << "valid_roi_right" << rig.roi2;
    out.writeComment("undistorted RGB images keep the RGB camera matrix K3 (as cv::undistort)", false);
    out << "rgb_width" << calib.rgb_width << "rgb_height" << calib.rgb_height;
    out << "rgb_camera_matrix" << cv::Mat(calib.K3);
    text = out.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw DataError(path, "cannot write: " + e.err);
  }
  io::AtomicFile f(path, false);
  f.write(text);
  f.commit();
}

namespace {

// Stage 1: the calibration, its rig, the --points queries and the frames to rectify, each
// checked: everything that can be refused is refused before the first output.
struct UndistortInputs {
  deploy::Deployment d;
  std::string calib_path;
  deploy::StereoCalib calib;
  StereoRig rig;
  std::vector<PixelQuery> queries;
  std::vector<deploy::FrameStamp> frames;  // with --images
};

UndistortInputs load_undistort_inputs(const std::string& dir, const UndistortOptions& opt) {
  auto d = deploy::Deployment::open(dir);
  d.require(Part::Calib, "undistort");
  const std::string calib_path = d.path(Part::Calib);
  const deploy::StereoCalib calib = d.calib();
  if (calib.mono)
    throw DataError(calib_path, "a stereo calibration (undistort rectifies the IR pair), got mono: 1 (one camera)");
  const StereoRig rig = StereoRig::from_calib(calib, opt.alpha, calib_path);
  UndistortInputs in{std::move(d), calib_path, calib, rig, {}, {}};
  if (!opt.points.empty()) in.queries = read_pixel_queries(opt.points, calib);
  const bool rgb_points =
      std::any_of(in.queries.begin(), in.queries.end(), [](const PixelQuery& q) { return q.camera == 3; });
  if (opt.rgb || rgb_points) warn_if_lens_folds(calib.K3, calib.D3, {calib.rgb_width, calib.rgb_height}, calib_path, "D3");
  if (opt.images) {
    in.d.require(Part::Frames, "undistort --images");
    if (opt.rgb && !fs::is_directory(in.d.camera_dir(Camera::Rgb)))
      throw DataError(in.d.camera_dir(Camera::Rgb), "an image folder (--rgb undistorts the RGB frames)");
    in.frames = deploy::frames_to_process(in.d, calib, opt.frames_max, opt.rgb);
    if (in.frames.empty())
      throw DataError(in.d.path(Part::Frames), "at least one frame to rectify, but frames.csv lists none");
  }
  return in;
}

// The remap tables, once per run, per camera (left, right, rgb); fixed-point (CV_16SC2) is
// what cv::remap uses inside anyway.
struct RemapTables {
  cv::Mat map[3][2];
};
RemapTables remap_tables(const UndistortInputs& in, bool rgb) {
  RemapTables t;
  in.rig.rectify_maps(1, CV_16SC2, t.map[0][0], t.map[0][1]);
  in.rig.rectify_maps(2, CV_16SC2, t.map[1][0], t.map[1][1]);
  const cv::Size rgb_size(in.calib.rgb_width, in.calib.rgb_height);
  if (rgb)
    cv::initUndistortRectifyMap(cv::Mat(in.calib.K3), in.calib.D3, cv::noArray(), cv::Mat(in.calib.K3), rgb_size,
                                CV_16SC2, t.map[2][0], t.map[2][1]);
  return t;
}

// One frame's images, each decoded and remapped; or the reason the frame is skipped (a
// missing or unreadable image, in any camera: the frame is skipped, not half written).
struct RectifiedFrame {
  std::string skip_reason;
  cv::Mat rectified[3];
};
RectifiedFrame rectify_frame(const UndistortInputs& in, const RemapTables& t, long frame, int ncams) {
  static const Camera cams[3] = {Camera::Left, Camera::Right, Camera::Rgb};
  RectifiedFrame out;
  cv::Mat src[3];
  for (int c = 0; c < ncams && out.skip_reason.empty(); ++c) {
    const int w = c == 2 ? in.calib.rgb_width : in.calib.image_width;
    const int h = c == 2 ? in.calib.rgb_height : in.calib.image_height;
    src[c] = deploy::read_frame_image(in.d.frame_path(cams[c], frame), w, h, out.skip_reason);
  }
  if (!out.skip_reason.empty()) return out;
  for (int c = 0; c < ncams; ++c)
    cv::remap(src[c], out.rectified[c], t.map[c][0], t.map[c][1], cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
  return out;
}

struct ImagesResult {
  size_t frames_ok = 0;
  deploy::SkippedFrames skipped;
};

// Stage 2 (--images): every frame rectified and written to subdirs[camera]/NNNNNN.png, by
// --threads workers in batches, in order (staged: published with the run's other outputs).
ImagesResult write_rectified_images(const UndistortInputs& in, const UndistortOptions& opt,
                                    const std::string (&subdirs)[3]) {
  const int threads = core::worker_threads(opt.threads);
  core::CvThreadScope thread_scope(threads);
  const RemapTables tables = remap_tables(in, opt.rgb);
  const int ncams = opt.rgb ? 3 : 2;
  const std::vector<deploy::FrameStamp>& frames = in.frames;
  const size_t batch = size_t(2 * threads);
  log::Progress progress("rectified", frames.size(), "frames");
  ImagesResult r;
  for (size_t b0 = 0; b0 < frames.size(); b0 += batch) {
    const size_t n = std::min(batch, frames.size() - b0);
    std::vector<FrameJob> jobs(n);
    std::vector<std::exception_ptr> errors(n);
    cv::parallel_for_(
        cv::Range(0, int(n)),
        [&](const cv::Range& range) {
          for (int k = range.start; k < range.end; ++k) {
            FrameJob& job = jobs[size_t(k)];
            job.frame = frames[b0 + size_t(k)].frame;
            try {
              const RectifiedFrame img = rectify_frame(in, tables, job.frame, ncams);
              job.skip_reason = img.skip_reason;
              if (!job.skip_reason.empty()) continue;
              const std::string name = deploy::frame_file_name(job.frame);
              for (int c = 0; c < ncams; ++c) {
                const std::string target = subdirs[c] + "/" + name;
                // No fsync per image (as pipesim): rectification.yml, published last, is.
                io::write_png(target, img.rectified[c], opt.png_compression, /*sync=*/false);
              }
            } catch (...) {
              errors[size_t(k)] = std::current_exception();
            }
          }
        },
        double(n));
    for (size_t k = 0; k < n; ++k) {
      if (errors[k]) std::rethrow_exception(errors[k]);
      const FrameJob& job = jobs[k];
      if (!job.skip_reason.empty()) {
        progress.skip(job.skip_reason);
        r.skipped.add(job.frame, job.skip_reason);
        continue;
      }
      ++r.frames_ok;
      progress.tick();
    }
  }
  progress.finish();
  if (!r.frames_ok)
    throw DataError(in.d.path(Part::Frames), "at least one frame whose images can be read, but all " +
                                                 std::to_string(frames.size()) + " were skipped: " + r.skipped.list());
  r.skipped.warn();
  return r;
}

// Stage 3 (--points): each query's rectified pixel (left, right) or undistorted pixel (rgb).
std::vector<cv::Point2d> map_points(const UndistortInputs& in) {
  const std::vector<PixelQuery>& queries = in.queries;
  std::vector<cv::Point2d> px[4];
  std::vector<size_t> idx[4];
  for (size_t i = 0; i < queries.size(); ++i) {
    px[queries[i].camera].emplace_back(queries[i].u, queries[i].v);
    idx[queries[i].camera].push_back(i);
  }
  std::vector<cv::Point2d> mapped(queries.size());
  for (int cam = 1; cam <= 3; ++cam) {
    if (px[cam].empty()) continue;
    const std::vector<cv::Point2d> m = cam == 3 ? undistort_rgb(in.calib, px[cam]) : in.rig.rectify(cam, px[cam]);
    for (size_t k = 0; k < m.size(); ++k) mapped[idx[cam][k]] = m[k];
  }
  return mapped;
}

void write_points_csv(const std::string& path, const std::vector<PixelQuery>& queries,
                      const std::vector<cv::Point2d>& mapped) {
  io::CsvWriter w(path, {"camera", "u", "v", "u_rect", "v_rect"});
  for (size_t i = 0; i < queries.size(); ++i)
    w.row({camera_name(queries[i].camera), io::format_double(queries[i].u), io::format_double(queries[i].v),
           io::format_fixed(mapped[i].x, 6), io::format_fixed(mapped[i].y, 6)});
  w.commit();
}

}  // namespace

nlohmann::json run_undistort(const std::string& dir, const std::string& out_dir, const UndistortOptions& opt_in) {
  opt_in.check();
  UndistortOptions opt = opt_in;
  if (opt.rgb) opt.images = true;
  const UndistortInputs in = load_undistort_inputs(dir, opt);
  const StereoRig& rig = in.rig;
  log::info("rectified pair: focal " + fmt(rig.f, 3) + " px, baseline " + fmt(rig.baseline, 3) + " mm, alpha " +
            fmt(rig.alpha, 3) + ", valid ROI left " + roi_text(rig.roi1) + " right " + roi_text(rig.roi2));

  nlohmann::json summary = {{"focal_px", rig.f},
                            {"baseline_mm", rig.baseline},
                            {"alpha", rig.alpha},
                            {"valid_roi_left", {rig.roi1.x, rig.roi1.y, rig.roi1.width, rig.roi1.height}},
                            {"valid_roi_right", {rig.roi2.x, rig.roi2.y, rig.roi2.width, rig.roi2.height}}};

  // Every output is published at the end, together (rectification.yml last): a failed run
  // leaves a previous run's images and rectification.yml as they were.
  io::PublishScope publication;
  const std::string subdirs[3] = {out_dir + "/left", out_dir + "/right", out_dir + "/rgb"};
  bool subdir_existed[3];
  for (int i = 0; i < 3; ++i) subdir_existed[i] = fs::exists(subdirs[i]);
  auto cleanup = [&] {
    std::error_code ec;
    for (int i = 0; i < 3; ++i)
      if (!subdir_existed[i]) fs::remove(subdirs[i], ec);  // only when empty
  };
  try {
    if (opt.images) {
      const ImagesResult images = write_rectified_images(in, opt, subdirs);
      summary["frames"] = in.frames.size();
      summary["frames_written"] = images.frames_ok;
      summary["skipped"] = images.skipped.names;
      summary["rgb"] = opt.rgb;
    }
    if (!opt.points.empty()) {
      const std::string path = out_dir + "/points_rectified.csv";
      write_points_csv(path, in.queries, map_points(in));
      summary["points"] = in.queries.size();
      log::info(std::to_string(in.queries.size()) + " points mapped to " + path);
    }
    // Last: the pipeline's target, so that a run killed before it is redone.
    write_rectification_yml(out_dir + "/rectification.yml", rig, in.calib, in.calib_path);
    publication.commit();
  } catch (...) {
    cleanup();
    throw;
  }
  return summary;
}

}  // namespace pipescan::profile
