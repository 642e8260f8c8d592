// deployment.yml and calib/stereo.yml: OpenCV FileStorage YAML, validated key by key so
// that a hand-edited file fails with the key and the reason, not later as a wrong result.
#include <opencv2/core.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <cstdlib>
#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/io/yaml_map.hpp"
#include "pipescan/io/yaml_text.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/io/atomic_file.hpp"

namespace fs = std::filesystem;

namespace pipescan::deploy {

namespace {

// ---------- formatting for messages ----------

std::string num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  // Shortest of 15 or 17 digits that reads back as the same value, so the user sees what is in the file.
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string shape(const cv::Mat& m) { return std::to_string(m.rows) + "x" + std::to_string(m.cols); }

// ---------- reading a FileStorage document ----------

using Doc = io::YamlMap;

// "(4): Incorrect indentation" (OpenCV's parser puts position and reason in func) -> "line 4: ...".
// Reads and parses `path`. The bytes are read here first so that a missing, unreadable or
// empty file gets an errno message instead of OpenCV's internal assertion text; the
// %YAML check refuses JSON/XML, which FileStorage would otherwise quietly accept.
template <class F>
auto with_document(const std::string& path, F&& body) {
  const std::string text = io::read_yaml_text(path);

  const std::string bad = "not a valid OpenCV YAML file: ";
  cv::FileStorage storage = io::open_yaml_text(path, text, bad);

  cv::FileNode root = storage.root();
  if (!root.empty() && !root.isNone() && !root.isMap())
    throw DataError(path, bad + "expected keys at the top level, got " + io::yaml_node_kind(root));
  try {
    return body(Doc::open(path, root));
  } catch (const cv::Exception& e) {
    throw DataError(path, bad + io::yaml_parse_reason(e));
  }
}

// ---------- writing ----------

// OpenCV's writer leaves "simple" strings unquoted, and an unquoted string followed by an
// end-of-line comment would read back with the comment in it; a value that already starts
// and ends with '"' is emitted verbatim, so quote and escape here (as OpenCV's reader unescapes).
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': q += "\\\""; break;
      case '\\': q += "\\\\"; break;
      case '\n': q += "\\n"; break;
      case '\r': q += "\\r"; break;
      case '\t': q += "\\t"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char hex[8];
          std::snprintf(hex, sizeof hex, "\\x%02x", c);
          q += hex;
        } else {
          q += static_cast<char>(c);
        }
    }
  }
  return q + "\"";
}

