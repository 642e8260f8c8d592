// heatmap's PLY exports (docs/heatmap.md, "cloud_heat.ply, mesh.ply"): the grid as a coloured
// cloud and as a triangle mesh, with outward normals, streamed to disk (memory: two rows).
//
// Property names are chosen for the viewers engineers open them in: CloudCompare loads a float
// vertex property as a scalar field only when it is named `scalar_*`, MeshLab reads `quality` as
// its vertex quality, and every one of them (VTK/ParaView's reader too) reads `nx ny nz` as normals
// and `red green blue` as colour.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/map/heatmap.hpp"

namespace pipescan::map {

namespace {

// Cell (i, j)'s position in the pipe frame (x to 3 o'clock, y to 6, z chainage; mm).
struct CellFrame {
  const Grid& g;
  std::vector<double> s, c;
  explicit CellFrame(const Grid& grid) : g(grid) { g.clock_sin_cos(s, c); }
  bool has(int i, int j) const { return i >= 0 && i < g.rows() && std::isfinite(g.radius_mm(i, j)); }
  std::array<double, 3> at(int i, int j) const {
    const double r = g.radius_mm(i, j);
    return {r * s[size_t(j)], -r * c[size_t(j)], g.chainage_m(i) * 1000.0};
  }
  // Outward unit normal: the cross product of the surface's tangents around the clock and along
  // the chainage, each a central difference of the neighbouring cells (one-sided at an edge or
  // beside a cell without data; a cylinder's tangent where neither neighbour has data).
  std::array<float, 3> normal(int i, int j) const {
    const int N = g.rays;
    const int jm = (j + N - 1) % N, jp = (j + 1) % N;
    const std::array<double, 3> p = at(i, j);
    // From cell (ia, ja) to cell (ib, jb), either one replaced by this cell when it has no data.
    auto tangent = [&](int ia, int ja, int ib, int jb, const std::array<double, 3>& fallback) {
      const bool ha = has(ia, ja), hb = has(ib, jb);
      if (!ha && !hb) return fallback;
      const std::array<double, 3> u = hb ? at(ib, jb) : p, v = ha ? at(ia, ja) : p;
      return std::array<double, 3>{u[0] - v[0], u[1] - v[1], u[2] - v[2]};
    };
    const double sj = s[size_t(j)], cj = c[size_t(j)];
    // d/dclock of (sin, -cos, 0) is (cos, sin, 0); along the pipe, +z.
    const auto tc = tangent(i, jm, i, jp, {cj, sj, 0});
    const auto ta = tangent(i - 1, j, i + 1, j, {0, 0, 1});
    std::array<double, 3> n = {tc[1] * ta[2] - tc[2] * ta[1], tc[2] * ta[0] - tc[0] * ta[2], tc[0] * ta[1] - tc[1] * ta[0]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 0)) return {float(sj), float(-cj), 0.f};
    const double k = (n[0] * sj - n[1] * cj) >= 0 ? 1 / len : -1 / len;  // outward: along (sin, -cos)
    return {float(n[0] * k), float(n[1] * k), float(n[2] * k)};
  }
};

// The rows [first, end) of a part, clamped to the grid.
std::pair<int, int> part_rows(const GridRows& g, const ExportPart& part) {
  const int a = std::clamp(part.row_begin, 0, g.rows());
  const int b = part.row_end < 0 ? g.rows() : std::clamp(part.row_end, a, g.rows());
  return {a, b};
}

constexpr int kPlyBlockRows = 256;  // grid rows read at a time

// The part's rows a block at a time, each block's window holding the rows either side its
// normals read: calls row(frame of the window, window, its row) for each row in order.
template <class F>
void for_rows(const GridRows& g, int row0, int row1, F&& row) {
  for (int a = row0; a < row1; a += kPlyBlockRows) {
    const int b = std::min(row1, a + kPlyBlockRows);
    const int w0 = std::max(0, a - 1);
    const Grid w = g.window(w0, b + 1);
    const CellFrame f(w);
    for (int i = a; i < b; ++i) row(f, w, i - w0);
  }
}

// The header's comments, with the part's own line last when it has one.
std::vector<std::string> with_comment(std::vector<std::string> comments, const std::string& extra) {
  if (!extra.empty()) comments.push_back(extra);
  return comments;
}

}  // namespace

size_t write_cloud_ply(const Grid& g, const std::string& path, double range_mm, const ExportPart& part) {
  return write_cloud_ply(WholeGrid(g), path, range_mm, part);
}

