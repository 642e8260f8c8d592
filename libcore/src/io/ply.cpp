#include "pipescan/io/ply.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "pipescan/core/error.hpp"

namespace pipescan::io {

std::optional<PlyType> parse_ply_type(const std::string& s) {
  if (s == "char" || s == "int8") return PlyType::Int8;
  if (s == "uchar" || s == "uint8") return PlyType::UInt8;
  if (s == "short" || s == "int16") return PlyType::Int16;
  if (s == "ushort" || s == "uint16") return PlyType::UInt16;
  if (s == "int" || s == "int32") return PlyType::Int32;
  if (s == "uint" || s == "uint32") return PlyType::UInt32;
  if (s == "float" || s == "float32") return PlyType::Float32;
  if (s == "double" || s == "float64") return PlyType::Float64;
  return std::nullopt;
}

size_t ply_type_size(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8: return 1;
    case PlyType::Int16:
    case PlyType::UInt16: return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 0;
}

const PlyScalar* PlyData::scalar(const std::string& name) const {
  for (const PlyScalar& s : scalars)
    if (s.name == name) return &s;
  return nullptr;
}

namespace {

// ---------------------------------------------------------------------------------------------
// Shared by the writers

constexpr size_t kFlushBytes = size_t(1) << 20;  // write in 1 MiB chunks, not per vertex
// The stream writer's padding comment; the reader drops it so a streamed file reads back with
// exactly the comments it was given.
constexpr const char* kPadTag = "pipescan-header-padding";
constexpr char kPadFill = '.';
// The placeholder count "0" has one digit and a size_t has at most 20, so 19 spare bytes let the
// header be rewritten in place for any count the writer can reach (10^12 needs 12).
constexpr size_t kCountReserve = 19;

// Names the reader would take for position or colour: a scalar with one of them would not read
// back as the same scalar.
constexpr const char* kReservedNames[] = {"x",  "y", "z", "red",         "green",         "blue",
                                          "r",  "g", "b", "diffuse_red", "diffuse_green", "diffuse_blue"};

bool valid_name(const std::string& s) {
  if (s.empty()) return false;
  for (unsigned char c : s)
    if (c <= ' ' || c == 0x7f) return false;
  return true;
}

void check_layout(const std::string& path, const std::vector<std::string>& names,
                  const std::vector<std::string>& comments) {
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string& n = names[i];
    if (!valid_name(n))
      throw DataError(path, "invalid scalar property name '" + n + "' (must be non-empty, without spaces)");
    for (const char* r : kReservedNames)
      if (n == r) throw DataError(path, "scalar property name '" + n + "' clashes with a position or colour property");
    for (size_t j = 0; j < i; ++j)
      if (names[j] == n) throw DataError(path, "duplicate scalar property name '" + n + "'");
  }
  for (const std::string& c : comments)
    if (c.find_first_of("\r\n") != std::string::npos)
      throw DataError(path, "comment contains a line break: '" + c + "'");
}

// `pad_fill`: nullopt writes no padding line; otherwise that many filler characters.
std::string build_header(PlyFormat format, size_t vertices, bool has_rgb, const std::vector<std::string>& names,
                         const std::vector<std::string>& comments, std::optional<size_t> faces,
                         std::optional<size_t> pad_fill) {
  std::string h = "ply\nformat ";
  h += format == PlyFormat::Ascii ? "ascii" : "binary_little_endian";
  h += " 1.0\n";
  for (const std::string& c : comments) h += c.empty() ? "comment\n" : "comment " + c + "\n";
  if (pad_fill) {
    h += "comment ";
    h += kPadTag;
    h.append(*pad_fill, kPadFill);
    h += '\n';
  }
  h += "element vertex " + std::to_string(vertices) + "\n";
  h += "property float x\nproperty float y\nproperty float z\n";
  if (has_rgb) h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  for (const std::string& n : names) h += "property float " + n + "\n";
  if (faces) {
    h += "element face " + std::to_string(*faces) + "\n";
    h += "property list uchar int vertex_indices\n";
  }
  h += "end_header\n";
  return h;
}

std::string describe_non_finite(float v) { return std::isnan(v) ? "NaN" : "infinite"; }

void check_vertex(const std::string& path, size_t index, const float* xyz, const float* scalars,
                  const std::vector<std::string>& names) {
  static const char* axis[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(xyz[k]))
      throw DataError(path, "vertex " + std::to_string(index) + ": " + axis[k] + " coordinate is " +
                                describe_non_finite(xyz[k]));
  for (size_t k = 0; k < names.size(); ++k)
    if (!std::isfinite(scalars[k]))
      throw DataError(path, "vertex " + std::to_string(index) + ": scalar '" + names[k] + "' is " +
                                describe_non_finite(scalars[k]));
}

// Explicit little-endian bytes so the output does not depend on the host.
void put_u32le(std::string& out, uint32_t v) {
  const char b[4] = {char(v & 0xff), char((v >> 8) & 0xff), char((v >> 16) & 0xff), char((v >> 24) & 0xff)};
  out.append(b, 4);
}

void put_f32(std::string& out, float f, PlyFormat format, bool last) {
  if (format == PlyFormat::Ascii) {
    char tmp[32];
    // Shortest representation that parses back to the same float: exact and deterministic.
    auto r = std::to_chars(tmp, tmp + sizeof tmp, f);
    out.append(tmp, r.ptr);
    out += last ? '\n' : ' ';
  } else {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    put_u32le(out, u);
  }
}

void encode_vertex(std::string& out, PlyFormat format, const float* xyz, const uint8_t* rgb, const float* scalars,
                   size_t n_scalars) {
  for (int k = 0; k < 3; ++k) put_f32(out, xyz[k], format, k == 2 && !rgb && n_scalars == 0);
  if (rgb) {
    if (format == PlyFormat::Ascii) {
      for (int k = 0; k < 3; ++k) {
        out += std::to_string(unsigned(rgb[k]));
        out += (k == 2 && n_scalars == 0) ? '\n' : ' ';
      }
    } else {
      out.append(reinterpret_cast<const char*>(rgb), 3);
    }
  }
  for (size_t k = 0; k < n_scalars; ++k) put_f32(out, scalars[k], format, k + 1 == n_scalars);
}

void encode_face(std::string& out, PlyFormat format, const std::array<int32_t, 3>& f) {
  if (format == PlyFormat::Ascii) {
    out += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) + "\n";
  } else {
    out += char(3);
    for (int32_t v : f) put_u32le(out, uint32_t(v));
  }
}

