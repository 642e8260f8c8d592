// The viewer's readers (view/view_data.hpp): rings and profiles into compact arrays, the mesh,
// the trajectory, the defect table, the frames to embed.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <unordered_map>

#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/map/grid.hpp"
#include "pipescan/report/summary.hpp"
#include "pipescan/view/view_data.hpp"

namespace fs = std::filesystem;

namespace pipescan::view {

namespace {



// rings.csv in file order; the columns the page shows.
RingTable read_rings(const std::string& path) {
  io::CsvReader r(path, {"frame", "t_s", "distance_m", "chainage_m", "centre_x_mm", "centre_y_mm", "mean_radius_mm",
                         "d_min_mm", "d_max_mm", "ovality_pct"});
  auto need = [&](const char* name) {
    const int c = r.column_index(name);
    if (c < 0) throw DataError(path, 1, std::string("a column '") + name + "' (raycast's rings.csv)");
    return size_t(c);
  };
  const size_t c_fit = need("fit_radius_mm"), c_ahead = need("ahead_mm");
  const int c_roll = r.column_index("roll_deg"), c_std = r.column_index("chainage_std_m"),
            c_pitch = r.column_index("pitch_deg"), c_yaw = r.column_index("yaw_deg");
  RingTable t;
  t.has_std = c_std >= 0;
  auto opt = [&](int c) { return c >= 0 && !r.empty_cell(size_t(c)) ? r.number(size_t(c)) : kNaN; };
  while (r.next()) {
    t.frame.push_back(long(r.integer(0)));
    t.t_s.push_back(r.number(1));
    t.chainage_m.push_back(r.number(3));
    t.centre_x_mm.push_back(r.number(4));
    t.centre_y_mm.push_back(r.number(5));
    t.d_min_mm.push_back(r.empty_cell(7) ? kNaN : r.number(7));
    t.d_max_mm.push_back(r.empty_cell(8) ? kNaN : r.number(8));
    t.ovality_pct.push_back(r.empty_cell(9) ? kNaN : r.number(9));
    t.fit_radius_mm.push_back(r.number(c_fit));
    t.ahead_mm.push_back(r.number(c_ahead));
    const double roll = opt(c_roll);
    t.roll_deg.push_back(std::isfinite(roll) ? roll : 0.0);
    const double pitch = opt(c_pitch), yaw = opt(c_yaw);
    t.pitch_deg.push_back(std::isfinite(pitch) ? pitch : 0.0);
    t.yaw_deg.push_back(std::isfinite(yaw) ? yaw : 0.0);
    t.chainage_std_m.push_back(opt(c_std));
  }
  if (t.size() == 0) throw DataError(path, "no rings (the file has a header and no rows): nothing to view");
  return t;
}

template <class T>
void permute(std::vector<T>& v, const std::vector<size_t>& order) {
  std::vector<T> out;
  out.reserve(order.size());
  for (size_t i : order) out.push_back(v[i]);
  v.swap(out);
}

// The grid averaged over blocks of rows and sectors.
Mesh mesh_of(const map::Grid& g, const ViewerOptions& o) {
  Mesh m;
  if (g.rows() == 0 || g.rays == 0) return m;
  // At least two sections, so a short run still has a surface between them.
  const int k = std::max(1, std::min(int(std::lround(o.mesh_step_mm / g.step_mm)), g.rows() / 2));
  m.columns = std::min(o.mesh_columns, g.rays);
  m.rows = (g.rows() + k - 1) / k;
  m.chainage_m.resize(size_t(m.rows));
  m.radius_mm.assign(size_t(m.rows) * size_t(m.columns), float(kNaN));
  m.deviation_mm.assign(m.radius_mm.size(), float(kNaN));
  std::vector<double> sr(size_t(m.columns)), sd(size_t(m.columns));
  std::vector<int> n(size_t(m.columns));
  for (int b = 0; b < m.rows; ++b) {
    std::fill(sr.begin(), sr.end(), 0.0);
    std::fill(sd.begin(), sd.end(), 0.0);
    std::fill(n.begin(), n.end(), 0);
    const int r0 = b * k, r1 = std::min(g.rows(), r0 + k);
    m.chainage_m[size_t(b)] = float(0.5 * (g.chainage_m(r0) + g.chainage_m(r1 - 1)));
    for (int r = r0; r < r1; ++r)
      for (int j = 0; j < g.rays; ++j) {
        const float rad = g.radius_mm(r, j), dev = g.deviation_mm(r, j);
        if (!std::isfinite(rad) || !std::isfinite(dev)) continue;
        const size_t c = size_t(j) * size_t(m.columns) / size_t(g.rays);
        sr[c] += rad, sd[c] += dev, ++n[c];
      }
    for (int c = 0; c < m.columns; ++c)
      if (n[size_t(c)]) {
        m.radius_mm[size_t(b) * size_t(m.columns) + size_t(c)] = float(sr[size_t(c)] / n[size_t(c)]);
        m.deviation_mm[size_t(b) * size_t(m.columns) + size_t(c)] = float(sd[size_t(c)] / n[size_t(c)]);
      }
  }
  return m;
}

}  // namespace

int16_t quantise(double mm) {
  const double q = std::round(mm / kDeviationStepMm);
  return int16_t(std::clamp(q, double(INT16_MIN + 1), double(INT16_MAX)));
}

std::vector<int16_t> bin_ring(const std::vector<double>& radius_mm, const std::vector<double>& confidence,
                              double fit_radius_mm, int bins) {
  std::vector<double> sum(size_t(bins), 0.0);
  std::vector<int> n(size_t(bins), 0);
  const size_t rays = radius_mm.size();
  for (size_t j = 0; j < rays; ++j) {
    if (!std::isfinite(radius_mm[j]) || !(j < confidence.size() && confidence[j] > 0)) continue;
    const size_t b = j * size_t(bins) / rays;
    sum[b] += radius_mm[j] - fit_radius_mm;
    ++n[b];
  }
  std::vector<int16_t> out(size_t(bins), kNoRay);
  for (size_t b = 0; b < size_t(bins); ++b)
    if (n[b]) out[b] = quantise(sum[b] / n[b]);
  return out;
}

std::vector<float> bin_clocks(int rays, int bins) {
  std::vector<double> sum(size_t(bins), 0.0);
  std::vector<int> n(size_t(bins), 0);
  for (int j = 0; j < rays; ++j) {
    const size_t b = size_t(j) * size_t(bins) / size_t(rays);
    sum[b] += 360.0 * j / rays;
    ++n[b];
  }
  std::vector<float> out(static_cast<size_t>(bins));
  for (size_t b = 0; b < size_t(bins); ++b) out[b] = float(n[b] ? sum[b] / n[b] : 360.0 * (b + 0.5) / bins);
  return out;
}

double colour_range_mm(const Profiles& p) {
  std::vector<float> a;
  a.reserve(p.deviation.size() / 4 + 1);
  for (size_t i = 0; i < p.deviation.size(); i += 3)  // every third cell: a percentile, not a sum
    if (p.deviation[i] != kNoRay) a.push_back(float(std::abs(p.deviation[i] * kDeviationStepMm)));
  if (a.empty()) return 1.0;
  const size_t k = std::min(a.size() - 1, size_t(0.99 * double(a.size())));
  std::nth_element(a.begin(), a.begin() + long(k), a.end());
  return std::max(1.0, std::ceil(double(a[k]) * 2) / 2);
}

ScanData load_scan(const std::string& deployment, const std::string& derived_dir, const ViewerOptions& o, bool with_mesh) {
  ScanData s;
  s.meta = deploy::read_deployment_yml(deployment + "/deployment.yml");
  s.files.push_back(deployment + "/deployment.yml");
  const std::string rings_dir = derived_dir + "/rings";
  for (const char* f : {"rings.csv", "profiles.csv"})
    if (!fs::exists(rings_dir + "/" + f))
      throw DataError(rings_dir + "/" + f, std::string("no rings (missing rings/") + f +
                                               "): the viewer needs raycast's rings/rings.csv and rings/profiles.csv");
  s.rings = read_rings(rings_dir + "/rings.csv");
  std::unordered_map<long, size_t> row_of;
  for (size_t i = 0; i < s.rings.size(); ++i) row_of[s.rings.frame[i]] = i;
  std::vector<std::vector<int16_t>> binned(s.rings.size());
  int rays = 0;
  const map::Grid g = map::load_grid(
      deployment, rings_dir, map::GridOptions{},
      [&](long frame, double, const std::vector<double>& radius, const std::vector<double>& confidence) {
        auto it = row_of.find(frame);
        if (it == row_of.end()) return;
        rays = int(radius.size());
        const int bins = std::min(o.profile_rays, rays);
        binned[it->second] = bin_ring(radius, confidence, s.rings.fit_radius_mm[it->second], bins);
      });
  s.files.push_back(rings_dir + "/rings.csv");
  s.files.push_back(rings_dir + "/profiles.csv");
  if (rays == 0) throw DataError(rings_dir + "/profiles.csv", "no rays: nothing to view");
  s.profiles.rays = std::min(o.profile_rays, rays);
  s.profiles.clock_deg = bin_clocks(rays, s.profiles.rays);

  std::vector<size_t> order(s.rings.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return s.rings.chainage_m[a] < s.rings.chainage_m[b]; });
  RingTable& t = s.rings;
  permute(t.frame, order), permute(t.t_s, order), permute(t.chainage_m, order), permute(t.fit_radius_mm, order);
  permute(t.centre_x_mm, order), permute(t.centre_y_mm, order), permute(t.d_min_mm, order);
  permute(t.d_max_mm, order), permute(t.ovality_pct, order), permute(t.ahead_mm, order), permute(t.roll_deg, order);
  permute(t.pitch_deg, order), permute(t.yaw_deg, order);
  permute(t.chainage_std_m, order);
  s.profiles.deviation.reserve(order.size() * size_t(s.profiles.rays));
  for (size_t i : order) {
    if (binned[i].empty()) binned[i].assign(size_t(s.profiles.rays), kNoRay);
    s.profiles.deviation.insert(s.profiles.deviation.end(), binned[i].begin(), binned[i].end());
  }
  if (with_mesh) s.mesh = mesh_of(g, o);
  if (fs::exists(rings_dir + "/rings.csv.meta.json")) {
    const nlohmann::json side = report::read_json_object(rings_dir + "/rings.csv.meta.json");
    if (side.contains("summary") && side["summary"].is_object())
      s.pose_source = report::json_text(side["summary"], "pose_source");
  }
  s.range_mm = o.range_mm > 0 ? o.range_mm : colour_range_mm(s.profiles);
  return s;
}

