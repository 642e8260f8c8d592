// A ROS 1 bag read record by record from its start, as `rosbag reindex` does: for a bag whose
// index is missing or lost (the recorder was killed, the file cut short), which librosbag
// cannot open. Format 2.0: records of a header (name=value fields) and data; messages sit in
// chunks (uncompressed, bz2 or lz4 as roslz4 writes it), each preceded by its connection record.
#include <bzlib.h>
#include <roslz4/lz4s.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/ingest/container.hpp"

namespace pipescan::ingest {
namespace {

enum Op : uint8_t { kMessage = 2, kBagHeader = 3, kIndex = 4, kChunk = 5, kChunkInfo = 6, kConnection = 7 };
constexpr uint64_t kMaxChunk = uint64_t(1) << 31;

// The name=value fields of a record header (or of a connection's data).
std::map<std::string, std::string> fields(const uint8_t* p, size_t n, const std::string& where) {
  std::map<std::string, std::string> out;
  size_t pos = 0;
  while (pos < n) {
    if (n - pos < 4) throw DataError(where, "corrupt ROS 1 record header: a field length cut short");
    uint32_t len;
    std::memcpy(&len, p + pos, 4);
    pos += 4;
    if (len > n - pos) throw DataError(where, "corrupt ROS 1 record header: a field longer than the header");
    const std::string f(reinterpret_cast<const char*>(p + pos), len);
    pos += len;
    const size_t eq = f.find('=');
    if (eq == std::string::npos) throw DataError(where, "corrupt ROS 1 record header: a field without '='");
    out[f.substr(0, eq)] = f.substr(eq + 1);
  }
  return out;
}

template <class T>
T field_as(const std::map<std::string, std::string>& f, const char* name, const std::string& where) {
  auto it = f.find(name);
  if (it == f.end() || it->second.size() != sizeof(T))
    throw DataError(where, std::string("corrupt ROS 1 record: no field ") + name + " of " + std::to_string(sizeof(T)) + " bytes");
  T v;
  std::memcpy(&v, it->second.data(), sizeof v);
  return v;
}

class Ros1Scan {
 public:
  Ros1Scan(const std::string& path, const Consumer& c) : path_(path), c_(c) {}

  // The records of a decompressed chunk, where a record cut short is corruption.
  void records(const uint8_t* p, size_t n, uint64_t base, bool in_chunk) {
    size_t pos = 0;
    while (pos < n) {
      const std::string where = path_ + " at byte " + std::to_string(base + pos);
      uint32_t hl, dl;
      if (n - pos < 4) throw DataError(where, "corrupt ROS 1 chunk: a record cut short");
      std::memcpy(&hl, p + pos, 4);
      if (hl > n - pos - 4 || n - pos - 4 - hl < 4) throw DataError(where, "corrupt ROS 1 chunk: a record cut short");
      std::memcpy(&dl, p + pos + 4 + hl, 4);
      if (dl > n - pos - 8 - hl) throw DataError(where, "corrupt ROS 1 chunk: record data cut short");
      record(fields(p + pos + 4, hl, where), p + pos + 8 + hl, dl, where, in_chunk);
      pos += 8 + size_t(hl) + dl;
    }
  }

  void record(const std::map<std::string, std::string>& h, const uint8_t* data, size_t n, const std::string& where,
              bool in_chunk) {
    const uint8_t op = field_as<uint8_t>(h, "op", where);
    if (op == kConnection) {
      connection(h, data, n, where);
    } else if (op == kMessage) {
      message(h, data, n, where);
    } else if (op == kChunk) {
      if (in_chunk) throw DataError(where, "corrupt ROS 1 bag: a chunk inside a chunk");
      chunk(h, data, n, where);
    }  // bag header, index data, chunk info: the scan needs none of them
  }
  uint64_t messages() const { return messages_; }

 private:
  struct Conn {
    Connection conn;
    bool wanted = false;
  };

  void connection(const std::map<std::string, std::string>& h, const uint8_t* data, size_t n, const std::string& where) {
    const uint32_t id = field_as<uint32_t>(h, "conn", where);
    if (conns_.count(id)) return;  // repeated after the chunks
    const auto f = fields(data, n, where);
    Conn k;
    k.conn.id = long(id);
    k.conn.topic = h.count("topic") ? h.at("topic") : (f.count("topic") ? f.at("topic") : "");
    k.conn.type = f.count("type") ? f.at("type") : "";
    k.conn.definition = f.count("message_definition") ? f.at("message_definition") : "";
    k.conn.encoding = Encoding::Ros1;
    k.conn.encoding_name = "ros1";
    k.wanted = c_.wants(k.conn);
    conns_[id] = std::move(k);
  }