// ---------------------------------------------------------------------------------------------
// Reader

bool is_float_type(PlyType t) { return t == PlyType::Float32 || t == PlyType::Float64; }

struct Property {
  std::string name;
  PlyType type = PlyType::Float32;
  bool is_list = false;
  PlyType count_type = PlyType::UInt8;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> props;
};

enum class Encoding { Ascii, BinaryLE, BinaryBE };

bool host_is_little_endian() {
  const uint16_t one = 1;
  unsigned char c;
  std::memcpy(&c, &one, 1);
  return c == 1;
}

// Buffered input serving header lines, ASCII tokens and raw binary reads from one FILE*.
class Input {
 public:
  explicit Input(const std::string& path) : path_(path), buf_(size_t(1) << 20) {
    fp_ = std::fopen(path.c_str(), "rb");
    if (!fp_) throw DataError(path, std::string("cannot open: ") + std::strerror(errno));
  }
  ~Input() { std::fclose(fp_); }
  Input(const Input&) = delete;
  Input& operator=(const Input&) = delete;

  long line() const { return line_; }

  // One line without its LF (and CR); false at end of file with nothing read.
  bool read_line(std::string& s, size_t max_len) {
    s.clear();
    bool any = false;
    for (;;) {
      if (pos_ == len_ && !fill()) break;
      any = true;
      const char* start = buf_.data() + pos_;
      const char* nl = static_cast<const char*>(std::memchr(start, '\n', len_ - pos_));
      const size_t take = nl ? size_t(nl - start) : len_ - pos_;
      s.append(start, take);
      pos_ += take;
      if (nl) {
        ++pos_;
        ++line_;
        break;
      }
      if (s.size() > max_len) return true;  // caller reports the over-long line
    }
    if (!s.empty() && s.back() == '\r') s.pop_back();
    return any;
  }

