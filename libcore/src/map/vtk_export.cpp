// The grid as VTK's own writer writes it: the reference for pipescan's streamed writer
// (vtk_legacy.cpp, the one the tools use); the only translation unit with VTK headers (they are
// slow to compile). Points: rows x (rays + 1), the first clock column repeated
// at the end so the tube closes at the seam; cells without data are blanked (vtkGhostType).
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkStructuredGrid.h>
#include <vtkStructuredGridWriter.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cmath>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/map/heatmap.hpp"

namespace pipescan::map {

void write_vtk_by_vtk(const Grid& g, const std::string& path, const std::string& reference, const ExportPart& part) {
  const int row0 = std::clamp(part.row_begin, 0, g.rows());
  const int row1 = part.row_end < 0 ? g.rows() : std::clamp(part.row_end, row0, g.rows());
  if (row1 - row0 < 1 || g.rays < 2) throw DataError(path, "a non-empty grid");
  io::ensure_parent_dir(path);
  const int nx = g.rays + 1, ny = row1 - row0;
  const vtkIdType n = vtkIdType(nx) * ny;
  vtkNew<vtkStructuredGrid> sg;
  sg->SetDimensions(nx, ny, 1);
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToFloat();
  pts->SetNumberOfPoints(n);
  auto make = [&](const char* name) {
    vtkNew<vtkFloatArray> a;
    a->SetName(name);
    a->SetNumberOfTuples(n);
    return a;
  };
  auto dev = make("deviation_mm"), rad = make("radius_mm"), conf = make("confidence");
  vtkNew<vtkUnsignedCharArray> rgb;
  rgb->SetName("rgb");
  rgb->SetNumberOfComponents(3);
  rgb->SetNumberOfTuples(n);
  const double ref = reference == "nominal" ? g.nominal_radius_mm : g.reference_radius_mm;
  std::vector<vtkIdType> hidden;
  // Raw pointers: the virtual per-value setters cost more than the writing itself.
  float* P = static_cast<vtkFloatArray*>(pts->GetData())->GetPointer(0);
  float *D = dev->GetPointer(0), *Rr = rad->GetPointer(0), *C = conf->GetPointer(0);
  unsigned char* K = rgb->GetPointer(0);
  std::vector<double> sn, cs;
  g.clock_sin_cos(sn, cs);
  for (int i = 0; i < ny; ++i) {
    if (part.progress) part.progress->tick();
    const int row = row0 + i;
    const float z = float(g.chainage_m(row) * 1000.0);
    const float *gr = g.radius_mm[row], *gd = g.deviation_mm[row], *gc = g.confidence[row];
    const cv::Vec3b* gk = g.rgb[row];
    for (int x = 0; x < nx; ++x) {
      const int j = x % g.rays;
      const vtkIdType id = vtkIdType(i) * nx + x;
      const float r = gr[j];
      const bool ok = std::isfinite(r);
      // No data: the point stays on the reference circle (the grid needs a position) and is blanked.
      const double rr = ok ? r : ref;
      P[3 * id] = float(rr * sn[size_t(j)]);
      P[3 * id + 1] = float(-rr * cs[size_t(j)]);
      P[3 * id + 2] = z;
      D[id] = gd[j];
      Rr[id] = r;
      C[id] = gc[j];
      for (int k = 0; k < 3; ++k) K[3 * id + k] = gk[j][k];
      if (!ok) hidden.push_back(id);
    }
  }
  sg->SetPoints(pts);
  sg->GetPointData()->AddArray(dev);
  sg->GetPointData()->AddArray(rad);
  sg->GetPointData()->AddArray(conf);
  sg->GetPointData()->AddArray(rgb);
  sg->GetPointData()->SetActiveScalars("deviation_mm");
  for (vtkIdType id : hidden) sg->BlankPoint(id);
  io::write_atomically(path, [&](const std::string& tmp) {
    vtkNew<vtkStructuredGridWriter> w;
    w->SetFileName(tmp.c_str());
    w->SetInputData(sg);
    w->SetFileTypeToBinary();
    w->SetHeader(("pipescan heatmap " + g.pipe_id + " " + g.date + " " + g.stage + " PIPE frame mm; deviation from " +
                  reference + (part.comment.empty() ? "" : "; " + part.comment))
                     .c_str());
    if (!w->Write()) throw DataError(path, "vtkStructuredGridWriter failed");
  });
}

}  // namespace pipescan::map
