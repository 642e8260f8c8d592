// The viewer's pre/post mode (view/view_data.hpp, load_compare): align-scans' folder checked
// against the deployment, the other scan moved into this one's chainage, the thickness map.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/report/summary.hpp"
#include "pipescan/view/view_data.hpp"

namespace fs = std::filesystem;

namespace pipescan::view {

namespace {

bool same_folder(const std::string& a, const std::string& b) {
  std::error_code ea, eb;
  const fs::path ca = fs::weakly_canonical(a, ea), cb = fs::weakly_canonical(b, eb);
  return !ea && !eb && ca == cb;
}

std::string text_of(const nlohmann::json& scan, const char* key) {
  auto it = scan.find(key);
  return it != scan.end() && it->is_string() ? it->get<std::string>() : std::string();
}

// Which scan of align.json this deployment is: by folder, else by stage and date.
bool is_scan_a(const nlohmann::json& align, const std::string& path, const std::string& deployment,
               const deploy::DeploymentMeta& meta) {
  const nlohmann::json &a = align["a"], &b = align["b"];
  for (const char* side : {"a", "b"}) {
    const nlohmann::json& s = align[side];
    if (text_of(s, "pipe_id") != meta.pipe_id)
      throw DataError(path, "a compare folder of another pipe: align.json's scan " + std::string(side) + " is pipe '" +
                                text_of(s, "pipe_id") + "', the deployment " + deployment + " is pipe '" +
                                meta.pipe_id + "'");
  }
  if (same_folder(text_of(a, "deployment"), deployment)) return true;
  if (same_folder(text_of(b, "deployment"), deployment)) return false;
  auto matches = [&](const nlohmann::json& s) {
    return text_of(s, "stage") == meta.stage && text_of(s, "date") == meta.date;
  };
  if (matches(a) && !matches(b)) return true;
  if (matches(b) && !matches(a)) return false;
  throw DataError(path, "the deployment " + deployment + " (stage " + meta.stage + ", " + meta.date +
                            ") is neither of its scans (a: " + text_of(a, "deployment") + ", b: " +
                            text_of(b, "deployment") + ")");
}

double number_of(const nlohmann::json& j, const char* key, const std::string& path) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_number() || !std::isfinite(it->get<double>()))
    throw DataError(path, std::string("a number '") + key + "' in align.json's transform");
  return it->get<double>();
}

// difference.csv (a's grid: chainage_m, d_<clock>...) resampled to step_mm x columns.
void read_thickness(const std::string& path, const ViewerOptions& o, CompareData& c) {
  io::CsvReader r(path, {"chainage_m"});
  const size_t rays = r.header().size() - 1;
  if (rays == 0) throw DataError(path, 1, "clock columns d_<clock> after chainage_m");
  std::vector<double> ch;
  std::vector<float> cells;
  while (r.next()) {
    ch.push_back(r.number(0));
    for (size_t j = 1; j <= rays; ++j)
      cells.push_back(j < r.num_fields() && !r.empty_cell(j) ? float(r.number(j)) : NAN);
  }
  if (ch.size() < 1) return;
  const double step_in = ch.size() > 1 ? (ch.back() - ch.front()) * 1000 / double(ch.size() - 1) : o.thickness_step_mm;
  const int k = std::max(1, int(std::lround(o.thickness_step_mm / std::max(1e-6, step_in))));
  c.thickness_columns = int(std::min<size_t>(size_t(o.thickness_columns), rays));
  c.thickness_rows = int((ch.size() + size_t(k) - 1) / size_t(k));
  c.thickness_step_mm = step_in * k;
  c.thickness_chainage0_m = ch.front() + 0.5 * (k - 1) * step_in / 1000 + c.offset_m;
  const size_t cols = size_t(c.thickness_columns);
  c.thickness.assign(size_t(c.thickness_rows) * cols, kNoRay);
  std::vector<double> sum(cols);
  std::vector<int> n(cols);
  for (int b = 0; b < c.thickness_rows; ++b) {
    std::fill(sum.begin(), sum.end(), 0.0);
    std::fill(n.begin(), n.end(), 0);
    for (size_t i = size_t(b) * size_t(k); i < std::min(ch.size(), size_t(b + 1) * size_t(k)); ++i)
      for (size_t j = 0; j < rays; ++j) {
        const float v = cells[i * rays + j];
        if (!std::isfinite(v)) continue;
        sum[j * cols / rays] += v;
        ++n[j * cols / rays];
      }
    for (size_t j = 0; j < cols; ++j)
      if (n[j])
        c.thickness[size_t(b) * cols + j] = quantise(sum[j] / n[j]);
  }
}

