// align-scans' CSV tables, thumbnails and difference maps (align/outputs.hpp, docs/align.md#outputs).
#include "pipescan/align/outputs.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "align_util.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/map/defects.hpp"
#include "pipescan/map/heatmap.hpp"

namespace fs = std::filesystem;

namespace pipescan::align {

std::string write_per_metre_csv(const std::string& out_dir, const Statistics& st) {
  const std::string path = out_dir + "/per_metre.csv";
  io::CsvWriter w(path, {"from_m", "to_m", "cells", "coverage_pct", "mean_mm", "min_mm", "p05_mm", "max_mm",
                         "under_spec_pct"});
  for (const MetreStats& ms : st.per_metre) {
    const Stats& s = ms.stats;
    w.row({std::to_string(ms.from_m), std::to_string(ms.from_m + 1), std::to_string(s.cells),
           io::format_fixed(ms.coverage_pct, 2), io::format_fixed(s.mean, 3), io::format_fixed(s.min, 3),
           io::format_fixed(s.p05, 3), io::format_fixed(s.max, 3), io::format_fixed(s.under_pct, 3)});
  }
  w.commit();
  return path;
}

std::string write_along_csv(const std::string& out_dir, const Statistics& st) {
  const std::string path = out_dir + "/along.csv";
  io::CsvWriter w(path, {"chainage_m", "cells", "mean_mm", "min_mm", "max_mm"});
  for (const RowStats& r : st.along)
    w.row({io::format_fixed(r.chainage_m, 4), std::to_string(r.cells), io::format_fixed(r.mean_mm, 3),
           io::format_fixed(r.min_mm, 3), io::format_fixed(r.max_mm, 3)});
  w.commit();
  return path;
}

std::string write_thin_spots_csv(const std::string& out_dir, const std::vector<ThinSpot>& spots) {
  const std::string path = out_dir + "/thin_spots.csv";
  io::CsvWriter w(path, {"id", "chainage_start_m", "chainage_end_m", "clock_start_deg", "clock_end_deg", "length_mm",
                         "arc_mm", "area_mm2", "min_mm", "mean_mm", "centre_chainage_m", "centre_clock_deg", "centre_clock"});
  for (const ThinSpot& s : spots)
    w.row({std::to_string(s.id), io::format_fixed(s.ch0, 4), io::format_fixed(s.ch1, 4), io::format_fixed(s.clock0, 2),
           io::format_fixed(s.clock1, 2), io::format_fixed(s.length_mm, 1), io::format_fixed(s.arc_mm, 1),
           io::format_fixed(s.area_mm2, 0), io::format_fixed(s.min_mm, 3), io::format_fixed(s.mean_mm, 3),
           io::format_fixed(s.centre_ch, 4), io::format_fixed(s.centre_clock, 2), oclock(s.centre_clock)});
  w.commit();
  return path;
}

std::vector<std::string> write_defect_changes(const std::string& out_dir, const AlignStages& st, const AlignOptions& o) {
  std::vector<std::string> outputs;
  const DefectChanges& dc = st.defects;
  const std::string thumbs_dir = out_dir + "/thumbs";
  fs::create_directories(thumbs_dir);
  for (const auto& e : fs::directory_iterator(thumbs_dir)) fs::remove(e.path());
  const std::string path = out_dir + "/defect_changes.csv";
  io::CsvWriter w(path, {"id", "status", "type", "direction", "a_id", "b_id", "centre_chainage_m", "centre_clock_deg",
                         "centre_clock", "a_area_mm2", "b_area_mm2", "area_change_mm2", "a_height_mm", "b_height_mm",
                         "height_change_mm", "min_difference_mm", "thumbnail"});
  int id = 0;
  for (const DefectChange& c : dc.list) {
    const map::Defect& d = dc.defect(c);
    const map::Defect* a = c.a >= 0 ? &dc.a.defects[size_t(c.a)] : nullptr;
    const map::Defect* b = c.b >= 0 ? &dc.b.defects[size_t(c.b)] : nullptr;
    ++id;
    char name[32];
    std::snprintf(name, sizeof name, "change_%03d.png", id);
    const std::string tpath = thumbs_dir + "/" + name;
    io::write_png(tpath, change_thumbnail(st.scans.grid_a, st.difference, dc, d, o));
    outputs.push_back(tpath);
    auto num = [](double v, int dec) { return std::isfinite(v) ? io::format_fixed(v, dec) : std::string(); };
    const double aa = a ? a->area_mm2 : 0, ba = b ? b->area_mm2 : 0;
    const double ah = a ? a->height_mm : 0, bh = b ? b->height_mm : 0;
    w.row({std::to_string(id), c.status, d.type, d.direction, a ? std::to_string(a->id) : "", b ? std::to_string(b->id) : "",
           io::format_fixed(d.centre_chainage_m, 4), io::format_fixed(d.centre_clock_deg, 2),
           map::oclock(d.centre_clock_deg), a ? num(aa, 0) : "", b ? num(ba, 0) : "", num(ba - aa, 0),
           a ? num(ah, 2) : "", b ? num(bh, 2) : "", num(bh - ah, 2), num(c.min_difference_mm, 3),
           std::string("thumbs/") + name});
  }
  w.commit();
  outputs.push_back(path);
  return outputs;
}

MapOutputs write_difference_maps(const std::string& out_dir, const AlignStages& st, const AlignOptions& o) {
  MapOutputs r;
  const map::Grid& diff = st.difference.grid;
  {
    const std::string path = out_dir + "/difference.csv";
    std::vector<std::string> head = {"chainage_m"};
    for (int j = 0; j < diff.rays; ++j) head.push_back("d_" + io::format_double(rounded(diff.clock_deg(j), 3)));
    io::CsvWriter w(path, head);
    for (int i = 0; i < diff.rows(); ++i) {
      std::vector<std::string> row = {io::format_fixed(diff.chainage_m(i), 4)};
      for (int j = 0; j < diff.rays; ++j) {
        const float v = diff.deviation_mm(i, j);
        row.push_back(std::isfinite(v) ? io::format_fixed(v, 3) : "");
      }
      w.row(row);
    }
    w.commit();
    r.outputs.push_back(path);
  }
  const std::string quantity = compared_quantity(st.scans);
  const std::string reference = "difference radius(a) - radius(b) after alignment (" + quantity + ")";
  if (!o.no_exr) {
    map::write_exr(diff, out_dir + "/difference.exr", reference);
    r.outputs.push_back(out_dir + "/difference.exr");
  }
  if (!o.no_png) {
    map::HeatmapOptions ho;
    ho.grid = o.grid;
    ho.sheet_length_m = o.sheet_length_m;
    ho.quantity = quantity + " against spec " + io::format_double(o.min_thickness_mm) + " mm (white)";
    ho.centre_mm = o.min_thickness_mm;
    ho.high_label = "above spec";
    ho.low_label = "under spec";
    const deploy::DeploymentMeta &A = st.scans.a.meta, &B = st.scans.b.meta;
    map::Grid titled = diff;
    titled.stage = A.stage + " vs " + B.stage;
    titled.date = A.date + " / " + B.date;
    for (const map::Sheet& s : map::write_sheets(titled, out_dir + "/difference", sheet_range_mm(st.difference.total, o), ho)) {
      r.outputs.push_back(s.path);
      r.sheets.push_back(s.path);
    }
  }
  const double ply_range = std::max(0.5, map::auto_range_mm(diff));
  if (!o.no_ply) {
    map::write_cloud_ply(diff, out_dir + "/difference.ply", ply_range);
    r.outputs.push_back(out_dir + "/difference.ply");
  }
  if (!o.no_vtk) {
    map::write_vtk(diff, out_dir + "/difference.vtk", reference);
    r.outputs.push_back(out_dir + "/difference.vtk");
  }
  return r;
}

}  // namespace pipescan::align
