// ingest: bags -> a deployment folder (ingest/ingest.hpp, docs/ingest.md).
#include "pipescan/ingest/ingest.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/threads.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/ingest/collect.hpp"
#include "pipescan/ingest/output_folder.hpp"
#include "pipescan/ingest/video.hpp"
#include "pipescan/ingest/reader_csv.hpp"
#include "pipescan/ingest/stereo_info.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/read_file.hpp"

namespace pipescan::ingest {
namespace fs = std::filesystem;

void IngestOptions::register_options(cli::OptionSet& set) {
  set.add("topic-map", topic_map, "", "topic map (OpenCV YAML, docs/ingest.md); empty: topics found by type and name");
  set.add("template", template_path, "",
          "deployment.yml to start from (pipe_id, stage, diameter, chainage, direction); its date becomes the bag's");
  set.add("calib", calib, "", "calib/stereo.yml to use instead of one made from the bag's CameraInfo");
  set.add("rfid-csv", rfid_csv, "",
          "the RFID reader's own CSV export (docs/ingest.md): its reads replace any RFID topic of the bags");
  set.add("pipe-id", pipe_id, "", "pipe_id without --template (empty: the first bag's file name stem)");
  set.add("stage", stage, "", "stage without --template: pre, post, survey or lab");
  set.add("nominal-diameter-mm", nominal_diameter_mm, "mm", "nominal pipe diameter without --template (required then)",
          0.0, 5000.0);
  set.add("stereo-tolerance-ms", stereo_tolerance_ms, "ms",
          "left and right (and RGB) images further apart in time are not one frame", 0.0, 1000.0);
  set.add("png-compression", png_compression, "", "deflate level of the frame PNGs (0 none, 1 fast .. 9 small)", 0, 9);
  set.add("threads", threads, "", "workers decoding and writing frames (0: one per core)", 0, 64);
  set.flag("allow-truncated", allow_truncated,
           "read a bag cut short (MCAP without footer, a truncated record) up to the cut, with a warning");
  set.flag("force", force, "replace a non-empty output folder");
  video.register_options(set);
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
std::string fx(double v, int d) { return io::format_fixed(v, d); }

// ---- reading

struct ReadResult {
  uint64_t bytes = 0;
  double seconds = 0;
};

ReadResult read_bags(const std::vector<std::string>& bags, Collector& collector, const IngestOptions& opt) {
  ReadResult r;
  uint64_t total = 0;
  for (const std::string& b : bags) {
    std::error_code ec;
    const auto n = fs::file_size(b, ec);
    if (ec) throw DataError(b, "cannot read the bag: " + ec.message());
    total += n;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto last = t0;
  uint64_t base = 0;
  ReadOptions ro;
  ro.allow_truncated = opt.allow_truncated;
  for (const std::string& b : bags) {
    const auto size = fs::file_size(b);
    log::info(b + ": " + container_name(detect_container(b)) + ", " + fx(double(size) / 1e6, 1) + " MB");
    auto progress = [&, base](uint64_t done) {
      const auto now = std::chrono::steady_clock::now();
      if (std::chrono::duration<double>(now - last).count() < 2.0) return;
      last = now;
      const double s = seconds_since(t0), mb = double(base + done) / 1e6, rate = s > 0 ? mb / s : 0;
      const double eta = rate > 0 ? (double(total) / 1e6 - mb) / rate : 0;
      log::info("read " + fx(mb, 1) + " of " + fx(double(total) / 1e6, 1) + " MB (" +
                fx(100.0 * mb * 1e6 / double(std::max<uint64_t>(total, 1)), 0) + " %), " + fx(rate, 1) + " MB/s, ETA " +
                fx(std::max(0.0, eta), 0) + " s");
    };
    read_container(b, collector.consumer(b, progress), ro);
    base += size;
  }
  collector.check_topics(bags);
  r.bytes = total;
  r.seconds = seconds_since(t0);
  return r;
}

// The run's clock: the earliest stamp of every message ingested is t = 0.
int64_t run_start_ns(const RunSamples& s) {
  int64_t t0 = INT64_MAX;
  for (const auto& cam : s.frame_stamps)
    for (int64_t t : cam) t0 = std::min(t0, t);
  for (const auto* v : {&s.encoder, &s.laser, &s.cmd})
    for (const auto& p : *v) t0 = std::min(t0, p.first);
  for (const auto& p : s.imu) t0 = std::min(t0, p.first);
  for (const auto& p : s.reads) t0 = std::min(t0, p.first);
  return t0;
}
double t_of(int64_t ns, int64_t t0) { return double(ns - t0) / 1e9; }

// ---- frames

struct FramesResult {
  long frames = 0, gaps = 0;
  double largest_gap_s = 0;
  FrameMatch match;
  cv::Size ir_size, rgb_size;
};

// Every matched image of one camera has the first one's size; else DataError naming it.
cv::Size common_size(const FrameWriter& w, int cam, const std::vector<long>& seqs) {
  cv::Size first;
  long first_seq = -1;
  for (long s : seqs) {
    const cv::Size z = w.sizes(cam).at(s);
    if (first_seq < 0) first = z, first_seq = s;
    if (z != first)
      throw DataError(w.names(cam).at(s), "an image of " + std::to_string(first.width) + "x" + std::to_string(first.height) +
                                              " like " + w.names(cam).at(first_seq) + ", got " + std::to_string(z.width) +
                                              "x" + std::to_string(z.height));
  }
  return first;
}

FramesResult write_frames(FrameWriter& w, const RunSamples& s, int64_t t0, const IngestOptions& opt, const std::string& P) {
  FramesResult r;
  r.match = match_frames(s.frame_stamps, int64_t(std::llround(opt.stereo_tolerance_ms * 1e6)));
  std::array<std::vector<long>, kCameras> used;
  for (const auto& f : r.match.frames) {
    used[0].push_back(f.left), used[1].push_back(f.right);
    if (f.rgb >= 0) used[2].push_back(f.rgb);
  }
  r.ir_size = common_size(w, 0, used[0]);
  const cv::Size right = common_size(w, 1, used[1]);
  if (!used[0].empty() && right != r.ir_size)
    throw DataError(w.names(1).at(used[1][0]), "a right image of the left images' size " + std::to_string(r.ir_size.width) +
                                                   "x" + std::to_string(r.ir_size.height));
  r.rgb_size = common_size(w, 2, used[2]);
  std::vector<deploy::FrameStamp> stamps;
  std::array<std::vector<bool>, kCameras> kept;
  for (int c = 0; c < kCameras; ++c) kept[size_t(c)].assign(s.frame_stamps[size_t(c)].size(), false);
  for (size_t k = 0; k < r.match.frames.size(); ++k) {
    const FrameMatch::Frame& f = r.match.frames[k];
    const std::string name = deploy::frame_file_name(long(k));
    const long seq[kCameras] = {f.left, f.right, f.rgb};
    for (int c = 0; c < kCameras; ++c) {
      if (seq[c] < 0) continue;
      fs::rename(w.temp_path(c, seq[c]), P + "frames/" + camera_dir(c) + "/" + name);
      kept[size_t(c)][size_t(seq[c])] = true;
    }
    stamps.push_back({long(k), t_of(f.stamp_ns, t0)});
  }
  for (int c = 0; c < kCameras; ++c)
    for (size_t i = 0; i < kept[size_t(c)].size(); ++i)
      if (!kept[size_t(c)][i]) fs::remove(w.temp_path(c, long(i)));
  r.frames = long(stamps.size());
  if (!stamps.empty()) deploy::write_frames_csv(P + "frames/frames.csv", stamps);
  // Gaps: a step over 1.5 times the median frame interval.
  std::vector<double> dt;
  for (size_t i = 1; i < stamps.size(); ++i) dt.push_back(stamps[i].t_s - stamps[i - 1].t_s);
  if (!dt.empty()) {
    std::vector<double> sorted = dt;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (double d : dt)
      if (d > 1.5 * median) ++r.gaps, r.largest_gap_s = std::max(r.largest_gap_s, d);
  }
  return r;
}

// ---- calibration, logs, deployment.yml

std::string write_calib(const RunSamples& s, const FramesResult& fr, const IngestOptions& opt, const std::string& P) {
  const std::string target = P + "calib/stereo.yml";
  deploy::StereoCalib calib;
  std::string source;
  if (!opt.calib.empty()) {
    calib = deploy::read_stereo_yml(opt.calib);
    source = opt.calib;
  } else {
    calib = stereo_from_camera_info(s.info, s.topic, fr.rgb_size.width > 0, s.tf);
    source = "CameraInfo";
  }
  if (calib.image_width != fr.ir_size.width || calib.image_height != fr.ir_size.height)
    throw DataError(opt.calib.empty() ? s.topic[size_t(Role::LeftInfo)] : opt.calib,
                    "a calibration of the IR frames' size " + std::to_string(fr.ir_size.width) + "x" +
                        std::to_string(fr.ir_size.height) + ", got " + std::to_string(calib.image_width) + "x" +
                        std::to_string(calib.image_height));
  if (fr.rgb_size.width > 0 && (calib.rgb_width != fr.rgb_size.width || calib.rgb_height != fr.rgb_size.height))
    throw DataError(opt.calib.empty() ? s.topic[size_t(Role::RgbInfo)] : opt.calib,
                    "a calibration of the RGB frames' size " + std::to_string(fr.rgb_size.width) + "x" +
                        std::to_string(fr.rgb_size.height) + ", got " + std::to_string(calib.rgb_width) + "x" +
                        std::to_string(calib.rgb_height));
  if (!opt.calib.empty()) {
    // The given file as it is (it was validated above).
    const std::string bytes = io::read_file(opt.calib);
    io::AtomicFile f(target);
    f.write(bytes);
    f.commit();
  } else {
    deploy::write_stereo_yml(target, calib);
  }
  return source;
}

template <class T, class F>
std::vector<T> rows_of(std::vector<std::pair<int64_t, F>> v, int64_t t0, const std::function<T(double, const F&)>& make) {
  std::stable_sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<T> out;
  out.reserve(v.size());
  for (const auto& [t, x] : v) out.push_back(make(t_of(t, t0), x));
  return out;
}

void write_logs(const RunSamples& s, int64_t t0, const std::string& P) {
  using Odo = deploy::OdomSample;
  const std::function<Odo(double, const double&)> odo = [](double t, const double& d) { return Odo{t, d}; };
  if (!s.encoder.empty()) deploy::write_odometry_csv(P + "odometry/encoder.csv", rows_of<Odo, double>(s.encoder, t0, odo));
  if (!s.laser.empty()) deploy::write_odometry_csv(P + "odometry/laser.csv", rows_of<Odo, double>(s.laser, t0, odo));
  if (!s.cmd.empty()) {
    const std::function<deploy::SpeedCmd(double, const double&)> f = [](double t, const double& v) {
      return deploy::SpeedCmd{t, v};
    };
    deploy::write_cmd_csv(P + "odometry/cmd.csv", rows_of<deploy::SpeedCmd, double>(s.cmd, t0, f));
  }
  if (!s.imu.empty()) {
    const std::function<deploy::ImuSample(double, const std::pair<double, double>&)> f =
        [](double t, const std::pair<double, double>& a) { return deploy::ImuSample{t, a.first, a.second}; };
    deploy::write_imu_csv(P + "odometry/imu.csv", rows_of<deploy::ImuSample, std::pair<double, double>>(s.imu, t0, f));
  }
  if (!s.reads.empty()) {
    const std::function<deploy::RfidRead(double, const deploy::RfidRead&)> f = [](double t, const deploy::RfidRead& r) {
      deploy::RfidRead o = r;
      o.t_s = t;
      return o;
    };
    deploy::write_reads_csv(P + "rfid/reads.csv", rows_of<deploy::RfidRead, deploy::RfidRead>(s.reads, t0, f),
                            s.reads_with_freq);
  }
}

std::string utc_time(int64_t ns) {
  const std::time_t t = std::time_t(ns / 1000000000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char frac[16];
  std::snprintf(frac, sizeof frac, ".%09lldZ", static_cast<long long>(ns % 1000000000));
  return std::string(buf) + frac;
}
std::string utc_date(int64_t ns) { return utc_time(ns).substr(0, 10); }

void write_meta(const std::vector<std::string>& bags, int64_t t0, const IngestOptions& opt, const std::string& P) {
  deploy::DeploymentMeta m;
  if (!opt.template_path.empty()) {
    m = deploy::read_deployment_yml(opt.template_path);
  } else {  // run_ingest has checked --nominal-diameter-mm
    m.pipe_id = opt.pipe_id.empty() ? fs::path(bags.front()).stem().string() : opt.pipe_id;
    m.stage = opt.stage;
    m.nominal_diameter_mm = opt.nominal_diameter_mm;
  }
  m.date = utc_date(t0);
  deploy::write_deployment_yml(P + "deployment.yml", m);
}

}  // namespace

nlohmann::json run_ingest(const std::vector<std::string>& bags, const std::string& out_dir, const IngestOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  if (bags.empty()) throw UsageError("no bag given");
  if (opt.stage != "pre" && opt.stage != "post" && opt.stage != "survey" && opt.stage != "lab")
    throw UsageError("--stage: pre, post, survey or lab, got '" + opt.stage + "'");
  if (opt.template_path.empty() && !(opt.nominal_diameter_mm > 0))
    throw UsageError("without --template, --nominal-diameter-mm is required (deployment.yml's nominal_diameter_mm)");
  if (is_video_file(bags.front())) {
    if (bags.size() > 1) throw UsageError("one video file at a time, got " + std::to_string(bags.size()) + " inputs");
    return run_video_ingest(bags.front(), out_dir, opt);
  }
  if (!opt.video.counter.empty() || !opt.video.overlay_box.empty())
    throw UsageError("--counter and --overlay-box are for a video input; " + bags.front() + " is not one");
  TopicMap map = opt.topic_map.empty() ? TopicMap{} : read_topic_map(opt.topic_map);
  if (!opt.rfid_csv.empty()) map.rfid_from_csv = true;
  OutputFolder folder;
  prepare_output(folder, out_dir, opt.force);
  const std::string& P = folder.P;

  const int threads = core::worker_threads(opt.threads);
  FrameWriter writer(P + "frames", threads, opt.png_compression);
  Collector collector(map, &writer);
  const ReadResult read = read_bags(bags, collector, opt);
  writer.finish();
  if (!opt.rfid_csv.empty())
    collector.samples().reads = read_reader_csv(opt.rfid_csv, map, &collector.samples().reads_with_freq);
  const RunSamples& s = collector.samples();
  const int64_t t0 = run_start_ns(s);
  if (t0 == INT64_MAX) {
    std::string list;
    for (const auto& [topic, type] : s.topics_seen) list += (list.empty() ? "" : ", ") + topic + " (" + type + ")";
    throw DataError(bags.front(), "a topic ingest reads (images, CameraInfo, encoder, laser, cmd, IMU, RFID; docs/ingest.md)"
                                  "; the bags have: " + (list.empty() ? "no topics" : list) +
                                      " (a topic map names the topics: --topic-map)");
  }
  for (const std::string& i : s.ignored) log::warn("ignored " + i);

  nlohmann::json summary;
  summary["bags"] = bags;
  summary["start_time_utc"] = utc_time(t0);
  summary["start_time_ns"] = t0;
  const FramesResult fr = write_frames(writer, s, t0, opt, P);
  if (fr.frames > 0) summary["calib_source"] = write_calib(s, fr, opt, P);
  write_logs(s, t0, P);
  write_meta(bags, t0, opt, P);
  publish(folder, out_dir);

  for (int i = 0; i < kRoles; ++i)
    if (!s.topic[size_t(i)].empty()) summary["topics"][role_key(Role(i))] = {{"topic", s.topic[size_t(i)]}, {"messages", s.messages[size_t(i)]}};
  summary["frames"] = fr.frames;
  summary["left_unmatched"] = fr.match.left_unmatched;
  summary["right_unmatched"] = fr.match.right_unmatched;
  summary["rgb_unmatched"] = fr.match.rgb_unmatched;
  summary["frames_without_rgb"] = fr.match.without_rgb;
  summary["frame_gaps"] = fr.gaps;
  summary["largest_frame_gap_s"] = fr.largest_gap_s;
  summary["rfid_reads"] = s.reads.size();
  summary["encoder_rows"] = s.encoder.size();
  summary["bag_mb"] = double(read.bytes) / 1e6;
  const double total_s = seconds_since(t_start);
  summary["total_s"] = total_s;
  summary["mb_per_s"] = total_s > 0 ? double(read.bytes) / 1e6 / total_s : 0.0;
  std::string line = out_dir + ": " + std::to_string(fr.frames) + " frames";
  if (fr.match.left_unmatched || fr.match.right_unmatched)
    line += " (unmatched: " + std::to_string(fr.match.left_unmatched) + " left, " +
            std::to_string(fr.match.right_unmatched) + " right)";
  if (fr.match.rgb_unmatched || fr.match.without_rgb)
    line += " (" + std::to_string(fr.match.without_rgb) + " without RGB, " + std::to_string(fr.match.rgb_unmatched) +
            " RGB images unmatched)";
  if (fr.gaps) line += ", " + std::to_string(fr.gaps) + " gaps (largest " + fx(fr.largest_gap_s, 3) + " s)";
  line += ", " + std::to_string(s.encoder.size()) + " encoder rows, " + std::to_string(s.reads.size()) + " RFID reads; " +
          fx(double(read.bytes) / 1e6, 1) + " MB in " + fx(total_s, 2) + " s (" +
          fx(total_s > 0 ? double(read.bytes) / 1e6 / total_s : 0.0, 1) + " MB/s)";
  log::info(line);
  return summary;
}

}  // namespace pipescan::ingest