  // Next whitespace-separated token; false at end of file. token_line() is where it started.
  bool token(std::string& s) {
    s.clear();
    for (;;) {
      if (pos_ == len_ && !fill()) return false;
      const char c = buf_[pos_];
      if (!is_space(c)) break;
      if (c == '\n') ++line_;
      ++pos_;
    }
    token_line_ = line_;
    for (;;) {
      if (pos_ == len_ && !fill()) return true;
      const char c = buf_[pos_];
      if (is_space(c)) return true;  // the delimiter is left for the next call to count
      s += c;
      ++pos_;
    }
  }
  long token_line() const { return token_line_; }

  bool read(void* dst, size_t n) {
    char* out = static_cast<char*>(dst);
    while (n) {
      if (pos_ == len_ && !fill()) return false;
      const size_t k = std::min(n, len_ - pos_);
      std::memcpy(out, buf_.data() + pos_, k);
      pos_ += k;
      out += k;
      n -= k;
    }
    return true;
  }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

  bool fill() {
    if (eof_) return false;
    len_ = std::fread(buf_.data(), 1, buf_.size(), fp_);
    pos_ = 0;
    if (len_ == 0) {
      if (std::ferror(fp_)) throw DataError(path_, std::string("read error: ") + std::strerror(errno));
      eof_ = true;
      return false;
    }
    return true;
  }

  std::string path_;
  std::FILE* fp_ = nullptr;
  std::vector<char> buf_;
  size_t pos_ = 0, len_ = 0;
  bool eof_ = false;
  long line_ = 1;
  long token_line_ = 0;
};

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

bool parse_u64(const std::string& s, uint64_t& v) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::string plural_of(const std::string& element) {
  if (element == "vertex") return "vertices";
  if (element == "face") return "faces";
  return "'" + element + "' elements";
}

// Reads one property value at a time in the file's encoding; false at end of file.
class BodyReader {
 public:
  BodyReader(Input& in, Encoding enc, const std::string& path)
      : in_(in), enc_(enc), path_(path),
        swap_((enc == Encoding::BinaryBE) == host_is_little_endian()) {}

  bool value(PlyType t, const std::string& prop, double& v) {
    if (enc_ == Encoding::Ascii) return ascii_value(t, prop, v);
    unsigned char b[8];
    const size_t n = ply_type_size(t);
    if (!in_.read(b, n)) return false;
    if (swap_) std::reverse(b, b + n);
    switch (t) {
      case PlyType::Int8: v = decode<int8_t>(b); break;
      case PlyType::UInt8: v = decode<uint8_t>(b); break;
      case PlyType::Int16: v = decode<int16_t>(b); break;
      case PlyType::UInt16: v = decode<uint16_t>(b); break;
      case PlyType::Int32: v = decode<int32_t>(b); break;
      case PlyType::UInt32: v = decode<uint32_t>(b); break;
      case PlyType::Float32: v = decode<float>(b); break;
      case PlyType::Float64: v = decode<double>(b); break;
    }
    return true;
  }

  // A list length: a non-negative integer.
  bool count(const Property& p, uint64_t& n) {
    double v;
    if (!value(p.count_type, p.name, v)) return false;
    if (!(v >= 0) || v != std::floor(v)) fail("bad list length '" + last_text(v) + "' for property '" + p.name + "'");
    n = uint64_t(v);
    return true;
  }

  // Where an error in the value just read sits: the line for ASCII, nothing for binary.
  [[noreturn]] void fail(const std::string& what) const {
    if (enc_ == Encoding::Ascii) throw DataError(path_, in_.token_line(), what);
    throw DataError(path_, what);
  }

 private:
  template <typename T>
  static double decode(const unsigned char* b) {
    T x;
    std::memcpy(&x, b, sizeof x);
    return double(x);
  }

  std::string last_text(double v) const {
    if (enc_ == Encoding::Ascii) return tok_;
    char tmp[32];
    auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    return std::string(tmp, r.ptr);
  }

