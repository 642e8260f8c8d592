// calibrate: chessboard sets -> stereo calibration (see calib/calibrate.hpp, docs/calibration.md).
#include "pipescan/calib/calibrate.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"

namespace fs = std::filesystem;

namespace pipescan::calib {

void CalibrateOptions::register_options(cli::OptionSet& set) {
  set.add("board-cols", board_cols, "corners", "inner corners along a row of the chessboard (squares - 1)", 3, 100);
  set.add("board-rows", board_rows, "corners", "inner corners along a column of the chessboard (squares - 1)", 3, 100);
  set.add("square-mm", square_mm, "mm", "side of one chessboard square (sets the unit of T and T3)", 0.01, 10000.0);
  set.flag("flags-rational", rational, "rational distortion model: k4 k5 k6 as well (8 coefficients)");
  set.flag("fix-k3", fix_k3, "keep k3 at 0 (narrow lenses)");
  set.flag("zero-tangent", zero_tangent, "keep p1 p2 at 0");
  set.flag("fix-aspect", fix_aspect, "keep fx/fy at its initial estimate");
  set.flag("refine-stereo", refine_stereo,
           "after the fixed-intrinsics stereo solve, refine intrinsics and extrinsics of the IR pair jointly");
  set.flag("no-rgb", no_rgb, "no rgb/ folder: K3 D3 copy the left camera, R3 = I, T3 = 0, rgb size = IR size");
  set.flag("sb-detector", sb_detector,
           "corners by findChessboardCornersSB first (slower), findChessboardCorners + cornerSubPix when it fails");
  set.add("min-views", min_views, "views", "fewer usable views than this is an error", 3, 10000);
  set.add("max-view-rms", max_view_rms, "px", "drop views whose reprojection RMS exceeds this and re-solve (0: off)",
          0.0, 1000.0);
  set.add("outlier-factor", outlier_factor, "",
          "drop views whose RMS exceeds this many times the median view RMS and re-solve (0: off)", 0.0, 1000.0);
  set.add("threads", threads, "", "board detection workers (0: one per core); results do not depend on it", 0, 64);
}

std::vector<cv::Point3f> board_object_points(int cols, int rows, double square_mm) {
  std::vector<cv::Point3f> p;
  p.reserve(size_t(cols) * size_t(rows));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) p.emplace_back(float(c * square_mm), float(r * square_mm), 0.f);
  return p;
}

std::string views_csv_path(const std::string& out) {
  fs::path p(out);
  return (p.parent_path() / (p.stem().string() + ".views.csv")).string();
}

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string fixed(double v, int d) { return io::format_fixed(v, d); }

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

struct Detection {
  bool readable = false, found = false;
  std::vector<cv::Point2f> corners;
};

