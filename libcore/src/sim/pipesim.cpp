// pipesim: scene -> deployment folder + truth/ (see sim/pipesim.hpp, docs/pipesim.md).
#include "pipescan/sim/pipesim.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/sim/checkerboard.hpp"
#include "pipescan/sim/invert_surface.hpp"
#include "pipescan/sim/laser_board.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/rfid_sim.hpp"
#include "pipescan/sim/robot.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"
#include "pipescan/core/threads.hpp"

namespace fs = std::filesystem;

namespace pipescan::sim {

void PipesimOptions::register_options(cli::OptionSet& set) {
  set.add("seed", seed, "", "seed of the run: wheel slip, pose wobble, sensor noise, RFID run-to-run changes", 0L,
          long(1) << 53);
  set.add("stage", stage, "", "override the scene's stage (pre, post, survey, lab); post needs a liner");
  set.add("frames-max", frames_max, "frames", "render only the first N frames (0: all); the logs cover the whole run",
          0L, 1000000L);
  set.add("frames-from-m", frames_from_m, "m",
          "render only frames whose true chainage (truth/pose.csv) is >= this; logs, RFID and truth cover the whole run",
          -1e9, 1e9);
  set.add("frames-to-m", frames_to_m, "m", "render only frames whose true chainage is <= this", -1e9, 1e9);
  set.flag("no-frames", no_frames, "no images and no calibration (an RFID/odometry-only run)");
  set.flag("no-rgb", no_rgb, "no frames/rgb/ images");
  set.add("fps", fps, "Hz", "camera frame rate (0: the scene's cameras.fps)", 0.0, 240.0);
  set.add("threads", threads, "", "worker threads rendering and writing frames (0: one per core)", 0, 64);
  set.flag("force", force, "replace a non-empty output folder");
  set.add("png-compression", png_compression, "", "deflate level of the PNG images (0 none, 1 fast .. 9 small)", 0, 9);
  set.flag("no-truth-maps", no_truth_maps, "skip truth/radius_map.csv and truth/liner_thickness_map.csv");
  set.add("checkerboard", checkerboard, "views",
          "render N chessboard views (9x6 inner corners, 30 mm squares) into calib/checkerboard/ for calibrate", 0,
          1000);
  video.register_options(set);
}

namespace {

std::string fx(double v, int d) { return io::format_fixed(v, d); }
std::string fd(double v) { return io::format_double(v); }
double round_us(double t) { return std::round(t * 1e6) / 1e6; }

std::string hex_digits(uint64_t v, size_t n) {
  static const char* d = "0123456789ABCDEF";
  std::string s(n, '0');
  for (size_t i = 0; i < n; ++i) s[n - 1 - i] = d[(v >> (4 * i)) & 15];
  return s;
}

struct Tags {
  std::vector<TagTruth> truth;
  std::vector<double> listed_chainage_m;  // per known tag, what rfid/tags.csv says
};

// Tags are part of the installation, not of the run: their positions come from the pipe's seed.
Tags make_tags(const Scene& scene) {
  Tags out;
  const TagSpec& T = scene.rfid.tags;
  const PipeSpec& pipe = scene.pipe;
  std::mt19937_64 rng(T.seed ? T.seed : derive_seed(pipe.geometry_seed, "tags"));
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> n(0, 1);
  int count = T.count;
  if (count == 0) count = int(std::floor((pipe.chainage1_m() - T.first_chainage_m) / T.spacing_m + 1e-9)) + 1;
  for (int i = 0; i < count; ++i) {
    TagTruth t;
    t.epc = T.epc_prefix + hex_digits(uint64_t(i + 1), 24 - T.epc_prefix.size());
    t.chainage_m = std::clamp(T.first_chainage_m + i * T.spacing_m + T.jitter_m * u(rng), pipe.chainage0_m,
                              pipe.chainage1_m());
    t.clock_deg = std::fmod(T.clock_deg + T.clock_jitter_deg * u(rng) + 360.0, 360.0);
    t.known = true;
    out.truth.push_back(t);
    // n(rng) is drawn in both cases so that `listed: planned` leaves every other draw as it was.
    const double err = T.listed_error_m * n(rng);
    const double listed = T.listed_planned ? T.first_chainage_m + i * T.spacing_m : t.chainage_m;
    out.listed_chainage_m.push_back(std::round((listed + err) * 1e4) / 1e4);
  }
  std::uniform_real_distribution<double> along(pipe.chainage0_m, pipe.chainage1_m()), clock(0, 360);
  for (int i = 0; i < T.stray_count; ++i) {
    TagTruth t;
    // Drawn in sequence: the operands of + are not (GCC drew the last 8 digits first, clang the first 16).
    const auto low = rng();
    const auto high = rng();
    t.epc = hex_digits(high, 16) + hex_digits(low, 8);
    t.chainage_m = along(rng);
    t.clock_deg = clock(rng);
    t.known = false;
    out.truth.push_back(t);
  }
  return out;
}

// The true wall on a (chainage x clock) grid, streamed row by row.
template <class F>
void write_map(const std::string& path, const Scene& scene, F&& value, int decimals) {
  const double step_m = scene.truth.radius_map_step_mm / 1000.0;
  const double cstep = scene.truth.radius_map_clock_step_deg;
  const long rows = long(std::floor(scene.pipe.length_m / step_m + 1e-9)) + 1;
  const int cols = int(std::ceil(360.0 / cstep - 1e-9));
  std::vector<std::string> header = {"chainage_m"};
  for (int j = 0; j < cols; ++j) header.push_back("r_" + fd(j * cstep));
  io::CsvWriter w(path, header);
  std::vector<std::string> cells(size_t(cols) + 1);
  for (long i = 0; i < rows; ++i) {
    const double c = scene.pipe.chainage0_m + double(i) * step_m;
    cells[0] = fx(c, 4);
    for (int j = 0; j < cols; ++j) cells[size_t(j) + 1] = fx(value(c, j * cstep), decimals);
    w.row(cells);
  }
  w.commit();
}

void copy_bytes(const std::string& path, const std::string& bytes) {
  io::AtomicFile f(path);
  f.write(bytes);
  f.commit();
}

fs::path normalised(const std::string& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p;
}


// ---- load

// The scene with the command line's overrides.
Scene load_run_scene(const std::string& scene_path, const PipesimOptions& opt) {
  if (!(opt.frames_from_m <= opt.frames_to_m))
    throw UsageError("--frames-from-m " + fd(opt.frames_from_m) + " is beyond --frames-to-m " + fd(opt.frames_to_m));
  Scene scene = load_scene(scene_path);
  if (!opt.stage.empty()) set_stage(scene, opt.stage);
  if (opt.fps > 0) scene.cameras.fps = opt.fps;
  if (opt.no_frames) scene.cameras.frames = false;
  if (opt.no_rgb) scene.cameras.rgb = false;
  return scene;
}

// The output folder: refuse to clobber, assemble beside it, rename at the end (publish).
struct OutputFolder {
  fs::path out, part;  // <deployment> and <deployment>.partial
  std::string P;       // part + "/": every file of the run is written under it
};
OutputFolder prepare_output(const std::string& out_dir, const Scene& scene, bool force) {
  OutputFolder f;
  f.out = normalised(out_dir);
  const fs::path& out = f.out;
  if (out.filename().empty() || out == out.root_path()) throw DataError(out_dir, "not a usable output folder");
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec)) throw DataError(out_dir, "exists and is not a folder");
    if (!fs::is_empty(out, ec) && !force)
      throw DataError(out_dir, "is not empty; refusing to overwrite it (--force replaces it)");
  }
  f.part = out.parent_path() / (out.filename().string() + ".partial");
  fs::remove_all(f.part, ec);
  fs::create_directories(f.part / "truth", ec);
  if (ec) throw DataError(f.part.string(), "cannot create the folder: " + ec.message());
  f.P = f.part.string() + "/";
  const std::string& P = f.P;
  fs::create_directories(P + "odometry");
  if (scene.cameras.frames) fs::create_directories(P + "frames");
  if (scene.cameras.frames) fs::create_directories(P + "calib");
  if (scene.rfid.enabled) fs::create_directories(P + "rfid");
  return f;
}