  bool ascii_value(PlyType t, const std::string& prop, double& v) {
    if (!in_.token(tok_)) return false;
    const char* b = tok_.data();
    const char* e = b + tok_.size();
    if (b != e && *b == '+') ++b;  // from_chars rejects a leading '+', which some writers emit
    std::from_chars_result r{};
    if (t == PlyType::Float32) {
      // Parsed as float directly: going through double could round twice and miss the value
      // our own writer's shortest form denotes.
      float f = 0;
      r = std::from_chars(b, e, f);
      v = f;
    }
    if (t != PlyType::Float32 || r.ec == std::errc::result_out_of_range) r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e) fail("bad value '" + tok_ + "' for property '" + prop + "'");
    if (!is_float_type(t) && v != std::floor(v))
      fail("bad value '" + tok_ + "' for integer property '" + prop + "'");
    return true;
  }

  Input& in_;
  Encoding enc_;
  const std::string& path_;
  bool swap_;
  std::string tok_;
};

uint8_t to_colour(double v, PlyType t) {
  // Float colours are taken as 0..1 (the PLY convention where they appear), integers as 0..255.
  if (is_float_type(t)) v *= 255.0;
  if (!(v > 0)) return 0;  // also NaN
  if (v >= 255) return 255;
  return uint8_t(std::lround(v));
}

bool is_pad_comment(const std::string& c) {
  const size_t n = std::strlen(kPadTag);
  if (c.compare(0, n, kPadTag) != 0) return false;
  return std::all_of(c.begin() + long(n), c.end(), [](char ch) { return ch == kPadFill; });
}

// ---- read_ply's stages

struct PlyHeader {
  Encoding enc = Encoding::Ascii;
  std::vector<Element> elements;
  std::vector<std::string> comments;  // without the writers' padding comments
};

// One "property ..." header line (its tokens `t`): a scalar or a list with its count type.
Property parse_property(const std::vector<std::string>& t, const std::string& line, const std::string& path, long ln) {
  Property p;
  if (t.size() >= 2 && t[1] == "list") {
    if (t.size() != 5) throw DataError(path, ln, "bad list property line '" + line + "'");
    auto ct = parse_ply_type(t[2]);
    if (!ct) throw DataError(path, ln, "unsupported property type '" + t[2] + "'");
    if (is_float_type(*ct)) throw DataError(path, ln, "unsupported list length type '" + t[2] + "'");
    auto it = parse_ply_type(t[3]);
    if (!it) throw DataError(path, ln, "unsupported property type '" + t[3] + "'");
    p.is_list = true;
    p.count_type = *ct;
    p.type = *it;
    p.name = t[4];
  } else {
    if (t.size() != 3) throw DataError(path, ln, "bad property line '" + line + "'");
    auto pt = parse_ply_type(t[1]);
    if (!pt) throw DataError(path, ln, "unsupported property type '" + t[1] + "'");
    p.type = *pt;
    p.name = t[2];
  }
  return p;
}

// The magic and the header up to end_header; throws DataError naming the line otherwise.
PlyHeader read_header(Input& in, const std::string& path) {
  std::string line;
  constexpr size_t kMaxHeaderLine = 64 * 1024;  // a binary file fed by mistake must not be slurped as one line

  const bool got = in.read_line(line, kMaxHeaderLine);
  const size_t end = line.find_last_not_of(" \t");  // tolerate trailing blanks after the magic
  if (!got || line.size() > kMaxHeaderLine || end == std::string::npos || line.compare(0, end + 1, "ply") != 0)
    throw DataError(path, "not a PLY file (missing 'ply' magic)");

  PlyHeader h;
  std::optional<Encoding> enc;
  std::vector<Element>& elements = h.elements;
  bool ended = false;
  for (;;) {
    const long ln = in.line();
    if (!in.read_line(line, kMaxHeaderLine)) break;
    if (line.size() > kMaxHeaderLine) throw DataError(path, ln, "header line too long");
    const std::vector<std::string> t = split_ws(line);
    if (t.empty()) continue;
    const std::string& kw = t[0];
    if (kw == "end_header") {
      ended = true;
      break;
    }
    if (kw == "comment") {
      const size_t at = line.find("comment") + 7;
      std::string text = at < line.size() ? line.substr(at + 1) : "";
      if (!is_pad_comment(text)) h.comments.push_back(std::move(text));
    } else if (kw == "obj_info") {
      // informational only
    } else if (kw == "format") {
      if (t.size() != 3) throw DataError(path, ln, "bad format line '" + line + "'");
      if (t[1] == "ascii") enc = Encoding::Ascii;
      else if (t[1] == "binary_little_endian") enc = Encoding::BinaryLE;
      else if (t[1] == "binary_big_endian") enc = Encoding::BinaryBE;
      else throw DataError(path, ln, "unsupported format '" + t[1] + "'");
    } else if (kw == "element") {
      Element e;
      if (t.size() != 3 || !parse_u64(t[2], e.count)) throw DataError(path, ln, "bad element line '" + line + "'");
      e.name = t[1];
      elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (elements.empty()) throw DataError(path, ln, "property before any element");
      elements.back().props.push_back(parse_property(t, line, path, ln));
    } else {
      throw DataError(path, ln, "unexpected header line '" + line + "'");
    }
  }
  if (!ended) throw DataError(path, "truncated header (no end_header line)");
  if (!enc) throw DataError(path, "header has no format line");
  h.enc = *enc;
  return h;
}

