// fuzz_seeds: writes the fuzz targets' seed corpora (one folder per target) from a small simulated
// deployment, an RFID training run with its gptrain model, triangulate's points.ply of the first,
// the scene files and align.json seeds: every input kept small (a fuzz input of a few KB runs
// thousands of times a second), each a valid file of its kind, plus variants the readers must
// take (CRLF, BOM, extra columns, ASCII and big-endian PLY, every PNG colour type, bit depth, row
// filter, interlace, palette, tRNS, split IDAT). Run by tests/fuzz/run.sh; nothing is committed.
//
//   fuzz_seeds <out> <lab deployment> <rfid deployment> <model.json> <points.ply> <file.yml|align.json>...
#include <libdeflate.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/io/read_file.hpp"

namespace fs = std::filesystem;
using namespace pipescan;
using Bytes = std::vector<uint8_t>;

namespace {

std::string g_out;

void put(const std::string& target, const std::string& name, const std::string& bytes) {
  fs::create_directories(g_out + "/" + target);
  std::ofstream f(g_out + "/" + target + "/" + name, std::ios::binary);
  f.write(bytes.data(), std::streamsize(bytes.size()));
  if (!f) throw Error("cannot write seed " + target + "/" + name);
}
void put(const std::string& target, const std::string& name, const Bytes& bytes) {
  put(target, name, std::string(bytes.begin(), bytes.end()));
}

// The first `lines` lines of a text file.
std::string head(const std::string& path, int lines) {
  std::istringstream in(io::read_file(path));
  std::string out, line;
  for (int i = 0; i < lines && std::getline(in, line); ++i) out += line + "\n";
  return out;
}

// A CSV seed and its variants: CRLF line ends, a BOM, an extra column.
void csv_seeds(const std::string& target, const std::string& name, const std::string& text) {
  put(target, name, text);
  std::string crlf;
  for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  put(target, "crlf_" + name, crlf);
  put(target, "bom_" + name, "\xEF\xBB\xBF" + text);
  std::istringstream in(text);
  std::string extra, line;
  for (bool first = true; std::getline(in, line); first = false) extra += line + (first ? ",note\n" : ",x\n");
  put(target, "extra_" + name, extra);
}

// ---- PNG

void be32(Bytes& b, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(uint8_t(v >> s));
}
void chunk(Bytes& png, const char* type, const Bytes& body) {
  be32(png, uint32_t(body.size()));
  const size_t at = png.size();
  png.insert(png.end(), type, type + 4);
  png.insert(png.end(), body.begin(), body.end());
  be32(png, libdeflate_crc32(0, png.data() + at, png.size() - at));
}
int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

struct Hand {
  int width = 12, height = 7, depth = 8, color = 0;
  bool interlace = false;
  int filter = -1;  // -1: row y uses filter y % 5
  int idat_chunks = 1;
  std::vector<std::pair<std::string, Bytes>> extra;  // chunks before IDAT
};

// Filtered rows of random pixels (PNG byte order) for one image or interlace pass.
void filtered_rows(const Hand& h, int w, int rows, std::mt19937& rng, Bytes& raw) {
  const int ch = h.color == 0 || h.color == 3 ? 1 : h.color == 2 ? 3 : h.color == 4 ? 2 : 4;
  const size_t rowbytes = (size_t(w) * size_t(ch) * size_t(h.depth) + 7) / 8;
  const size_t bpp = std::max<size_t>(1, size_t(ch * h.depth / 8));
  Bytes prev(rowbytes, 0), cur(rowbytes);
  for (int y = 0; y < rows; ++y) {
    for (auto& b : cur) b = uint8_t(rng() % 7 ? (y * 31 + int(&b - cur.data()) * 7) : rng());
    if (h.color == 3) {  // palette indices within the 16-entry palette
      Bytes idx(rowbytes, 0);
      for (size_t i = 0; i < rowbytes; ++i) idx[i] = h.depth == 8 ? uint8_t(cur[i] % 16) : cur[i] & 0x33;
      cur = idx;
    }
    const int f = h.filter >= 0 ? h.filter : y % 5;
    raw.push_back(uint8_t(f));
    for (size_t i = 0; i < rowbytes; ++i) {
      const int a = i >= bpp ? cur[i - bpp] : 0, b = prev[i], c = i >= bpp ? prev[i - bpp] : 0;
      const int pred = f == 0 ? 0 : f == 1 ? a : f == 2 ? b : f == 3 ? (a + b) / 2 : paeth(a, b, c);
      raw.push_back(uint8_t(cur[i] - pred));
    }
    prev = cur;
  }
}

Bytes hand_png(const Hand& h, uint32_t seed) {
  std::mt19937 rng(seed);
  Bytes raw;
  if (!h.interlace) {
    filtered_rows(h, h.width, h.height, rng, raw);
  } else {
    const int P[7][4] = {{0, 0, 8, 8}, {4, 0, 8, 8}, {0, 4, 4, 8}, {2, 0, 4, 4}, {0, 2, 2, 4}, {1, 0, 2, 2}, {0, 1, 1, 2}};
    for (const auto& p : P) {
      const int w = (h.width - p[0] + p[2] - 1) / p[2], n = (h.height - p[1] + p[3] - 1) / p[3];
      if (w > 0 && n > 0) filtered_rows(h, w, n, rng, raw);
    }
  }
  libdeflate_compressor* c = libdeflate_alloc_compressor(6);
  Bytes z(libdeflate_zlib_compress_bound(c, raw.size()));
  z.resize(libdeflate_zlib_compress(c, raw.data(), raw.size(), z.data(), z.size()));
  libdeflate_free_compressor(c);
  Bytes png = {137, 80, 78, 71, 13, 10, 26, 10}, ihdr;
  be32(ihdr, uint32_t(h.width));
  be32(ihdr, uint32_t(h.height));
  ihdr.insert(ihdr.end(), {uint8_t(h.depth), uint8_t(h.color), 0, 0, uint8_t(h.interlace ? 1 : 0)});
  chunk(png, "IHDR", ihdr);
  for (const auto& [type, body] : h.extra) chunk(png, type.c_str(), body);
  const size_t step = z.size() / size_t(h.idat_chunks) + 1;
  for (size_t o = 0; o < z.size(); o += step)
    chunk(png, "IDAT", Bytes(z.begin() + long(o), z.begin() + long(std::min(o + step, z.size()))));
  chunk(png, "IEND", {});
  return png;
}

void png_seeds(const std::string& lab) {
  // Crops of the simulated frames: the laser ring's edge in IR, the wall in colour.
  const cv::Mat ir = cv::imread(lab + "/frames/left/000000.png", cv::IMREAD_UNCHANGED);
  const cv::Mat rgb = cv::imread(lab + "/frames/rgb/000000.png", cv::IMREAD_UNCHANGED);
  if (ir.empty() || rgb.empty()) throw Error(lab + ": no frames/left/000000.png or frames/rgb/000000.png");
  cv::Mat grey;
  cv::resize(ir, grey, cv::Size(40, 24), 0, 0, cv::INTER_AREA);
  cv::Mat colour = rgb(cv::Rect(rgb.cols / 2, rgb.rows / 2, 24, 16)).clone();
  cv::Mat grey16, colour16, bgra, bgra16;
  grey.convertTo(grey16, CV_16U, 257);
  colour.convertTo(colour16, CV_16U, 257);
  cv::cvtColor(colour, bgra, cv::COLOR_BGR2BGRA);
  bgra.convertTo(bgra16, CV_16U, 257);
  const std::vector<std::pair<std::string, cv::Mat>> images = {
      {"grey8", grey}, {"grey16", grey16}, {"rgb8", colour}, {"rgb16", colour16}, {"rgba8", bgra}, {"rgba16", bgra16}};
  for (const auto& [name, img] : images)
    for (int level : {1, 6, 9})
      for (int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED, cv::IMWRITE_PNG_STRATEGY_RLE}) {
        Bytes out;
        cv::imencode(".png", img, out, {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy});
        put("png", name + "_l" + std::to_string(level) + "_s" + std::to_string(strategy) + ".png", out);
      }
  // Hand-made: each row filter on each fast-path type, the types left to libpng, split IDAT,
  // ancillary chunks.
  uint32_t seed = 1;
  const int fast[][2] = {{0, 8}, {0, 16}, {2, 8}, {2, 16}, {6, 8}, {6, 16}};
  for (const auto& t : fast)
    for (int f = -1; f < 5; ++f) {
      Hand h;
      h.color = t[0];
      h.depth = t[1];
      h.filter = f;
      put("png", "hand_c" + std::to_string(t[0]) + "_d" + std::to_string(t[1]) + "_f" + std::to_string(f) + ".png",
          hand_png(h, seed++));
    }
  Bytes plte, trns_pal;
  for (int i = 0; i < 16; ++i) plte.insert(plte.end(), {uint8_t(i * 16), uint8_t(255 - i * 16), uint8_t(i * 5)});
  for (int i = 0; i < 16; ++i) trns_pal.push_back(uint8_t(i * 17));
  const int other[][2] = {{0, 1}, {0, 2}, {0, 4}, {3, 1}, {3, 2}, {3, 4}, {3, 8}, {4, 8}, {4, 16}};
  for (const auto& t : other) {
    Hand h;
    h.color = t[0];
    h.depth = t[1];
    if (h.color == 3) h.extra.push_back({"PLTE", plte});
    put("png", "hand_c" + std::to_string(t[0]) + "_d" + std::to_string(t[1]) + ".png", hand_png(h, seed++));
  }
  for (const auto& t : fast) {
    Hand h;
    h.color = t[0];
    h.depth = t[1];
    h.interlace = true;
    h.width = 13;
    h.height = 9;
    put("png", "interlaced_c" + std::to_string(t[0]) + "_d" + std::to_string(t[1]) + ".png", hand_png(h, seed++));
  }
  {
    Hand h;
    h.color = 3;
    h.extra = {{"PLTE", plte}, {"tRNS", trns_pal}};
    put("png", "palette_trns.png", hand_png(h, seed++));
    h = Hand();
    h.extra = {{"tRNS", {0, 40}}};
    put("png", "grey_trns.png", hand_png(h, seed++));
    h = Hand();
    h.color = 2;
    h.extra = {{"tRNS", {0, 1, 0, 2, 0, 3}}};
    put("png", "rgb_trns.png", hand_png(h, seed++));
    h = Hand();
    h.color = 2;
    h.idat_chunks = 4;
    h.extra = {{"gAMA", {0, 0, 0xb1, 0x8f}}, {"tEXt", Bytes({'C', 'o', 'm', 'm', 'e', 'n', 't', 0, 'f', 'u', 'z', 'z'})}};
    put("png", "rgb_split_idat_ancillary.png", hand_png(h, seed++));
  }
}

