#pragma once
// PLY point clouds and meshes: x y z (float32, mm), optional red green blue (uchar),
// any number of float32 scalar properties (e.g. confidence, quality, deviation_mm),
// optional triangle faces (list uchar int vertex_indices). Binary little-endian or ASCII.
// Hand-written rather than PCL's writer because we stream vertices to disk without holding
// the cloud and carry arbitrary named scalars; MeshLab, PCL and ParaView read the output.
#include <array>
#include <cstdint>
#include <string>
#include <optional>
#include <vector>

#include "pipescan/io/atomic_file.hpp"

namespace pipescan::io {

enum class PlyFormat { BinaryLE, Ascii };

// A PLY scalar type and its size in bytes; parse_ply_type takes both spellings ("uchar",
// "uint8", ...) and gives nothing for an unknown name (for readers of PLY bodies: read_ply and
// raycast's streamed points.ply).
enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };
std::optional<PlyType> parse_ply_type(const std::string& name);
size_t ply_type_size(PlyType t);

struct PlyScalar {
  std::string name;
  std::vector<float> values;  // one per vertex
};

struct PlyData {
  std::vector<std::array<float, 3>> xyz;
  std::vector<std::array<uint8_t, 3>> rgb;   // empty or one per vertex
  std::vector<PlyScalar> scalars;             // each empty-free, one value per vertex
  std::vector<std::array<int32_t, 3>> faces;  // triangles, 0-based vertex indices
  std::vector<std::string> comments;

  const PlyScalar* scalar(const std::string& name) const;
};

// Writes atomically. Throws DataError on inconsistent sizes or out-of-range face indices.
void write_ply(const std::string& path, const PlyData& data, PlyFormat format = PlyFormat::BinaryLE);

// Reads ASCII, binary_little_endian and binary_big_endian PLY with a vertex element
// (x y z required; red/green/blue or r/g/b optional; any other numeric vertex property becomes
// a scalar) and optional face element (triangles; polygons are fan-triangulated).
// Throws DataError naming the file and what is wrong (bad header, truncated body, ...).
PlyData read_ply(const std::string& path);

// Streams vertices (and, with `with_faces`, then triangles) straight to disk: memory stays flat
// however long the pipe. The counts in the header are fixed up on finish() (the header reserves room).
class PlyStreamWriter {
 public:
  PlyStreamWriter(const std::string& path, bool has_rgb, std::vector<std::string> scalar_names,
                  PlyFormat format = PlyFormat::BinaryLE, std::vector<std::string> comments = {},
                  bool with_faces = false);
  // `scalars` points to scalar_names.size() values. Not after the first add_face().
  void add(float x, float y, float z, const uint8_t* rgb, const float* scalars);
  // A triangle of vertices already added (0-based); needs with_faces.
  void add_face(int32_t a, int32_t b, int32_t c);
  size_t count() const { return count_; }
  size_t face_count() const { return faces_; }
  void finish();  // fixes the header and publishes the file atomically

 private:
  AtomicFile file_;
  bool has_rgb_;
  std::vector<std::string> scalar_names_;
  PlyFormat format_;
  std::vector<std::string> comments_;
  bool with_faces_ = false;
  size_t count_ = 0, faces_ = 0;
  size_t header_bytes_ = 0;
  std::string buf_;
  std::string header_text(size_t count, size_t faces, size_t pad_to) const;
  void flush_if_full();
};

}  // namespace pipescan::io