// What each vertex property feeds: >= 0 a scalar's index, else one of these.
enum Role : int { kSkip = -1, kX = -2, kY = -3, kZ = -4, kR = -5, kG = -6, kB = -7 };

struct VertexLayout {
  const Element* vertex = nullptr;
  std::vector<int> roles;  // per vertex property
  bool has_rgb = false;
};

// The vertex element's x y z, colour (the first complete set of names) and scalars (every other
// non-list property, added to d.scalars in file order).
VertexLayout vertex_layout(const PlyHeader& h, const std::string& path, PlyData& d) {
  VertexLayout lay;
  for (const Element& e : h.elements)
    if (e.name == "vertex") {
      lay.vertex = &e;
      break;
    }
  if (!lay.vertex) throw DataError(path, "no vertex element");
  const Element* vertex = lay.vertex;
  std::vector<int>& roles = lay.roles;
  roles.assign(vertex->props.size(), kSkip);
  auto find = [&](const char* name) -> int {
    for (size_t i = 0; i < vertex->props.size(); ++i)
      if (!vertex->props[i].is_list && vertex->props[i].name == name && roles[i] == kSkip) return int(i);
    return -1;
  };
  const char* axis[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const int i = find(axis[k]);
    if (i < 0) throw DataError(path, std::string("vertex element lacks property '") + axis[k] + "'");
    roles[size_t(i)] = kX - k;
  }
  static const char* colour_sets[][3] = {
      {"red", "green", "blue"}, {"r", "g", "b"}, {"diffuse_red", "diffuse_green", "diffuse_blue"}};
  for (const auto& set : colour_sets) {
    const int r = find(set[0]), g = find(set[1]), b = find(set[2]);
    if (r >= 0 && g >= 0 && b >= 0) {
      roles[size_t(r)] = kR;
      roles[size_t(g)] = kG;
      roles[size_t(b)] = kB;
      lay.has_rgb = true;
      break;
    }
  }
  for (size_t i = 0; i < vertex->props.size(); ++i) {
    if (roles[i] != kSkip || vertex->props[i].is_list) continue;
    roles[i] = int(d.scalars.size());
    d.scalars.push_back(PlyScalar{vertex->props[i].name, {}});
  }
  return lay;
}

