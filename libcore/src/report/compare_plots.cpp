// compare-report, stage 2: the page's plots as inline SVG (report/compare_stages.hpp).
#include <vector>

#include "compare_util.hpp"
#include "pipescan/report/compare_stages.hpp"

namespace pipescan::report {

using compare::jd;
using compare::jt;

namespace {

PlotOptions plot_options(const CompareOptions& opt) {
  PlotOptions po;
  po.width_px = opt.plot_width_px;
  po.height_px = opt.plot_height_px;
  return po;
}

// The correlation's axial profile at the peak's roll, the applied shift as a band.
std::string correlation_plot(const nlohmann::json& j, const CompareOptions& opt) {
  const nlohmann::json &C = j["correlation"], &T = j["transform"];
  if (!(C.contains("profile") && C["profile"].is_array() && !C["profile"].empty())) return "";
  PlotSeries s{"NCC at the peak's roll", "#1f77b4", {}, {}};
  for (const auto& p : C["profile"])
    if (p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number()) {
      s.x.push_back(p[0].get<double>());
      s.y.push_back(p[1].get<double>());
    }
  PlotOptions po = plot_options(opt);
  po.x_label = "axial shift of scan b (mm)";
  po.y_label = "normalised cross-correlation";
  po.title = "correlation against axial shift";
  const double shift = jd(T, "axial_shift_mm");
  return svg_line_plot({s}, {PlotBand{shift - 1, shift + 1, "applied shift"}}, po);
}

// Per window (thesis Fig. 3.33): the pose sources' chainage errors against the simulator's truth
// when align-scans had it, and the shift applied to b.
void window_plots(const nlohmann::json& j, const CompareOptions& opt, ComparePlots& p) {
  const nlohmann::json& W = j["windows"];
  p.truth = W.contains("truth") && W["truth"].is_boolean() && W["truth"].get<bool>();
  const std::string src_a = j.contains("a") ? jt(j["a"], "pose_source") : "", src_b = j.contains("b") ? jt(j["b"], "pose_source") : "";
  struct Col {
    const char* key;
    std::string label;
    const char* colour;
  };
  std::vector<Col> cols;
  if (p.truth)
    cols = {{"a_encoder_mm", "scan a, encoder only", "#ff7f0e"},
            {"b_encoder_mm", "scan b, encoder only", "#d62728"},
            {"a_pose_mm", "scan a, " + src_a, "#1f77b4"},
            {"b_pose_mm", "scan b, " + src_b, "#9467bd"},
            {"b_registered_mm", "scan b, registered onto a", "#2ca02c"}};
  std::vector<PlotSeries> series;
  for (const Col& c : cols) series.push_back({c.label, c.colour, {}, {}});
  PlotSeries shift{"shift applied to b", "#2ca02c", {}, {}}, lo{"- 1 sigma", "#999999", {}, {}}, hi{"+ 1 sigma", "#999999", {}, {}};
  for (const auto& w : W["list"]) {
    if (!w.is_object() || !w.contains("ok") || !w["ok"].is_boolean() || !w["ok"].get<bool>()) continue;
    const double z = jd(w, "chainage_m");
    if (p.truth && w.contains("chainage_error") && w["chainage_error"].is_object()) {
      for (size_t k = 0; k < cols.size(); ++k) {
        const auto& e = w["chainage_error"];
        if (!e.contains(cols[k].key) || !e[cols[k].key].is_number()) continue;
        series[k].x.push_back(z);
        series[k].y.push_back(e[cols[k].key].get<double>());
      }
    }
    shift.x.push_back(z), lo.x.push_back(z), hi.x.push_back(z);
    shift.y.push_back(jd(w, "shift_mm"));
    lo.y.push_back(jd(w, "shift_mm") - jd(w, "sigma_mm"));
    hi.y.push_back(jd(w, "shift_mm") + jd(w, "sigma_mm"));
  }
  PlotOptions po = plot_options(opt);
  if (p.truth) {
    po.y_label = "chainage error (mm)";
    po.title = "chainage error along the pipe";
    p.chainage_error = svg_line_plot(series, {}, po);
  }
  po.y_label = "axial shift of scan b (mm)";
  po.title = "registration shift along the pipe";
  p.shift = svg_line_plot({shift, lo, hi}, {}, po);
}

// The difference along chainage: mean and minimum around the pipe, the spec, thin spots as bands.
std::string along_plot(const CompareInputs& in, const CompareOptions& opt) {
  const nlohmann::json& j = in.align;
  const std::string quantity = j.value("quantity", std::string("difference"));
  PlotSeries mean{"mean around the pipe", "#1f77b4", {}, {}}, mn{"minimum around the pipe", "#d62728", {}, {}},
      spec{"spec minimum", "#555555", {}, {}};
  const double sp = jd(j["spec"], "min_thickness_mm");
  for (const CompareAlongRow& r : in.along) {
    mean.x.push_back(r.chainage_m);
    mean.y.push_back(r.mean_mm);
    mn.x.push_back(r.chainage_m);
    mn.y.push_back(r.min_mm);
  }
  if (!mean.x.empty()) {
    spec.x = {mean.x.front(), mean.x.back()};
    spec.y = {sp, sp};
  }
  PlotOptions po = plot_options(opt);
  po.y_label = quantity + " (mm)";
  po.title = quantity + " along chainage";
  std::vector<PlotBand> bands;
  if (j.contains("thin_spots") && j["thin_spots"].is_array())
    for (const auto& t : j["thin_spots"])
      bands.push_back({jd(t, "chainage_start_m"), jd(t, "chainage_end_m"), "thin spot " + jt(t, "id")});
  return svg_line_plot({mean, mn, spec}, bands, po);
}

}  // namespace

ComparePlots build_compare_plots(const CompareInputs& in, const CompareOptions& opt) {
  const nlohmann::json& j = in.align;
  ComparePlots p;
  p.correlation = correlation_plot(j, opt);
  p.windows = j.contains("windows") && j["windows"].is_object() && j["windows"].contains("list") &&
              j["windows"]["list"].is_array() && !j["windows"]["list"].empty();
  if (p.windows) window_plots(j, opt, p);
  if (in.have_along) p.along = along_plot(in, opt);
  return p;
}

}  // namespace pipescan::report
