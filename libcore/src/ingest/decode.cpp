// Decoded messages -> deployment quantities (ingest/decode.hpp).
#include "pipescan/core/text.hpp"
#include "pipescan/ingest/decode.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>

#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/io/codecs.hpp"
#include "pipescan/io/png.hpp"

namespace pipescan::ingest {
namespace {


const Value& need(const Fields& f, const std::string& path, Value::Kind kind, const std::string& what) {
  const Value* v = f.find(path);
  if (!v || v->kind != kind) throw DataError(what, "the message has no field " + path + " of the expected kind");
  return *v;
}

void check_size(long w, long h, const std::string& what) {
  if (w <= 0 || h <= 0 || w > long(io::kMaxImageSide) || h > long(io::kMaxImageSide) ||
      uint64_t(w) * uint64_t(h) > io::kMaxImagePixels)
    throw DataError(what, "an image of 1.." + std::to_string(io::kMaxImageSide) + " pixels a side and at most " +
                              std::to_string(io::kMaxImagePixels) + " in all, got " + std::to_string(w) + "x" +
                              std::to_string(h));
}

// A raw Image's pixel layout: OpenCV type and, for Bayer and RGB data, the conversion to BGR.
struct Layout {
  int type = -1;
  int to_bgr = -1;  // cv::ColorConversionCodes, -1: none
};
Layout layout_of(const std::string& enc) {
  // ROS's bayer_rggb8 is OpenCV's BayerBG (OpenCV names the pattern from the second row).
  if (enc == "mono8" || enc == "8UC1") return {CV_8UC1, -1};
  if (enc == "mono16" || enc == "16UC1") return {CV_16UC1, -1};
  if (enc == "bgr8" || enc == "8UC3") return {CV_8UC3, -1};
  if (enc == "rgb8") return {CV_8UC3, cv::COLOR_RGB2BGR};
  if (enc == "bgra8" || enc == "8UC4") return {CV_8UC4, cv::COLOR_BGRA2BGR};
  if (enc == "rgba8") return {CV_8UC4, cv::COLOR_RGBA2BGR};
  if (enc == "bayer_rggb8") return {CV_8UC1, cv::COLOR_BayerBG2BGR};
  if (enc == "bayer_bggr8") return {CV_8UC1, cv::COLOR_BayerRG2BGR};
  if (enc == "bayer_gbrg8") return {CV_8UC1, cv::COLOR_BayerGR2BGR};
  if (enc == "bayer_grbg8") return {CV_8UC1, cv::COLOR_BayerGB2BGR};
  return {};
}

cv::Mat decode_raw(const ImageData& img, const std::string& what) {
  const Layout l = layout_of(img.encoding);
  if (l.type < 0)
    throw DataError(what, "an image encoding among mono8, mono16, bgr8, rgb8, bgra8, rgba8, bayer_{rggb,bggr,gbrg,grbg}8, "
                          "got '" + img.encoding + "'");
  check_size(img.width, img.height, what);
  const size_t row = size_t(img.width) * CV_ELEM_SIZE(l.type);
  if (size_t(img.step) < row)
    throw DataError(what, "a row step of at least " + std::to_string(row) + " bytes, got " + std::to_string(img.step));
  const size_t need_bytes = size_t(img.step) * size_t(img.height - 1) + row;
  if (img.bytes.size() < need_bytes)
    throw DataError(what, "image data of " + std::to_string(need_bytes) + " bytes (" + std::to_string(img.width) + "x" +
                              std::to_string(img.height) + " " + img.encoding + "), got " +
                              std::to_string(img.bytes.size()));
  cv::Mat view(img.height, img.width, l.type, const_cast<uint8_t*>(img.bytes.data()), size_t(img.step));
  cv::Mat out = view.clone();
  if (l.type == CV_16UC1 && img.big_endian)
    for (int y = 0; y < out.rows; ++y) {
      uint16_t* p = out.ptr<uint16_t>(y);
      for (int x = 0; x < out.cols; ++x) p[x] = uint16_t((p[x] >> 8) | (p[x] << 8));
    }
  if (l.to_bgr >= 0) cv::cvtColor(out, out, l.to_bgr);
  return out;
}

cv::Mat decode_compressed(const ImageData& img, const std::string& what) {
  const std::string fmt = lower_ascii(img.encoding);
  if (fmt.find("png") != std::string::npos) return io::decode_png(img.bytes.data(), img.bytes.size(), what);
  if (fmt.find("jpeg") != std::string::npos || fmt.find("jpg") != std::string::npos) {
    const cv::Mat buf(1, int(img.bytes.size()), CV_8UC1, const_cast<uint8_t*>(img.bytes.data()));
    cv::Mat m = io::opencv_imdecode(buf, -1 /*IMREAD_UNCHANGED*/, what);
    if (m.empty()) throw DataError(what, "a decodable JPEG image");
    check_size(m.cols, m.rows, what);
    return m;
  }
  throw DataError(what, "a CompressedImage format of png or jpeg, got '" + img.encoding + "'");
}

std::string hex_of(const uint8_t* b, size_t n) {
  static const char* d = "0123456789ABCDEF";
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    s += d[b[i] >> 4];
    s += d[b[i] & 15];
  }
  return s;
}

std::string epc_text(const Value& v, const std::string& what) {
  if (v.kind == Value::Kind::Bytes) return hex_of(v.bytes, v.size);
  if (v.kind == Value::Kind::Text) {
    std::string s;
    for (char c : v.text)
      if (!std::isspace(static_cast<unsigned char>(c))) s += char(std::toupper(static_cast<unsigned char>(c)));
    if (s.rfind("0X", 0) == 0) s = s.substr(2);
    if (s.empty() || !std::all_of(s.begin(), s.end(), [](char c) { return std::isxdigit(static_cast<unsigned char>(c)); }))
      throw DataError(what, "an EPC of hex digits, got '" + v.text + "'");
    return s;
  }
  if (v.kind == Value::Kind::Numbers) {
    std::vector<uint8_t> b;
    for (double x : v.numbers) b.push_back(uint8_t(x));
    return hex_of(b.data(), b.size());
  }
  throw DataError(what, "an EPC as text or bytes, got a number");
}

}  // namespace