// Every element's rows in header order: vertices into d, faces (fanned into triangles) into
// d.faces, other elements read and dropped.
void read_body(Input& in, const PlyHeader& h, const VertexLayout& lay, const std::string& path, PlyData& d) {
  const Element* vertex = lay.vertex;
  const uint64_t n_vertices = vertex->count;
  // A bogus header count must not turn into a giant allocation before a single byte is read.
  const size_t reserve = size_t(std::min<uint64_t>(n_vertices, uint64_t(1) << 22));
  d.xyz.reserve(reserve);
  if (lay.has_rgb) d.rgb.reserve(reserve);
  for (PlyScalar& s : d.scalars) s.values.reserve(reserve);

  BodyReader body(in, h.enc, path);
  std::vector<int64_t> polygon;
  double v = 0;
  for (const Element& e : h.elements) {
    const bool is_vertex = &e == vertex;
    const bool is_face = e.name == "face" && !is_vertex;
    int index_prop = -1;
    if (is_face) {
      for (size_t i = 0; i < e.props.size(); ++i)
        if (e.props[i].is_list && (e.props[i].name == "vertex_indices" || e.props[i].name == "vertex_index")) {
          index_prop = int(i);
          break;
        }
      if (index_prop < 0) throw DataError(path, "face element lacks a 'vertex_indices' list");
    }
    // Records of an element without properties are empty: nothing to read however many the
    // header claims (2^64 - 1 of them would loop for ever).
    if (e.props.empty()) continue;
    for (uint64_t idx = 0; idx < e.count; ++idx) {
      auto truncated = [&]() {
        return DataError(path, "truncated body: expected " + std::to_string(e.count) + " " + plural_of(e.name) +
                                   ", got " + std::to_string(idx));
      };
      std::array<float, 3> xyz{};
      std::array<uint8_t, 3> rgb{};
      for (size_t p = 0; p < e.props.size(); ++p) {
        const Property& prop = e.props[p];
        if (prop.is_list) {
          uint64_t len;
          if (!body.count(prop, len)) throw truncated();
          const bool indices = is_face && int(p) == index_prop;
          if (indices) polygon.clear();
          for (uint64_t j = 0; j < len; ++j) {
            if (!body.value(prop.type, prop.name, v)) throw truncated();
            if (!indices) continue;
            if (!(v >= 0) || v >= double(n_vertices) || v > double(std::numeric_limits<int32_t>::max())) {
              char tmp[32];
              auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
              body.fail("face " + std::to_string(idx) + ": vertex index " + std::string(tmp, r.ptr) +
                        " is out of range [0, " + std::to_string(n_vertices) + ")");
            }
            polygon.push_back(int64_t(v));
          }
          if (indices)
            for (size_t j = 2; j < polygon.size(); ++j)  // fan: (0, j-1, j); fewer than 3 corners add nothing
              d.faces.push_back({int32_t(polygon[0]), int32_t(polygon[j - 1]), int32_t(polygon[j])});
          continue;
        }
        if (!body.value(prop.type, prop.name, v)) throw truncated();
        if (!is_vertex) continue;
        const int role = lay.roles[p];
        if (role >= 0) d.scalars[size_t(role)].values.push_back(float(v));
        else if (role == kX || role == kY || role == kZ) xyz[size_t(kX - role)] = float(v);
        else if (role == kR || role == kG || role == kB) rgb[size_t(kR - role)] = to_colour(v, prop.type);
      }
      if (is_vertex) {
        d.xyz.push_back(xyz);
        if (lay.has_rgb) d.rgb.push_back(rgb);
      }
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------

void write_ply(const std::string& path, const PlyData& data, PlyFormat format) {
  const size_t n = data.xyz.size();
  std::vector<std::string> names;
  for (const PlyScalar& s : data.scalars) names.push_back(s.name);
  check_layout(path, names, data.comments);
  if (!data.rgb.empty() && data.rgb.size() != n)
    throw DataError(path, "rgb has " + std::to_string(data.rgb.size()) + " entries for " + std::to_string(n) +
                              " vertices");
  for (const PlyScalar& s : data.scalars)
    if (s.values.size() != n)
      throw DataError(path, "scalar '" + s.name + "' has " + std::to_string(s.values.size()) + " values for " +
                                std::to_string(n) + " vertices");
  std::vector<float> row(names.size());
  // Everything is checked before the temp file exists, so a rejected cloud leaves no trace.
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 0; k < names.size(); ++k) row[k] = data.scalars[k].values[i];
    check_vertex(path, i, data.xyz[i].data(), row.data(), names);
  }
  for (size_t f = 0; f < data.faces.size(); ++f)
    for (int32_t v : data.faces[f])
      if (v < 0 || uint64_t(v) >= n)
        throw DataError(path, "face " + std::to_string(f) + ": vertex index " + std::to_string(v) +
                                  " is out of range [0, " + std::to_string(n) + ")");

  const bool has_faces = !data.faces.empty();
  AtomicFile file(path);
  std::string buf = build_header(format, n, !data.rgb.empty(), names, data.comments,
                                 has_faces ? std::optional<size_t>(data.faces.size()) : std::nullopt, std::nullopt);
  buf.reserve(kFlushBytes + 4096);
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 0; k < names.size(); ++k) row[k] = data.scalars[k].values[i];
    encode_vertex(buf, format, data.xyz[i].data(), data.rgb.empty() ? nullptr : data.rgb[i].data(), row.data(),
                  names.size());
    if (buf.size() >= kFlushBytes) {
      file.write(buf);
      buf.clear();
    }
  }
  for (const auto& f : data.faces) {
    encode_face(buf, format, f);
    if (buf.size() >= kFlushBytes) {
      file.write(buf);
      buf.clear();
    }
  }
  file.write(buf);
  file.commit();
}