// ---- the frames

// The run's camera times: every 1/fps of the run; `frames` lists the numbers of those rendered
// (all of them, or those inside the chainage window, at most frames_max). Frame numbers and
// times stay those of the whole run.
struct FramePlan {
  double fps = 0;
  long all = 0;
  std::vector<long> frames;
  double t_s(long k) const { return round_us(double(k) / fps); }
};
FramePlan plan_frames(const Scene& scene, const Trajectory& traj, const PipesimOptions& opt) {
  FramePlan f;
  f.fps = scene.cameras.fps;
  f.all = long(std::floor(traj.duration_s() * f.fps + 1e-9)) + 1;
  if (!scene.cameras.frames) return f;
  for (long k = 0; k < f.all; ++k) {
    if (opt.frames_max > 0 && long(f.frames.size()) >= opt.frames_max) break;
    const double c = traj.chainage_m(f.t_s(k));
    if (c < opt.frames_from_m || c > opt.frames_to_m) continue;
    f.frames.push_back(k);
  }
  return f;
}

struct FramesResult {
  double render_s = 0;
  int threads = 0;  // frames rendered at once
  std::string image_size;
};

// Every frame rendered and written by a pool of workers, one whole frame at a time (memory
// stays flat whatever the run's length), then frames.csv. Each render uses what is left of
// the threads: the bytes do not depend on either split.
FramesResult render_frames(Renderer& renderer, const PipeSurface& surface, const Trajectory& traj,
                           const FramePlan& plan, bool rgb, const PipesimOptions& opt, const std::string& P) {
  const uint64_t seed = uint64_t(opt.seed);
  const long n_frames = long(plan.frames.size());
  FramesResult r;
  const int want = core::worker_threads(opt.threads);
  r.threads = int(std::min<long>(want, std::max<long>(1, n_frames)));
  renderer.set_threads(std::max(1, want / r.threads));
  log::Progress progress("render", size_t(n_frames));
  std::atomic<long> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mu;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    try {
      for (long i = next++; i < n_frames && !failed; i = next++) {
        const long k = plan.frames[size_t(i)];
        const FrameImages img = renderer.render(surface, traj.pose(plan.t_s(k)), derive_seed(seed, "frame", uint64_t(k)));
        const std::string name = deploy::frame_file_name(k);
        // No fsync per image: a killed run leaves only the .partial folder, redone next time.
        io::write_png(P + "frames/left/" + name, img.left, opt.png_compression, /*sync=*/false);
        if (!img.right.empty()) io::write_png(P + "frames/right/" + name, img.right, opt.png_compression, /*sync=*/false);
        if (rgb) io::write_png(P + "frames/rgb/" + name, img.rgb, opt.png_compression, /*sync=*/false);
        progress.tick();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mu);
      if (!error) error = std::current_exception();
      failed = true;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < r.threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
  progress.finish();
  r.render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<deploy::FrameStamp> stamps;
  for (long k : plan.frames) stamps.push_back({k, plan.t_s(k)});
  deploy::write_frames_csv(P + "frames/frames.csv", stamps);
  return r;
}

// A mono rig: the stereo rig's left camera alone. With a red laser that camera is the colour
// camera too (calib/stereo.yml's K3 D3 R3 T3 are its own: the colour of the frames themselves).
void make_mono(deploy::StereoCalib& calib, bool red) {
  calib.mono = true;
  calib.K2 = calib.K1;
  calib.D2 = calib.D1.clone();
  calib.R = cv::Matx33d::eye();
  calib.T = cv::Vec3d(0, 0, 0);
  if (!red) return;
  calib.K3 = calib.K1;
  calib.D3 = calib.D1.clone();
  calib.R3 = cv::Matx33d::eye();
  calib.T3 = cv::Vec3d(0, 0, 0);
  calib.rgb_width = calib.image_width;
  calib.rgb_height = calib.image_height;
}

// calib/stereo.yml (the rig, with the renderer's laser plane), the chessboard views on
// request, and frames/.
FramesResult make_frames(const Scene& scene, const PipeSurface& surface, const Trajectory& traj,
                         const FramePlan& plan, const PipesimOptions& opt, const std::string& P) {
  deploy::StereoCalib calib = scene.cameras.calib_file.empty()
                                  ? default_rig(scene.cameras.baseline_mm, scene.cameras.hfov_deg,
                                                scene.cameras.width, scene.cameras.height)
                                  : deploy::read_stereo_yml(scene.cameras.calib_file);
  const bool mono = scene.cameras.mono, red = scene.cameras.laser.red;
  const bool rgb = scene.cameras.rgb && !red;  // a red laser's camera is the colour camera
  if (mono) make_mono(calib, red);
  Renderer renderer(calib, scene.cameras.laser, scene.cameras.rgb_model, rgb);
  if (scene.cameras.laser.cone_half_angle_deg > 0) calib.laser_cone = renderer.laser_cone_left();
  else calib.laser_plane = renderer.laser_plane_left();
  deploy::write_stereo_yml(P + "calib/stereo.yml", calib);
  if (opt.checkerboard > 0) {
    if (mono) {
      write_laser_board_set(P + "calib/laser", calib, ChessboardSpec{}, opt.checkerboard,
                            derive_seed(uint64_t(opt.seed), "laser-views"), red, opt.png_compression);
    } else {
      write_checkerboard_set(P + "calib/checkerboard", calib, ChessboardSpec{}, opt.checkerboard,
                           derive_seed(uint64_t(opt.seed), "checkerboard"), scene.cameras.rgb, opt.png_compression);
    }
  }
  for (const char* d : {"left", "right", "rgb"})
    if ((d != std::string("rgb") || rgb) && (d != std::string("right") || !mono)) fs::create_directories(P + "frames/" + d);
  FramesResult r = render_frames(renderer, surface, traj, plan, rgb, opt, P);
  r.image_size = std::to_string(calib.image_width) + "x" + std::to_string(calib.image_height);
  return r;
}

// ---- odometry

struct OdometryResult {
  std::vector<deploy::OdomSample> encoder;
  double travel_m = 0, path_m = 0, encoder_m = 0;  // at the end of the run
};
OdometryResult write_odometry(const Scene& scene, const Trajectory& traj, const std::string& P) {
  OdometryResult r;
  r.encoder = traj.encoder_log();
  deploy::write_odometry_csv(P + "odometry/encoder.csv", r.encoder);
  if (scene.robot.laser_meter) deploy::write_odometry_csv(P + "odometry/laser.csv", traj.laser_log());
  deploy::write_cmd_csv(P + "odometry/cmd.csv", traj.cmd_log());
  if (scene.robot.imu) deploy::write_imu_csv(P + "odometry/imu.csv", traj.imu_log());
  const double T = traj.duration_s();
  r.travel_m = traj.travel_m(T);
  r.path_m = traj.path_m(T);
  r.encoder_m = traj.encoder_m(T);
  return r;
}

// ---- video: the rendered frames as a CCTV recorder writes them, the counter at each frame

nlohmann::json write_video(const Trajectory& traj, const FramePlan& plan, const PipesimOptions& opt,
                           const std::string& P) {
  if (plan.frames.empty()) throw UsageError("--video-mbps: the run renders no frames");
  std::vector<double> t_s, distance_m;
  for (long k : plan.frames) t_s.push_back(plan.t_s(k)), distance_m.push_back(traj.encoder_m(plan.t_s(k)));
  const VideoOutResult v = write_videos(P, plan.frames, t_s, distance_m, plan.fps, opt.video);
  nlohmann::json j;
  j["codec"] = v.codec;
  j["files"] = v.files;
  for (double b : v.bytes_per_s) j["written_mbps"].push_back(8 * b / 1e6);
  j["counter"] = "video/counter.csv";
  if (opt.video.overlay) {
    const cv::Rect box = overlay_box(v.frame_size);
    j["overlay_box"] = {box.x, box.y, box.width, box.height};
  }
  return j;
}

// ---- RFID

struct RfidResult {
  Tags tags;
  std::vector<deploy::RfidRead> reads;
  std::vector<deploy::TagPosition> listed;  // what rfid/tags.csv lists: the known tags
  bool write_freq = false;
};
RfidResult simulate_rfid(const Scene& scene, const Trajectory& traj, uint64_t seed) {
  RfidResult r;
  r.tags = make_tags(scene);
  RfidConfig cfg = scene.rfid.reader;
  cfg.pipe_radius_mm = scene.pipe.nominal_diameter_mm / 2 - (scene.lined() ? scene.liner.thickness_mm : 0);
  RfidRun run;
  run.t0_s = 0;
  run.t1_s = traj.duration_s();
  run.chainage_m = [&traj](double t) { return traj.chainage_m(t); };
  run.facing = scene.robot.facing;
  run.run_seed = derive_seed(seed, "rfid-run");
  r.reads = simulate_reads(cfg, r.tags.truth, run);
  r.write_freq = cfg.write_freq;
  for (size_t i = 0; i < r.tags.truth.size(); ++i)
    if (r.tags.truth[i].known) r.listed.push_back({r.tags.truth[i].epc, r.tags.listed_chainage_m[i]});
  return r;
}
void write_rfid(const RfidResult& r, const std::string& P) {
  deploy::write_reads_csv(P + "rfid/reads.csv", r.reads, r.write_freq);
  deploy::write_tags_csv(P + "rfid/tags.csv", r.listed);
}

// ---- truth/

void write_truth_pose(const std::string& path, const Trajectory& traj, const FramePlan& plan) {
  io::CsvWriter w(path, {"t_s", "chainage_m", "lateral_x_mm", "lateral_y_mm", "yaw_deg", "pitch_deg", "roll_deg",
                         "facing", "travel_m", "encoder_m", "slip"});
  for (long k = 0; k < plan.all; ++k) {
    const double t = plan.t_s(k);
    const RobotPose p = traj.pose(t);
    w.row({fx(t, 6), fx(p.chainage_m, 6), fx(p.lateral_x_mm, 4), fx(p.lateral_y_mm, 4), fx(p.yaw_deg, 5),
           fx(p.pitch_deg, 5), fx(p.roll_deg, 5), std::to_string(p.facing), fx(traj.travel_m(t), 6),
           fd(traj.encoder_m(t)), fx(traj.slip(t), 6)});
  }
  w.commit();
}

void write_truth_odometry(const std::string& path, const Trajectory& traj,
                          const std::vector<deploy::OdomSample>& enc) {
  io::CsvWriter w(path, {"t_s", "travel_m", "encoder_m", "encoder_continuous_m", "slip", "speed_mps",
                         "commanded_mps"});
  for (const auto& e : enc)
    w.row({fx(e.t_s, 6), fx(traj.travel_m(e.t_s), 7), fd(e.distance_m), fx(traj.encoder_continuous_m(e.t_s), 7),
           fx(traj.slip(e.t_s), 6), fx(traj.speed_mps(e.t_s), 6), fd(traj.commanded_mps(e.t_s))});
  w.commit();
}

void write_truth_defects(const std::string& path, const Scene& scene) {
  io::CsvWriter w(path, {"id", "type", "profile", "chainage_m", "clock_deg", "length_mm", "width_mm", "height_mm",
                         "radial_deviation_mm", "waves", "painted", "ir_reflectance", "on_liner", "present"});
  for (size_t i = 0; i < scene.defects.size(); ++i) {
    const Defect& d = scene.defects[i];
    w.row({std::to_string(i + 1), defect_type_name(d.type), profile_name(d.profile), fd(d.chainage_m),
           fd(d.clock_deg), fd(d.length_mm), fx(d.width_mm, 3), fd(d.height_mm), fd(d.radial_deviation_mm()),
           std::to_string(d.waves), d.painted ? "1" : "0", d.painted ? fd(d.ir_reflectance) : "",
           d.on_liner ? "1" : "0", !d.on_liner || scene.lined() ? "1" : "0"});
  }
  w.commit();
}

void write_truth_patches(const std::string& path, const Scene& scene) {
  io::CsvWriter w(path, {"id", "chainage_m", "clock_deg", "length_mm", "width_mm", "red", "green", "blue",
                         "ir_reflectance", "on_liner", "visible"});
  for (size_t i = 0; i < scene.colour.patches.size(); ++i) {
    const Patch& p = scene.colour.patches[i];
    w.row({std::to_string(i + 1), fd(p.chainage_m), fd(p.clock_deg), fd(p.length_mm), fd(p.width_mm),
           fx(p.rgb[0], 3), fx(p.rgb[1], 3), fx(p.rgb[2], 3), fd(p.ir_reflectance), p.on_liner ? "1" : "0",
           p.on_liner == scene.lined() ? "1" : "0"});
  }
  w.commit();
}

void write_truth_tags(const std::string& path, const Tags& tags) {
  io::CsvWriter w(path, {"epc", "chainage_m", "clock_deg", "known", "listed_chainage_m"});
  for (size_t i = 0; i < tags.truth.size(); ++i) {
    const TagTruth& t = tags.truth[i];
    w.row({t.epc, fx(t.chainage_m, 4), fx(t.clock_deg, 2), t.known ? "1" : "0",
           t.known ? fd(tags.listed_chainage_m[i]) : ""});
  }
  w.commit();
}

void write_truth_thin_spots(const std::string& path, const Scene& scene) {
  io::CsvWriter w(path, {"id", "chainage_m", "clock_deg", "length_mm", "width_mm", "thickness_mm"});
  for (size_t i = 0; i < scene.liner.thin_spots.size(); ++i) {
    const ThinSpot& s = scene.liner.thin_spots[i];
    w.row({std::to_string(i + 1), fd(s.chainage_m), fd(s.clock_deg), fd(s.length_mm), fd(s.width_mm),
           fd(s.thickness_mm)});
  }
  w.commit();
}

// truth/invert.csv: the water's depth and the deposits' height along the pipe, on the radius
// map's chainage step.
void write_truth_invert(const std::string& path, const Scene& scene, const InvertSurface& inv) {
  const double step_m = scene.truth.radius_map_step_mm / 1000.0;
  const long rows = long(std::floor(scene.pipe.length_m / step_m + 1e-9)) + 1;
  io::CsvWriter w(path, {"chainage_m", "water_depth_mm", "sediment_height_mm", "level_mm"});
  for (long i = 0; i < rows; ++i) {
    const double c = scene.pipe.chainage0_m + double(i) * step_m;
    const double water = inv.water_depth_mm(c), sediment = inv.sediment_height_mm(c);
    w.row({fx(c, 4), fx(water, 3), fx(sediment, 3), fx(std::max(water, sediment), 3)});
  }
  w.commit();
}

// truth/: the robot's pose at every camera time, the odometry behind the logs, the scene's
// defects, patches, tags and thin spots, the true wall maps and the scene itself.
void write_truth(const std::string& P, const Scene& scene, const Trajectory& traj, const ScenePipeSurface& surface,
                 const FramePlan& plan, const OdometryResult& odo, const RfidResult* rfid, bool maps) {
  write_truth_pose(P + "truth/pose.csv", traj, plan);
  write_truth_odometry(P + "truth/odometry.csv", traj, odo.encoder);
  write_truth_defects(P + "truth/defects.csv", scene);
  write_truth_patches(P + "truth/patches.csv", scene);
  if (rfid) write_truth_tags(P + "truth/tags.csv", rfid->tags);
  if (scene.lined()) write_truth_thin_spots(P + "truth/liner_thin_spots.csv", scene);
  if (scene.invert.any()) write_truth_invert(P + "truth/invert.csv", scene, InvertSurface(scene, surface));
  if (maps) {
    write_map(P + "truth/radius_map.csv", scene, [&](double c, double k) { return surface.radius_mm(c, k); }, 3);
    if (scene.lined())
      write_map(P + "truth/liner_thickness_map.csv", scene,
                [&](double c, double k) { return surface.liner_thickness_mm(c, k); }, 3);
  }
  copy_bytes(P + "truth/scene.yml", scene.text);
}

// ---- publish

void publish(const OutputFolder& f, const std::string& out_dir) {
  std::error_code ec;
  if (fs::exists(f.out, ec)) fs::remove_all(f.out);
  fs::rename(f.part, f.out, ec);
  if (ec)
    throw DataError(out_dir, "cannot move the finished deployment into place from " + f.part.string() + ": " +
                                 ec.message());
}

}  // namespace