int64_t message_stamp_ns(const Fields& f, int64_t log_time_ns) {
  const Value* s = f.find("header.stamp.sec");
  const Value* ns = f.find("header.stamp.nanosec");
  if (!s || !ns) return log_time_ns;
  const int64_t t = int64_t(s->number) * 1000000000 + int64_t(ns->number);
  return t == 0 ? log_time_ns : t;
}

ImageData image_data(const Fields& f, bool compressed, const std::string& what) {
  ImageData img;
  img.compressed = compressed;
  const Value& data = need(f, "data", Value::Kind::Bytes, what);
  img.bytes.assign(data.bytes, data.bytes + data.size);
  if (compressed) {
    img.encoding = need(f, "format", Value::Kind::Text, what).text;
    return img;
  }
  img.encoding = need(f, "encoding", Value::Kind::Text, what).text;
  img.width = int(std::min(need(f, "width", Value::Kind::Number, what).number, 1e9));
  img.height = int(std::min(need(f, "height", Value::Kind::Number, what).number, 1e9));
  img.step = int(std::min(need(f, "step", Value::Kind::Number, what).number, 2e9));
  img.big_endian = need(f, "is_bigendian", Value::Kind::Number, what).number != 0;
  return img;
}

cv::Mat decode_image(const ImageData& img, bool grey, const std::string& what) {
  cv::Mat m = img.compressed ? decode_compressed(img, what) : decode_raw(img, what);
  if (grey && m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
  if (grey && m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2GRAY);
  if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
  return m;
}

CameraInfo camera_info(const Fields& f, const std::string& what) {
  CameraInfo c;
  if (const Value* id = f.find("header.frame_id")) c.frame_id = id->text;
  c.width = int(std::min(need(f, "width", Value::Kind::Number, what).number, 1e9));
  c.height = int(std::min(need(f, "height", Value::Kind::Number, what).number, 1e9));
  if (const Value* m = f.find("distortion_model")) c.distortion_model = m->text;
  c.D = need(f, "d", Value::Kind::Numbers, what).numbers;
  c.K = need(f, "k", Value::Kind::Numbers, what).numbers;
  c.R = need(f, "r", Value::Kind::Numbers, what).numbers;
  c.P = need(f, "p", Value::Kind::Numbers, what).numbers;
  if (c.K.size() != 9 || c.R.size() != 9 || c.P.size() != 12)
    throw DataError(what, "CameraInfo with K and R of 9 numbers and P of 12");
  return c;
}

std::vector<std::pair<std::string, TfLink>> transforms(const Fields& f, const std::string& what) {
  std::vector<std::pair<std::string, TfLink>> out;
  for (size_t i = 0;; ++i) {
    const std::string p = "transforms[" + std::to_string(i) + "].";
    const Value* child = f.find(p + "child_frame_id");
    if (!child) break;
    TfLink l;
    l.parent = need(f, p + "header.frame_id", Value::Kind::Text, what).text;
    const std::string tr = p + "transform.translation.", ro = p + "transform.rotation.";
    l.t = {scalar(f, tr + "x", {}, what), scalar(f, tr + "y", {}, what), scalar(f, tr + "z", {}, what)};
    double x = scalar(f, ro + "x", {}, what), y = scalar(f, ro + "y", {}, what), z = scalar(f, ro + "z", {}, what),
           w = scalar(f, ro + "w", {}, what);
    const double n = std::sqrt(x * x + y * y + z * z + w * w);
    if (!(n > 0.5 && n < 1.5)) throw DataError(what, "a unit rotation quaternion for " + child->text);
    x /= n, y /= n, z /= n, w /= n;
    l.R = cv::Matx33d(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),  //
                      2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),  //
                      2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y));
    out.push_back({child->text, l});
  }
  return out;
}