Trajectory load_trajectory(const std::string& derived_dir, size_t max_rows) {
  Trajectory tr;
  const std::string path = derived_dir + "/poses/trajectory.csv";
  if (!fs::exists(path)) return tr;
  tr.file = path;
  io::CsvReader r(path, {"t_s", "chainage_m", "std_m"});
  const int c_src = r.column_index("source");
  std::vector<double> t, c, sd;
  std::vector<std::string> src;
  while (r.next()) {
    t.push_back(r.number(0));
    c.push_back(r.number(1));
    sd.push_back(r.number(2));
    src.emplace_back(c_src >= 0 ? std::string(r.str(size_t(c_src))) : std::string("file"));
  }
  const size_t stride = std::max<size_t>(1, (t.size() + max_rows - 1) / std::max<size_t>(1, max_rows));
  for (size_t i = 0; i < t.size(); i += stride) {
    tr.t_s.push_back(t[i]);
    tr.chainage_m.push_back(c[i]);
    tr.std_m.push_back(sd[i]);
    auto it = std::find(tr.source_names.begin(), tr.source_names.end(), src[i]);
    if (it == tr.source_names.end()) {
      if (tr.source_names.size() == 255) throw DataError(path, "more than 255 distinct pose sources in column 'source'");
      tr.source_names.push_back(src[i]);
      it = tr.source_names.end() - 1;
    }
    tr.source.push_back(uint8_t(it - tr.source_names.begin()));
  }
  return tr;
}