// One camera's images: decoded (grey), size-checked against the first readable one.
struct CameraSet {
  std::string name, folder;             // "left", <dir>/left
  std::vector<std::string> files;       // per view ("" when the camera has no image of it)
  std::vector<cv::Mat> images;
  std::vector<Detection> det;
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
      img = cv::imread(path, cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception&) {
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

bool detect_sb(const cv::Mat& img, cv::Size pattern, std::vector<cv::Point2f>& corners) {
  corners.clear();
  if (cv::findChessboardCornersSB(img, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY))
    return true;
  corners.clear();
  return false;
}

bool detect_classic(const cv::Mat& img, cv::Size pattern, std::vector<cv::Point2f>& corners) {
  // Full scale, then half scale (large images with small or strongly distorted boards),
  // as OpenCV's stereo_calib sample does; corners are refined at full scale either way.
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  bool found = false;
  const bool large = img.cols >= 1000;  // large images: half scale first (faster, fewer noise quads)
  for (int pass = 0; pass < 2 && !found; ++pass) {
    const int scale = large ? 2 - pass : 1 + pass;
    corners.clear();
    if (scale == 1) {
      found = cv::findChessboardCorners(img, pattern, corners, flags);
    } else if (img.cols >= 640) {
      cv::Mat half;
      cv::resize(img, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      found = cv::findChessboardCorners(half, pattern, corners, flags);
      for (auto& p : corners) p = (p + cv::Point2f(0.5f, 0.5f)) * 2.f - cv::Point2f(0.5f, 0.5f);
    }
  }
  if (!found) {
    corners.clear();
    return false;
  }
  // Sub-pixel window: under half the smallest corner spacing, at most 11 px.
  double spacing = 1e9;
  for (int r = 0; r < pattern.height; ++r)
    for (int c = 0; c + 1 < pattern.width; ++c) {
      const auto& a = corners[size_t(r * pattern.width + c)];
      const auto& b = corners[size_t(r * pattern.width + c + 1)];
      spacing = std::min(spacing, double(cv::norm(a - b)));
    }
  const int win = std::clamp(int(spacing * 0.4), 2, 11);
  cv::cornerSubPix(img, corners, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001));
  return true;
}

// findChessboardCorners + cornerSubPix (fast), or with --sb-detector findChessboardCornersSB
// first (slow on large images: up to minutes per image where it fails) and the classic one after.
Detection detect(const cv::Mat& img, cv::Size pattern, bool sb_first) {
  Detection d;
  d.readable = true;
  d.found = sb_first ? (detect_sb(img, pattern, d.corners) || detect_classic(img, pattern, d.corners))
                     : detect_classic(img, pattern, d.corners);
  return d;
}

// The corner order of a rectangular board is fixed up to a 180 degree turn; make every
// camera's order agree with the left camera's (similarly oriented cameras).
void align_order(const std::vector<cv::Point2f>& ref, std::vector<cv::Point2f>& pts) {
  if (ref.empty() || pts.empty()) return;
  const cv::Point2f a = ref.back() - ref.front(), b = pts.back() - pts.front();
  if (a.dot(b) < 0) std::reverse(pts.begin(), pts.end());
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

}  // namespace

CalibrationResult calibrate_dir(const std::string& dir_in, const CalibrateOptions& opt) {
  std::string dir = dir_in;
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  {
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw DataError(dir, "no such folder: expected a checkerboard folder with left/ and right/ (and rgb/) images");
  }
  require_folder(dir + "/left", "the left IR camera's chessboard images");
  require_folder(dir + "/right", "the right IR camera's chessboard images");
  const bool use_rgb = !opt.no_rgb;
  if (use_rgb)
    require_folder(dir + "/rgb",
                   "the RGB camera's chessboard images (--no-rgb calibrates without them and copies the left camera "
                   "into K3 D3, with R3 = I and T3 = 0)");

  const auto left_files = list_images(dir + "/left", "left");
  const auto right_files = list_images(dir + "/right", "right");
  std::map<std::string, std::string> rgb_files;
  if (use_rgb) rgb_files = list_images(dir + "/rgb", "rgb");

  std::set<std::string> keys;
  for (const auto& kv : left_files) keys.insert(kv.first);
  for (const auto& kv : right_files) keys.insert(kv.first);
  for (const auto& kv : rgb_files) keys.insert(kv.first);

  CalibrationResult res;
  std::vector<CameraSet> cams(use_rgb ? 3 : 2);
  const char* names[] = {"left", "right", "rgb"};
  const std::map<std::string, std::string>* files[] = {&left_files, &right_files, &rgb_files};
  for (size_t c = 0; c < cams.size(); ++c) {
    cams[c].name = names[c];
    cams[c].folder = dir + "/" + names[c];
  }
  for (const auto& k : keys) {
    ViewReport v;
    v.key = k;
    std::string* slot[] = {&v.left_file, &v.right_file, &v.rgb_file};
    for (size_t c = 0; c < cams.size(); ++c) {
      auto it = files[c]->find(k);
      *slot[c] = it == files[c]->end() ? "" : it->second;
      cams[c].files.push_back(*slot[c]);
    }
    res.views.push_back(v);
  }
  for (auto& cam : cams) load_camera(cam, res.unreadable);
  if (cams[1].size != cams[0].size)
    throw DataError(dir + "/right", "images are " + std::to_string(cams[1].size.width) + "x" +
                                        std::to_string(cams[1].size.height) + ", expected the left camera's " +
                                        std::to_string(cams[0].size.width) + "x" +
                                        std::to_string(cams[0].size.height) + " (one IR image size)");

  // ---- board detection, every image in parallel (each result in its own slot)
  const cv::Size pattern(opt.board_cols, opt.board_rows);
  std::vector<std::pair<size_t, size_t>> jobs;
  for (size_t c = 0; c < cams.size(); ++c)
    for (size_t i = 0; i < res.views.size(); ++i)
      if (cams[c].det[i].readable) jobs.emplace_back(c, i);
  {
    log::Progress progress("detect", jobs.size(), "images");
    std::atomic<size_t> next{0};
    auto worker = [&] {
      for (size_t j = next++; j < jobs.size(); j = next++) {
        auto [c, i] = jobs[j];
        const auto t0 = std::chrono::steady_clock::now();
        cams[c].det[i] = detect(cams[c].images[i], pattern, opt.sb_detector);
        log::debug(cams[c].files[i] + (cams[c].det[i].found ? ": board found in " : ": board not found, ") +
                   fixed(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2) + " s");
        if (!cams[c].det[i].found) progress.skip("board not found");
        else progress.tick();
      }
    };
    const int want = opt.threads > 0 ? opt.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    std::vector<std::thread> pool;
    for (int t = 1; t < std::min<int>(want, int(jobs.size())); ++t) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();
    progress.finish();
  }
  for (auto& cam : cams) cam.images.clear();

  // ---- per-view status
  std::vector<std::pair<std::string, std::string>> ir_reasons, rgb_reasons;
  std::vector<size_t> ir_views, rgb_intr_views, rgb_pair_views;
  for (size_t i = 0; i < res.views.size(); ++i) {
    ViewReport& v = res.views[i];
    bool ok = true;
    for (size_t c = 0; c < 2; ++c) {
      const std::string& f = cams[c].files[i];
      const Detection& d = cams[c].det[i];
      if (f.empty()) {
        const std::string other = c == 0 ? v.right_file : v.left_file;
        ir_reasons.push_back({std::string("no ") + names[c] + " image for", other});
        add_note(v.note, std::string("no ") + names[c] + " image");
        ok = false;
      } else if (!d.readable) {
        ir_reasons.push_back({"unreadable", f});
        add_note(v.note, "unreadable " + f);
        ok = false;
      } else if (!d.found) {
        ir_reasons.push_back({"board not found in", f});
        add_note(v.note, "board not found in " + f);
        ok = false;
      }
    }
    v.found_left = cams[0].det[i].found;
    v.found_right = cams[1].det[i].found;
    if (ok) {
      align_order(cams[0].det[i].corners, cams[1].det[i].corners);
      ir_views.push_back(i);
    }
    if (use_rgb) {
      const std::string& f = cams[2].files[i];
      const Detection& d = cams[2].det[i];
      v.found_rgb = d.found;
      if (f.empty()) {
        rgb_reasons.push_back({"no rgb image for", v.left_file.empty() ? v.right_file : v.left_file});
        add_note(v.note, "no rgb image");
      } else if (!d.readable) {
        rgb_reasons.push_back({"unreadable", f});
        add_note(v.note, "unreadable " + f);
      } else if (!d.found) {
        rgb_reasons.push_back({"board not found in", f});
        add_note(v.note, "board not found in " + f);
      } else {
        rgb_intr_views.push_back(i);
        if (v.found_left) {
          align_order(cams[0].det[i].corners, cams[2].det[i].corners);
          rgb_pair_views.push_back(i);
        } else if (!v.left_file.empty()) {
          rgb_reasons.push_back({"board not found in", v.left_file});
        }
      }
    }
  }

  const auto too_few = [&](const std::string& where, size_t n, const std::string& what,
                           const std::vector<std::pair<std::string, std::string>>& reasons) {
    std::string msg = "only " + std::to_string(n) + " " + what + " (need " + std::to_string(opt.min_views) + ")";
    if (!reasons.empty()) msg += ": " + reasons_text(reasons);
    return DataError(where, msg);
  };
  if (ir_views.size() < size_t(opt.min_views)) throw too_few(dir, ir_views.size(), "usable views", ir_reasons);

  const int flags = calib_flags(opt);
  const auto object = board_object_points(opt.board_cols, opt.board_rows, opt.square_mm);
  auto gather = [&](const std::vector<size_t>& idx, size_t c) {
    Points2 p;
    for (size_t i : idx) p.push_back(cams[c].det[i].corners);
    return p;
  };
  auto objects = [&](size_t n) { return Points3(n, object); };

  // ---- the IR pair: intrinsics per camera, stereo with intrinsics fixed, optional joint refinement
  Intrinsics L, Rt;
  Extrinsics S;
  double stereo_fixed = 0;
  auto solve_ir = [&](const std::vector<size_t>& idx) {
    const auto obj = objects(idx.size());
    const auto pl = gather(idx, 0), pr = gather(idx, 1);
    L = calibrate_one(obj, pl, cams[0].size, flags, dir + "/left");
    Rt = calibrate_one(obj, pr, cams[1].size, flags, dir + "/right");
    S = stereo_one(obj, pl, pr, L, Rt, cams[0].size, cv::CALIB_FIX_INTRINSIC, dir);
    stereo_fixed = S.rms;
    if (opt.refine_stereo) {
      Intrinsics L2 = L, R2 = Rt;
      Extrinsics S2 = stereo_one(obj, pl, pr, L2, R2, cams[0].size, cv::CALIB_USE_INTRINSIC_GUESS | flags, dir);
      L.K = L2.K, L.D = L2.D, Rt.K = R2.K, Rt.D = R2.D;
      S = S2;
    }
    for (size_t j = 0; j < idx.size(); ++j) {
      res.views[idx[j]].left_rms_px = S.err_a[j];
      res.views[idx[j]].right_rms_px = S.err_b[j];
    }
  };
  solve_ir(ir_views);
  if (opt.max_view_rms > 0 || opt.outlier_factor > 0) {
    std::vector<double> err;
    for (size_t j = 0; j < ir_views.size(); ++j) err.push_back(std::max(S.err_a[j], S.err_b[j]));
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
        add_note(v.note, "outlier: " + fixed(err[j], 3) + " px > " + fixed(limit, 3) + " px");
        ir_reasons.push_back({"outlier (view RMS > " + fixed(limit, 3) + " px):", v.left_file});
      }
      log::info("dropping " + std::to_string(drop.size()) + " outlier view(s) above " + fixed(limit, 3) +
                " px and solving again");
      if (keep.size() < size_t(opt.min_views)) throw too_few(dir, keep.size(), "usable views", ir_reasons);
      ir_views = keep;
      solve_ir(ir_views);
    }
  }
  for (size_t i : ir_views) res.views[i].used = true;
  res.used_views = int(ir_views.size());
  res.left_rms_px = L.rms;
  res.right_rms_px = Rt.rms;
  res.stereo_rms_px = S.rms;
  res.stereo_fixed_rms_px = stereo_fixed;

