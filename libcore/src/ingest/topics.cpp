// The topic map and the rules for the roles it leaves open (ingest/topics.hpp).
#include "pipescan/ingest/topics.hpp"

#include <algorithm>
#include <cctype>

#include "pipescan/core/error.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/io/yaml_text.hpp"

namespace pipescan::ingest {
namespace {

const char* kKeys[kRoles] = {"left",    "right", "rgb", "left_info", "right_info", "rgb_info",
                             "encoder", "laser", "cmd", "imu",       "rfid",       "tf"};

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
bool has(const std::string& s, const char* word) { return s.find(word) != std::string::npos; }

std::string string_key(const cv::FileNode& n, const std::string& key, const std::string& path) {
  if (!n.isString()) throw DataError(path, 0, key, "a text value (a topic name, a field name or a unit)");
  return n.string();
}

}  // namespace

const char* role_key(Role r) { return kKeys[int(r)]; }

TopicMap read_topic_map(const std::string& path) {
  TopicMap m;
  m.source = path;
  const std::string text = io::read_file(path, io::kMaxYamlBytes, "a topic map");
  cv::FileStorage fs = io::open_yaml_text(path, text, "not a valid topic map (OpenCV YAML): ");
  for (cv::FileNodeIterator it = fs.root().begin(); it != fs.root().end(); ++it) {
    const cv::FileNode n = *it;
    const std::string key = n.name();
    const auto role = std::find(std::begin(kKeys), std::end(kKeys), key);
    if (role != std::end(kKeys)) {
      m.topic[size_t(role - std::begin(kKeys))] = string_key(n, key, path);
    } else if (key == "rfid_fields") {
      if (!n.isMap()) throw DataError(path, 0, key, "a map such as { epc: tag_id, rssi: rssi_dbm }");
      for (cv::FileNodeIterator f = n.begin(); f != n.end(); ++f) {
        const std::string k = (*f).name();
        if (!m.rfid_fields.count(k))
          throw DataError(path, 0, key, "keys epc, antenna, rssi, phase or frequency, got '" + k + "'");
        m.rfid_fields[k] = lower(string_key(*f, key + "." + k, path));
      }
    } else if (key == "rfid_phase_unit") {
      m.rfid_phase_unit = string_key(n, key, path);
      if (m.rfid_phase_unit != "rad" && m.rfid_phase_unit != "deg")
        throw DataError(path, 0, key, "rad or deg, got '" + m.rfid_phase_unit + "'");
    } else if (key == "rfid_frequency_unit") {
      m.rfid_frequency_unit = string_key(n, key, path);
      if (m.rfid_frequency_unit != "Hz" && m.rfid_frequency_unit != "kHz" && m.rfid_frequency_unit != "MHz")
        throw DataError(path, 0, key, "Hz, kHz or MHz, got '" + m.rfid_frequency_unit + "'");
    } else if (key == "encoder_field") {
      m.encoder_field = lower(string_key(n, key, path));
    } else if (key == "laser_field") {
      m.laser_field = lower(string_key(n, key, path));
    } else if (key == "rfid_csv_time") {
      m.rfid_csv_time = string_key(n, key, path);
    } else if (key == "rfid_csv_time_unit") {
      m.rfid_csv_time_unit = string_key(n, key, path);
      if (m.rfid_csv_time_unit != "s" && m.rfid_csv_time_unit != "ms" && m.rfid_csv_time_unit != "us" &&
          m.rfid_csv_time_unit != "ns")
        throw DataError(path, 0, key, "s, ms, us or ns, got '" + m.rfid_csv_time_unit + "'");
    } else if (key == "encoder_joint") {
      m.encoder_joint = string_key(n, key, path);
    } else if (key == "wheel_radius_mm") {
      if (!n.isReal() && !n.isInt()) throw DataError(path, 0, key, "a number (mm)");
      m.wheel_radius_mm = double(n);
      if (!(m.wheel_radius_mm > 0 && m.wheel_radius_mm < 10000))
        throw DataError(path, 0, key, "a wheel radius in (0, 10000) mm, got " + std::to_string(m.wheel_radius_mm));
    } else {
      std::string known;
      for (const char* k : kKeys) known += std::string(k) + ", ";
      throw DataError(path, 0, key,
                      "a key among " + known +
                          "rfid_fields, rfid_phase_unit, rfid_frequency_unit, encoder_field, laser_field, encoder_joint, "
                          "wheel_radius_mm, rfid_csv_time, rfid_csv_time_unit; got '" + key +
                          "'");
    }
  }
  return m;
}

std::optional<Role> rule_role(const Connection& c, const TopicMap& map) {
  const std::string type = normalise_type(c.type);
  const std::string t = lower(c.topic);
  auto camera = [&](Role left, Role right, Role rgb) -> std::optional<Role> {
    if (has(t, "left")) return left;
    if (has(t, "right")) return right;
    if (has(t, "rgb") || has(t, "color") || has(t, "colour")) return rgb;
    return std::nullopt;
  };
  if (type == "sensor_msgs/Image" || type == "sensor_msgs/CompressedImage")
    return camera(Role::Left, Role::Right, Role::Rgb);
  if (type == "sensor_msgs/CameraInfo") return camera(Role::LeftInfo, Role::RightInfo, Role::RgbInfo);
  if (type == "sensor_msgs/Imu") return Role::Imu;
  if (type == "tf2_msgs/TFMessage") return t == "/tf_static" ? std::optional<Role>(Role::Tf) : std::nullopt;
  if (type == "nav_msgs/Odometry") return Role::Encoder;
  if (type == "sensor_msgs/JointState") return map.wheel_radius_mm > 0 ? std::optional<Role>(Role::Encoder) : std::nullopt;
  if (type == "geometry_msgs/Twist" || type == "geometry_msgs/TwistStamped") return Role::Cmd;
  if (type == "std_msgs/Float64" || type == "std_msgs/Float32" || type == "sensor_msgs/Range") {
    if (has(t, "laser")) return Role::Laser;
    if (has(t, "encoder") || has(t, "odom") || has(t, "distance")) return Role::Encoder;
    return std::nullopt;
  }
  // A reader's own type: a field named as the map's epc field, in its definition text.
  const std::string epc = map.rfid_fields.at("epc");
  const std::string def = lower(c.definition);
  for (size_t p = def.find(epc); p != std::string::npos; p = def.find(epc, p + 1)) {
    const bool start = p > 0 && (def[p - 1] == ' ' || def[p - 1] == '\t');
    const size_t e = p + epc.size();
    const bool end = e == def.size() || def[e] == '\n' || def[e] == ' ' || def[e] == '\r' || def[e] == '#';
    if (start && end) return Role::Rfid;
  }
  return std::nullopt;
}

}  // namespace pipescan::ingest