// ---- PLY

// `keep` vertices of each of the first frames of triangulate's points.ply, as binary (the
// streamed reader's input) and, for read_ply, ASCII, big-endian and a small mesh.
void ply_seeds(const std::string& points_ply) {
  const io::PlyData all = io::read_ply(points_ply);
  const io::PlyScalar* frame = all.scalar("frame");
  if (!frame || all.xyz.empty()) throw Error(points_ply + ": no vertices with a frame scalar");
  io::PlyData d;
  d.comments = all.comments;
  for (const auto& s : all.scalars) d.scalars.push_back({s.name, {}});
  const size_t stride = std::max<size_t>(1, all.xyz.size() / 60);
  for (size_t i = 0; i < all.xyz.size(); i += stride) {
    d.xyz.push_back(all.xyz[i]);
    if (!all.rgb.empty()) d.rgb.push_back(all.rgb[i]);
    for (size_t k = 0; k < all.scalars.size(); ++k) d.scalars[k].values.push_back(all.scalars[k].values[i]);
  }
  const std::string tmp = g_out + "/.points.ply";
  io::write_ply(tmp, d, io::PlyFormat::BinaryLE);
  const std::string bin = io::read_file(tmp);
  put("points_ply", "points.ply", bin);
  put("ply", "points.ply", bin);
  io::write_ply(tmp, d, io::PlyFormat::Ascii);
  put("ply", "points_ascii.ply", io::read_file(tmp));
  // Colours as float 0..1 (MeshLab's convention for float colour properties).
  if (!d.rgb.empty()) {
    io::PlyData f = d;
    f.rgb.clear();
    const char* names[] = {"fuzz_red", "fuzz_green", "fuzz_blue"};  // write_ply keeps "red" for uchar
    for (int k = 0; k < 3; ++k) {
      io::PlyScalar c{names[k], {}};
      for (const auto& px : d.rgb) c.values.push_back(float(px[size_t(k)]) / 255.0f);
      f.scalars.insert(f.scalars.begin() + k, c);
    }
    io::write_ply(tmp, f, io::PlyFormat::BinaryLE);
    std::string text = io::read_file(tmp);
    const size_t end = text.find("end_header\n");
    for (const char* n : names) {
      const size_t at = text.find(std::string(" ") + n + "\n");
      if (at < end) text.erase(at + 1, 5);  // " fuzz_red" -> " red"
    }
    put("points_ply", "points_float_rgb.ply", text);
    put("ply", "points_float_rgb.ply", text);
  }
  // Big-endian: the same header with the format swapped and every 4-byte value reversed (all
  // properties are float32 or uchar: swap field by field).
  {
    const size_t end = bin.find("end_header\n") + 11;
    std::string header = bin.substr(0, end);
    header.replace(header.find("binary_little_endian"), 20, "binary_big_endian");
    std::string body;
    const size_t n = d.xyz.size();
    auto f32 = [&](float v) {
      uint8_t b[4];
      std::memcpy(b, &v, 4);
      body.append({char(b[3]), char(b[2]), char(b[1]), char(b[0])});
    };
    for (size_t i = 0; i < n; ++i) {
      for (float v : d.xyz[i]) f32(v);
      if (!d.rgb.empty()) body.append({char(d.rgb[i][0]), char(d.rgb[i][1]), char(d.rgb[i][2])});
      for (const auto& s : d.scalars) f32(s.values[i]);
    }
    put("ply", "points_be.ply", header + body);
  }
  io::PlyData mesh;
  mesh.xyz = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {10, 10, 5}};
  mesh.rgb = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {9, 9, 9}};
  mesh.scalars = {{"deviation_mm", {0.1f, -0.2f, 0.3f, 0}}, {"quality", {1, 2, 3, 4}}};
  mesh.faces = {{0, 1, 2}, {1, 3, 2}};
  for (auto format : {io::PlyFormat::BinaryLE, io::PlyFormat::Ascii}) {
    io::write_ply(tmp, mesh, format);
    put("ply", format == io::PlyFormat::Ascii ? "mesh_ascii.ply" : "mesh.ply", io::read_file(tmp));
  }
  put("ply", "quad_list.ply",
      "ply\nformat ascii 1.0\ncomment a quad, fan-triangulated\nelement vertex 4\nproperty double x\nproperty double y\n"
      "property double z\nproperty uint8 r\nproperty uint8 g\nproperty uint8 b\nelement face 1\n"
      "property list uint8 uint32 vertex_index\nend_header\n0 0 0 1 2 3\n1 0 0 4 5 6\n1 1 0 7 8 9\n0 1 0 1 1 1\n4 0 1 2 3\n");
  fs::remove(tmp);
}