  deploy::StereoCalib& cal = res.calib;
  cal.image_width = cams[0].size.width;
  cal.image_height = cams[0].size.height;
  cal.K1 = cv::Matx33d(L.K);
  cal.D1 = L.D.clone();
  cal.K2 = cv::Matx33d(Rt.K);
  cal.D2 = Rt.D.clone();
  cal.R = S.R;
  cal.T = S.T;

  // ---- the RGB camera: its intrinsics, then rgb-from-left with both intrinsics fixed
  if (!use_rgb) {
    cal.rgb_width = cal.image_width;
    cal.rgb_height = cal.image_height;
    cal.K3 = cal.K1;
    cal.D3 = cal.D1.clone();
    cal.R3 = cv::Matx33d::eye();
    cal.T3 = cv::Vec3d(0, 0, 0);
  } else {
    const std::string rgb_dir = dir + "/rgb";
    if (rgb_pair_views.size() < size_t(opt.min_views))
      throw too_few(rgb_dir, rgb_pair_views.size(), "views with the board in both the left and the rgb image",
                    rgb_reasons);
    Intrinsics C;
    Extrinsics S3;
    auto solve_rgb = [&](const std::vector<size_t>& intr, const std::vector<size_t>& pair) {
      C = calibrate_one(objects(intr.size()), gather(intr, 2), cams[2].size, flags, rgb_dir);
      Intrinsics Lf = L;
      S3 = stereo_one(objects(pair.size()), gather(pair, 0), gather(pair, 2), Lf, C, cams[0].size,
                      cv::CALIB_FIX_INTRINSIC, rgb_dir);
      for (size_t j = 0; j < pair.size(); ++j) res.views[pair[j]].rgb_rms_px = S3.err_b[j];
    };
    solve_rgb(rgb_intr_views, rgb_pair_views);
    if (opt.max_view_rms > 0 || opt.outlier_factor > 0) {
      std::vector<double> err;
      for (size_t j = 0; j < rgb_pair_views.size(); ++j) err.push_back(std::max(S3.err_a[j], S3.err_b[j]));
      double limit = 0;
      const auto drop = outliers(err, opt, limit);
      if (!drop.empty()) {
        std::set<size_t> dropped_views;
        for (size_t j : drop) {
          dropped_views.insert(rgb_pair_views[j]);
          ViewReport& v = res.views[rgb_pair_views[j]];
          add_note(v.note, "rgb outlier: " + fixed(err[j], 3) + " px > " + fixed(limit, 3) + " px");
          rgb_reasons.push_back({"outlier (view RMS > " + fixed(limit, 3) + " px):", v.rgb_file});
        }
        auto without = [&](const std::vector<size_t>& v) {
          std::vector<size_t> o;
          for (size_t i : v)
            if (!dropped_views.count(i)) o.push_back(i);
          return o;
        };
        rgb_intr_views = without(rgb_intr_views);
        rgb_pair_views = without(rgb_pair_views);
        log::info("dropping " + std::to_string(drop.size()) + " rgb outlier view(s) above " + fixed(limit, 3) +
                  " px and solving again");
        if (rgb_pair_views.size() < size_t(opt.min_views))
          throw too_few(rgb_dir, rgb_pair_views.size(), "views with the board in both the left and the rgb image",
                        rgb_reasons);
        solve_rgb(rgb_intr_views, rgb_pair_views);
      }
    }
    for (size_t i : rgb_pair_views) res.views[i].used_rgb = true;
    res.used_rgb_views = int(rgb_pair_views.size());
    res.rgb_rms_px = C.rms;
    res.rgb_stereo_rms_px = S3.rms;
    cal.rgb_width = cams[2].size.width;
    cal.rgb_height = cams[2].size.height;
    cal.K3 = cv::Matx33d(C.K);
    cal.D3 = C.D.clone();
    cal.R3 = S3.R;
    cal.T3 = S3.T;
  }
  return res;
}