void write_yaml(const std::string& path, const std::function<void(cv::FileStorage&)>& body) {
  io::write_atomically(path, [&](const std::string& tmp) {
    try {
      cv::FileStorage storage(tmp, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
      if (!storage.isOpened()) throw DataError(path, "cannot open for writing");
      body(storage);
      storage.release();
    } catch (const cv::Exception& e) {
      throw DataError(path, "cannot write: " + e.err);
    }
  });
}

// ---------- shared validation (reader and writer) ----------
// Each returns an empty string when the value is fine, else the reason (without the key).

const char* const kStages[] = {"pre", "post", "survey", "lab"};

std::string check_stage(const std::string& s) {
  for (const char* st : kStages)
    if (s == st) return "";
  return "expected one of pre, post, survey, lab, got \"" + s + "\"";
}

std::string check_date(const std::string& s) {
  const std::string bad = "expected a date YYYY-MM-DD, got \"" + s + "\"";
  if (s.size() != 10 || s[4] != '-' || s[7] != '-') return bad;
  for (size_t i : {0, 1, 2, 3, 5, 6, 8, 9})
    if (s[i] < '0' || s[i] > '9') return bad;
  const int y = std::stoi(s.substr(0, 4)), m = std::stoi(s.substr(5, 2)), d = std::stoi(s.substr(8, 2));
  static const int days[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (m < 1 || m > 12) return bad + " (no month " + std::to_string(m) + ")";
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  const int last = days[m - 1] + (m == 2 && leap ? 1 : 0);
  if (d < 1 || d > last) return bad + " (no day " + std::to_string(d) + " in month " + std::to_string(m) + ")";
  return "";
}

std::string check_diameter(double v) {
  if (!std::isfinite(v) || v <= 0 || v > 5000) return "expected a diameter in (0, 5000] mm, got " + num(v);
  return "";
}

std::string check_direction(int v) {
  if (v != 1 && v != -1) return "expected +1 or -1, got " + std::to_string(v);
  return "";
}

std::string check_meta(const DeploymentMeta& m, std::string& key) {
  std::string why;
  if (m.pipe_id.empty()) { key = "pipe_id"; return "must not be empty"; }
  if (!(why = check_stage(m.stage)).empty()) { key = "stage"; return why; }
  if (!(why = check_date(m.date)).empty()) { key = "date"; return why; }
  if (!(why = check_diameter(m.nominal_diameter_mm)).empty()) { key = "nominal_diameter_mm"; return why; }
  if (!std::isfinite(m.start_chainage_m)) { key = "start_chainage_m"; return "expected a finite number, got " + num(m.start_chainage_m); }
  if (!(why = check_direction(m.direction)).empty()) { key = "direction"; return why; }
  return "";
}

std::string check_finite(const cv::Mat& m) {
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) {
      double v = m.at<double>(r, c);
      if (!std::isfinite(v))
        return "element (" + std::to_string(r) + "," + std::to_string(c) + ") is not finite (" + num(v) + ")";
    }
  return "";
}

std::string check_camera_matrix(const cv::Mat& K) {
  if (K.rows != 3 || K.cols != 3) return "expected a 3x3 matrix, got " + shape(K);
  std::string why = check_finite(K);
  if (!why.empty()) return why;
  const double fx = K.at<double>(0, 0), fy = K.at<double>(1, 1);
  if (!(fx > 0) || !(fy > 0))
    return "not a camera matrix: fx and fy must be positive, got fx=" + num(fx) + ", fy=" + num(fy);
  if (K.at<double>(1, 0) != 0 || K.at<double>(2, 0) != 0 || K.at<double>(2, 1) != 0 || K.at<double>(2, 2) != 1)
    return "not a camera matrix: the last row must be [0 0 1] and K(1,0) must be 0";
  return "";
}

std::string check_distortion(const cv::Mat& D) {
  const int n = D.rows == 1 ? D.cols : D.cols == 1 ? D.rows : 0;
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
    return "expected 1xN or Nx1 distortion coefficients with N in {4, 5, 8, 12, 14}, got " + shape(D);
  return check_finite(D);
}

std::string check_rotation(const cv::Mat& R) {
  if (R.rows != 3 || R.cols != 3) return "expected a 3x3 matrix, got " + shape(R);
  std::string why = check_finite(R);
  if (!why.empty()) return why;
  const double off = cv::norm(R.t() * R - cv::Mat::eye(3, 3, CV_64F), cv::NORM_INF);
  if (off > 1e-6 || cv::determinant(R) <= 0) return "expected a rotation matrix (orthonormal, det +1)";
  return "";
}

std::string check_vector(const cv::Mat& v, int n, const std::string& expected) {
  if (!((v.rows == n && v.cols == 1) || (v.rows == 1 && v.cols == n)))
    return "expected " + expected + ", got " + shape(v);
  return check_finite(v);
}

// K and R cannot be singular past check_camera_matrix and check_rotation; T = 0 is the one
// singular stereo geometry left (no baseline: the essential matrix is zero and
// cv::stereoRectify returns NaN).
std::string check_baseline(const cv::Mat& T) {
  std::string why = check_vector(T, 3, "a 3x1 or 1x3 matrix");
  if (!why.empty()) return why;
  if (cv::norm(T) == 0) return "the baseline between the IR cameras must not be zero, got T = 0";
  return "";
}

std::string check_plane(const cv::Mat& p) {
  std::string why = check_vector(p, 4, "a 1x4 (or 4x1) matrix");
  if (!why.empty()) return why;
  const double* a = p.ptr<double>();
  if (a[0] == 0 && a[1] == 0 && a[2] == 0) return "the plane normal (a, b, c) must not be zero";
  return "";
}

// laser_cone as 1x7: apex (mm), axis (non-zero), half-angle strictly between 0 and 90 deg.
std::string check_cone_matrix(const cv::Mat& m) {
  std::string why = check_vector(m, 7, "a 1x7 (or 7x1) matrix: apex x y z (mm), axis x y z, half-angle (deg)");
  if (!why.empty()) return why;
  const double* a = m.ptr<double>();
  if (a[3] == 0 && a[4] == 0 && a[5] == 0) return "the cone axis (elements 4..6) must not be zero";
  if (!(a[6] > 0 && a[6] < 90))
    return "the half-angle (element 7) must lie strictly between 0 and 90 deg (90 is a plane: laser_plane), got " + num(a[6]);
  return "";
}

cv::Mat cone_matrix(const LaserCone& c) {
  return (cv::Mat_<double>(1, 7) << c.apex_mm[0], c.apex_mm[1], c.apex_mm[2], c.axis[0], c.axis[1], c.axis[2],
          c.half_angle_deg);
}

// The sizes within the PNG decoder's limits: a stereo.yml with image_width: 1000000000 would have
// undistort build remap tables of gigabytes before the first frame is refused.
std::string check_sizes(const StereoCalib& c, std::string& key) {
  std::string why = image_size_problem(c.image_width, c.image_height);
  if (!why.empty()) {
    key = "image_width";
    return why;
  }
  why = image_size_problem(c.rgb_width, c.rgb_height);
  if (!why.empty()) key = "rgb_width";
  return why;
}

// One check per key; the writer runs the same ones so it cannot produce a file the reader refuses.
std::string check_calib(const StereoCalib& c, std::string& key) {
  auto run = [&](const char* k, const std::string& why) {
    if (!why.empty()) key = k;
    return why;
  };
  std::string why;
  const std::pair<const char*, int> sizes[] = {{"image_width", c.image_width}, {"image_height", c.image_height},
                                               {"rgb_width", c.rgb_width}, {"rgb_height", c.rgb_height}};
  for (const auto& [k, v] : sizes)
    if (v <= 0 && !(why = run(k, "expected a positive integer, got " + std::to_string(v))).empty()) return why;
  if (!(why = check_sizes(c, key)).empty()) return why;
  if (!(why = run("K1", check_camera_matrix(cv::Mat(c.K1)))).empty()) return why;
  if (!(why = run("D1", check_distortion(c.D1))).empty()) return why;
  if (!c.mono) {
    if (!(why = run("K2", check_camera_matrix(cv::Mat(c.K2)))).empty()) return why;
    if (!(why = run("D2", check_distortion(c.D2))).empty()) return why;
    if (!(why = run("R", check_rotation(cv::Mat(c.R)))).empty()) return why;
    if (!(why = run("T", check_baseline(cv::Mat(c.T)))).empty()) return why;
  }
  if (!(why = run("K3", check_camera_matrix(cv::Mat(c.K3)))).empty()) return why;
  if (!(why = run("D3", check_distortion(c.D3))).empty()) return why;
  if (!(why = run("R3", check_rotation(cv::Mat(c.R3)))).empty()) return why;
  if (!(why = run("T3", check_vector(cv::Mat(c.T3), 3, "a 3x1 or 1x3 matrix"))).empty()) return why;
  if (c.laser_plane && !(why = run("laser_plane", check_plane(cv::Mat(*c.laser_plane)))).empty()) return why;
  if (c.laser_cone && !(why = run("laser_cone", check_cone_matrix(cone_matrix(*c.laser_cone)))).empty()) return why;
  return "";
}

// Distortion as the struct documents it: 1xN CV_64F (an empty or unconvertible Mat stays as is
// so that check_distortion reports its shape).
cv::Mat as_row64(const cv::Mat& m) {
  if (m.empty() || m.channels() != 1) return m;
  cv::Mat d;
  m.convertTo(d, CV_64F);
  return d.reshape(1, 1).clone();
}

}  // namespace

