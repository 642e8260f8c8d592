// ingest of CCTV video into a mono deployment (ingest/video.hpp, docs/ingest.md#video).
#include "pipescan/ingest/video.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <memory>
#include <opencv2/imgproc.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/ingest/ingest.hpp"
#include "pipescan/ingest/output_folder.hpp"
#include "pipescan/ingest/overlay_ocr.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/video.hpp"

namespace pipescan::ingest {
namespace fs = std::filesystem;

void VideoOptions::register_options(cli::OptionSet& set) {
  set.add("counter", counter, "",
          "video input: the distance counter's log (CSV t_s,distance_m; t_s from the video's first frame)");
  set.add("overlay-box", overlay_box, "px",
          "video input without a counter log: read the distance from this box x,y,w,h of each frame (tesseract)");
  set.add("mask-box", mask_box, "px",
          "video input: black out this box x,y,w,h of every frame (burnt-in text; --overlay-box is blacked out too)");
  set.add("overlay-max-speed-mps", overlay_max_speed_mps, "m/s",
          "overlay readings moving faster than this between frames are implausible and dropped", 0.01, 10.0);
  set.add("overlay-tolerance-m", overlay_tolerance_m, "m",
          "slack of the overlay plausibility test (the counter's last digit)", 0.0, 1.0);
  set.flag("overlay-allow-reverse", overlay_allow_reverse, "accept an overlay counter that runs backwards");
}

bool is_video_file(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!f) return false;
  unsigned char h[12] = {};
  if (std::fread(h, 1, sizeof h, f.get()) < sizeof h) return false;
  if (std::memcmp(h + 4, "ftyp", 4) == 0) return true;                                   // MP4, MOV
  if (std::memcmp(h, "RIFF", 4) == 0 && std::memcmp(h + 8, "AVI ", 4) == 0) return true;  // AVI
  return h[0] == 0x1A && h[1] == 0x45 && h[2] == 0xDF && h[3] == 0xA3;                    // Matroska, WebM
}

