// pipe.vtk from a grid's rows a block at a time (heatmap.hpp, write_vtk over GridRows): the
// legacy binary structured grid byte for byte as vtkStructuredGridWriter writes it from the
// same grid (vtk_export.cpp; the test HeatmapVtk.StreamedFileIsVtksByteForByte holds them
// equal), without VTK's copy of the whole part (about 28 bytes per point). The file's arrays
// follow one another, so the rows are read once per array.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/map/heatmap.hpp"

namespace pipescan::map {

namespace {

constexpr int kVtkBlockRows = 256;  // grid rows read at a time

// Big-endian float32s and bytes, buffered into an AtomicFile (which checks every write).
class BigEndianOut {
 public:
  explicit BigEndianOut(io::AtomicFile& f) : f_(f) {}
  void text(const std::string& s) { write(s.data(), s.size()); }
  void f32(float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    const unsigned char b[4] = {uint8_t(u >> 24), uint8_t(u >> 16), uint8_t(u >> 8), uint8_t(u)};
    write(b, 4);
  }
  void u8(uint8_t v) { write(&v, 1); }
  void write(const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    buf_.insert(buf_.end(), c, c + n);
    if (buf_.size() >= (1u << 20)) flush();
  }
  void flush() {
    f_.write(buf_.data(), buf_.size());
    buf_.clear();
  }

 private:
  io::AtomicFile& f_;
  std::vector<unsigned char> buf_;
};

enum class Array { Points, Deviation, Radius, Confidence, Rgb, Ghost };

}  // namespace

void write_vtk(const Grid& g, const std::string& path, const std::string& reference, const ExportPart& part) {
  write_vtk(WholeGrid(g), path, reference, part);
}

void write_vtk(const GridRows& rows, const std::string& path, const std::string& reference, const ExportPart& part) {
  const Grid& h = rows.header();
  const int row0 = std::clamp(part.row_begin, 0, rows.rows());
  const int row1 = part.row_end < 0 ? rows.rows() : std::clamp(part.row_end, row0, rows.rows());
  if (row1 - row0 < 1 || h.rays < 2) throw DataError(path, "a non-empty grid");
  const int nx = h.rays + 1, ny = row1 - row0;
  const long n = long(nx) * ny;
  const double ref = reference == "nominal" ? h.nominal_radius_mm : h.reference_radius_mm;
  std::vector<double> sn, cs;
  h.clock_sin_cos(sn, cs);
  // One pass over the part's rows writing one array (points with a progress tick per row);
  // returns the points without data (blanked: VTK's ghost array, written only when some are).
  auto pass = [&](BigEndianOut& out, Array what) {
    long hidden = 0;
    for (int a = row0; a < row1; a += kVtkBlockRows) {
      const int b = std::min(row1, a + kVtkBlockRows);
      const Grid w = rows.window(a, b);
      for (int i = 0; i < w.rows(); ++i) {
        if (what == Array::Points && part.progress) part.progress->tick();
        const float z = float(w.chainage_m(i) * 1000.0);
        const float *gr = w.radius_mm[i], *gd = w.deviation_mm[i], *gc = w.confidence[i];
        const cv::Vec3b* gk = w.rgb[i];
        for (int x = 0; x < nx; ++x) {
          const int j = x % h.rays;
          const float r = gr[j];
          const bool ok = std::isfinite(r);
          hidden += !ok;
          switch (what) {
            case Array::Points: {
              // No data: the point stays on the reference circle (the grid needs a position).
              const double rr = ok ? r : ref;
              out.f32(float(rr * sn[size_t(j)])), out.f32(float(-rr * cs[size_t(j)])), out.f32(z);
              break;
            }
            case Array::Deviation: out.f32(gd[j]); break;
            case Array::Radius: out.f32(r); break;
            case Array::Confidence: out.f32(gc[j]); break;
            case Array::Rgb: out.u8(gk[j][0]), out.u8(gk[j][1]), out.u8(gk[j][2]); break;
            case Array::Ghost: out.u8(ok ? 0 : 2); break;  // vtkDataSetAttributes::HIDDENPOINT
          }
        }
      }
    }
    out.text("\n");
    return hidden;
  };
  const std::string N = std::to_string(n);
  io::AtomicFile f(path);
  BigEndianOut out(f);
  out.text("# vtk DataFile Version 5.1\npipescan heatmap " + h.pipe_id + " " + h.date + " " + h.stage +
           " PIPE frame mm; deviation from " + reference + (part.comment.empty() ? "" : "; " + part.comment) +
           "\nBINARY\nDATASET STRUCTURED_GRID\nDIMENSIONS " + std::to_string(nx) + " " + std::to_string(ny) +
           " 1\nPOINTS " + N + " float\n");
  const long hidden = pass(out, Array::Points);
  out.text("POINT_DATA " + N + "\nSCALARS deviation_mm float\nLOOKUP_TABLE default\n");
  pass(out, Array::Deviation);
  out.text("FIELD FieldData " + std::string(hidden ? "4" : "3") + "\nradius_mm 1 " + N + " float\n");
  pass(out, Array::Radius);
  out.text("confidence 1 " + N + " float\n");
  pass(out, Array::Confidence);
  out.text("rgb 3 " + N + " unsigned_char\n");
  pass(out, Array::Rgb);
  if (hidden) {
    out.text("vtkGhostType 1 " + N + " unsigned_char\n");
    pass(out, Array::Ghost);
  }
  out.flush();
  f.commit();
}

}  // namespace pipescan::map