// align.json's accepted windows (docs/align.md#windows), when align-scans applied them.
void read_windows(const nlohmann::json& align, const std::string& path, CompareData& c) {
  auto w = align.find("windows");
  if (w == align.end() || !w->is_object() || !w->value("applied", false)) return;
  auto list = w->find("list");
  if (list == w->end() || !list->is_array())
    throw DataError(path, "a list 'windows.list' (align-scans' windows, applied: true)");
  double last = -INFINITY;
  for (const nlohmann::json& e : *list) {
    if (!e.is_object() || !e.value("ok", false)) continue;
    auto ch = e.find("chainage_m"), sh = e.find("shift_mm");
    if (ch == e.end() || sh == e.end() || !ch->is_number() || !sh->is_number() || !std::isfinite(ch->get<double>()) ||
        !std::isfinite(sh->get<double>()))
      throw DataError(path, "numbers 'chainage_m' and 'shift_mm' in every accepted window of 'windows.list'");
    if (ch->get<double>() <= last)
      throw DataError(path, "'windows.list' by increasing chainage_m (" + std::to_string(ch->get<double>()) +
                                " after " + std::to_string(last) + ")");
    last = ch->get<double>();
    align::WindowShift ws;
    ws.chainage_m = last;
    ws.shift_mm = sh->get<double>();
    ws.ok = true;
    c.windows.windows.push_back(ws);
  }
}

// The other scan's rings in this scan's frame: chainage and clock moved by the transform. With
// windows, b at chainage z_b sits at a's z_a = z_b + shift(z_a) / 1000 (the field is given at
// a's chainage; a few fixed-point steps, as the shift changes by millimetres per window), and a
// at z_a sits at b's z_a - shift(z_a) / 1000.
double to_this_frame(const CompareData& c, double z) {
  if (!c.this_is_a) return z - c.shift_at_mm(z) / 1000;
  double za = z + c.shift_at_mm(z + c.shift_mm / 1000) / 1000;
  for (int k = 0; k < 3; ++k) za = z + c.shift_at_mm(za) / 1000;
  return za;
}

void move_other(CompareData& c) {
  const double droll = c.this_is_a ? c.roll_deg : -c.roll_deg;
  for (double& z : c.other.rings.chainage_m) z = to_this_frame(c, z);
  for (float& a : c.other.profiles.clock_deg) a = float(std::fmod(a + droll + 360.0, 360.0));
}

}  // namespace

CompareData load_compare(const std::string& compare_dir, const std::string& deployment,
                         const deploy::DeploymentMeta& meta, const ViewerOptions& o) {
  CompareData c;
  if (compare_dir.empty()) return c;
  const std::string path = compare_dir + "/align.json";
  if (!fs::exists(path))
    throw DataError(path, "no align.json: the compare folder is align-scans' output folder of two scans of this pipe");
  const nlohmann::json align = report::read_json_object(path);
  for (const char* side : {"a", "b"})
    if (!align.contains(side) || !align[side].is_object())
      throw DataError(path, std::string("an object '") + side + "' (align-scans' scan metadata)");
  if (!align.contains("transform") || !align["transform"].is_object())
    throw DataError(path, "an object 'transform' (align-scans' alignment)");
  c.present = true;
  c.files.push_back(path);
  c.this_is_a = is_scan_a(align, path, deployment, meta);
  c.shift_mm = number_of(align["transform"], "axial_shift_mm", path);
  c.roll_deg = number_of(align["transform"], "roll_deg", path);
  c.offset_m = c.this_is_a ? 0.0 : -c.shift_mm / 1000;
  c.windows.global_mm = c.shift_mm;
  read_windows(align, path, c);
  const nlohmann::json& other = align[c.this_is_a ? "b" : "a"];
  const std::string other_dep = text_of(other, "deployment"), other_derived = text_of(other, "derived");
  if (!other_dep.empty() && fs::exists(other_derived + "/rings/rings.csv") && fs::exists(other_dep + "/deployment.yml")) {
    c.other = load_scan(other_dep, other_derived, o, false);
    c.have_other = true;
    c.files.insert(c.files.end(), c.other.files.begin(), c.other.files.end());
    move_other(c);
  } else {
    log::warn("the other scan (" + other_dep + ") is not readable here (" + other_dep + "/deployment.yml, " + other_derived +
              "/rings/rings.csv): the page shows the thickness map without its rings");
  }
  if (fs::exists(compare_dir + "/difference.csv")) {
    read_thickness(compare_dir + "/difference.csv", o, c);
    c.files.push_back(compare_dir + "/difference.csv");
  }
  nlohmann::json& s = c.summary;
  s["this_scan"] = c.this_is_a ? "a" : "b";
  s["other"] = {{"stage", text_of(other, "stage")}, {"date", text_of(other, "date")}, {"pose_source", text_of(other, "pose_source")}};
  s["transform"] = align["transform"];
  s["quantity"] = align.value("quantity", "");
  s["offset_m"] = c.offset_m;
  if (!c.windows.windows.empty()) {
    const auto [lo, hi] = std::minmax_element(c.windows.windows.begin(), c.windows.windows.end(),
                                              [](const auto& x, const auto& y) { return x.shift_mm < y.shift_mm; });
    s["windows"] = {{"accepted", c.windows.windows.size()}, {"shift_min_mm", lo->shift_mm}, {"shift_max_mm", hi->shift_mm}};
  }
  for (const char* k : {"spec", "thin_spots", "defect_changes", "correlation"})
    if (align.contains(k)) s[k] = align[k];
  if (s.contains("correlation") && s["correlation"].is_object()) s["correlation"].erase("profile");
  return c;
}

}  // namespace pipescan::view
