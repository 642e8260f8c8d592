// Calibration from chessboard views (calib/stereo_calib.hpp): the views listed and matched by
// name, the images read (io/codecs) and searched for the board, the usable views selected, then
// the IR pair solved and the RGB camera against the left one.
#include "pipescan/calib/stereo_calib.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>  // the IMREAD flags; decoding goes through io/codecs

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <thread>

#include "pipescan/calib/chessboard.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/codecs.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/core/threads.hpp"

namespace fs = std::filesystem;

namespace pipescan::calib {

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool is_image_name(const fs::path& p) {
  const std::string e = lower(p.extension().string());
  return e == ".png" || e == ".jpg" || e == ".jpeg";
}

// The matching name of an image: its stem, without a leading copy of the folder's name
// ("left01.jpg" in left/ -> "01"; "003.png" -> "003").
std::string view_key(const std::string& file, const std::string& cam) {
  std::string stem = fs::path(file).stem().string();
  const std::string ls = lower(stem);
  if (ls.size() > cam.size() && ls.compare(0, cam.size(), cam) == 0) {
    std::string rest = stem.substr(cam.size());
    if (rest.front() == '_' || rest.front() == '-') rest.erase(0, 1);
    if (!rest.empty()) return rest;
  }
  return stem;
}

// key -> file name, for one camera folder.
std::map<std::string, std::string> list_images(const std::string& folder, const std::string& cam) {
  std::map<std::string, std::string> out;
  std::error_code ec;
  std::vector<std::string> names;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec))
    if (is_image_name(it->path()) && !it->is_directory()) names.push_back(it->path().filename().string());
  if (ec) throw DataError(folder, "cannot list the folder: " + ec.message());
  std::sort(names.begin(), names.end());
  for (const auto& n : names) {
    const std::string k = view_key(n, cam);
    auto [it, fresh] = out.emplace(k, n);
    if (!fresh)
      throw DataError(folder, "two images for view '" + k + "' (" + it->second + " and " + n +
                                  "); expected one image per view");
  }
  if (out.empty()) throw DataError(folder, "no chessboard images (expected .png or .jpg files)");
  return out;
}

void require_folder(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) throw DataError(path, "missing folder: expected " + what);
}

// One camera's images: decoded (grey), size-checked against the first readable one.
struct CameraSet {
  std::string name, folder;             // "left", <dir>/left
  std::vector<std::string> files;       // per view ("" when the camera has no image of it)
  std::vector<cv::Mat> images;
  std::vector<BoardDetection> det;
  cv::Size size;
};

void load_camera(CameraSet& cam, std::vector<std::string>& unreadable) {
  std::string first;
  cam.images.resize(cam.files.size());
  cam.det.resize(cam.files.size());
  for (size_t i = 0; i < cam.files.size(); ++i) {
    if (cam.files[i].empty()) continue;
    const std::string path = cam.folder + "/" + cam.files[i];
    cv::Mat img;
    try {
      img = io::opencv_imread(path, cv::IMREAD_GRAYSCALE);
    } catch (const DataError&) {  // OpenCV threw while decoding: unreadable, as when it returns nothing
      img.release();
    }
    if (img.empty()) {
      log::warn("cannot read " + path + " (skipped)");
      unreadable.push_back(path);
      continue;
    }
    if (first.empty()) {
      first = cam.files[i];
      cam.size = img.size();
    } else if (img.size() != cam.size) {
      throw DataError(path, "image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) + ", expected " +
                                std::to_string(cam.size.width) + "x" + std::to_string(cam.size.height) + " like " +
                                first + " (one size per camera)");
    }
    cam.images[i] = img;
    cam.det[i].readable = true;
  }
  if (first.empty()) throw DataError(cam.folder, "no readable chessboard image");
}

int calib_flags(const CalibrateOptions& opt) {
  int f = 0;
  if (opt.rational) f |= cv::CALIB_RATIONAL_MODEL;
  if (opt.fix_k3) f |= cv::CALIB_FIX_K3;
  if (opt.zero_tangent) f |= cv::CALIB_ZERO_TANGENT_DIST;
  if (opt.fix_aspect) f |= cv::CALIB_FIX_ASPECT_RATIO;
  return f;
}

const cv::TermCriteria kCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12);

struct Intrinsics {
  cv::Mat K, D;
  double rms = 0;
};