namespace {

std::string fx(double v, int d) { return io::format_fixed(v, d); }

// Grey when the colour channels agree (an IR camera's video: YUV 4:2:0 leaves chroma near zero).
bool looks_grey(const cv::Mat& bgr) {
  cv::Mat ch[3], d1, d2;
  cv::split(bgr, ch);
  cv::absdiff(ch[2], ch[1], d1);
  cv::absdiff(ch[0], ch[1], d2);
  return cv::mean(d1)[0] < 2.0 && cv::mean(d2)[0] < 2.0;
}

struct VideoFrames {
  std::vector<deploy::FrameStamp> stamps;
  std::vector<cv::Mat> overlay_crops;
  bool grey = false;
  double fps = 0;
};

// Every frame to frames/left/NNNNNN.png (grey or colour, by the first frame), by its time.
VideoFrames write_video_frames(const std::string& video, const deploy::StereoCalib& calib, const IngestOptions& opt,
                               const std::string& P) {
  VideoFrames r;
  io::VideoReader in(video);
  r.fps = in.fps();
  cv::Mat bgr;
  double t = 0, last_t = -1;
  cv::Rect box, mask;
  log::Progress progress("video", size_t(std::max(0L, in.frame_count())));
  for (long k = 0; in.read(bgr, t); ++k) {
    if (bgr.cols != calib.image_width || bgr.rows != calib.image_height)
      throw DataError(video, "frame " + std::to_string(k) + ": the calibration's " + std::to_string(calib.image_width) +
                                 "x" + std::to_string(calib.image_height) + ", got " + std::to_string(bgr.cols) + "x" +
                                 std::to_string(bgr.rows));
    if (k == 0) {
      r.grey = looks_grey(bgr);
      if (!opt.video.overlay_box.empty()) box = parse_overlay_box(opt.video.overlay_box, bgr.size());
      if (!opt.video.mask_box.empty()) mask = parse_overlay_box(opt.video.mask_box, bgr.size(), "--mask-box");
    }
    // A stream without presentation times gives 0 for every frame: count by the frame rate.
    if (t <= last_t) {
      if (!(r.fps > 0)) throw DataError(video, "frame " + std::to_string(k) + ": no time stamp and no frame rate");
      t = double(k) / r.fps;
    }
    last_t = t;
    if (!box.empty()) r.overlay_crops.push_back(bgr(box).clone());
    // Burnt-in text is brighter than an IR ring: the ring finder must not see it.
    for (const cv::Rect& b : {box, mask})
      if (!b.empty()) bgr(b).setTo(cv::Scalar(0, 0, 0));
    cv::Mat out;
    if (r.grey) cv::cvtColor(bgr, out, cv::COLOR_BGR2GRAY);
    else out = bgr;
    io::write_png(P + "frames/left/" + deploy::frame_file_name(k), out, opt.png_compression, /*sync=*/false);
    r.stamps.push_back({k, std::round(t * 1e6) / 1e6});
    progress.tick();
  }
  progress.finish();
  if (r.stamps.empty()) throw DataError(video, "at least one frame, got none");
  deploy::write_frames_csv(P + "frames/frames.csv", r.stamps);
  return r;
}

struct DistanceResult {
  std::string source;
  long rows = 0, unread = 0, implausible = 0;
};

std::string frame_list(const std::vector<long>& f, const std::vector<OverlayReading>& r) {
  std::string s;
  for (size_t i = 0; i < f.size() && i < 8; ++i)
    s += (i ? ", " : "") + std::to_string(f[i]) + " ('" + r[size_t(f[i])].text + "')";
  if (f.size() > 8) s += ", ... (" + std::to_string(f.size()) + " in all)";
  return s;
}

// The overlay's readings (tesseract), filtered, as odometry/encoder.csv.
DistanceResult distance_from_overlay(const std::string& video, const VideoFrames& vf, const VideoOptions& vo,
                                     const std::string& P) {
  DistanceResult d;
  d.source = "overlay " + vo.overlay_box;
  const std::vector<std::string> texts = ocr_texts(vf.overlay_crops, P + "ocr");
  std::vector<OverlayReading> r(texts.size());
  for (size_t i = 0; i < r.size(); ++i) {
    r[i].t_s = vf.stamps[i].t_s;
    r[i].text = texts[i];
    r[i].parsed = parse_distance(texts[i], &r[i].distance_m);
  }
  filter_plausible(r, vo.overlay_max_speed_mps, vo.overlay_tolerance_m, vo.overlay_allow_reverse);
  std::vector<deploy::OdomSample> rows;
  std::vector<long> unread, implausible;
  long first_bad = -1;
  for (size_t i = 0; i < r.size(); ++i) {
    if (r[i].accepted) {
      rows.push_back({r[i].t_s, r[i].distance_m});
      continue;
    }
    (r[i].parsed ? implausible : unread).push_back(long(i));
    if (first_bad < 0) first_bad = long(i);
  }
  d.unread = long(unread.size());
  d.implausible = long(implausible.size());
  // Half the frames read plausibly, and two at least: otherwise the box holds no counter.
  if (rows.size() < 2 || 2 * rows.size() < r.size()) {
    const size_t b = size_t(first_bad);
    throw DataError(video, "frame " + std::to_string(first_bad) + ": the overlay box " + vo.overlay_box + " reads '" +
                               r[b].text + "', " + (r[b].parsed ? "an implausible distance" : "not a distance") + "; " +
                               std::to_string(rows.size()) + " of " + std::to_string(r.size()) +
                               " frames read a plausible distance (at least half needed: is the box on the counter?)");
  }
  if (!unread.empty()) log::warn(video + ": overlay unreadable in frames " + frame_list(unread, r));
  if (!implausible.empty())
    log::warn(video + ": overlay reading implausible (off the counter's course, over " +
              fx(vo.overlay_max_speed_mps, 2) + " m/s" + (vo.overlay_allow_reverse ? "" : " or backwards") + ") in frames " + frame_list(implausible, r));
  deploy::write_odometry_csv(P + "odometry/encoder.csv", rows);
  d.rows = long(rows.size());
  return d;
}

DistanceResult distance_source(const std::string& video, const VideoFrames& vf, const VideoOptions& vo,
                               const std::string& P) {
  if (!vo.counter.empty()) {
    // The counter log as given (read_odometry_csv checks its header and every row).
    const std::vector<deploy::OdomSample> rows = deploy::read_odometry_csv(vo.counter);
    if (rows.empty()) throw DataError(vo.counter, "at least one row t_s,distance_m, got only the header");
    deploy::write_odometry_csv(P + "odometry/encoder.csv", rows);
    return {"counter " + vo.counter, long(rows.size()), 0, 0};
  }
  return distance_from_overlay(video, vf, vo, P);
}

void write_video_meta(const std::string& video, const IngestOptions& opt, const std::string& P) {
  deploy::DeploymentMeta m;
  if (!opt.template_path.empty()) {
    m = deploy::read_deployment_yml(opt.template_path);
  } else {
    m.pipe_id = opt.pipe_id.empty() ? fs::path(video).stem().string() : opt.pipe_id;
    m.stage = opt.stage;
    m.nominal_diameter_mm = opt.nominal_diameter_mm;
    // The recording's date: the file's modification time (UTC), what a copied video keeps.
    const auto ft = fs::last_write_time(video);
    const auto st = std::chrono::time_point_cast<std::chrono::system_clock::duration>(
        ft - fs::file_time_type::clock::now() + std::chrono::system_clock::now());
    const std::time_t tt = std::chrono::system_clock::to_time_t(st);
    std::tm tm{};
    gmtime_r(&tt, &tm);
    char buf[16];
    std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
    m.date = buf;
  }
  deploy::write_deployment_yml(P + "deployment.yml", m);
}

}  // namespace