// ---- gptrain model: the first channel of each kind (with a phase map and without), its point
// arrays cut to a few entries.
void model_seeds(const std::string& model_json) {
  nlohmann::json j = nlohmann::json::parse(io::read_file(model_json));
  auto cut = [](nlohmann::json& o, std::initializer_list<const char*> keys) {
    for (const char* k : keys)
      if (o.contains(k) && o[k].is_array() && o[k].size() > 6) o[k] = nlohmann::json(std::vector<nlohmann::json>(o[k].begin(), o[k].begin() + 6));
  };
  nlohmann::json chans = j["channels"];
  j["channels"] = nlohmann::json::array();
  for (size_t i = 0; i < chans.size() && i < 2; ++i) {
    nlohmann::json c = chans[i];
    cut(c["rssi"], {"x_m", "y_dbm", "count"});
    if (c["phase"].is_object()) cut(c["phase"], {"x_m", "cos", "sin", "count"});
    j["channels"].push_back(c);
  }
  put("gp_model", "model.json", j.dump(1));
  j["channels"][0]["phase"] = nullptr;
  j["channels"].erase(1);
  put("gp_model", "model_no_phase.json", j.dump());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: fuzz_seeds <out> <lab deployment> <rfid deployment> <model.json> <points.ply> [file.yml|.json]...\n");
    return 2;
  }
  try {
    g_out = argv[1];
    const std::string lab = argv[2], rfid = argv[3];
    fs::create_directories(g_out);
    csv_seeds("frames_csv", "frames.csv", head(lab + "/frames/frames.csv", 20));
    csv_seeds("odometry_csv", "encoder.csv", head(lab + "/odometry/encoder.csv", 20));
    csv_seeds("odometry_csv", "laser.csv", head(rfid + "/odometry/laser.csv", 20));
    csv_seeds("cmd_csv", "cmd.csv", head(lab + "/odometry/cmd.csv", 20));
    csv_seeds("imu_csv", "imu.csv", head(lab + "/odometry/imu.csv", 20));
    csv_seeds("reads_csv", "reads.csv", head(rfid + "/rfid/reads.csv", 20));
    {  // without the optional freq_khz column
      std::istringstream in(head(rfid + "/rfid/reads.csv", 20));
      std::string out, line;
      while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
      put("reads_csv", "reads_no_freq.csv", out);
    }
    csv_seeds("tags_csv", "tags.csv", head(rfid + "/rfid/tags.csv", 20));
    csv_seeds("poses_csv", "pose.csv", head(lab + "/truth/pose.csv", 20));
    put("poses_csv", "no_std.csv", "t_s,chainage_m\n0,1.5\n0.5,1.55\n1,1.61\n");
    put("deployment_yml", "deployment.yml", io::read_file(lab + "/deployment.yml"));
    put("deployment_yml", "rfid_deployment.yml", io::read_file(rfid + "/deployment.yml"));
    put("stereo_yml", "stereo.yml", io::read_file(lab + "/calib/stereo.yml"));
    png_seeds(lab);
    model_seeds(argv[4]);
    ply_seeds(argv[5]);
    for (int i = 6; i < argc; ++i) {
      const fs::path p(argv[i]);
      put(p.extension() == ".json" ? "align_json" : "scene_yml", p.filename().string(), io::read_file(p.string()));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