size_t write_cloud_ply(const GridRows& rows, const std::string& path, double range_mm, const ExportPart& part) {
  io::ensure_parent_dir(path);
  const Grid& g = rows.header();
  const auto [row0, row1] = part_rows(rows, part);
  io::PlyStreamWriter w(path, true,
                        {"nx", "ny", "nz", "quality", "scalar_deviation_mm", "scalar_radius_mm", "scalar_confidence"},
                        io::PlyFormat::BinaryLE,
                        with_comment({"pipescan heatmap: one vertex per grid cell with data, PIPE frame, mm: x to 3 o'clock, y to 6 "
                         "o'clock, z chainage",
                         "rgb: deviation colour, -" + io::format_double(range_mm) + " (blue, inward) .. +" +
                             io::format_double(range_mm) + " mm (red, outward); quality = scalar_deviation_mm",
                         "nx ny nz: outward surface normal",
                         "pipe " + g.pipe_id + ", " + g.date + ", stage " + g.stage},
                                     part.comment));
  for_rows(rows, row0, row1, [&](const CellFrame& f, const Grid& win, int i) {
    if (part.progress) part.progress->tick();
    const float z = float(win.chainage_m(i) * 1000.0);
    const float *r = win.radius_mm[i], *d = win.deviation_mm[i], *q = win.confidence[i];
    for (int j = 0; j < g.rays; ++j) {
      if (!std::isfinite(r[j])) continue;
      const cv::Vec3b col = deviation_rgb(d[j], range_mm);
      const std::array<float, 3> n = f.normal(i, j);
      const float sc[7] = {n[0], n[1], n[2], d[j], d[j], r[j], q[j]};
      w.add(float(r[j] * f.s[size_t(j)]), float(-r[j] * f.c[size_t(j)]), z, &col[0], sc);
    }
  });
  const size_t n = w.count();
  w.finish();
  return n;
}

size_t write_mesh_ply(const Grid& g, const std::string& path, const std::string& colour, double range_mm,
                      const ExportPart& part) {
  return write_mesh_ply(WholeGrid(g), path, colour, range_mm, part);
}

size_t write_mesh_ply(const GridRows& rows, const std::string& path, const std::string& colour, double range_mm,
                      const ExportPart& part) {
  io::ensure_parent_dir(path);
  const Grid& g = rows.header();
  const auto [row0, row1] = part_rows(rows, part);
  const bool by_deviation = colour == "deviation";
  if (!by_deviation && colour != "camera") throw UsageError("--mesh-colour: expected camera or deviation, got '" + colour + "'");
  io::PlyStreamWriter w(path, true, {"nx", "ny", "nz", "scalar_deviation_mm", "quality"}, io::PlyFormat::BinaryLE,
                        with_comment({"pipescan heatmap: the grid as a triangle mesh, PIPE frame, mm: x to 3 o'clock, y to 6 "
                         "o'clock, z chainage",
                         (by_deviation ? "rgb: deviation colour, -" + io::format_double(range_mm) + " (blue, inward) .. +" +
                                             io::format_double(range_mm) + " mm (red, outward), as the sheets"
                                       : std::string("rgb: camera colour")) +
                             "; quality = scalar_deviation_mm; nx ny nz and the triangles' winding face outward",
                         "pipe " + g.pipe_id + ", " + g.date + ", stage " + g.stage},
                                     part.comment),
                        true);
  for_rows(rows, row0, row1, [&](const CellFrame& f, const Grid& win, int i) {
    if (part.progress) part.progress->tick();
    const float z = float(win.chainage_m(i) * 1000.0);
    const float *r = win.radius_mm[i], *d = win.deviation_mm[i];
    for (int j = 0; j < g.rays; ++j) {
      if (!std::isfinite(r[j])) continue;
      const cv::Vec3b col = by_deviation ? deviation_rgb(d[j], range_mm) : win.rgb(i, j);
      const std::array<float, 3> n = f.normal(i, j);
      const float sc[5] = {n[0], n[1], n[2], d[j], d[j]};
      w.add(float(r[j] * f.s[size_t(j)]), float(-r[j] * f.c[size_t(j)]), z, &col[0], sc);
    }
  });
  if (w.count() > size_t(INT32_MAX)) throw DataError(path, "at most 2^31 vertices (PLY int indices); raise --step-mm");
  // Vertex indices of two rows at a time (vertices were written in row order): memory is two rows.
  const int N = g.rays;
  const size_t nn = size_t(N);
  std::vector<int32_t> a(nn), b(nn);
  int32_t next = 0;
  auto index_row = [&](const float* r, std::vector<int32_t>& out) {
    for (int j = 0; j < N; ++j) out[size_t(j)] = std::isfinite(r[j]) ? next++ : -1;
  };
  bool first = true;
  for_rows(rows, row0, row1, [&](const CellFrame&, const Grid& win, int i) {
    if (first) {
      index_row(win.radius_mm[i], a);
      first = false;
      return;
    }
    index_row(win.radius_mm[i], b);
    for (int j = 0; j < N; ++j) {
      const int k = (j + 1) % N;  // wraps around the clock seam
      const int32_t p = a[size_t(j)], q = a[size_t(k)], u = b[size_t(j)], v = b[size_t(k)];
      if (p < 0 || q < 0 || u < 0 || v < 0) continue;
      // (row i, j) (row i, j+1) (row i+1, j): counter-clockwise seen from outside the pipe.
      w.add_face(p, q, u);
      w.add_face(q, v, u);
    }
    std::swap(a, b);
  });
  const size_t faces = w.face_count();
  w.finish();
  return faces;
}

}  // namespace pipescan::map
