#pragma once
// The containers ingest reads, each as one stream of raw message records: ROS 1 bags
// (librosbag, ingest/bag_ros1.cpp), MCAP (our reader of the published spec, ingest/mcap.cpp)
// and ROS 2 sqlite3 bags (ingest/bag_db3.cpp). A reader hands every record of a wanted
// connection to the consumer in file order, one at a time: memory stays flat in bag length.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "pipescan/ingest/message.hpp"

namespace pipescan::ingest {

// A topic as the container declares it.
struct Connection {
  std::string topic;
  std::string type;        // "sensor_msgs/Image" or ROS 2's "sensor_msgs/msg/Image"
  std::string definition;  // the .msg text the container carries ("" when none)
  Encoding encoding = Encoding::Ros1;
  std::string encoding_name;  // as the container names it ("ros1", "cdr", "protobuf", ...)
  bool supported = true;      // false: an encoding ingest does not decode (encoding_name says which)
  long id = 0;                // unique within one container file
};

// One message: its receive (log) time and its serialised bytes (valid during the call only).
struct Record {
  int64_t log_time_ns = 0;  // since the Unix epoch
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct Consumer {
  // Asked once per connection: whether its records are wanted (the others are not decoded).
  std::function<bool(const Connection&)> wants;
  std::function<void(const Connection&, const Record&)> take;
  // Called now and then with the bytes of the file read so far.
  std::function<void(uint64_t bytes_done)> progress;
};

struct ReadOptions {
  bool allow_truncated = false;  // a truncated tail ends the stream with a warning, not an error
};

enum class ContainerKind { Ros1, Mcap, Db3 };
// By the file's first bytes ("#ROSBAG V2.0", MCAP's magic, "SQLite format 3"); throws DataError
// naming the file when it is none of them.
ContainerKind detect_container(const std::string& path);
const char* container_name(ContainerKind k);

// librosbag; a bag it cannot open (its index lost: the recording was cut short) is scanned
// record by record instead (scan_ros1_bag), with a warning.
void read_ros1_bag(const std::string& path, const Consumer& c, const ReadOptions& opt);
// Every record from the file's start, as `rosbag reindex` does; messages in file order. A record
// cut short at the end is an error, or with allow_truncated the end of the stream.
void scan_ros1_bag(const std::string& path, const Consumer& c, const ReadOptions& opt);
void read_mcap(const std::string& path, const Consumer& c, const ReadOptions& opt);
void read_db3(const std::string& path, const Consumer& c, const ReadOptions& opt);
void read_container(const std::string& path, const Consumer& c, const ReadOptions& opt);

}  // namespace pipescan::ingest