nlohmann::json run_video_ingest(const std::string& video, const std::string& out_dir, const IngestOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  const VideoOptions& vo = opt.video;
  if (opt.calib.empty())
    throw UsageError("a video input needs --calib: the camera's calib/stereo.yml (mono: 1, with its laser surface)");
  if (vo.counter.empty() && vo.overlay_box.empty())
    throw DataError(video, "no distance source for the video: --counter (a counter log CSV t_s,distance_m) or "
                           "--overlay-box x,y,w,h (the on-screen counter, read by tesseract)");
  if (!vo.counter.empty() && !vo.overlay_box.empty()) throw UsageError("--counter or --overlay-box, not both");
  const deploy::StereoCalib calib = deploy::read_stereo_yml(opt.calib);
  if (!calib.mono)
    throw DataError(opt.calib, "a mono calibration (mono: 1) for a video input: one camera and a laser surface");
  OutputFolder folder;
  prepare_output(folder, out_dir, opt.force);
  const std::string& P = folder.P;

  const VideoFrames vf = write_video_frames(video, calib, opt, P);
  const DistanceResult d = distance_source(video, vf, vo, P);
  {
    io::AtomicFile f(P + "calib/stereo.yml");
    f.write(io::read_file(opt.calib));
    f.commit();
  }
  write_video_meta(video, opt, P);
  publish(folder, out_dir);

  nlohmann::json s;
  s["video"] = video;
  s["frames"] = long(vf.stamps.size());
  s["fps"] = vf.fps;
  s["frames_grey"] = vf.grey;
  s["calib_source"] = opt.calib;
  s["distance_source"] = d.source;
  s["encoder_rows"] = d.rows;
  if (!vo.overlay_box.empty()) {
    s["overlay_unread"] = d.unread;
    s["overlay_implausible"] = d.implausible;
  }
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  s["total_s"] = total_s;
  log::info(out_dir + ": " + std::to_string(vf.stamps.size()) + " frames (" + (vf.grey ? "grey" : "colour") + ") of " +
            video + ", distance from the " + d.source + " (" + std::to_string(d.rows) + " rows" +
            (vo.overlay_box.empty() ? std::string()
                                    : ", " + std::to_string(d.unread) + " unread, " + std::to_string(d.implausible) +
                                          " implausible") +
            "); " + fx(total_s, 2) + " s");
  return s;
}

}  // namespace pipescan::ingest