PlyData read_ply(const std::string& path) {
  Input in(path);
  PlyHeader header = read_header(in, path);
  PlyData d;
  d.comments = std::move(header.comments);
  const VertexLayout layout = vertex_layout(header, path, d);
  read_body(in, header, layout, path, d);
  return d;
}

// ---------------------------------------------------------------------------------------------

PlyStreamWriter::PlyStreamWriter(const std::string& path, bool has_rgb, std::vector<std::string> scalar_names,
                                 PlyFormat format, std::vector<std::string> comments, bool with_faces)
    : file_(path),
      has_rgb_(has_rgb),
      scalar_names_(std::move(scalar_names)),
      format_(format),
      comments_(std::move(comments)),
      with_faces_(with_faces) {
  check_layout(file_.target(), scalar_names_, comments_);  // on throw, file_ removes its temp file
  header_bytes_ = header_text(0, 0, 0).size() + kCountReserve * (with_faces_ ? 2 : 1);
  file_.write(header_text(0, 0, header_bytes_));
  buf_.reserve(kFlushBytes + 4096);
}

std::string PlyStreamWriter::header_text(size_t count, size_t faces, size_t pad_to) const {
  std::optional<size_t> f;  // (gcc 12 warns maybe-uninitialized on the conditional-operator form)
  if (with_faces_) f.emplace(faces);
  const std::string shortest = build_header(format_, count, has_rgb_, scalar_names_, comments_, f, 0);
  if (pad_to == 0) return shortest;
  if (shortest.size() > pad_to)
    throw DataError(file_.target(), "vertex count " + std::to_string(count) + " does not fit the reserved header");
  return build_header(format_, count, has_rgb_, scalar_names_, comments_, f, pad_to - shortest.size());
}

void PlyStreamWriter::flush_if_full() {
  if (buf_.size() >= kFlushBytes) {
    file_.write(buf_);
    buf_.clear();
  }
}

void PlyStreamWriter::add(float x, float y, float z, const uint8_t* rgb, const float* scalars) {
  if (!file_.get()) throw DataError(file_.target(), "add() after finish()");
  if (faces_) throw DataError(file_.target(), "add() after add_face(): vertices come first");
  if (has_rgb_ && !rgb) throw DataError(file_.target(), "vertex " + std::to_string(count_) + ": rgb missing");
  if (!scalar_names_.empty() && !scalars)
    throw DataError(file_.target(), "vertex " + std::to_string(count_) + ": scalars missing");
  const float xyz[3] = {x, y, z};
  check_vertex(file_.target(), count_, xyz, scalars, scalar_names_);
  encode_vertex(buf_, format_, xyz, has_rgb_ ? rgb : nullptr, scalars, scalar_names_.size());
  ++count_;
  flush_if_full();
}

void PlyStreamWriter::add_face(int32_t a, int32_t b, int32_t c) {
  if (!file_.get()) throw DataError(file_.target(), "add_face() after finish()");
  if (!with_faces_) throw DataError(file_.target(), "add_face() on a writer made without faces");
  for (int32_t v : {a, b, c})
    if (v < 0 || size_t(v) >= count_)
      throw DataError(file_.target(), "face " + std::to_string(faces_) + ": vertex index " + std::to_string(v) +
                                          " out of range (" + std::to_string(count_) + " vertices)");
  encode_face(buf_, format_, {a, b, c});
  ++faces_;
  flush_if_full();
}

void PlyStreamWriter::finish() {
  if (!file_.get()) throw DataError(file_.target(), "finish() called twice");
  file_.write(buf_);
  buf_.clear();
  buf_.shrink_to_fit();
  const std::string header = header_text(count_, faces_, header_bytes_);
  std::FILE* fp = file_.get();
  // Same byte length as the placeholder header, so it overwrites it exactly.
  if (std::fflush(fp) != 0 || std::fseek(fp, 0, SEEK_SET) != 0)
    throw DataError(file_.target(), std::string("cannot rewrite the header: ") + std::strerror(errno));
  file_.write(header);
  file_.commit();
}

}  // namespace pipescan::io
