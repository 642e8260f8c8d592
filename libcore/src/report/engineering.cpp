// The report's engineering figures (report/engineering.hpp): the rings of ovality.csv, the
// per-metre grades, the plots' series, the cross-sections from profiles.csv and the F3080 export.
#include "pipescan/report/engineering.hpp"
#include "pipescan/core/math.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"

namespace fs = std::filesystem;

namespace pipescan::report {

namespace {

double max_nan(double a, double b) {
  if (!std::isfinite(a)) return b;
  if (!std::isfinite(b)) return a;
  return std::max(a, b);
}
double min_nan(double a, double b) {
  if (!std::isfinite(a)) return b;
  if (!std::isfinite(b)) return a;
  return std::min(a, b);
}
}  // namespace

double SectionRow::diameter_deviation_mm(double nominal_mm) const {
  const double lo = d_min_mm - nominal_mm, hi = d_max_mm - nominal_mm;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return kNaN;
  return std::fabs(lo) >= std::fabs(hi) ? lo : hi;
}

SectionData read_sections(const std::string& derived_dir, const std::vector<UnmeasuredRow>& areas) {
  SectionData d;
  const std::string path = derived_dir + "/ovality.csv";
  if (!fs::exists(path)) return d;
  d.source = "ovality.csv";
  io::CsvReader r(path, {"frame", "chainage_m"});
  const std::vector<std::string> names = {"d_mean_mm", "d_min_mm", "d_max_mm", "d_x_mm", "d_y_mm",
                                          "ovality_astm_f1216_pct", "area_change_pct"};
  std::vector<size_t> cols;
  for (const std::string& n : names) {
    const int c = r.column_index(n);
    if (c < 0) throw DataError(path, 1, "a column '" + n + "' in the header");
    cols.push_back(size_t(c));
  }
  auto cell = [&](size_t k) { return r.empty_cell(cols[k]) ? kNaN : r.number(cols[k]); };
  while (r.next()) {
    SectionRow s;
    s.frame = long(r.integer(0));
    s.chainage_m = r.number(1);
    s.d_mean_mm = cell(0);
    s.d_min_mm = cell(1);
    s.d_max_mm = cell(2);
    s.d_x_mm = cell(3);
    s.d_y_mm = cell(4);
    s.ovality_pct = cell(5);
    s.area_change_pct = cell(6);
    double gap_deg = 0;
    for (const UnmeasuredRow& a : areas)
      if (s.chainage_m >= a.chainage_start_m - 1e-9 && s.chainage_m <= a.chainage_end_m + 1e-9)
        gap_deg += std::fmod(a.clock_end_deg - a.clock_start_deg + 360.0, 360.0);
    s.unreliable = gap_deg >= kBridgedGapDeg;
    d.rows.push_back(s);
  }
  return d;
}

const char* grade_text(Grade g) {
  switch (g) {
    case Grade::Pass: return "pass";
    case Grade::Fail: return "FAIL";
    case Grade::NotMeasured: return "not measured";
  }
  return "";
}

Grade grade(double value, double limit) {
  if (!std::isfinite(value)) return Grade::NotMeasured;
  return value > limit ? Grade::Fail : Grade::Pass;
}

std::vector<MetreRow> per_metre_table(const SectionData& sections, const std::vector<DefectRow>& defects,
                                      double nominal_mm, const EngineeringLimits& lim, double bin_m) {
  std::vector<MetreRow> out;
  if (sections.rows.empty() || !(bin_m > 0)) return out;
  double lo = INFINITY, hi = -INFINITY;
  for (const SectionRow& s : sections.rows) lo = std::min(lo, s.chainage_m), hi = std::max(hi, s.chainage_m);
  const long first = long(std::floor(lo / bin_m + 1e-9)), last = long(std::floor(hi / bin_m + 1e-9));
  for (long k = first; k <= last; ++k) {
    MetreRow m;
    m.from_m = double(k) * bin_m;
    m.to_m = double(k + 1) * bin_m;
    out.push_back(m);
  }
  std::vector<double> sx(out.size(), 0), sy(out.size(), 0);
  std::vector<int> nx(out.size(), 0), ny(out.size(), 0);
  for (const SectionRow& s : sections.rows) {
    const size_t bin = size_t(long(std::floor(s.chainage_m / bin_m + 1e-9)) - first);
    MetreRow& m = out[bin];
    if (s.unreliable) {
      ++m.rings_left_out;
      continue;
    }
    ++m.rings;
    m.ovality_max_pct = max_nan(m.ovality_max_pct, s.ovality_pct);
    m.capacity_loss_max_pct = max_nan(m.capacity_loss_max_pct, s.capacity_loss_pct());
    m.min_bore_mm = min_nan(m.min_bore_mm, s.d_min_mm);
    if (std::isfinite(s.d_x_mm)) sx[bin] += s.d_x_mm, ++nx[bin];
    if (std::isfinite(s.d_y_mm)) sy[bin] += s.d_y_mm, ++ny[bin];
    const double dev = s.diameter_deviation_mm(nominal_mm);
    if (std::isfinite(dev) && !(std::fabs(dev) <= std::fabs(m.diameter_deviation_mm))) m.diameter_deviation_mm = dev;
  }
  for (size_t i = 0; i < out.size(); ++i) {
    MetreRow& m = out[i];
    if (nx[i]) m.d_x_mean_mm = sx[i] / nx[i];
    if (ny[i]) m.d_y_mean_mm = sy[i] / ny[i];
    for (const DefectRow& d : defects)
      if (d.chainage_end_m >= m.from_m && d.chainage_start_m < m.to_m) {
        m.defect_ids.push_back(d.id);
        m.defect_height_max_mm = max_nan(m.defect_height_max_mm, d.height_mm);
      }
    m.ovality = grade(m.ovality_max_pct, lim.ovality_pct);
    m.diameter = grade(std::fabs(m.diameter_deviation_mm), lim.diameter_deviation_mm);
    m.capacity = grade(m.capacity_loss_max_pct, lim.capacity_loss_pct);
    m.defect = m.defect_ids.empty() ? Grade::Pass : grade(m.defect_height_max_mm, lim.defect_height_mm);
    const Grade all[] = {m.ovality, m.diameter, m.capacity, m.defect};
    if (std::find(std::begin(all), std::end(all), Grade::Fail) != std::end(all))
      m.overall = Grade::Fail;
    else if (m.ovality == Grade::Pass && m.diameter == Grade::Pass && m.capacity == Grade::Pass)
      m.overall = Grade::Pass;
  }
  return out;
}

std::vector<EngineeringPlot> engineering_plots(const SectionData& sections, double nominal_mm,
                                               const EngineeringLimits& lim) {
  std::vector<EngineeringPlot> plots;
  if (sections.rows.empty()) return plots;
  // Rings crossing unmeasured areas break the lines (NaN) rather than draw what was misread.
  auto series = [&](const std::string& label, const std::string& colour, auto value) {
    PlotSeries s{label, colour, {}, {}};
    for (const SectionRow& r : sections.rows) {
      s.x.push_back(r.chainage_m);
      s.y.push_back(r.unreliable ? kNaN : value(r));
    }
    return s;
  };
  EngineeringPlot d;
  d.id = "diameters";
  d.heading = "Diameters along chainage";
  d.series = {series("X (3-9 o'clock)", "#1b9e77", [](const SectionRow& r) { return r.d_x_mm; }),
              series("Y (12-6 o'clock)", "#7570b3", [](const SectionRow& r) { return r.d_y_mm; }),
              series("mean", "#666666", [](const SectionRow& r) { return r.d_mean_mm; }),
              series("minimum bore (Dmin)", "#d95f02", [](const SectionRow& r) { return r.d_min_mm; })};
  d.options.y_label = "diameter (mm)";
  d.options.y_from_zero = false;
  d.options.title = "X, Y, mean diameter and minimum bore along chainage";
  d.options.ref_lines = {{nominal_mm, "DN " + fixed_text(nominal_mm, 1) + " mm", "#333333"}};
  d.caption = "per ring, from ovality.csv: X and Y the smoothed opposite-ray diameters 3-9 and 12-6 o'clock, "
              "minimum bore the smallest smoothed diameter of the section";
  plots.push_back(d);

  EngineeringPlot c;
  c.id = "capacity";
  c.heading = "Cross-sectional area: capacity loss along chainage";
  c.series = {series("capacity loss 100 (1 - A / A_nominal)", "#b2182b", [](const SectionRow& r) { return r.capacity_loss_pct(); })};
  c.options.y_label = "capacity loss (%)";
  c.options.y_from_zero = true;
  c.options.title = "capacity loss along chainage";
  c.options.ref_lines = {{lim.capacity_loss_pct, "limit " + fixed_text(lim.capacity_loss_pct, 2) + " %", "#b2182b"},
                         {0, "nominal area", "#333333"}};
  c.caption = "per ring: the measured section's area (polar integral of the rays) against the nominal circle's, "
              "positive = less area than nominal";
  plots.push_back(c);

  EngineeringPlot o;
  o.id = "ovality-limit";
  o.heading = "Ovality (ASTM F1216) against the limit";
  o.series = {series("ASTM F1216 (Dmean - Dmin) / Dmean", "#b2182b", [](const SectionRow& r) { return r.ovality_pct; })};
  o.options.y_label = "ovality (%)";
  o.options.title = "ASTM F1216 ovality along chainage with the limit";
  o.options.ref_lines = {{lim.ovality_pct, "limit " + fixed_text(lim.ovality_pct, 2) + " %", "#b2182b"}};
  o.caption = "per ring; the dashed line is the ovality limit of the per-metre table";
  plots.push_back(o);
  return plots;
}

std::vector<double> resample_ring(const RingProfile& ring, int n) {
  std::vector<std::pair<double, double>> rays;  // clock in [0, 360), radius (NaN invalid)
  size_t valid = 0;
  for (size_t i = 0; i < ring.clock_deg.size() && i < ring.radius_mm.size(); ++i) {
    double c = std::fmod(ring.clock_deg[i], 360.0);
    if (c < 0) c += 360;
    rays.push_back({c, ring.radius_mm[i]});
    valid += std::isfinite(ring.radius_mm[i]);
  }
  std::vector<double> out(size_t(std::max(n, 0)), kNaN);
  if (valid < 3 || n <= 0) return out;
  std::sort(rays.begin(), rays.end());
  for (int k = 0; k < n; ++k) {
    const double a = 360.0 * k / n;
    // The rays either side of a, around the circle.
    auto it = std::upper_bound(rays.begin(), rays.end(), a, [](double v, const std::pair<double, double>& ray) { return v < ray.first; });
    const auto& after = it == rays.end() ? rays.front() : *it;
    const auto& before = it == rays.begin() ? rays.back() : *(it - 1);
    if (before.first == a) {
      out[size_t(k)] = before.second;
      continue;
    }
    double span = after.first - before.first;
    if (span <= 0) span += 360;
    double t = a - before.first;
    if (t < 0) t += 360;
    out[size_t(k)] = before.second + (after.second - before.second) * (t / span);  // NaN when either is
  }
  return out;
}

namespace {
std::map<long, double> ring_chainages(const std::string& derived_dir) {
  std::map<long, double> m;
  const std::string path = derived_dir + "/rings/rings.csv";
  if (!fs::exists(path)) return m;
  io::CsvReader r(path, {"frame", "t_s", "distance_m", "chainage_m"});
  while (r.next()) m[long(r.integer(0))] = r.number(3);
  return m;
}

void write_f3080_ring(io::CsvWriter& w, const RingProfile& ring, double nominal_r) {
  const std::vector<double> v = resample_ring(ring, kF3080Measurements);
  const std::string frame = std::to_string(ring.frame), ch = io::format_fixed(ring.chainage_m, 4);
  for (int k = 0; k < kF3080Measurements; ++k) {
    const double r = v[size_t(k)];
    const bool ok = std::isfinite(r);
    w.row({frame, ch, std::to_string(k), io::format_fixed(360.0 * k / kF3080Measurements, 4),
           ok ? io::format_fixed(r, 3) : "", ok ? io::format_fixed(r - nominal_r, 3) : "", ok ? "1" : "0"});
  }
}
}  // namespace

ProfilesPass read_profiles(const std::string& derived_dir, const std::vector<long>& frames, double min_confidence,
                           double nominal_mm, const std::string& f3080_csv,
                           const std::function<void(const RingProfile&)>& on_ring) {
  ProfilesPass pass;
  const std::string path = derived_dir + "/rings/profiles.csv";
  if (!fs::exists(path)) return pass;
  const std::map<long, double> chainage = ring_chainages(derived_dir);
  const std::set<long> wanted(frames.begin(), frames.end());
  std::map<long, RingProfile> kept;
  io::CsvReader r(path, {"frame", "ray", "clock_deg", "radius_mm", "deviation_mm", "confidence"});
  const int c_red = r.column_index("red"), c_green = r.column_index("green"), c_blue = r.column_index("blue");
  const bool colour = c_red >= 0 && c_green >= 0 && c_blue >= 0;
  auto byte = [&](int c) { return (unsigned char)std::clamp(r.integer(size_t(c)), 0LL, 255LL); };
  std::unique_ptr<io::CsvWriter> w;
  if (!f3080_csv.empty())
    w = std::make_unique<io::CsvWriter>(f3080_csv, std::vector<std::string>{"frame", "chainage_m", "index", "clock_deg", "radius_mm",
                                                                           "deviation_from_nominal_mm", "valid"});
  RingProfile cur;
  auto flush = [&]() {
    if (cur.frame < 0) return;
    auto c = chainage.find(cur.frame);
    cur.chainage_m = c == chainage.end() ? kNaN : c->second;
    ++pass.rings;
    if (w) {
      write_f3080_ring(*w, cur, nominal_mm / 2);
      pass.f3080_rows += kF3080Measurements;
    }
    if (on_ring) on_ring(cur);
    if (wanted.count(cur.frame)) kept[cur.frame] = cur;
  };
  while (r.next()) {
    const long frame = long(r.integer(0));
    if (frame != cur.frame) {
      flush();
      cur = RingProfile{};
      cur.frame = frame;
    }
    const bool valid = !r.empty_cell(3) && r.number(5) > 0 && r.number(5) >= min_confidence;
    cur.clock_deg.push_back(r.number(2));
    cur.radius_mm.push_back(valid ? r.number(3) : kNaN);
    for (int c : {c_red, c_green, c_blue}) cur.rgb.push_back(colour ? byte(c) : 128);
  }
  flush();
  if (w) w->commit();
  for (long f : frames)
    if (auto it = kept.find(f); it != kept.end()) pass.wanted.push_back(it->second);
  return pass;
}

SectionPick pick_sections(const SectionData& sections, const std::vector<DefectRow>& worst, int max_sections) {
  SectionPick p;
  if (sections.rows.empty()) return p;
  auto nearest = [&](double ch) {
    const SectionRow* best = &sections.rows.front();
    for (const SectionRow& s : sections.rows)
      if (std::fabs(s.chainage_m - ch) < std::fabs(best->chainage_m - ch)) best = &s;
    return best->frame;
  };
  for (const char* sev : {"severe", "moderate"})
    for (const DefectRow& d : worst) {
      if (d.severity != sev || int(p.defect_frames.size()) >= max_sections) continue;
      p.defect_frames.push_back(nearest(d.peak_chainage_m));
      p.defects.push_back(d);
    }
  std::vector<const SectionRow*> ok;
  for (const SectionRow& s : sections.rows)
    if (!s.unreliable && std::isfinite(s.d_mean_mm)) ok.push_back(&s);
  // Every ring crossing a wide unmeasured area (a blind arc along the whole run): the match is
  // still drawn, on all the rings (the page lists the areas).
  if (ok.empty())
    for (const SectionRow& s : sections.rows)
      if (std::isfinite(s.d_mean_mm)) ok.push_back(&s);
  if (!ok.empty()) {
    std::sort(ok.begin(), ok.end(), [](const SectionRow* a, const SectionRow* b) {
      return a->d_mean_mm != b->d_mean_mm ? a->d_mean_mm < b->d_mean_mm : a->frame < b->frame;
    });
    p.reference_frame = ok[ok.size() / 2]->frame;
  }
  return p;
}

namespace {
CrossSection make_section(const RingProfile& ring, double nominal_mm) {
  CrossSection c;
  c.ring = ring;
  c.nominal_radius_mm = nominal_mm / 2;
  double sum = 0, worst = 0;
  size_t n = 0;
  for (double r : ring.radius_mm) {
    if (!std::isfinite(r)) continue;
    sum += r - c.nominal_radius_mm;
    worst = std::max(worst, std::fabs(r - c.nominal_radius_mm));
    ++n;
  }
  if (n) c.mean_offset_mm = sum / double(n), c.max_offset_mm = worst;
  c.valid_pct = ring.radius_mm.empty() ? 0 : 100.0 * double(n) / double(ring.radius_mm.size());
  return c;
}
}  // namespace

std::vector<CrossSection> cross_sections(const SectionPick& pick, const std::vector<RingProfile>& profiles,
                                         double nominal_mm, double exaggeration) {
  std::vector<CrossSection> out;
  auto find = [&](long frame) -> const RingProfile* {
    for (const RingProfile& p : profiles)
      if (p.frame == frame) return &p;
    return nullptr;
  };
  for (size_t i = 0; i < pick.defect_frames.size(); ++i) {
    const RingProfile* p = find(pick.defect_frames[i]);
    if (!p) continue;
    const DefectRow& d = pick.defects[i];
    CrossSection c = make_section(*p, nominal_mm);
    c.exaggeration = exaggeration;
    c.purpose = "defect";
    c.title = "defect " + std::to_string(d.id) + ": " + d.severity + " " + d.type + ", peak " + fixed_text(d.peak_mm, 2) +
              " mm at " + fixed_text(d.peak_chainage_m, 3) + " m, " + d.peak_clock;
    out.push_back(std::move(c));
  }
  if (const RingProfile* p = pick.reference_frame >= 0 ? find(pick.reference_frame) : nullptr) {
    CrossSection c = make_section(*p, nominal_mm);
    c.exaggeration = exaggeration;
    c.purpose = "reference";
    c.title = "reference: nominal circle DN " + fixed_text(nominal_mm, 1) + " mm on the measured profile";
    out.push_back(std::move(c));
  }
  return out;
}

std::string sibling_path(const std::string& out_html, const std::string& suffix) {
  const std::string ext = ".html";
  if (out_html.size() > ext.size() && out_html.compare(out_html.size() - ext.size(), ext.size(), ext) == 0)
    return out_html.substr(0, out_html.size() - ext.size()) + suffix;
  return out_html + suffix;
}

void write_per_metre_csv(const std::string& path, const std::vector<MetreRow>& rows, const EngineeringLimits& lim) {
  io::CsvWriter w(path, {"chainage_from_m", "chainage_to_m", "rings", "rings_left_out", "ovality_max_pct", "ovality",
                         "diameter_deviation_mm", "diameter", "capacity_loss_max_pct", "capacity", "min_bore_mm", "d_x_mean_mm", "d_y_mean_mm",
                         "defect_height_max_mm", "defect", "defect_ids", "overall", "ovality_limit_pct",
                         "diameter_deviation_limit_mm", "capacity_loss_limit_pct", "defect_height_limit_mm"});
  auto cell = [](double v, int d) { return std::isfinite(v) ? io::format_fixed(v, d) : std::string(); };
  auto g = [](Grade x) { return std::string(x == Grade::Pass ? "pass" : x == Grade::Fail ? "fail" : "not_measured"); };
  for (const MetreRow& m : rows) {
    std::string ids;
    for (int id : m.defect_ids) ids += (ids.empty() ? "" : " ") + std::to_string(id);
    w.row({io::format_fixed(m.from_m, 3), io::format_fixed(m.to_m, 3), std::to_string(m.rings),
           std::to_string(m.rings_left_out), cell(m.ovality_max_pct, 4), g(m.ovality), cell(m.diameter_deviation_mm, 3),
           g(m.diameter), cell(m.capacity_loss_max_pct, 4), g(m.capacity), cell(m.min_bore_mm, 3), cell(m.d_x_mean_mm, 3), cell(m.d_y_mean_mm, 3),
           cell(m.defect_height_max_mm, 3), g(m.defect), ids, g(m.overall), io::format_double(lim.ovality_pct),
           io::format_double(lim.diameter_deviation_mm), io::format_double(lim.capacity_loss_pct),
           io::format_double(lim.defect_height_mm)});
  }
  w.commit();
}

}  // namespace pipescan::report
