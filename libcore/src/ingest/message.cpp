// Message definitions and the ROS 1 / CDR decoder (ingest/message.hpp).
#include "pipescan/core/text.hpp"
#include "pipescan/ingest/message.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <sstream>

#include "pipescan/core/error.hpp"

namespace pipescan::ingest {
namespace {

// Wire size of a primitive (0: string; 8 for ROS 1 time/duration, two 32-bit words).
int primitive_size(const std::string& t) {
  static const std::map<std::string, int> sizes = {
      {"bool", 1},    {"int8", 1},   {"uint8", 1},   {"byte", 1},    {"char", 1},    {"octet", 1},
      {"int16", 2},   {"uint16", 2}, {"int32", 4},   {"uint32", 4},  {"int64", 8},   {"uint64", 8},
      {"float32", 4}, {"float64", 8}, {"string", 0}, {"time", 8},    {"duration", 8}};
  auto it = sizes.find(t);
  return it == sizes.end() ? -1 : it->second;
}
bool is_byte_type(const std::string& t) {
  return t == "uint8" || t == "int8" || t == "byte" || t == "char" || t == "octet";
}


std::string package_of(const std::string& type) {
  const size_t slash = type.find('/');
  return slash == std::string::npos ? "" : type.substr(0, slash);
}

// A field's type token -> FieldDef type, primitive flag and array kind.
void resolve_type(std::string tok, const std::string& package, FieldDef& f, const std::string& source, long line) {
  const size_t br = tok.find('[');
  if (br != std::string::npos) {
    const size_t close = tok.find(']', br);
    if (close == std::string::npos) throw DataError(source, line, "an array type with a closing ], got " + tok);
    const std::string n = tok.substr(br + 1, close - br - 1);
    if (n.empty() || n.rfind("<=", 0) == 0) {
      f.array = -1;  // a sequence, bounded or not: its length is on the wire
    } else {
      char* end = nullptr;
      const long v = std::strtol(n.c_str(), &end, 10);
      if (*end != '\0' || v <= 0 || v > 1000000) throw DataError(source, line, "an array length, got " + tok);
      f.array = int(v);
    }
    tok = tok.substr(0, br);
  }
  const size_t bound = tok.find("<=");  // string<=10
  if (bound != std::string::npos) tok = tok.substr(0, bound);
  if (tok == "wstring") throw DataError(source, line, "wstring fields are not supported");
  if (primitive_size(tok) >= 0) {
    f.type = tok;
    f.primitive = true;
    return;
  }
  f.primitive = false;
  if (tok == "Header") f.type = "std_msgs/Header";
  else if (tok.find('/') != std::string::npos) f.type = normalise_type(tok);
  else f.type = package + "/" + tok;
}

// Splits a definition text into its sections: the root's, then each "MSG: pkg/Type" one.
struct Section {
  std::string type;
  std::vector<std::pair<long, std::string>> lines;
};
std::vector<Section> split_sections(const std::string& root, const std::string& text, const std::string& source) {
  std::vector<Section> out(1);
  out[0].type = root;
  std::istringstream in(text);
  std::string raw;
  long line = 0;
  while (std::getline(in, raw)) {
    ++line;
    std::string l = trim_space(raw);
    if (l.rfind("===", 0) == 0) continue;
    if (l.rfind("MSG:", 0) == 0) {
      out.push_back({normalise_type(trim_space(l.substr(4))), {}});
      continue;
    }
    if (l.rfind("IDL:", 0) == 0) throw DataError(source, line, "an .msg definition, got IDL (ros2idl is not supported)");
    const size_t hash = l.find('#');
    if (hash != std::string::npos) l = trim_space(l.substr(0, hash));
    if (!l.empty()) out.back().lines.push_back({line, l});
  }
  return out;
}

TypeDef parse_section(const Section& s, const std::string& source) {
  TypeDef t;
  t.name = s.type;
  const std::string package = package_of(s.type);
  for (const auto& [line, l] : s.lines) {
    std::istringstream ls(l);
    std::string type_tok, name_tok, rest;
    ls >> type_tok >> name_tok;
    std::getline(ls, rest);
    if (name_tok.empty()) throw DataError(source, line, "a field 'type name', got '" + l + "'");
    // A constant ("uint8 MONO=0", "string X = a"): not on the wire.
    if (name_tok.find('=') != std::string::npos || trim_space(rest).rfind('=', 0) == 0) continue;
    FieldDef f;
    f.name = name_tok;
    resolve_type(type_tok, package, f, source, line);
    t.fields.push_back(std::move(f));
  }
  return t;
}


}  // namespace

std::string normalise_type(const std::string& type_name) {
  std::string t = trim_space(type_name);
  const size_t m = t.find("/msg/");
  if (m != std::string::npos) t = t.substr(0, m) + "/" + t.substr(m + 5);
  return t;
}

std::shared_ptr<const Schema> Schema::parse(const std::string& type_name, const std::string& text,
                                            const std::string& source, Encoding enc) {
  auto s = std::make_shared<Schema>();
  s->root_ = normalise_type(type_name);
  for (const Section& sec : split_sections(s->root_, text, source)) s->types_[sec.type] = parse_section(sec, source);
  // Nested types the text leaves out (a minimal definition): from the built-in ones.
  for (bool added = true; added;) {
    added = false;
    std::vector<std::string> missing;
    for (const auto& [name, def] : s->types_)
      for (const FieldDef& f : def.fields)
        if (!f.primitive && !s->types_.count(f.type)) missing.push_back(f.type);
    for (const std::string& m : missing) {
      if (s->types_.count(m)) continue;
      const std::string text2 = known_definition(m, enc);
      if (text2.empty()) throw DataError(source, "the definition of " + m + " (used by " + s->root_ + "), not in the bag");
      for (const Section& sec : split_sections(m, text2, "built-in " + m)) s->types_[sec.type] = parse_section(sec, source);
      added = true;
    }
  }
  return s;
}

std::shared_ptr<const Schema> Schema::known(const std::string& type_name, Encoding enc) {
  const std::string text = known_definition(normalise_type(type_name), enc);
  if (text.empty()) return nullptr;
  return parse(type_name, text, "built-in " + normalise_type(type_name), enc);
}

const TypeDef* Schema::find(const std::string& name) const {
  auto it = types_.find(name);
  return it == types_.end() ? nullptr : &it->second;
}

const Value* Fields::find(const std::string& path) const {
  auto it = values_.find(lower_ascii(path));
  return it == values_.end() ? nullptr : &it->second;
}

double Fields::number(const std::string& path) const {
  const Value* v = find(path);
  if (!v || v->kind != Value::Kind::Number) throw Error("no numeric field " + path);
  return v->number;
}

namespace {

// A bounded reader over one message's bytes.
class Reader {
 public:
  Reader(const uint8_t* data, size_t size, Encoding enc, const std::string& what)
      : p_(data), size_(size), enc_(enc), what_(what) {
    if (enc == Encoding::Cdr) {
      need(4, "the 4-byte CDR encapsulation header");
      // 0x00 0x01: CDR little-endian (0x00 0x00 big-endian, which ROS 2 does not write).
      if (p_[0] != 0 || (p_[1] != 1 && p_[1] != 3))
        throw DataError(what_, "CDR little-endian data (encapsulation 00 01), got " + hex2(p_[0], p_[1]));
      origin_ = 4;
      pos_ = 4;
    }
  }
  void align(size_t n) {
    if (enc_ != Encoding::Cdr || n <= 1) return;
    const size_t rel = pos_ - origin_;
    const size_t pad = (n - rel % n) % n;
    need(pad, "alignment padding");
    pos_ += pad;
  }
  void need(size_t n, const std::string& field) const {
    if (n > size_ - pos_)
      throw DataError(what_, "message truncated: " + field + " needs " + std::to_string(n) + " bytes at byte " +
                                 std::to_string(pos_) + ", " + std::to_string(size_ - pos_) + " left");
  }
  const uint8_t* take(size_t n, const std::string& field) {
    need(n, field);
    const uint8_t* r = p_ + pos_;
    pos_ += n;
    return r;
  }
  uint32_t u32(const std::string& field) {
    align(4);
    uint32_t v;
    std::memcpy(&v, take(4, field), 4);
    return v;
  }
  double primitive(const std::string& t, const std::string& field) {
    const int n = primitive_size(t);
    align(size_t(n));
    const uint8_t* b = take(size_t(n), field);
    if (t == "bool" || t == "uint8" || t == "byte" || t == "char" || t == "octet") return b[0];
    if (t == "int8") return int8_t(b[0]);
    if (t == "int16") return get<int16_t>(b);
    if (t == "uint16") return get<uint16_t>(b);
    if (t == "int32") return get<int32_t>(b);
    if (t == "uint32") return get<uint32_t>(b);
    if (t == "int64") return double(get<int64_t>(b));
    if (t == "uint64") return double(get<uint64_t>(b));
    if (t == "float32") return get<float>(b);
    return get<double>(b);
  }
  std::string string(const std::string& field) {
    const uint32_t n = u32(field + " length");
    const uint8_t* b = take(n, field);
    size_t len = n;
    if (enc_ == Encoding::Cdr && len > 0 && b[len - 1] == 0) --len;  // CDR counts the NUL
    return std::string(reinterpret_cast<const char*>(b), len);
  }
  size_t left() const { return size_ - pos_; }
  size_t pos() const { return pos_; }
  Encoding enc() const { return enc_; }
  const std::string& what() const { return what_; }