using Points2 = std::vector<std::vector<cv::Point2f>>;
using Points3 = std::vector<std::vector<cv::Point3f>>;

Intrinsics calibrate_one(const Points3& obj, const Points2& img, cv::Size size, int flags, const std::string& what) {
  Intrinsics in;
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    in.rms = cv::calibrateCamera(obj, img, size, in.K, in.D, rvecs, tvecs, flags, kCriteria);
  } catch (const cv::Exception& e) {
    throw DataError(what, "cv::calibrateCamera failed: " + e.err);
  }
  if (!std::isfinite(in.rms)) throw DataError(what, "cv::calibrateCamera did not converge");
  in.D = in.D.reshape(1, 1);
  return in;
}

struct Extrinsics {
  cv::Matx33d R;
  cv::Vec3d T;
  double rms = 0;
  std::vector<double> err_a, err_b;  // per view
};

Extrinsics stereo_one(const Points3& obj, const Points2& a, const Points2& b, Intrinsics& A, Intrinsics& B,
                      cv::Size size, int flags, const std::string& what) {
  Extrinsics ex;
  cv::Mat R, T, E, F, per_view;
  try {
    ex.rms = cv::stereoCalibrate(obj, a, b, A.K, A.D, B.K, B.D, size, R, T, E, F, per_view, flags, kCriteria);
  } catch (const cv::Exception& e) {
    throw DataError(what, "cv::stereoCalibrate failed: " + e.err);
  }
  if (!std::isfinite(ex.rms)) throw DataError(what, "cv::stereoCalibrate did not converge");
  R.convertTo(R, CV_64F);
  T.convertTo(T, CV_64F);
  ex.R = cv::Matx33d(R);
  ex.T = cv::Vec3d(T.at<double>(0), T.at<double>(1), T.at<double>(2));
  per_view.convertTo(per_view, CV_64F);
  for (int i = 0; i < per_view.rows; ++i) {
    ex.err_a.push_back(per_view.at<double>(i, 0));
    ex.err_b.push_back(per_view.at<double>(i, 1));
  }
  A.D = A.D.reshape(1, 1);
  B.D = B.D.reshape(1, 1);
  return ex;
}

// Views to drop as outliers: error above the --max-view-rms or --outlier-factor limit.
std::vector<size_t> outliers(const std::vector<double>& err, const CalibrateOptions& opt, double& limit) {
  limit = std::numeric_limits<double>::infinity();
  if (opt.max_view_rms > 0) limit = opt.max_view_rms;
  if (opt.outlier_factor > 0 && !err.empty()) {
    std::vector<double> s = err;
    std::nth_element(s.begin(), s.begin() + long(s.size() / 2), s.end());
    limit = std::min(limit, opt.outlier_factor * s[s.size() / 2]);
  }
  std::vector<size_t> out;
  for (size_t i = 0; i < err.size(); ++i)
    if (err[i] > limit) out.push_back(i);
  return out;
}

void add_note(std::string& note, const std::string& s) { note += (note.empty() ? "" : "; ") + s; }

// "board not found in left03.jpg, right04.jpg; unreadable left05.jpg; ..." grouped by reason.
std::string reasons_text(const std::vector<std::pair<std::string, std::string>>& reasons) {
  std::vector<std::string> order;
  std::map<std::string, std::vector<std::string>> by;
  for (const auto& [why, file] : reasons) {
    if (!by.count(why)) order.push_back(why);
    by[why].push_back(file);
  }
  std::string s;
  for (const auto& why : order) {
    if (!s.empty()) s += "; ";
    s += why + " ";
    const auto& files = by[why];
    const size_t shown = std::min<size_t>(files.size(), 10);
    for (size_t i = 0; i < shown; ++i) s += (i ? ", " : "") + files[i];
    if (files.size() > shown) s += " and " + std::to_string(files.size() - shown) + " more";
  }
  return s;
}

DataError too_few(const std::string& where, size_t n, const std::string& what,
                  const std::vector<std::pair<std::string, std::string>>& reasons, const CalibrateOptions& opt) {
  std::string msg = "only " + std::to_string(n) + " " + what + " (need " + std::to_string(opt.min_views) + ")";
  if (!reasons.empty()) msg += ": " + reasons_text(reasons);
  return DataError(where, msg);
}

const char* const kCameraNames[] = {"left", "right", "rgb"};

// ---- stage 1: the camera folders, their images matched into views by name