// ---------- deployment.yml ----------

DeploymentMeta read_deployment_yml(const std::string& path) {
  return with_document(path, [](const Doc& doc) {
    DeploymentMeta m;
    m.pipe_id = doc.string("pipe_id");
    if (m.pipe_id.empty()) doc.fail("pipe_id", "must not be empty");
    m.stage = doc.string("stage");
    if (auto why = check_stage(m.stage); !why.empty()) doc.fail("stage", why);
    m.date = doc.string("date");
    if (auto why = check_date(m.date); !why.empty()) doc.fail("date", why);
    m.nominal_diameter_mm = doc.number("nominal_diameter_mm");
    if (auto why = check_diameter(m.nominal_diameter_mm); !why.empty()) doc.fail("nominal_diameter_mm", why);
    m.start_chainage_m = doc.number("start_chainage_m");
    m.direction = doc.integer("direction");
    if (auto why = check_direction(m.direction); !why.empty()) doc.fail("direction", why);
    if (doc.has("liner")) m.liner = doc.string("liner");
    // Unknown keys are tolerated: the contract may grow optional keys.
    return m;
  });
}

void write_deployment_yml(const std::string& path, const DeploymentMeta& meta) {
  std::string key;
  if (std::string why = check_meta(meta, key); !why.empty())
    throw DataError(path, "refusing to write: key '" + key + "': " + why);
  write_yaml(path, [&](cv::FileStorage& out) {
    out << "pipe_id" << quoted(meta.pipe_id);
    out << "stage" << quoted(meta.stage);
    out.writeComment("pre | post | survey | lab", true);
    out << "date" << quoted(meta.date);
    out << "nominal_diameter_mm" << meta.nominal_diameter_mm;
    out << "start_chainage_m" << meta.start_chainage_m;
    out.writeComment("chainage where distance_m = 0", true);
    out << "direction" << meta.direction;
    out.writeComment("+1: travelling toward increasing chainage; -1: the other way", true);
    out << "liner" << quoted(meta.liner);
    out.writeComment("free text, may be empty", true);
  });
}

