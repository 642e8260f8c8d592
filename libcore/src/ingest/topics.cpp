// The topic map and the rules for the roles it leaves open (ingest/topics.hpp).
#include "pipescan/core/text.hpp"
#include "pipescan/ingest/topics.hpp"

#include <algorithm>
#include <cctype>
#include <initializer_list>

#include "pipescan/core/error.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/io/yaml_map.hpp"
#include "pipescan/io/yaml_text.hpp"

namespace pipescan::ingest {
namespace {

const char* kKeys[kRoles] = {"left",    "right", "rgb", "left_info", "right_info", "rgb_info",
                             "encoder", "laser", "cmd", "imu",       "rfid",       "tf"};

bool has(const std::string& s, const char* word) { return s.find(word) != std::string::npos; }

}  // namespace

const char* role_key(Role r) { return kKeys[int(r)]; }

// One of `allowed` (units), as the map's messages name them.
static std::string one_of(const io::YamlMap& m, const std::string& key, std::initializer_list<const char*> allowed) {
  const std::string v = m.string(key);
  std::string list;
  for (const char* a : allowed) {
    if (v == a) return v;
    list += (list.empty() ? "" : ", ") + std::string(a);
  }
  m.fail(key, "expected one of " + list + ", got '" + v + "'");
}

TopicMap read_topic_map(const std::string& path) {
  TopicMap m;
  m.source = path;
  const std::string text = io::read_file(path, io::kMaxYamlBytes, "a topic map");
  cv::FileStorage fs = io::open_yaml_text(path, text, "not a valid topic map (OpenCV YAML): ");
  const io::YamlMap root = io::YamlMap::closed(
      path, fs.root(), "",
      {"left", "right", "rgb", "left_info", "right_info", "rgb_info", "encoder", "laser", "cmd", "imu", "rfid", "tf",
       "rfid_fields", "rfid_phase_unit", "rfid_frequency_unit", "encoder_field", "laser_field", "encoder_joint",
       "wheel_radius_mm", "rfid_csv_time", "rfid_csv_time_unit"},
      std::make_shared<io::YamlLines>(text));
  for (int r = 0; r < kRoles; ++r)
    if (root.has(kKeys[r])) m.topic[size_t(r)] = root.string(kKeys[r]);
  const io::YamlMap fields = root.map("rfid_fields", {"epc", "antenna", "rssi", "phase", "frequency"});
  for (const std::string& k : fields.keys()) m.rfid_fields[k] = lower_ascii(fields.string(k));
  if (root.has("rfid_phase_unit")) m.rfid_phase_unit = one_of(root, "rfid_phase_unit", {"rad", "deg"});
  if (root.has("rfid_frequency_unit")) m.rfid_frequency_unit = one_of(root, "rfid_frequency_unit", {"Hz", "kHz", "MHz"});
  if (root.has("encoder_field")) m.encoder_field = lower_ascii(root.string("encoder_field"));
  if (root.has("laser_field")) m.laser_field = lower_ascii(root.string("laser_field"));
  if (root.has("rfid_csv_time")) m.rfid_csv_time = root.string("rfid_csv_time");
  if (root.has("rfid_csv_time_unit")) m.rfid_csv_time_unit = one_of(root, "rfid_csv_time_unit", {"s", "ms", "us", "ns"});
  if (root.has("encoder_joint")) m.encoder_joint = root.string("encoder_joint");
  if (root.has("wheel_radius_mm")) {
    m.wheel_radius_mm = root.number("wheel_radius_mm");
    if (!(m.wheel_radius_mm > 0 && m.wheel_radius_mm < 10000))
      root.fail("wheel_radius_mm", "expected a wheel radius in (0, 10000) mm, got " + io::format_double(m.wheel_radius_mm));
  }
  return m;
}

std::optional<Role> rule_role(const Connection& c, const TopicMap& map) {
  const std::string type = normalise_type(c.type);
  const std::string t = lower_ascii(c.topic);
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
  const std::string def = lower_ascii(c.definition);
  for (size_t p = def.find(epc); p != std::string::npos; p = def.find(epc, p + 1)) {
    const bool start = p > 0 && (def[p - 1] == ' ' || def[p - 1] == '\t');
    const size_t e = p + epc.size();
    const bool end = e == def.size() || def[e] == '\n' || def[e] == ' ' || def[e] == '\r' || def[e] == '#';
    if (start && end) return Role::Rfid;
  }
  return std::nullopt;
}

}  // namespace pipescan::ingest