  void message(const std::map<std::string, std::string>& h, const uint8_t* data, size_t n, const std::string& where) {
    const uint32_t id = field_as<uint32_t>(h, "conn", where);
    const uint64_t t = field_as<uint64_t>(h, "time", where);
    auto it = conns_.find(id);
    if (it == conns_.end()) throw DataError(where, "a message of connection " + std::to_string(id) + ", never declared");
    ++messages_;
    if (!it->second.wanted) return;
    Record r;
    r.log_time_ns = int64_t(t & 0xffffffffu) * 1000000000 + int64_t(t >> 32);  // sec, then nsec
    r.data = data;
    r.size = n;
    c_.take(it->second.conn, r);
  }

  void chunk(const std::map<std::string, std::string>& h, const uint8_t* data, size_t n, const std::string& where) {
    const std::string comp = h.count("compression") ? h.at("compression") : "";
    const uint32_t size = field_as<uint32_t>(h, "size", where);
    if (size > kMaxChunk) throw DataError(where, "corrupt ROS 1 chunk: uncompressed size " + std::to_string(size));
    if (comp == "none") {
      if (size != n) throw DataError(where, "corrupt ROS 1 chunk: its size field differs from its data");
      return records(data, n, 0, true);
    }
    raw_.resize(size);
    unsigned out = size;
    if (comp == "bz2") {
      const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(raw_.data()), &out,
                                                const_cast<char*>(reinterpret_cast<const char*>(data)), unsigned(n), 0, 0);
      if (rc != BZ_OK || out != size) throw DataError(where, "corrupt bz2 chunk (bzip2 error " + std::to_string(rc) + ")");
    } else if (comp == "lz4") {
      const int rc = roslz4_buffToBuffDecompress(const_cast<char*>(reinterpret_cast<const char*>(data)), unsigned(n),
                                                 reinterpret_cast<char*>(raw_.data()), &out);
      if (rc != 0 || out != size) throw DataError(where, "corrupt lz4 chunk (roslz4 error " + std::to_string(rc) + ")");
    } else {
      throw DataError(where, "chunk compression none, bz2 or lz4, got '" + comp + "'");
    }
    std::vector<uint8_t> recs;
    recs.swap(raw_);  // records() of a chunk never reaches chunk() again
    records(recs.data(), recs.size(), 0, true);
    recs.swap(raw_);
  }

  std::string path_;
  const Consumer& c_;
  std::map<uint32_t, Conn> conns_;
  std::vector<uint8_t> raw_;
  uint64_t messages_ = 0;
};

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

void scan_ros1_bag(const std::string& path, const Consumer& c, const ReadOptions& opt) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) throw DataError(path, "cannot open the bag");
  std::fseek(f.get(), 0, SEEK_END);
  const uint64_t file_size = uint64_t(std::ftell(f.get()));
  std::fseek(f.get(), 13, SEEK_SET);  // "#ROSBAG V2.0\n"
  Ros1Scan scan(path, c);
  std::vector<uint8_t> head, data;
  uint64_t pos = 13, reported = 0;
  auto truncated = [&](const std::string& what) {
    const std::string msg = "ROS 1 bag truncated at byte " + std::to_string(pos) + " of " + std::to_string(file_size) +
                            ": " + what;
    if (!opt.allow_truncated) throw DataError(path, msg + " (--allow-truncated reads what precedes)");
    log::warn(path + ": " + msg + "; the " + std::to_string(scan.messages()) + " messages before it are used");
  };
  while (pos < file_size) {
    uint32_t hl = 0, dl = 0;
    if (file_size - pos < 4 || std::fread(&hl, 4, 1, f.get()) != 1) return truncated("a record header cut short");
    if (hl > file_size - pos - 4 || file_size - pos - 4 - hl < 4) return truncated("a record header cut short");
    head.resize(hl);
    if (hl && std::fread(head.data(), 1, hl, f.get()) != hl) throw DataError(path, "read error");
    if (std::fread(&dl, 4, 1, f.get()) != 1) throw DataError(path, "read error");
    if (dl > file_size - pos - 8 - hl) return truncated("a record of " + std::to_string(dl) + " bytes past the end");
    data.resize(dl);
    if (dl && std::fread(data.data(), 1, dl, f.get()) != dl) throw DataError(path, "read error");
    const std::string where = path + " at byte " + std::to_string(pos);
    scan.record(fields(head.data(), head.size(), where), data.data(), data.size(), where, false);
    pos += 8 + uint64_t(hl) + dl;
    if (c.progress && pos - reported > (8u << 20)) {
      c.progress(pos);
      reported = pos;
    }
  }
  if (c.progress) c.progress(file_size);
}

}  // namespace pipescan::ingest
