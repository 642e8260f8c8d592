// Which container a file is, by its first bytes, and the reader for it.
#include <cstdio>
#include <cstring>
#include <memory>

#include "pipescan/core/error.hpp"
#include "pipescan/ingest/container.hpp"

namespace pipescan::ingest {

ContainerKind detect_container(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!f) throw DataError(path, "cannot open the bag");
  char head[16] = {};
  const size_t n = std::fread(head, 1, sizeof head, f.get());
  if (n >= 13 && std::memcmp(head, "#ROSBAG V2.0\n", 13) == 0) return ContainerKind::Ros1;
  if (n >= 8 && std::memcmp(head, "\x89MCAP0\r\n", 8) == 0) return ContainerKind::Mcap;
  if (n >= 16 && std::memcmp(head, "SQLite format 3\0", 16) == 0) return ContainerKind::Db3;
  if (n == 0) throw DataError(path, "an empty file, not a bag");
  if (n >= 9 && std::memcmp(head, "#ROSBAG V", 9) == 0)
    throw DataError(path, "a ROS 1 bag of version 2.0, got " + std::string(head, 12));
  throw DataError(path, "a ROS 1 bag (#ROSBAG V2.0), an MCAP file or a ROS 2 .db3 bag; its first bytes are none of them");
}

const char* container_name(ContainerKind k) {
  switch (k) {
    case ContainerKind::Ros1: return "ROS 1 bag";
    case ContainerKind::Mcap: return "MCAP";
    case ContainerKind::Db3: return "ROS 2 sqlite3 bag";
  }
  return "?";
}

void read_container(const std::string& path, const Consumer& c, const ReadOptions& opt) {
  switch (detect_container(path)) {
    case ContainerKind::Ros1: return read_ros1_bag(path, c, opt);
    case ContainerKind::Mcap: return read_mcap(path, c, opt);
    case ContainerKind::Db3: return read_db3(path, c, opt);
  }
}

}  // namespace pipescan::ingest