struct ViewSet {
  std::string dir;              // the checkerboard folder, without a trailing '/'
  bool use_rgb = false;
  std::vector<CameraSet> cams;  // left, right[, rgb]; files per view
};

ViewSet list_views(const std::string& dir_in, const CalibrateOptions& opt, std::vector<ViewReport>& views) {
  ViewSet vs;
  std::string& dir = vs.dir;
  dir = dir_in;
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  {
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw DataError(dir, "no such folder: expected a checkerboard folder with left/ and right/ (and rgb/) images");
  }
  require_folder(dir + "/left", "the left IR camera's chessboard images");
  require_folder(dir + "/right", "the right IR camera's chessboard images");
  vs.use_rgb = !opt.no_rgb;
  if (vs.use_rgb)
    require_folder(dir + "/rgb",
                   "the RGB camera's chessboard images (--no-rgb calibrates without them and copies the left camera "
                   "into K3 D3, with R3 = I and T3 = 0)");

  const auto left_files = list_images(dir + "/left", "left");
  const auto right_files = list_images(dir + "/right", "right");
  std::map<std::string, std::string> rgb_files;
  if (vs.use_rgb) rgb_files = list_images(dir + "/rgb", "rgb");

  std::set<std::string> keys;
  for (const auto& kv : left_files) keys.insert(kv.first);
  for (const auto& kv : right_files) keys.insert(kv.first);
  for (const auto& kv : rgb_files) keys.insert(kv.first);

  vs.cams.resize(vs.use_rgb ? 3 : 2);
  const std::map<std::string, std::string>* files[] = {&left_files, &right_files, &rgb_files};
  for (size_t c = 0; c < vs.cams.size(); ++c) {
    vs.cams[c].name = kCameraNames[c];
    vs.cams[c].folder = dir + "/" + kCameraNames[c];
  }
  for (const auto& k : keys) {
    ViewReport v;
    v.key = k;
    std::string* slot[] = {&v.left_file, &v.right_file, &v.rgb_file};
    for (size_t c = 0; c < vs.cams.size(); ++c) {
      auto it = files[c]->find(k);
      *slot[c] = it == files[c]->end() ? "" : it->second;
      vs.cams[c].files.push_back(*slot[c]);
    }
    views.push_back(v);
  }
  return vs;
}

// ---- stage 2: every image decoded, one size per camera and one for the IR pair

void load_images(ViewSet& vs, std::vector<std::string>& unreadable) {
  for (auto& cam : vs.cams) load_camera(cam, unreadable);
  const auto& cams = vs.cams;
  if (cams[1].size != cams[0].size)
    throw DataError(vs.dir + "/right", "images are " + std::to_string(cams[1].size.width) + "x" +
                                           std::to_string(cams[1].size.height) + ", expected the left camera's " +
                                           std::to_string(cams[0].size.width) + "x" +
                                           std::to_string(cams[0].size.height) + " (one IR image size)");
}

// ---- stage 3: board detection, every image in parallel (each result in its own slot)

void detect_boards(ViewSet& vs, size_t n_views, const CalibrateOptions& opt) {
  auto& cams = vs.cams;
  const cv::Size pattern(opt.board_cols, opt.board_rows);
  std::vector<std::pair<size_t, size_t>> jobs;
  for (size_t c = 0; c < cams.size(); ++c)
    for (size_t i = 0; i < n_views; ++i)
      if (cams[c].det[i].readable) jobs.emplace_back(c, i);
  log::Progress progress("detect", jobs.size(), "images");
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t j = next++; j < jobs.size(); j = next++) {
      auto [c, i] = jobs[j];
      const auto t0 = std::chrono::steady_clock::now();
      cams[c].det[i] = detect_board(cams[c].images[i], pattern, opt.sb_detector);
      log::debug(cams[c].files[i] + (cams[c].det[i].found ? ": board found in " : ": board not found, ") +
                 io::format_fixed(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2) + " s");
      if (!cams[c].det[i].found) progress.skip("board not found");
      else progress.tick();
    }
  };
  const int want = core::worker_threads(opt.threads);
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(want, int(jobs.size())); ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  progress.finish();
  for (auto& cam : cams) cam.images.clear();
}

// ---- stage 4: which views each solve can use, and why the others cannot

using Reasons = std::vector<std::pair<std::string, std::string>>;  // (why, file)