void write_views_csv(const std::string& path, const CalibrationResult& r) {
  io::CsvWriter w(path, {"view", "left_rms_px", "right_rms_px", "rgb_rms_px", "used", "note"});
  auto cell = [](double v) { return v < 0 ? std::string() : fixed(v, 4); };
  for (const auto& v : r.views) {
    std::string note = v.note;
    for (auto& ch : note)
      if (ch == ',' || ch == '"' || ch == '\n') ch = ' ';
    w.row({v.key, cell(v.left_rms_px), cell(v.right_rms_px), cell(v.rgb_rms_px), v.used ? "1" : "0", note});
  }
  w.commit();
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

std::vector<std::string> summary_lines(const CalibrationResult& r) {
  std::vector<std::string> out;
  size_t rejected = 0;
  for (const auto& v : r.views) rejected += !v.used;
  out.push_back(std::to_string(r.views.size()) + " views: " + std::to_string(r.used_views) + " used, " +
                std::to_string(rejected) + " rejected" +
                (r.unreadable.empty() ? "" : ", " + std::to_string(r.unreadable.size()) + " unreadable image(s)"));
  const auto& c = r.calib;
  auto cam = [&](const char* name, const cv::Matx33d& K, double rms) {
    return std::string(name) + " RMS " + fixed(rms, 3) + " px: fx " + fixed(K(0, 0), 2) + " fy " + fixed(K(1, 1), 2) +
           " cx " + fixed(K(0, 2), 2) + " cy " + fixed(K(1, 2), 2);
  };
  out.push_back(cam("left ", c.K1, r.left_rms_px));
  out.push_back(cam("right", c.K2, r.right_rms_px));
  out.push_back("stereo RMS " + fixed(r.stereo_rms_px, 3) + " px (intrinsics fixed: " +
                fixed(r.stereo_fixed_rms_px, 3) + " px), T = (" + fixed(c.T[0], 2) + ", " + fixed(c.T[1], 2) + ", " +
                fixed(c.T[2], 2) + ") mm, baseline " + fixed(cv::norm(c.T), 2) + " mm");
  if (r.used_rgb_views > 0) {
    out.push_back(cam("rgb  ", c.K3, r.rgb_rms_px));
    out.push_back("rgb-from-left RMS " + fixed(r.rgb_stereo_rms_px, 3) + " px over " +
                  std::to_string(r.used_rgb_views) + " views, T3 = (" + fixed(c.T3[0], 2) + ", " + fixed(c.T3[1], 2) +
                  ", " + fixed(c.T3[2], 2) + ") mm");
  } else {
    out.push_back("no rgb images: K3 D3 copy the left camera, R3 = I, T3 = 0");
  }
  double worst = -1;
  std::string worst_key;
  for (const auto& v : r.views)
    if (v.used && std::max(v.left_rms_px, v.right_rms_px) > worst) {
      worst = std::max(v.left_rms_px, v.right_rms_px);
      worst_key = v.key;
    }
  if (worst >= 0) out.push_back("worst used view: " + worst_key + " at " + fixed(worst, 3) + " px");
  for (const auto& v : r.views)
    if (!v.note.empty()) out.push_back("view " + v.key + (v.used ? "" : " (rejected)") + ": " + v.note);
  return out;
}

}  // namespace pipescan::calib
