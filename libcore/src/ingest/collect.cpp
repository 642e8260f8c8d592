// Records -> run samples (ingest/collect.hpp).
#include "pipescan/ingest/collect.hpp"

#include <algorithm>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"

namespace pipescan::ingest {
namespace {

bool is_image(const std::string& t) { return t == "sensor_msgs/Image" || t == "sensor_msgs/CompressedImage"; }

// The message types a role takes ("" = any with the fields the role reads).
bool type_fits(Role role, const std::string& type, const TopicMap& map) {
  switch (role) {
    case Role::Left: case Role::Right: case Role::Rgb: return is_image(type);
    case Role::LeftInfo: case Role::RightInfo: case Role::RgbInfo: return type == "sensor_msgs/CameraInfo";
    case Role::Imu: return type == "sensor_msgs/Imu";
    case Role::Cmd: return type == "geometry_msgs/Twist" || type == "geometry_msgs/TwistStamped";
    case Role::Encoder:
      return !map.encoder_field.empty() || type == "std_msgs/Float64" || type == "std_msgs/Float32" ||
             type == "nav_msgs/Odometry" || (type == "sensor_msgs/JointState" && map.wheel_radius_mm > 0);
    case Role::Laser:
      return !map.laser_field.empty() || type == "std_msgs/Float64" || type == "std_msgs/Float32" ||
             type == "sensor_msgs/Range";
    case Role::Rfid: return true;
    case Role::Tf: return type == "tf2_msgs/TFMessage";
  }
  return false;
}

const char* expected_types(Role role) {
  switch (role) {
    case Role::Left: case Role::Right: case Role::Rgb: return "sensor_msgs/Image or CompressedImage";
    case Role::LeftInfo: case Role::RightInfo: case Role::RgbInfo: return "sensor_msgs/CameraInfo";
    case Role::Imu: return "sensor_msgs/Imu";
    case Role::Cmd: return "geometry_msgs/Twist or TwistStamped";
    case Role::Encoder:
      return "std_msgs/Float64, Float32, nav_msgs/Odometry, sensor_msgs/JointState with wheel_radius_mm (or set "
             "encoder_field)";
    case Role::Laser: return "std_msgs/Float64, Float32 or sensor_msgs/Range (or set laser_field)";
    case Role::Rfid: return "any";
    case Role::Tf: return "tf2_msgs/TFMessage";
  }
  return "";
}

int camera_of(Role r) {
  switch (r) {
    case Role::Left: case Role::LeftInfo: return 0;
    case Role::Right: case Role::RightInfo: return 1;
    default: return 2;
  }
}

}  // namespace

Consumer Collector::consumer(const std::string& bag, std::function<void(uint64_t)> progress) {
  Consumer c;
  c.wants = [this, bag](const Connection& k) { return wants(bag, k); };
  c.take = [this, bag](const Connection& k, const Record& r) { take(bag, k, r); };
  c.progress = std::move(progress);
  return c;
}

std::optional<Role> Collector::role_of(const Connection& c) const {
  // With a reader's CSV export (--rfid-csv) no topic is read as RFID.
  if (map_.rfid_from_csv && map_.topic[size_t(Role::Rfid)] == c.topic) return std::nullopt;
  for (int i = 0; i < kRoles; ++i)
    if (map_.topic[size_t(i)] == c.topic) return Role(i);
  const std::optional<Role> r = rule_role(c, map_);
  if (r == Role::Rfid && map_.rfid_from_csv) return std::nullopt;
  if (!r || !map_.topic[size_t(*r)].empty()) return std::nullopt;  // the map names another topic
  return r;
}

bool Collector::wants(const std::string& bag, const Connection& c) {
  const std::string type = normalise_type(c.type);
  s_.topics_seen[c.topic] = type;
  Conn& conn = conns_[{bag, c.id}];
  conn.role = role_of(c);
  if (!conn.role) return false;
  const Role role = *conn.role;
  const bool named = map_.topic[size_t(role)] == c.topic;
  std::string& owner = s_.topic[size_t(role)];
  if (!owner.empty() && owner != c.topic) {
    s_.ignored.push_back(c.topic + " (" + type + "): " + role_key(role) + " is read from " + owner);
    conn.role.reset();
    return false;
  }
  const std::string what = bag + ": topic " + c.topic;
  if (!type_fits(role, type, map_)) {
    if (!named) return conn.role.reset(), false;
    throw DataError(what, std::string("a message type ") + expected_types(role) + " for " + role_key(role) + ", got " + type);
  }
  if (!c.supported) {
    if (!named) {
      s_.ignored.push_back(c.topic + " (" + type + "): message encoding " + c.encoding_name + " (ros1 and cdr are read)");
      return conn.role.reset(), false;
    }
    throw DataError(what, "a message encoding ingest decodes (ros1, cdr), got " + c.encoding_name);
  }
  conn.schema = c.definition.empty() ? Schema::known(type, c.encoding)
                                     : Schema::parse(type, c.definition, what + " definition", c.encoding);
  if (!conn.schema)
    throw DataError(what, "the definition of " + type + ": the bag has none and it is not a built-in type (docs/ingest.md)");
  owner = c.topic;
  return true;
}

void Collector::take(const std::string& bag, const Connection& c, const Record& r) {
  Conn& conn = conns_.at({bag, c.id});
  const Role role = *conn.role;
  const long n = s_.messages[size_t(role)]++;
  const std::string what = bag + ": " + c.topic + " message " + std::to_string(n + 1);
  const Fields f = decode(*conn.schema, c.encoding, r.data, r.size, what);
  const int64_t t = message_stamp_ns(f, r.log_time_ns);
  const std::string type = normalise_type(c.type);
  switch (role) {
    case Role::Left: case Role::Right: case Role::Rgb: {
      const int cam = camera_of(role);
      FrameJob job;
      job.camera = cam;
      job.seq = long(s_.frame_stamps[size_t(cam)].size());
      job.image = image_data(f, type == "sensor_msgs/CompressedImage", what);
      job.what = what;
      s_.frame_stamps[size_t(cam)].push_back(t);
      frames_->submit(std::move(job));
      break;
    }
    case Role::LeftInfo: case Role::RightInfo: case Role::RgbInfo:
      if (!s_.info[size_t(camera_of(role))]) s_.info[size_t(camera_of(role))] = camera_info(f, what);
      break;
    case Role::Encoder:
      s_.encoder.push_back({t, type == "sensor_msgs/JointState" && map_.encoder_field.empty()
                                   ? wheel_distance_m(f, map_, what)
                                   : scalar(f, map_.encoder_field, {"data", "pose.pose.position.x"}, what)});
      break;
    case Role::Laser:
      s_.laser.push_back({t, scalar(f, map_.laser_field, {"data", "range"}, what)});
      break;
    case Role::Cmd:
      s_.cmd.push_back({t, scalar(f, "", {"linear.x", "twist.linear.x"}, what)});
      break;
    case Role::Imu: {
      const deploy::ImuSample a = imu_angles(f, 0, what);
      s_.imu.push_back({t, {a.roll_deg, a.pitch_deg}});
      break;
    }
    case Role::Tf:
      for (auto& [child, link] : transforms(f, what)) s_.tf[child] = std::move(link);
      break;
    case Role::Rfid:
      for (deploy::RfidRead& rd : rfid_reads(f, map_, 0, &s_.reads_with_freq, what)) s_.reads.push_back({t, std::move(rd)});
      break;
  }
}

void Collector::check_topics(const std::vector<std::string>& bags) const {
  for (int i = 0; i < kRoles; ++i) {
    const std::string& want = map_.topic[size_t(i)];
    if (want.empty() || !s_.topic[size_t(i)].empty() || (Role(i) == Role::Rfid && map_.rfid_from_csv)) continue;
    std::string list;
    for (const auto& [topic, type] : s_.topics_seen) list += (list.empty() ? "" : ", ") + topic + " (" + type + ")";
    std::string files;
    for (const std::string& b : bags) files += (files.empty() ? "" : ", ") + b;
    throw DataError(map_.source, 0, role_key(Role(i)),
                    "topic " + want + " in " + files + "; the bags have: " + (list.empty() ? "no topics" : list));
  }
}

}  // namespace pipescan::ingest