// ---------- calib/stereo.yml ----------

StereoCalib read_stereo_yml(const std::string& path) {
  return with_document(path, [](const Doc& doc) {
    StereoCalib c;
    if (doc.has("mono")) {
      const int m = doc.integer("mono");
      if (m != 0 && m != 1) doc.fail("mono", "expected 0 or 1, got " + std::to_string(m));
      c.mono = m == 1;
    }
    c.image_width = doc.positive_integer("image_width");
    c.image_height = doc.positive_integer("image_height");
    // Mono: the colour camera is optional as a whole (absent: the mono camera's own colour).
    const bool own_colour = c.mono && !doc.has("K3");
    if (own_colour) {
      for (const char* k : {"rgb_width", "rgb_height", "D3", "R3", "T3"})
        if (doc.has(k)) doc.fail(k, "mono: 1 without K3 takes no other colour camera key (give K3 D3 R3 T3 rgb_width rgb_height together)");
      c.rgb_width = c.image_width;
      c.rgb_height = c.image_height;
    } else {
      c.rgb_width = doc.positive_integer("rgb_width");
      c.rgb_height = doc.positive_integer("rgb_height");
    }
    std::string size_key;
    if (auto why = check_sizes(c, size_key); !why.empty()) doc.fail(size_key, why);

    auto camera = [&](const char* key) {
      cv::Mat K = doc.matrix(key, "a 3x3 matrix");
      if (auto why = check_camera_matrix(K); !why.empty()) doc.fail(key, why);
      return cv::Matx33d(K);
    };
    auto distortion = [&](const char* key) {
      cv::Mat D = doc.matrix(key, "1xN or Nx1 distortion coefficients");
      if (auto why = check_distortion(D); !why.empty()) doc.fail(key, why);
      return as_row64(D);
    };
    auto rotation = [&](const char* key) {
      cv::Mat R = doc.matrix(key, "a 3x3 matrix");
      if (auto why = check_rotation(R); !why.empty()) doc.fail(key, why);
      return cv::Matx33d(R);
    };
    auto translation = [&](const char* key) {
      cv::Mat T = doc.matrix(key, "a 3x1 or 1x3 matrix");
      if (auto why = check_vector(T, 3, "a 3x1 or 1x3 matrix"); !why.empty()) doc.fail(key, why);
      return cv::Vec3d(T.ptr<double>());
    };

    c.K1 = camera("K1");
    c.D1 = distortion("D1");
    if (c.mono) {
      for (const char* k : {"K2", "D2", "R", "T"})
        if (doc.has(k)) doc.fail(k, "mono: 1 has no right camera: remove " + std::string(k));
      c.K2 = c.K1;
      c.D2 = c.D1.clone();
      c.R = cv::Matx33d::eye();
      c.T = cv::Vec3d(0, 0, 0);
    } else {
      c.K2 = camera("K2");
      c.D2 = distortion("D2");
      c.R = rotation("R");
      c.T = translation("T");
      if (auto why = check_baseline(cv::Mat(c.T)); !why.empty()) doc.fail("T", why);
    }
    if (own_colour) {
      c.K3 = c.K1;
      c.D3 = c.D1.clone();
      c.R3 = cv::Matx33d::eye();
      c.T3 = cv::Vec3d(0, 0, 0);
    } else {
      c.K3 = camera("K3");
      c.D3 = distortion("D3");
      c.R3 = rotation("R3");
      c.T3 = translation("T3");
    }
    if (doc.has("laser_plane")) {
      cv::Mat p = doc.matrix("laser_plane", "a 1x4 (or 4x1) matrix");
      if (auto why = check_plane(p); !why.empty()) doc.fail("laser_plane", why);
      c.laser_plane = cv::Vec4d(p.ptr<double>());
    }
    if (doc.has("laser_cone")) {
      cv::Mat m = doc.matrix("laser_cone", "a 1x7 (or 7x1) matrix");
      if (auto why = check_cone_matrix(m); !why.empty()) doc.fail("laser_cone", why);
      const double* a = m.ptr<double>();
      LaserCone cone;
      cone.apex_mm = cv::Vec3d(a[0], a[1], a[2]);
      cone.axis = cv::normalize(cv::Vec3d(a[3], a[4], a[5]));
      cone.half_angle_deg = a[6];
      c.laser_cone = cone;
    }
    if (c.laser_plane && c.laser_cone)
      doc.fail("laser_cone", "one laser surface: laser_plane or laser_cone, not both");
    return c;
  });
}

