#pragma once
// Which topic feeds which part of the deployment: the topic map (an OpenCV YAML file, see
// docs/ingest.md) and, for the roles it leaves open, rules on the message type and topic name.
#include <array>
#include <map>
#include <optional>
#include <string>

#include "pipescan/ingest/container.hpp"

namespace pipescan::ingest {

enum class Role { Left, Right, Rgb, LeftInfo, RightInfo, RgbInfo, Encoder, Laser, Cmd, Imu, Rfid, Tf };
constexpr int kRoles = 12;
const char* role_key(Role r);  // "left", "left_info", ..., the topic map's keys

struct TopicMap {
  std::array<std::string, kRoles> topic;  // "" = found by the rules
  // The reader message's field names (lower case) for epc, antenna, rssi, phase, frequency.
  std::map<std::string, std::string> rfid_fields = {
      {"epc", "epc"}, {"antenna", "antenna"}, {"rssi", "rssi"}, {"phase", "phase"}, {"frequency", "frequency"}};
  std::string rfid_phase_unit = "rad";      // rad | deg
  std::string rfid_frequency_unit = "kHz";  // Hz | kHz | MHz
  std::string encoder_field;                // "" = data (Float64) / pose.pose.position.x (Odometry)
  std::string laser_field;                  // "" = data (Float64) / range (Range)
  std::string encoder_joint;                // JointState: the wheel's joint ("" = its only joint)
  double wheel_radius_mm = 0;               // JointState: distance = wheel angle (rad) x radius
  std::string rfid_csv_time = "timestamp";  // a reader's CSV export (--rfid-csv): the time column
  std::string rfid_csv_time_unit = "s";     // its Unix time unit: s | ms | us | ns
  std::string source;                       // the file read ("" = defaults)
  bool rfid_from_csv = false;               // --rfid-csv: no topic is read as RFID
};

// Reads a topic map; throws DataError(path, ...) naming an unknown key or a bad value.
TopicMap read_topic_map(const std::string& path);

// The role the rules give a connection ("" when none): by type (Image, CameraInfo, Imu,
// Odometry, Twist, Float64, Range, JointState with a wheel radius, a type with an `epc` field)
// and topic name (left, right, rgb/color/colour, encoder, laser).
std::optional<Role> rule_role(const Connection& c, const TopicMap& map);

}  // namespace pipescan::ingest