nlohmann::json load_defects(const std::string& derived_dir) {
  const std::string json_path = derived_dir + "/defects.json", csv_path = derived_dir + "/defects.csv";
  if (fs::exists(json_path)) {
    const nlohmann::json j = report::read_json_object(json_path);
    nlohmann::json out = {{"source", "defects.json"}, {"defects", nlohmann::json::array()},
                          {"unmeasured", nlohmann::json::array()}};
    if (j.contains("defects") && j["defects"].is_array()) out["defects"] = j["defects"];
    if (j.contains("unmeasured") && j["unmeasured"].is_array()) out["unmeasured"] = j["unmeasured"];
    for (const char* k : {"threshold_mm", "noise_sigma_mm", "measured_fraction"})
      if (j.contains(k)) out[k] = j[k];
    return out;
  }
  if (!fs::exists(csv_path)) return {{"source", ""}, {"defects", nlohmann::json::array()}, {"unmeasured", nlohmann::json::array()}};
  io::CsvReader r(csv_path, {"id", "type", "direction", "severity", "chainage_start_m", "chainage_end_m",
                             "clock_start_deg", "clock_end_deg"});
  nlohmann::json list = nlohmann::json::array();
  while (r.next()) {
    nlohmann::json d = nlohmann::json::object();
    for (size_t c = 0; c < r.header().size() && c < r.num_fields(); ++c) {
      const std::string cell(r.str(c));
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (!cell.empty() && end && *end == 0 && std::isfinite(v))
        d[r.header()[c]] = v;
      else
        d[r.header()[c]] = cell;
    }
    list.push_back(d);
  }
  return {{"source", "defects.csv"}, {"defects", list}, {"unmeasured", nlohmann::json::array()}};
}

std::vector<size_t> pick_still_rings(const RingTable& rings, double spacing_m, const std::vector<double>& must) {
  std::vector<size_t> out;
  double last = -INFINITY;
  for (size_t i = 0; i < rings.size(); ++i)
    if (spacing_m <= 0 || rings.chainage_m[i] >= last + spacing_m) {
      out.push_back(i);
      last = rings.chainage_m[i];
    }
  for (double c : must) {
    if (rings.size() == 0 || !std::isfinite(c)) continue;
    auto it = std::lower_bound(rings.chainage_m.begin(), rings.chainage_m.end(), c);
    size_t i = size_t(it - rings.chainage_m.begin());
    if (i == rings.size() || (i > 0 && c - rings.chainage_m[i - 1] <= rings.chainage_m[i] - c)) --i;
    out.push_back(i);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace pipescan::view