struct Selection {
  std::vector<size_t> ir_views;        // board in both IR images
  std::vector<size_t> rgb_intr_views;  // board in the rgb image
  std::vector<size_t> rgb_pair_views;  // board in the rgb and the left image
  Reasons ir_reasons, rgb_reasons;
};

Selection select_views(ViewSet& vs, std::vector<ViewReport>& views) {
  auto& cams = vs.cams;
  Selection s;
  for (size_t i = 0; i < views.size(); ++i) {
    ViewReport& v = views[i];
    bool ok = true;
    for (size_t c = 0; c < 2; ++c) {
      const std::string& f = cams[c].files[i];
      const BoardDetection& d = cams[c].det[i];
      if (f.empty()) {
        const std::string other = c == 0 ? v.right_file : v.left_file;
        s.ir_reasons.push_back({std::string("no ") + kCameraNames[c] + " image for", other});
        add_note(v.note, std::string("no ") + kCameraNames[c] + " image");
        ok = false;
      } else if (!d.readable) {
        s.ir_reasons.push_back({"unreadable", f});
        add_note(v.note, "unreadable " + f);
        ok = false;
      } else if (!d.found) {
        s.ir_reasons.push_back({"board not found in", f});
        add_note(v.note, "board not found in " + f);
        ok = false;
      }
    }
    v.found_left = cams[0].det[i].found;
    v.found_right = cams[1].det[i].found;
    if (ok) {
      align_corner_order(cams[0].det[i].corners, cams[1].det[i].corners);
      s.ir_views.push_back(i);
    }
    if (vs.use_rgb) {
      const std::string& f = cams[2].files[i];
      const BoardDetection& d = cams[2].det[i];
      v.found_rgb = d.found;
      if (f.empty()) {
        s.rgb_reasons.push_back({"no rgb image for", v.left_file.empty() ? v.right_file : v.left_file});
        add_note(v.note, "no rgb image");
      } else if (!d.readable) {
        s.rgb_reasons.push_back({"unreadable", f});
        add_note(v.note, "unreadable " + f);
      } else if (!d.found) {
        s.rgb_reasons.push_back({"board not found in", f});
        add_note(v.note, "board not found in " + f);
      } else {
        s.rgb_intr_views.push_back(i);
        if (v.found_left) {
          align_corner_order(cams[0].det[i].corners, cams[2].det[i].corners);
          s.rgb_pair_views.push_back(i);
        } else if (!v.left_file.empty()) {
          s.rgb_reasons.push_back({"board not found in", v.left_file});
        }
      }
    }
  }
  return s;
}

// The corners of camera c in the views idx, and as many copies of the board.
Points2 gather(const ViewSet& vs, const std::vector<size_t>& idx, size_t c) {
  Points2 p;
  for (size_t i : idx) p.push_back(vs.cams[c].det[i].corners);
  return p;
}

Points3 objects(const CalibrateOptions& opt, size_t n) {
  return Points3(n, board_object_points(opt.board_cols, opt.board_rows, opt.square_mm));
}

// ---- stage 5: the IR pair: intrinsics per camera, stereo with intrinsics fixed, optional joint
// refinement; outlier views dropped and the pair solved again

struct IrPair {
  Intrinsics L, R;
  Extrinsics S;
  double stereo_fixed = 0;  // RMS with the intrinsics fixed
};

IrPair solve_ir_views(const ViewSet& vs, const std::vector<size_t>& idx, const CalibrateOptions& opt,
                      std::vector<ViewReport>& views) {
  const int flags = calib_flags(opt);
  IrPair p;
  const auto obj = objects(opt, idx.size());
  const auto pl = gather(vs, idx, 0), pr = gather(vs, idx, 1);
  const cv::Size size = vs.cams[0].size;
  p.L = calibrate_one(obj, pl, size, flags, vs.dir + "/left");
  p.R = calibrate_one(obj, pr, vs.cams[1].size, flags, vs.dir + "/right");
  p.S = stereo_one(obj, pl, pr, p.L, p.R, size, cv::CALIB_FIX_INTRINSIC, vs.dir);
  p.stereo_fixed = p.S.rms;
  if (opt.refine_stereo) {
    Intrinsics L2 = p.L, R2 = p.R;
    Extrinsics S2 = stereo_one(obj, pl, pr, L2, R2, size, cv::CALIB_USE_INTRINSIC_GUESS | flags, vs.dir);
    p.L.K = L2.K, p.L.D = L2.D, p.R.K = R2.K, p.R.D = R2.D;
    p.S = S2;
  }
  for (size_t j = 0; j < idx.size(); ++j) {
    views[idx[j]].left_rms_px = p.S.err_a[j];
    views[idx[j]].right_rms_px = p.S.err_b[j];
  }
  return p;
}

