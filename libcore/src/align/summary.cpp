// align-scans' align.json (align/outputs.hpp, docs/align.md#outputs): every stage's result.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "align_util.hpp"
#include "pipescan/align/outputs.hpp"
#include "pipescan/map/defects.hpp"

namespace fs = std::filesystem;

namespace pipescan::align {

namespace {

using nlohmann::json;

json scan_json(const Scan& s, const map::Grid& g) {
  json j = {{"deployment", s.deployment},
            {"derived", s.derived},
            {"pipe_id", s.meta.pipe_id},
            {"stage", s.meta.stage},
            {"date", s.meta.date},
            {"liner", s.meta.liner},
            {"nominal_diameter_mm", s.meta.nominal_diameter_mm},
            {"direction", s.meta.direction},
            {"start_chainage_m", s.meta.start_chainage_m},
            {"pose_source", s.pose.name},
            {"pose_file", s.pose.path},
            {"pose_std_mean_m", rounded(s.std_mean_m, 4)},
            {"pose_std_max_m", rounded(s.std_max_m, 4)},
            {"rings", s.t_of_frame.size()}};
  j.update({{"chainage_from_m", rounded(g.chainage_m(0), 4)}, {"chainage_to_m", rounded(g.chainage_m(g.rows() - 1), 4)},
            {"rays", g.rays}});
  return j;
}

json transform_json(const AlignStages& st, const AlignOptions& o) {
  const Correlation& cor = st.coarse.correlation;
  const Refinement& w = st.windows;
  const double sigma_pose = std::hypot(st.scans.a.std_max_m, st.scans.b.std_max_m) * 1000;
  const double sigma_shift = cor.flat                         ? sigma_pose
                             : std::isfinite(w.axis_sigma_mm) ? std::max(w.axis_sigma_mm, cor.sigma_shift_mm)
                                                              : cor.sigma_shift_mm;
  return {{"frame", "b moves onto a: chainage_b' = chainage_b(pose source) + shift(z, clock) / 1000 with shift = s0 + "
                    "tilt_sin sin(clock) + tilt_cos cos(clock) interpolated between the windows (axial_shift_mm: mean s0; "
                    "global_shift_mm without windows); clock_b' = clock_b + roll_deg"},
          {"axial_shift_mm", rounded(w.axis_mean_mm, 3)},
          {"axial_sigma_mm", rounded(sigma_shift, 3)},
          {"axial_shift_min_mm", rounded(w.axis_min_mm, 3)},
          {"axial_shift_max_mm", rounded(w.axis_max_mm, 3)},
          {"global_shift_mm", rounded(st.icp.shift_mm, 3)},
          {"windows_accepted", w.field.accepted()},
          {"windows_applied", w.applied},
          {"tilt_mean_mm", rounded(w.tilt_mean_mm, 3)},
          {"roll_deg", rounded(st.icp.roll_deg, 4)},
          {"roll_sigma_deg", rounded(cor.flat ? o.max_roll_deg : cor.sigma_roll_deg, 4)},
          {"axial_refined", !cor.flat},
          {"pose_sigma_mm", rounded(sigma_pose, 1)}};
}

json correlation_json(const Correlation& cor, const AlignOptions& o) {
  json profile = json::array();
  for (const auto& [s, v] : cor.profile) profile.push_back({rounded(s, 2), rounded(v, 4)});
  return {{"verdict", cor.verdict},
          {"shift_mm", rounded(cor.shift_mm, 3)},
          {"roll_deg", rounded(cor.roll_deg, 4)},
          {"peak", rounded(cor.peak, 4)},
          {"second", rounded(cor.second, 4)},
          {"second_shift_mm", rounded(cor.second_shift_mm, 1)},
          {"sigma_shift_mm", rounded(cor.sigma_shift_mm, 3)},
          {"sigma_roll_deg", rounded(cor.sigma_roll_deg, 4)},
          {"overlap_m", rounded(cor.overlap_m, 3)},
          {"overlap_cells", cor.overlap_cells},
          {"search_shift_m", o.max_shift_m},
          {"search_roll_deg", o.max_roll_deg},
          {"profile", profile}};
}

json along_json(const AlongError& e) {
  if (!e.have) return json::object();
  return {{"from_m", rounded(e.from_m, 3)}, {"to_m", rounded(e.to_m, 3)}, {"points", e.points},
          {"b_minus_a_pose_rms_mm", rounded(e.pose_rms_mm, 2)},
          {"b_minus_a_registered_rms_mm", rounded(e.registered_rms_mm, 2)},
          {"b_minus_a_registered_max_mm", rounded(e.registered_max_mm, 2)},
          {"inner_from_m", rounded(e.inner_from_m, 3)}, {"inner_to_m", rounded(e.inner_to_m, 3)},
          {"inner_registered_rms_mm", e.inner_points ? json(rounded(e.inner_rms_mm, 2)) : json()},
          {"inner_registered_max_mm", e.inner_points ? json(rounded(e.inner_max_mm, 2)) : json()}};
}

json window_error_json(const WindowError& e) {
  json err = json::object();
  if (!e.have) return err;
  err = {{"a_pose_mm", rounded(e.a_pose_mm, 2)}, {"b_pose_mm", rounded(e.b_pose_mm, 2)},
         {"b_registered_mm", rounded(e.b_registered_mm, 2)}};
  if (e.have_window) {
    err["b_minus_a_window_mean_mm"] = rounded(e.window_mean_mm, 2);
    err["b_minus_a_window_spread_mm"] = rounded(e.window_spread_mm, 2);
  }
  if (e.have_a_encoder) err["a_encoder_mm"] = rounded(e.a_encoder_mm, 2);
  if (e.have_b_encoder) err["b_encoder_mm"] = rounded(e.b_encoder_mm, 2);
  return err;
}

json windows_json(const AlignStages& st, const AlignOptions& o) {
  const Refinement& r = st.windows;
  json list = json::array();
  for (size_t k = 0; k < r.field.windows.size(); ++k) {
    const WindowShift& w = r.field.windows[k];
    json sec = json::array();
    for (double v : w.sector_mm) sec.push_back(std::isfinite(v) ? json(rounded(v, 3)) : json());
    list.push_back({{"chainage_m", rounded(w.chainage_m, 4)}, {"ok", w.ok}, {"peak", rounded(w.peak, 4)},
                    {"shift_mm", rounded(w.shift_mm, 3)}, {"sigma_mm", rounded(w.sigma_mm, 3)},
                    {"all_columns_mm", rounded(w.all_mm, 3)}, {"tilt_sin_mm", rounded(w.tilt_sin_mm, 3)},
                    {"tilt_cos_mm", rounded(w.tilt_cos_mm, 3)}, {"sectors_used", w.sectors_used},
                    {"sector_shift_mm", sec}, {"chainage_error", window_error_json(st.truth.windows[k])}});
  }
  return {{"window_m", o.window_m}, {"search_mm", o.window_search_mm}, {"sectors", o.sectors}, {"applied", r.applied},
          {"rms_about_global_mm", rounded(r.rms_about_global_mm, 3)},
          {"sampling_floor_mm", rounded(r.sampling_floor_mm, 3)}, {"truth", st.truth.have_truth},
          {"chainage_error_along", along_json(st.truth.along)}, {"list", list}};
}

json icp_json(const IcpCheck& c, const AlignOptions& o) {
  json j = {{"mode", o.icp}};
  if (c.ran)
    j.update({{"converged", c.icp.converged},
              {"points_a", c.icp.target_points},
              {"points_b", c.icp.source_points},
              {"radial_offset_mm", rounded(c.radial_offset_mm, 3)},
              {"step_mm", rounded(c.icp.tz_mm, 3)},
              {"roll_step_deg", rounded(c.icp.roll_deg, 4)},
              {"rms_before_mm", rounded(c.icp.rms_before_mm, 4)},
              {"rms_after_mm", rounded(c.icp.rms_after_mm, 4)},
              {"inliers_before", rounded(c.icp.inliers_before, 4)},
              {"inliers_after", rounded(c.icp.inliers_after, 4)}});
  if (!c.verdict.empty()) j["verdict"] = c.verdict;
  return j;
}

json second_pass_json(const SecondPass& p, const AlignOptions& o) {
  json j = {{"outlier_mm", o.outlier_mm}};
  if (p.run)
    j.update({{"excluded_cells", p.excluded_cells},
              {"excluded_pct",
               rounded(100.0 * double(p.excluded_cells) / double(std::max<size_t>(1, size_t(p.compared_cells))), 2)},
              {"first_shift_mm", rounded(p.first_shift_mm, 3)},
              {"first_roll_deg", rounded(p.first_roll_deg, 4)},
              {"shift_mm", rounded(p.shift_mm, 3)},
              {"roll_deg", rounded(p.roll_deg, 4)},
              {"verdict", p.verdict}});
  return j;
}

json difference_json(const Difference& d, const AlignOptions& o) {
  const Stats& tot = d.total;
  const map::Grid& diff = d.grid;
  return {{"cells", tot.cells},
          {"area_m2", rounded(double(tot.cells) * d.cell_mm2 / 1e6, 4)},
          {"chainage_from_m", rounded(diff.chainage_m(0), 4)},
          {"chainage_to_m", rounded(diff.chainage_m(diff.rows() - 1), 4)},
          {"mean_mm", rounded(tot.mean, 3)},
          {"median_mm", rounded(tot.median, 3)},
          {"min_mm", rounded(tot.min, 3)},
          {"p05_mm", rounded(tot.p05, 3)},
          {"max_mm", rounded(tot.max, 3)},
          {"under_spec_pct", rounded(tot.under_pct, 3)},
          {"step_mm", diff.step_mm},
          {"clock_step_deg", rounded(diff.clock_step_deg(), 4)},
          {"sheet_range_mm", sheet_range_mm(tot, o)}};
}

json per_metre_json(const Statistics& st, const AlignOptions& o) {
  json per_m = json::array();
  for (const MetreStats& ms : st.per_metre) {
    const Stats& s = ms.stats;
    const long m = ms.from_m;
    per_m.push_back({{"from_m", m}, {"to_m", m + 1}, {"cells", s.cells}, {"coverage_pct", rounded(ms.coverage_pct, 2)},
                     {"mean_mm", rounded(s.mean, 3)}, {"min_mm", rounded(s.min, 3)}, {"p05_mm", rounded(s.p05, 3)},
                     {"max_mm", rounded(s.max, 3)}, {"under_spec_pct", rounded(s.under_pct, 3)},
                     {"pass", s.under_pct <= o.max_under_pct}});
  }
  return per_m;
}

json thin_spots_json(const std::vector<ThinSpot>& spots) {
  json spots_json = json::array();
  for (const ThinSpot& s : spots)
    spots_json.push_back({{"id", s.id}, {"chainage_start_m", rounded(s.ch0, 4)}, {"chainage_end_m", rounded(s.ch1, 4)},
                          {"clock_start_deg", rounded(s.clock0, 2)}, {"clock_end_deg", rounded(s.clock1, 2)},
                          {"length_mm", rounded(s.length_mm, 1)}, {"arc_mm", rounded(s.arc_mm, 1)},
                          {"area_mm2", rounded(s.area_mm2, 0)}, {"min_mm", rounded(s.min_mm, 3)},
                          {"mean_mm", rounded(s.mean_mm, 3)}, {"centre_chainage_m", rounded(s.centre_ch, 4)},
                          {"centre_clock_deg", rounded(s.centre_clock, 2)}, {"centre_clock", oclock(s.centre_clock)}});
  return spots_json;
}

json defect_changes_json(const DefectChanges& dc) {
  json changes = json::array();
  int id = 0;
  for (const DefectChange& c : dc.list) {
    const map::Defect& d = dc.defect(c);
    const map::Defect* a = c.a >= 0 ? &dc.a.defects[size_t(c.a)] : nullptr;
    const map::Defect* b = c.b >= 0 ? &dc.b.defects[size_t(c.b)] : nullptr;
    ++id;
    char name[32];
    std::snprintf(name, sizeof name, "change_%03d.png", id);
    const double aa = a ? a->area_mm2 : 0, ba = b ? b->area_mm2 : 0;
    const double ah = a ? a->height_mm : 0, bh = b ? b->height_mm : 0;
    const double mind = c.min_difference_mm;
    changes.push_back({{"id", id},
                       {"status", c.status},
                       {"type", d.type},
                       {"direction", d.direction},
                       {"centre_chainage_m", rounded(d.centre_chainage_m, 4)},
                       {"centre_clock_deg", rounded(d.centre_clock_deg, 2)},
                       {"centre_clock", map::oclock(d.centre_clock_deg)},
                       {"a_area_mm2", a ? json(rounded(aa, 0)) : json()},
                       {"b_area_mm2", b ? json(rounded(ba, 0)) : json()},
                       {"area_change_mm2", rounded(ba - aa, 0)},
                       {"a_height_mm", a ? json(rounded(ah, 2)) : json()},
                       {"b_height_mm", b ? json(rounded(bh, 2)) : json()},
                       {"height_change_mm", rounded(bh - ah, 2)},
                       {"min_difference_mm", std::isfinite(mind) ? json(rounded(mind, 3)) : json()},
                       {"thumbnail", std::string("thumbs/") + name}});
  }
  return changes;
}

}  // namespace

json align_summary(const AlignStages& st, const MapOutputs& maps, const std::string& out_dir, const AlignOptions& o) {
  const bool pass_area = st.difference.total.under_pct <= o.max_under_pct;
  json sheets = json::array();
  for (const std::string& p : maps.sheets) sheets.push_back(fs::path(p).lexically_relative(out_dir).string());
  return {{"a", scan_json(st.scans.a, st.scans.grid_a)},
          {"b", scan_json(st.scans.b, st.grid_b)},
          {"quantity", compared_quantity(st.scans)},
          {"method", "pose sources; masked NCC of high-passed deviation grids (FFT) for axial shift and roll; PCL ICP "
                     "(axial + roll) on the ring clouds, bounded by the correlation"},
          {"transform", transform_json(st, o)},
          {"correlation", correlation_json(st.coarse.correlation, o)},
          {"windows", windows_json(st, o)},
          {"icp", icp_json(st.icp, o)},
          {"second_pass", second_pass_json(st.coarse.second_pass, o)},
          {"difference", difference_json(st.difference, o)},
          {"spec",
           {{"min_thickness_mm", o.min_thickness_mm},
            {"max_under_pct", o.max_under_pct},
            {"min_spot_mm", o.min_spot_mm},
            {"thin_spots", st.spots.size()},
            {"pass", pass_area && st.spots.empty()},
            {"pass_area", pass_area}}},
          {"per_metre", per_metre_json(st.statistics, o)},
          {"thin_spots", thin_spots_json(st.spots)},
          {"defect_changes", defect_changes_json(st.defects)},
          {"sheets", sheets}};
}

}  // namespace pipescan::align
