// pipe.vtk for ParaView: the grid as a VTK structured grid (the only translation unit with VTK
// headers: they are slow to compile). Points: rows x (rays + 1), the first clock column repeated
// at the end so the tube closes at the seam; cells without data are blanked (vtkGhostType).
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkStructuredGrid.h>
#include <vtkStructuredGridWriter.h>
#include <vtkUnsignedCharArray.h>

#include <cmath>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/map/heatmap.hpp"

namespace pipescan::map {

void write_vtk(const Grid& g, const std::string& path, const std::string& reference) {
  if (g.rows() < 1 || g.rays < 2) throw DataError(path, "a non-empty grid");
  io::ensure_parent_dir(path);
  const int nx = g.rays + 1, ny = g.rows();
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
  for (int i = 0; i < ny; ++i) {
    const double z = g.chainage_m(i) * 1000.0;
    for (int x = 0; x < nx; ++x) {
      const int j = x % g.rays;
      const vtkIdType id = vtkIdType(i) * nx + x;
      const float r = g.radius_mm(i, j);
      const bool ok = std::isfinite(r);
      // No data: the point stays on the reference circle (the grid needs a position) and is blanked.
      const double rr = ok ? r : ref;
      const double a = g.clock_deg(j) * 3.14159265358979323846 / 180;
      pts->SetPoint(id, rr * std::sin(a), -rr * std::cos(a), z);
      dev->SetValue(id, g.deviation_mm(i, j));
      rad->SetValue(id, r);
      conf->SetValue(id, g.confidence(i, j));
      const cv::Vec3b c = g.rgb(i, j);
      rgb->SetTypedTuple(id, &c[0]);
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
                  reference)
                     .c_str());
    if (!w->Write()) throw DataError(path, "vtkStructuredGridWriter failed");
  });
}

}  // namespace pipescan::map
