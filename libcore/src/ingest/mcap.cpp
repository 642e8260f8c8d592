// MCAP, written to its published specification (mcap.dev/spec): a linear scan of the data
// section, chunks decompressed (zstd, lz4 frames or none) and checked by their CRC, so the
// summary section is never needed (a file cut short has none). Schemas "ros1msg" / "ros2msg"
// with message encodings "ros1" / "cdr" are decoded; other channels are listed as unsupported.
#include <libdeflate.h>
#include <lz4frame.h>
#include <zstd.h>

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

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
enum Op : uint8_t { kHeader = 1, kFooter = 2, kSchema = 3, kChannel = 4, kMessage = 5, kChunk = 6, kDataEnd = 15 };
// A record or a chunk's records larger than this is taken for corruption (chunks are ~MBs).
constexpr uint64_t kMaxRecordBytes = uint64_t(4) << 30;

// A bounded view over one record's content.
class Cursor {
 public:
  Cursor(const uint8_t* p, size_t n, const std::string& what) : p_(p), n_(n), what_(what) {}
  template <class T>
  T get(const char* field) {
    T v;
    std::memcpy(&v, take(sizeof v, field), sizeof v);
    return v;
  }
  std::string str(const char* field) {
    const uint32_t n = get<uint32_t>(field);
    const uint8_t* b = take(n, field);
    return std::string(reinterpret_cast<const char*>(b), n);
  }
  const uint8_t* take(size_t n, const char* field) {
    if (n > n_ - pos_)
      throw DataError(what_, std::string("corrupt MCAP record: ") + field + " needs " + std::to_string(n) +
                                 " bytes, " + std::to_string(n_ - pos_) + " left");
    const uint8_t* r = p_ + pos_;
    pos_ += n;
    return r;
  }
  size_t left() const { return n_ - pos_; }
  const uint8_t* here() const { return p_ + pos_; }

 private:
  const uint8_t* p_;
  size_t n_, pos_ = 0;
  std::string what_;
};

struct Schema2 {
  std::string name, encoding, text;
};

class McapScan {
 public:
  McapScan(const std::string& path, const Consumer& c) : path_(path), c_(c) {}

  // One record of the data section or of a chunk.
  void record(uint8_t op, const uint8_t* p, size_t n, uint64_t offset) {
    const std::string where = path_ + " at byte " + std::to_string(offset);
    Cursor cur(p, n, where);
    switch (op) {
      case kSchema: {
        const uint16_t id = cur.get<uint16_t>("schema id");
        Schema2 s;
        s.name = cur.str("schema name");
        s.encoding = cur.str("schema encoding");
        s.text = cur.str("schema data");
        schemas_[id] = std::move(s);
        break;
      }
      case kChannel: channel(cur); break;
      case kMessage: message(cur, where); break;
      case kChunk: chunk(cur, where, offset); break;
      default: break;  // indexes, attachments, metadata, statistics: not needed for a scan
    }
  }
  uint64_t messages() const { return messages_; }

 private:
  struct Chan {
    Connection conn;
    bool wanted = false;
  };

  void channel(Cursor& cur) {
    const uint16_t id = cur.get<uint16_t>("channel id");
    const uint16_t schema_id = cur.get<uint16_t>("channel schema id");
    if (chans_.count(id)) return;  // repeated in the summary section
    Chan ch;
    ch.conn.topic = cur.str("channel topic");
    ch.conn.encoding_name = cur.str("channel message encoding");
    ch.conn.id = id;
    auto s = schemas_.find(schema_id);
    if (s != schemas_.end()) {
      ch.conn.type = s->second.name;
      ch.conn.definition = s->second.text;
    }
    const std::string schema_enc = s == schemas_.end() ? "" : s->second.encoding;
    if (ch.conn.encoding_name == "ros1" && (schema_enc == "ros1msg" || schema_enc.empty())) {
      ch.conn.encoding = Encoding::Ros1;
    } else if (ch.conn.encoding_name == "cdr" && (schema_enc == "ros2msg" || schema_enc.empty())) {
      ch.conn.encoding = Encoding::Cdr;
    } else {
      ch.conn.supported = false;
      ch.conn.encoding_name += " (schema " + (schema_enc.empty() ? std::string("none") : schema_enc) + ")";
    }
    ch.wanted = c_.wants(ch.conn);
    chans_[id] = std::move(ch);
  }

  void message(Cursor& cur, const std::string& where) {
    const uint16_t id = cur.get<uint16_t>("message channel id");
    cur.get<uint32_t>("message sequence");
    Record r;
    r.log_time_ns = int64_t(cur.get<uint64_t>("message log time"));
    cur.get<uint64_t>("message publish time");
    r.size = cur.left();
    r.data = cur.here();
    auto ch = chans_.find(id);
    if (ch == chans_.end()) throw DataError(where, "a message of channel " + std::to_string(id) + ", never declared");
    ++messages_;
    if (ch->second.wanted) c_.take(ch->second.conn, r);
  }