nlohmann::json run_pipesim(const std::string& scene_path, const std::string& out_dir, const PipesimOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  const Scene scene = load_run_scene(scene_path, opt);
  const uint64_t seed = uint64_t(opt.seed);
  const OutputFolder folder = prepare_output(out_dir, scene, opt.force);
  const std::string& P = folder.P;

  const Trajectory traj(scene.robot, seed);
  const ScenePipeSurface surface(scene);
  const double T = traj.duration_s();
  const FramePlan plan = plan_frames(scene, traj, opt);
  const long n_frames = long(plan.frames.size());
  auto [lo, hi] = travel_extent_m(scene.robot);
  log::info(scene.pipe_id + " (" + scene.stage + (scene.lined() ? ", lined" : "") + "): " +
            fx(scene.pipe.nominal_diameter_mm, 0) + " mm x " + fd(scene.pipe.length_m) + " m, " +
            std::to_string(scene.defects.size()) + " defects; run of " + fx(T, 1) + " s, travel " + fx(lo, 2) + ".." +
            fx(hi, 2) + " m, " +
            (n_frames ? std::to_string(n_frames) + " frames at " + fd(plan.fps) + " Hz" : "no frames"));
  nlohmann::json summary;
  summary["scene"] = scene_path;
  summary["stage"] = scene.stage;
  summary["seed"] = opt.seed;
  summary["duration_s"] = T;
  summary["frames"] = n_frames;

  deploy::write_deployment_yml(P + "deployment.yml", deployment_meta(scene));
  FramesResult frames;
  if (scene.cameras.frames) {
    // Water and deposits only where the scene has them: other scenes render the wall itself.
    std::optional<InvertSurface> invert;
    if (scene.invert.any()) invert.emplace(scene, surface);
    frames = make_frames(scene, invert ? static_cast<const PipeSurface&>(*invert) : surface, traj, plan, opt, P);
    if (opt.checkerboard > 0) summary["checkerboard_views"] = opt.checkerboard;
    summary["render_s"] = frames.render_s;
    summary["frames_per_s"] = frames.render_s > 0 ? double(n_frames) / frames.render_s : 0.0;
    summary["image_size"] = frames.image_size;
    summary["threads"] = frames.threads;
  }

  const OdometryResult odo = write_odometry(scene, traj, P);
  summary["travel_m"] = odo.travel_m;
  summary["path_m"] = odo.path_m;
  summary["encoder_end_m"] = odo.encoder_m;
  summary["encoder_error_m"] = odo.encoder_m - odo.travel_m;

  if (!opt.video.bit_rates_mbps.empty()) summary["video"] = write_video(traj, plan, opt, P);

  std::optional<RfidResult> rfid;
  if (scene.rfid.enabled) {
    const auto t0 = std::chrono::steady_clock::now();
    rfid = simulate_rfid(scene, traj, seed);
    write_rfid(*rfid, P);
    summary["rfid_reads"] = rfid->reads.size();
    summary["rfid_tags"] = rfid->listed.size();
    summary["rfid_stray_tags"] = rfid->tags.truth.size() - rfid->listed.size();
    summary["rfid_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  write_truth(P, scene, traj, surface, plan, odo, rfid ? &*rfid : nullptr, !opt.no_truth_maps);
  publish(folder, out_dir);

  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  summary["total_s"] = total_s;
  std::string line = out_dir + ": " + std::to_string(n_frames) + " frames";
  if (frames.render_s > 0)
    line += " in " + fx(frames.render_s, 1) + " s (" + fx(double(n_frames) / frames.render_s, 2) + " frames/s)";
  line += "; travel " + fx(odo.travel_m, 3) + " m, encoder " + fx(odo.encoder_m, 3) + " m (error " +
          fx(odo.encoder_m - odo.travel_m, 3) + " m)";
  if (rfid)
    line += "; " + std::to_string(rfid->reads.size()) + " RFID reads of " + std::to_string(rfid->tags.truth.size()) +
            " tags";
  line += "; " + fx(total_s, 1) + " s in all";
  log::info(line);
  return summary;
}

}  // namespace pipescan::sim