 private:
  template <class T>
  static T get(const uint8_t* b) {
    T v;
    std::memcpy(&v, b, sizeof v);
    return v;
  }
  static std::string hex2(uint8_t a, uint8_t b) {
    char s[8];
    std::snprintf(s, sizeof s, "%02x %02x", a, b);
    return s;
  }
  const uint8_t* p_;
  size_t size_, pos_ = 0, origin_ = 0;
  Encoding enc_;
  std::string what_;
};

void decode_type(const Schema& schema, const TypeDef& t, Reader& r, const std::string& prefix, Fields& out, int depth);

void decode_time(Reader& r, const std::string& path, Fields& out) {
  // ROS 1 time/duration: two 32-bit words, named as ROS 2's builtin_interfaces/Time.
  out.all()[path + ".sec"].number = r.primitive("uint32", path);
  out.all()[path + ".nanosec"].number = r.primitive("uint32", path);
}

void decode_scalar(const Schema& schema, const FieldDef& f, Reader& r, const std::string& path, Fields& out,
                   int depth) {
  if (!f.primitive) {
    const TypeDef* nested = schema.find(f.type);
    if (!nested) throw DataError(r.what(), "the definition of " + f.type);
    decode_type(schema, *nested, r, path + ".", out, depth + 1);
  } else if (f.type == "string") {
    Value& v = out.all()[path];
    v.kind = Value::Kind::Text;
    v.text = r.string(path);
  } else if (f.type == "time" || f.type == "duration") {
    decode_time(r, path, out);
  } else {
    out.all()[path].number = r.primitive(f.type, path);
  }
}

void decode_field(const Schema& schema, const FieldDef& f, Reader& r, const std::string& prefix, Fields& out,
                  int depth) {
  const std::string path = prefix + lower_ascii(f.name);
  if (f.array == 0) return decode_scalar(schema, f, r, path, out, depth);
  const size_t n = f.array > 0 ? size_t(f.array) : r.u32(path + " count");
  // Every element takes at least a byte (an empty nested type excepted), so a count beyond the
  // bytes left is corrupt.
  if (n > r.left() + 1) r.need(n, path + " (" + std::to_string(n) + " elements)");
  if (f.primitive && is_byte_type(f.type)) {
    Value& v = out.all()[path];
    v.kind = Value::Kind::Bytes;
    v.size = n;
    v.bytes = r.take(n, path);
    return;
  }
  if (f.primitive && f.type != "string" && f.type != "time" && f.type != "duration") {
    Value& v = out.all()[path];
    v.kind = Value::Kind::Numbers;
    const int sz = primitive_size(f.type);
    // An empty sequence has no padding after its count (Fast-CDR aligns at the first element).
    if (n > 0) r.align(size_t(sz));
    r.need(n * size_t(sz), path);
    v.numbers.reserve(n);
    for (size_t i = 0; i < n; ++i) v.numbers.push_back(r.primitive(f.type, path));
    return;
  }
  FieldDef e = f;
  e.array = 0;
  for (size_t i = 0; i < n; ++i) decode_scalar(schema, e, r, path + "[" + std::to_string(i) + "]", out, depth);
}

void decode_type(const Schema& schema, const TypeDef& t, Reader& r, const std::string& prefix, Fields& out, int depth) {
  if (depth > 32) throw DataError(r.what(), "message types nested at most 32 deep (" + t.name + ")");
  for (const FieldDef& f : t.fields) decode_field(schema, f, r, prefix, out, depth);
}

}  // namespace

Fields decode(const Schema& schema, Encoding enc, const uint8_t* data, size_t size, const std::string& what) {
  Fields out;
  Reader r(data, size, enc, what);
  decode_type(schema, schema.root(), r, "", out, 0);
  return out;
}

}  // namespace pipescan::ingest