  void chunk(Cursor& cur, const std::string& where, uint64_t offset) {
    cur.get<uint64_t>("chunk start time");
    cur.get<uint64_t>("chunk end time");
    const uint64_t raw_size = cur.get<uint64_t>("chunk uncompressed size");
    const uint32_t crc = cur.get<uint32_t>("chunk uncompressed crc");
    const std::string compression = cur.str("chunk compression");
    const uint64_t n = cur.get<uint64_t>("chunk records length");
    if (n > cur.left()) throw DataError(where, "corrupt MCAP chunk: records longer than the chunk");
    if (raw_size > kMaxRecordBytes) throw DataError(where, "corrupt MCAP chunk: uncompressed size " + std::to_string(raw_size));
    const uint8_t* src = cur.take(size_t(n), "chunk records");
    const uint8_t* recs = src;
    if (compression == "zstd") {
      raw_.resize(size_t(raw_size));
      const size_t got = ZSTD_decompress(raw_.data(), raw_.size(), src, size_t(n));
      if (ZSTD_isError(got) || got != raw_size)
        throw DataError(where, std::string("corrupt zstd chunk: ") + (ZSTD_isError(got) ? ZSTD_getErrorName(got) : "size differs"));
      recs = raw_.data();
    } else if (compression == "lz4") {
      lz4(src, size_t(n), size_t(raw_size), where);
      recs = raw_.data();
    } else if (!compression.empty()) {
      throw DataError(where, "chunk compression zstd, lz4 or none, got '" + compression + "'");
    } else if (n != raw_size) {
      throw DataError(where, "corrupt MCAP chunk: uncompressed records of the wrong size");
    }
    if (crc != 0 && libdeflate_crc32(0, recs, size_t(raw_size)) != crc)
      throw DataError(where, "corrupt MCAP chunk: CRC of its records does not match");
    // Nested record() calls never touch raw_: a chunk inside a chunk is refused.
    Cursor in(recs, size_t(raw_size), where);
    while (in.left() > 0) {
      const uint8_t op = in.get<uint8_t>("chunk record opcode");
      const uint64_t len = in.get<uint64_t>("chunk record length");
      if (len > in.left()) throw DataError(where, "corrupt MCAP chunk: a record longer than the chunk");
      const uint8_t* p = in.take(size_t(len), "chunk record");
      if (op == kChunk) throw DataError(where, "corrupt MCAP chunk: a chunk inside a chunk");
      record(op, p, size_t(len), offset);
    }
  }

  void lz4(const uint8_t* src, size_t n, size_t raw_size, const std::string& where) {
    raw_.resize(raw_size);
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) throw Error("lz4: no decompression context");
    std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> guard(ctx, LZ4F_freeDecompressionContext);
    size_t in_pos = 0, out_pos = 0;
    while (in_pos < n) {
      size_t in_n = n - in_pos, out_n = raw_size - out_pos;
      const size_t rc = LZ4F_decompress(ctx, raw_.data() + out_pos, &out_n, src + in_pos, &in_n, nullptr);
      if (LZ4F_isError(rc)) throw DataError(where, std::string("corrupt lz4 chunk: ") + LZ4F_getErrorName(rc));
      in_pos += in_n;
      out_pos += out_n;
      if (rc == 0) break;
      if (in_n == 0 && out_n == 0) throw DataError(where, "corrupt lz4 chunk: no progress");
    }
    if (out_pos != raw_size) throw DataError(where, "corrupt lz4 chunk: uncompressed size differs");
  }

  std::string path_;
  const Consumer& c_;
  std::map<uint16_t, Schema2> schemas_;
  std::map<uint16_t, Chan> chans_;
  std::vector<uint8_t> raw_;
  uint64_t messages_ = 0;
};

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

void read_mcap(const std::string& path, const Consumer& c, const ReadOptions& opt) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) throw DataError(path, "cannot open the file");
  std::fseek(f.get(), 0, SEEK_END);
  const uint64_t file_size = uint64_t(std::ftell(f.get()));
  std::fseek(f.get(), 0, SEEK_SET);
  uint8_t magic[8];
  if (std::fread(magic, 1, 8, f.get()) != 8 || std::memcmp(magic, kMagic, 8) != 0)
    throw DataError(path, "not an MCAP file (no MCAP magic at its start)");
  McapScan scan(path, c);
  std::vector<uint8_t> buf;
  uint64_t pos = 8, reported = 0;
  auto truncated = [&](const std::string& what) {
    const std::string msg = "MCAP file truncated at byte " + std::to_string(pos) + " of " +
                            std::to_string(file_size) + ": " + what;
    if (!opt.allow_truncated) throw DataError(path, msg + " (--allow-truncated reads what precedes)");
    log::warn(path + ": " + msg + "; the " + std::to_string(scan.messages()) + " messages before it are used");
  };
  for (;;) {
    uint8_t head[9];
    const size_t got = std::fread(head, 1, 9, f.get());
    if (got < 9) {
      truncated(got == 0 ? "no footer record" : "a record header cut short");
      break;
    }
    const uint8_t op = head[0];
    uint64_t len;
    std::memcpy(&len, head + 1, 8);
    if (len > file_size - pos - 9 || len > kMaxRecordBytes) {
      truncated("a record of " + std::to_string(len) + " bytes with " + std::to_string(file_size - pos - 9) + " left");
      break;
    }
    buf.resize(size_t(len));
    if (len && std::fread(buf.data(), 1, size_t(len), f.get()) != len) throw DataError(path, "read error");
    if (op == kFooter || op == kDataEnd) break;  // the summary section repeats what was read
    scan.record(op, buf.data(), buf.size(), pos);
    pos += 9 + len;
    if (c.progress && pos - reported > (8u << 20)) {
      c.progress(pos);
      reported = pos;
    }
  }
  if (c.progress) c.progress(file_size);
}

}  // namespace pipescan::ingest