IrPair solve_ir_pair(const ViewSet& vs, Selection& sel, const CalibrateOptions& opt, CalibrationResult& res) {
  std::vector<size_t>& ir_views = sel.ir_views;
  IrPair p = solve_ir_views(vs, ir_views, opt, res.views);
  if (opt.max_view_rms > 0 || opt.outlier_factor > 0) {
    std::vector<double> err;
    for (size_t j = 0; j < ir_views.size(); ++j) err.push_back(std::max(p.S.err_a[j], p.S.err_b[j]));
    double limit = 0;
    const auto drop = outliers(err, opt, limit);
    if (!drop.empty()) {
      std::vector<size_t> keep;
      std::set<size_t> dropped(drop.begin(), drop.end());
      for (size_t j = 0; j < ir_views.size(); ++j) {
        if (!dropped.count(j)) {
          keep.push_back(ir_views[j]);
          continue;
        }
        ViewReport& v = res.views[ir_views[j]];
        add_note(v.note, "outlier: " + io::format_fixed(err[j], 3) + " px > " + io::format_fixed(limit, 3) + " px");
        sel.ir_reasons.push_back({"outlier (view RMS > " + io::format_fixed(limit, 3) + " px):", v.left_file});
      }
      log::info("dropping " + std::to_string(drop.size()) + " outlier view(s) above " + io::format_fixed(limit, 3) +
                " px and solving again");
      if (keep.size() < size_t(opt.min_views)) throw too_few(vs.dir, keep.size(), "usable views", sel.ir_reasons, opt);
      ir_views = keep;
      p = solve_ir_views(vs, ir_views, opt, res.views);
    }
  }
  for (size_t i : ir_views) res.views[i].used = true;
  res.used_views = int(ir_views.size());
  res.left_rms_px = p.L.rms;
  res.right_rms_px = p.R.rms;
  res.stereo_rms_px = p.S.rms;
  res.stereo_fixed_rms_px = p.stereo_fixed;
  deploy::StereoCalib& cal = res.calib;
  cal.image_width = vs.cams[0].size.width;
  cal.image_height = vs.cams[0].size.height;
  cal.K1 = cv::Matx33d(p.L.K);
  cal.D1 = p.L.D.clone();
  cal.K2 = cv::Matx33d(p.R.K);
  cal.D2 = p.R.D.clone();
  cal.R = p.S.R;
  cal.T = p.S.T;
  return p;
}

// ---- stage 6: the RGB camera: its intrinsics, then rgb-from-left with both intrinsics fixed
// (or, without rgb/, a copy of the left camera)

struct RgbSolve {
  Intrinsics C;
  Extrinsics S3;
};

RgbSolve solve_rgb_views(const ViewSet& vs, const Intrinsics& L, const std::vector<size_t>& intr,
                         const std::vector<size_t>& pair, const CalibrateOptions& opt, std::vector<ViewReport>& views) {
  const std::string rgb_dir = vs.dir + "/rgb";
  RgbSolve r;
  r.C = calibrate_one(objects(opt, intr.size()), gather(vs, intr, 2), vs.cams[2].size, calib_flags(opt), rgb_dir);
  Intrinsics Lf = L;
  r.S3 = stereo_one(objects(opt, pair.size()), gather(vs, pair, 0), gather(vs, pair, 2), Lf, r.C, vs.cams[0].size,
                    cv::CALIB_FIX_INTRINSIC, rgb_dir);
  for (size_t j = 0; j < pair.size(); ++j) views[pair[j]].rgb_rms_px = r.S3.err_b[j];
  return r;
}

