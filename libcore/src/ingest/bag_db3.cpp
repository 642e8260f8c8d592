// ROS 2 sqlite3 bags (.db3): tables topics (id, name, type, serialization_format) and messages
// (topic_id, timestamp, data), and, from ROS 2 Iron on, message_definitions. Without that
// table the built-in definitions of the well-known types are used (message.hpp).
#include <sqlite3.h>

#include <map>
#include <memory>

#include "pipescan/core/error.hpp"
#include "pipescan/ingest/container.hpp"

namespace pipescan::ingest {
namespace {

struct Db {
  sqlite3* db = nullptr;
  ~Db() { sqlite3_close(db); }
};
struct Stmt {
  sqlite3_stmt* s = nullptr;
  ~Stmt() { sqlite3_finalize(s); }
};

std::string text_col(sqlite3_stmt* s, int i) {
  const unsigned char* t = sqlite3_column_text(s, i);
  return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
}

void prepare(const Db& db, const std::string& path, const char* sql, Stmt& st) {
  if (sqlite3_prepare_v2(db.db, sql, -1, &st.s, nullptr) != SQLITE_OK)
    throw DataError(path, std::string("not a ROS 2 sqlite3 bag (") + sqlite3_errmsg(db.db) + ")");
}

// message_definitions (ROS 2 Iron and later): type -> .msg text, when the table exists.
std::map<std::string, std::string> definitions(const Db& db, const std::string& path) {
  std::map<std::string, std::string> out;
  Stmt st;
  if (sqlite3_prepare_v2(db.db, "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
                         -1, &st.s, nullptr) != SQLITE_OK)
    return out;
  int rc;
  while ((rc = sqlite3_step(st.s)) == SQLITE_ROW)
    if (text_col(st.s, 1) == "ros2msg") out[text_col(st.s, 0)] = text_col(st.s, 2);
  if (rc != SQLITE_DONE) throw DataError(path, std::string("corrupt sqlite3 bag: ") + sqlite3_errmsg(db.db));
  return out;
}

}  // namespace

void read_db3(const std::string& path, const Consumer& c, const ReadOptions&) {
  Db db;
  if (sqlite3_open_v2(path.c_str(), &db.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    throw DataError(path, std::string("cannot open the sqlite3 bag: ") + sqlite3_errmsg(db.db));
  const std::map<std::string, std::string> defs = definitions(db, path);
  std::map<long, std::pair<Connection, bool>> conns;
  {
    Stmt st;
    prepare(db, path, "SELECT id, name, type, serialization_format FROM topics ORDER BY id", st);
    int rc;
    while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
      Connection k;
      k.id = sqlite3_column_int64(st.s, 0);
      k.topic = text_col(st.s, 1);
      k.type = text_col(st.s, 2);
      k.encoding_name = text_col(st.s, 3);
      k.encoding = Encoding::Cdr;
      k.supported = k.encoding_name == "cdr";
      auto d = defs.find(k.type);
      if (d != defs.end()) k.definition = d->second;
      const bool want = c.wants(k);
      conns[k.id] = {std::move(k), want};
    }
    if (rc != SQLITE_DONE) throw DataError(path, std::string("corrupt sqlite3 bag: ") + sqlite3_errmsg(db.db));
  }
  Stmt st;
  prepare(db, path, "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id", st);
  uint64_t bytes = 0, reported = 0;
  int rc;
  while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
    auto it = conns.find(long(sqlite3_column_int64(st.s, 0)));
    if (it == conns.end())
      throw DataError(path, "a message of topic id " + std::to_string(sqlite3_column_int64(st.s, 0)) +
                                ", which the topics table does not list");
    if (!it->second.second) continue;
    Record r;
    r.log_time_ns = sqlite3_column_int64(st.s, 1);
    r.data = static_cast<const uint8_t*>(sqlite3_column_blob(st.s, 2));
    r.size = size_t(sqlite3_column_bytes(st.s, 2));
    c.take(it->second.first, r);
    bytes += r.size;
    if (c.progress && bytes - reported > (8u << 20)) {
      c.progress(bytes);
      reported = bytes;
    }
  }
  if (rc != SQLITE_DONE) throw DataError(path, std::string("corrupt sqlite3 bag: ") + sqlite3_errmsg(db.db));
  if (c.progress) c.progress(bytes);
}

}  // namespace pipescan::ingest
