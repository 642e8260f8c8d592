// ROS 1 bags through Debian's librosbag: its headers stay in this file (their include folders
// are set on it alone, libcore/CMakeLists.txt).
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <map>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/ingest/container.hpp"

namespace pipescan::ingest {

void read_ros1_bag(const std::string& path, const Consumer& c, const ReadOptions& opt) {
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    // Unindexed (the recorder was killed) or cut short before the index its header points to.
    log::warn(path + ": librosbag cannot open it (" + e.what() +
              "): reading it record by record instead, as rosbag reindex does");
    return scan_ros1_bag(path, c, opt);
  }
  // librosbag's connections by topic and type (a MessageInstance does not expose its id).
  std::map<std::pair<std::string, std::string>, std::pair<Connection, bool>> conns;
  auto connection = [&](const std::string& topic, const std::string& type,
                        const std::string& def) -> std::pair<Connection, bool>& {
    auto [it, added] = conns.try_emplace({topic, type});
    if (added) {
      Connection& k = it->second.first;
      k.topic = topic;
      k.type = type;
      k.definition = def;
      k.encoding = Encoding::Ros1;
      k.id = long(conns.size());
      it->second.second = c.wants(k);
    }
    return it->second;
  };
  std::vector<uint8_t> buf;
  uint64_t bytes = 0, reported = 0;
  try {
    rosbag::View view(bag, [&](const rosbag::ConnectionInfo* ci) {
      return connection(ci->topic, ci->datatype, ci->msg_def).second;
    });
    for (const rosbag::MessageInstance& m : view) {
      const auto& [k, want] = connection(m.getTopic(), m.getDataType(), m.getMessageDefinition());
      if (!want) continue;
      buf.resize(m.size());
      ros::serialization::OStream s(buf.data(), uint32_t(buf.size()));
      m.write(s);
      Record r;
      r.log_time_ns = int64_t(m.getTime().toNSec());
      r.data = buf.data();
      r.size = buf.size();
      c.take(k, r);
      // librosbag reads by its index, not in file order: the bytes of the messages stand for
      // the progress through the file.
      bytes += buf.size();
      if (c.progress && bytes - reported > (8u << 20)) {
        c.progress(bytes);
        reported = bytes;
      }
    }
  } catch (const rosbag::BagException& e) {
    throw DataError(path, std::string("a corrupt ROS 1 bag: ") + e.what());
  } catch (const ros::Exception& e) {
    throw DataError(path, std::string("a corrupt ROS 1 bag: ") + e.what());
  }
  if (c.progress) c.progress(bytes);
}

}  // namespace pipescan::ingest
