#pragma once
// The records of every bag of a run -> the run's samples, in memory only where small
// (odometry, RFID, stamps); images go straight to the frame writer.
#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipescan/ingest/container.hpp"
#include "pipescan/ingest/decode.hpp"
#include "pipescan/ingest/frames.hpp"
#include "pipescan/ingest/topics.hpp"

namespace pipescan::ingest {

struct RunSamples {
  std::array<std::vector<int64_t>, kCameras> frame_stamps;  // by camera, in arrival (seq) order
  std::array<std::optional<CameraInfo>, kCameras> info;     // the first CameraInfo of each camera
  std::vector<std::pair<int64_t, double>> encoder, laser, cmd;
  std::vector<std::pair<int64_t, std::pair<double, double>>> imu;  // roll_deg, pitch_deg
  std::vector<std::pair<int64_t, deploy::RfidRead>> reads;
  bool reads_with_freq = false;
  std::map<std::string, TfLink> tf;  // /tf_static: child frame -> its parent and pose there
  std::array<std::string, kRoles> topic;  // the topic that fed each role ("" = none)
  std::array<long, kRoles> messages{};
  std::map<std::string, std::string> topics_seen;  // every topic of the bags -> its type
  std::vector<std::string> ignored;                // "/x (sensor_msgs/Image): role left taken by /y"
};

class Collector {
 public:
  Collector(const TopicMap& map, FrameWriter* frames) : map_(map), frames_(frames) {}
  // The consumer for one bag file (call per file, in the run's order).
  Consumer consumer(const std::string& bag, std::function<void(uint64_t)> progress);
  // After every file: throws DataError when a topic the map names was never seen, listing the
  // topics the bags have.
  void check_topics(const std::vector<std::string>& bags) const;
  RunSamples& samples() { return s_; }

 private:
  struct Conn {
    std::optional<Role> role;
    std::shared_ptr<const Schema> schema;
  };
  bool wants(const std::string& bag, const Connection& c);
  void take(const std::string& bag, const Connection& c, const Record& r);
  std::optional<Role> role_of(const Connection& c) const;

  const TopicMap& map_;
  FrameWriter* frames_;
  RunSamples s_;
  std::map<std::pair<std::string, long>, Conn> conns_;  // by (bag, connection id)
};

}  // namespace pipescan::ingest