void write_stereo_yml(const std::string& path, const StereoCalib& calib) {
  StereoCalib c = calib;
  c.D1 = as_row64(c.D1);
  c.D2 = as_row64(c.D2);
  c.D3 = as_row64(c.D3);
  std::string key;
  if (std::string why = check_calib(c, key); !why.empty())
    throw DataError(path, "refusing to write: key '" + key + "': " + why);
  if (c.laser_plane && c.laser_cone)
    throw DataError(path, "refusing to write: key 'laser_cone': one laser surface: laser_plane or laser_cone, not both");
  write_yaml(path, [&](cv::FileStorage& out) {
    if (c.mono) {
      out << "mono" << 1;
      out.writeComment("one camera (K1 D1, frames/left) and a laser surface: no right camera", true);
    }
    out << "image_width" << c.image_width;
    out << "image_height" << c.image_height;
    out << "rgb_width" << c.rgb_width;
    out << "rgb_height" << c.rgb_height;
    out.writeComment("left IR intrinsics; distortion k1 k2 p1 p2 k3 [k4 k5 k6 ...]", false);
    out << "K1" << cv::Mat(c.K1) << "D1" << c.D1;
    if (!c.mono) {
      out.writeComment("right IR; X_right = R X_left + T, T in mm", false);
      out << "K2" << cv::Mat(c.K2) << "D2" << c.D2;
      out << "R" << cv::Mat(c.R) << "T" << cv::Mat(c.T);
    }
    out.writeComment("RGB; X_rgb = R3 X_left + T3, T3 in mm", false);
    out << "K3" << cv::Mat(c.K3) << "D3" << c.D3;
    out << "R3" << cv::Mat(c.R3) << "T3" << cv::Mat(c.T3);
    if (c.laser_plane) {
      out.writeComment("laser ring plane a x + b y + c z + d = 0 in the left IR frame, mm", false);
      out << "laser_plane" << cv::Mat(*c.laser_plane).reshape(1, 1);
    }
    if (c.laser_cone) {
      out.writeComment("laser cone in the left IR frame: apex x y z (mm), axis x y z, half-angle (deg)", false);
      out << "laser_cone" << cone_matrix(*c.laser_cone);
    }
  });
}

}  // namespace pipescan::deploy