double scalar(const Fields& f, const std::string& field, const std::vector<std::string>& defaults,
              const std::string& what) {
  std::vector<std::string> names = field.empty() ? defaults : std::vector<std::string>{field};
  for (const std::string& n : names)
    if (const Value* v = f.find(n); v && v->kind == Value::Kind::Number) {
      if (!std::isfinite(v->number)) throw DataError(what, n + " finite, got " + std::to_string(v->number));
      return v->number;
    }
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : " or ") + n;
  throw DataError(what, "a numeric field " + list + " in the message");
}

double wheel_distance_m(const Fields& f, const TopicMap& map, const std::string& what) {
  const Value& pos = need(f, "position", Value::Kind::Numbers, what);
  std::vector<std::string> names;
  for (size_t i = 0;; ++i) {
    const Value* n = f.find("name[" + std::to_string(i) + "]");
    if (!n) break;
    names.push_back(n->text);
  }
  size_t j = 0;
  if (!map.encoder_joint.empty()) {
    j = size_t(std::find(names.begin(), names.end(), map.encoder_joint) - names.begin());
    if (j == names.size()) throw DataError(what, "a joint named " + map.encoder_joint + " (encoder_joint)");
  } else if (pos.numbers.size() != 1) {
    throw DataError(what, "one joint, or encoder_joint in the topic map naming the wheel's; got " +
                              std::to_string(pos.numbers.size()));
  }
  if (j >= pos.numbers.size()) throw DataError(what, "a position for joint " + std::to_string(j + 1));
  const double a = pos.numbers[j];
  if (!std::isfinite(a)) throw DataError(what, "a finite wheel angle");
  return a * map.wheel_radius_mm / 1000.0;
}

deploy::ImuSample imu_angles(const Fields& f, double t_s, const std::string& what) {
  const double x = scalar(f, "orientation.x", {}, what), y = scalar(f, "orientation.y", {}, what);
  const double z = scalar(f, "orientation.z", {}, what), w = scalar(f, "orientation.w", {}, what);
  const double n = std::sqrt(x * x + y * y + z * z + w * w);
  if (!(n > 0.5 && n < 1.5)) throw DataError(what, "a unit orientation quaternion, got norm " + std::to_string(n));
  const double qx = x / n, qy = y / n, qz = z / n, qw = w / n;
  const double roll = std::atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy));
  const double pitch_ros = std::asin(std::clamp(2 * (qw * qy - qz * qx), -1.0, 1.0));  // nose down positive
  return {t_s, roll * 180 / kPi, -pitch_ros * 180 / kPi};
}

std::vector<deploy::RfidRead> rfid_reads(const Fields& f, const TopicMap& map, double t_s, bool* with_freq,
                                         const std::string& what) {
  const std::string epc = map.rfid_fields.at("epc");
  // The prefixes of the reads: "" for a message that is one read, "reads[3]." for arrays.
  std::vector<std::pair<long, std::string>> prefixes;
  for (const auto& [key, v] : f.all()) {
    if (key.size() < epc.size() || key.compare(key.size() - epc.size(), epc.size(), epc) != 0) continue;
    const std::string prefix = key.substr(0, key.size() - epc.size());
    if (!prefix.empty() && prefix.back() != '.') continue;
    const size_t br = prefix.rfind('[');
    prefixes.push_back({br == std::string::npos ? 0 : std::atol(prefix.c_str() + br + 1), prefix});
  }
  std::sort(prefixes.begin(), prefixes.end());
  std::vector<deploy::RfidRead> out;
  for (const auto& [index, p] : prefixes) {
    deploy::RfidRead r;
    r.t_s = t_s;
    r.epc = epc_text(*f.find(p + epc), what);
    const double antenna = scalar(f, p + map.rfid_fields.at("antenna"), {}, what);
    if (antenna < 1 || antenna > 1e6 || antenna != std::floor(antenna))
      throw DataError(what, "an antenna (reader port) number >= 1, got " + std::to_string(antenna));
    r.antenna = int(antenna);
    r.rssi_dbm = scalar(f, p + map.rfid_fields.at("rssi"), {}, what);
    r.phase_rad = scalar(f, p + map.rfid_fields.at("phase"), {}, what);
    if (map.rfid_phase_unit == "deg") r.phase_rad = r.phase_rad * kPi / 180;
    // Readers report phase in [0, 2 pi) or (-pi, pi]: the contract's range, a value in it untouched.
    if (r.phase_rad < 0 || r.phase_rad >= 2 * kPi) r.phase_rad -= 2 * kPi * std::floor(r.phase_rad / (2 * kPi));
    r.freq_khz = std::nan("");
    if (const Value* fr = f.find(p + map.rfid_fields.at("frequency")); fr && fr->kind == Value::Kind::Number) {
      const double scale = map.rfid_frequency_unit == "Hz" ? 1e-3 : map.rfid_frequency_unit == "MHz" ? 1e3 : 1.0;
      r.freq_khz = fr->number * scale;
      *with_freq = true;
    }
    out.push_back(std::move(r));
  }
  if (out.empty()) throw DataError(what, "an RFID read with a field " + epc + " (rfid_fields.epc of the topic map)");
  return out;
}

}  // namespace pipescan::ingest