void solve_rgb(const ViewSet& vs, const Intrinsics& L, Selection& sel, const CalibrateOptions& opt,
               CalibrationResult& res) {
  deploy::StereoCalib& cal = res.calib;
  if (!vs.use_rgb) {
    cal.rgb_width = cal.image_width;
    cal.rgb_height = cal.image_height;
    cal.K3 = cal.K1;
    cal.D3 = cal.D1.clone();
    cal.R3 = cv::Matx33d::eye();
    cal.T3 = cv::Vec3d(0, 0, 0);
    return;
  }
  const std::string rgb_dir = vs.dir + "/rgb";
  std::vector<size_t>& intr = sel.rgb_intr_views;
  std::vector<size_t>& pair = sel.rgb_pair_views;
  if (pair.size() < size_t(opt.min_views))
    throw too_few(rgb_dir, pair.size(), "views with the board in both the left and the rgb image", sel.rgb_reasons, opt);
  RgbSolve r = solve_rgb_views(vs, L, intr, pair, opt, res.views);
  if (opt.max_view_rms > 0 || opt.outlier_factor > 0) {
    std::vector<double> err;
    for (size_t j = 0; j < pair.size(); ++j) err.push_back(std::max(r.S3.err_a[j], r.S3.err_b[j]));
    double limit = 0;
    const auto drop = outliers(err, opt, limit);
    if (!drop.empty()) {
      std::set<size_t> dropped_views;
      for (size_t j : drop) {
        dropped_views.insert(pair[j]);
        ViewReport& v = res.views[pair[j]];
        add_note(v.note, "rgb outlier: " + io::format_fixed(err[j], 3) + " px > " + io::format_fixed(limit, 3) + " px");
        sel.rgb_reasons.push_back({"outlier (view RMS > " + io::format_fixed(limit, 3) + " px):", v.rgb_file});
      }
      auto without = [&](const std::vector<size_t>& v) {
        std::vector<size_t> o;
        for (size_t i : v)
          if (!dropped_views.count(i)) o.push_back(i);
        return o;
      };
      intr = without(intr);
      pair = without(pair);
      log::info("dropping " + std::to_string(drop.size()) + " rgb outlier view(s) above " + io::format_fixed(limit, 3) +
                " px and solving again");
      if (pair.size() < size_t(opt.min_views))
        throw too_few(rgb_dir, pair.size(), "views with the board in both the left and the rgb image", sel.rgb_reasons,
                      opt);
      r = solve_rgb_views(vs, L, intr, pair, opt, res.views);
    }
  }
  for (size_t i : pair) res.views[i].used_rgb = true;
  res.used_rgb_views = int(pair.size());
  res.rgb_rms_px = r.C.rms;
  res.rgb_stereo_rms_px = r.S3.rms;
  cal.rgb_width = vs.cams[2].size.width;
  cal.rgb_height = vs.cams[2].size.height;
  cal.K3 = cv::Matx33d(r.C.K);
  cal.D3 = r.C.D.clone();
  cal.R3 = r.S3.R;
  cal.T3 = r.S3.T;
}

}  // namespace

CalibrationResult calibrate_dir(const std::string& dir, const CalibrateOptions& opt) {
  CalibrationResult res;
  ViewSet vs = list_views(dir, opt, res.views);
  load_images(vs, res.unreadable);
  detect_boards(vs, res.views.size(), opt);
  Selection sel = select_views(vs, res.views);
  if (sel.ir_views.size() < size_t(opt.min_views))
    throw too_few(vs.dir, sel.ir_views.size(), "usable views", sel.ir_reasons, opt);
  const IrPair ir = solve_ir_pair(vs, sel, opt, res);
  solve_rgb(vs, ir.L, sel, opt, res);
  return res;
}

nlohmann::json CalibrationResult::summary() const {
  nlohmann::json j;
  j["views"] = views.size();
  j["used_views"] = used_views;
  j["used_rgb_views"] = used_rgb_views;
  j["left_rms_px"] = left_rms_px;
  j["right_rms_px"] = right_rms_px;
  j["stereo_rms_px"] = stereo_rms_px;
  j["stereo_fixed_intrinsics_rms_px"] = stereo_fixed_rms_px;
  j["rgb_rms_px"] = rgb_rms_px;
  j["rgb_stereo_rms_px"] = rgb_stereo_rms_px;
  j["baseline_mm"] = cv::norm(calib.T);
  j["unreadable"] = unreadable;
  nlohmann::json rejected = nlohmann::json::array();
  for (const auto& v : views)
    if (!v.note.empty()) rejected.push_back({{"view", v.key}, {"used", v.used}, {"note", v.note}});
  j["notes"] = rejected;
  return j;
}

}  // namespace pipescan::calib
