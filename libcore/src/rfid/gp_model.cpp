// GpModel: the model file (read, validated, written) and the tabulated predictions.
#include <algorithm>
#include <cmath>
#include <limits>

#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/rfid/gp_model.hpp"

namespace pipescan::rfid {

namespace {

using json = nlohmann::json;

// Strict accessors: every key the model needs, with the JSON path in the message.
const json& need(const json& j, const std::string& key, const std::string& file, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw DataError(file, where + ": missing key '" + key + "' (a " + kGpModelFormat + " file)");
  return j.at(key);
}
double need_num(const json& j, const std::string& key, const std::string& file, const std::string& where) {
  const json& v = need(j, key, file, where);
  if (!v.is_number()) throw DataError(file, where + "." + key + ": expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw DataError(file, where + "." + key + ": expected a finite number");
  return d;
}
double need_pos(const json& j, const std::string& key, const std::string& file, const std::string& where) {
  const double d = need_num(j, key, file, where);
  if (!(d > 0)) throw DataError(file, where + "." + key + ": expected a positive number, got " + std::to_string(d));
  return d;
}
std::vector<double> need_array(const json& j, const std::string& key, const std::string& file,
                               const std::string& where) {
  const json& v = need(j, key, file, where);
  if (!v.is_array()) throw DataError(file, where + "." + key + ": expected an array of numbers");
  std::vector<double> out;
  out.reserve(v.size());
  for (const json& e : v) {
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      throw DataError(file, where + "." + key + ": expected finite numbers only");
    out.push_back(e.get<double>());
  }
  return out;
}
// Bounds on what a model file may make load() build: GP points per channel (each GP solves an
// n x n system; gptrain's --max-points stops at 5000) and prediction cells per channel.
constexpr size_t kMaxModelPoints = 5000;
constexpr double kMaxTableCells = 1e7;
void check_point_count(const std::string& file, const std::string& where, size_t n) {
  if (n > kMaxModelPoints)
    throw DataError(file, where + ": at most " + std::to_string(kMaxModelPoints) +
                              " training points (gptrain's --max-points limit), got " + std::to_string(n));
}
void check_support(const std::string& file, const std::string& where, double lo_m, double hi_m, double step_m) {
  if (!((hi_m - lo_m) / step_m <= kMaxTableCells))
    throw DataError(file, where + ".support_m: a support of at most " + io::format_fixed(kMaxTableCells, 0) +
                              " grid steps, got [" + io::format_double(lo_m) + ", " + io::format_double(hi_m) +
                              "] m at grid_step_m " + io::format_double(step_m));
}

GpData need_data(const json& j, const std::string& ykey, const std::string& file, const std::string& where) {
  GpData d;
  d.x = need_array(j, "x_m", file, where);
  d.y = need_array(j, ykey, file, where);
  d.count = need_array(j, "count", file, where);
  if (d.y.size() != d.x.size() || d.count.size() != d.x.size())
    throw DataError(file, where + ": x_m, " + ykey + " and count must have the same length");
  if (d.x.size() < 2) throw DataError(file, where + ": at least 2 training points expected");
  check_point_count(file, where, d.x.size());
  for (double c : d.count)
    if (!(c >= 1)) throw DataError(file, where + ".count: expected counts >= 1");
  return d;
}
GpHyper need_hyper(const json& j, const std::string& prefix_unit, const std::string& file, const std::string& where) {
  return GpHyper{need_pos(j, "sigma_f" + prefix_unit, file, where), need_pos(j, "length_m", file, where),
                 need_pos(j, "sigma_n" + prefix_unit, file, where)};
}

double wrap(double a) {
  a -= kTwoPi * std::floor(a / kTwoPi);
  return a >= kTwoPi || a < 0 ? 0.0 : a;
}
}  // namespace

// ---------- predictions ----------

double PhaseFit::demod(double x_m, double freq_khz) const {
  const double d = std::abs(x_m - x0_m), df = (freq_khz - f0_khz) * 1e-3;
  return kappa * (kTwoPi * f0_khz * 1e3 / kSpeedOfLight_mps) * d + df * (a_rad_per_mhz + b_rad_per_mhz_m * d);
}

void GpModel::tabulate() {
  tables_.assign(fits_.size(), Table{});
  index_.clear();
  for (size_t c = 0; c < fits_.size(); ++c) {
    ChannelFit& f = fits_[c];
    index_[{f.epc, f.antenna}] = static_cast<int>(c);
    const Gp gp(f.data, f.mean_dbm, f.hyper);
    f.lml = gp.log_marginal_likelihood();
    Table& t = tables_[c];
    t.lo = f.lo_m;
    const size_t n = static_cast<size_t>(std::ceil((f.hi_m - f.lo_m) / step_m_ - 1e-9)) + 1;
    t.cells.assign(std::max<size_t>(n, 2), Cell{0, 0, 0, -1});
    const double sn2 = f.hyper.sigma_n * f.hyper.sigma_n;
    for (size_t i = 0; i < t.cells.size(); ++i) {
      double m, v;
      gp.predict_local(f.lo_m + static_cast<double>(i) * step_m_, m, v);
      t.cells[i].mean = static_cast<float>(m);
      t.cells[i].var = static_cast<float>(v + sn2);
    }
    if (f.phase.ok) {
      const Gp gc(f.phase.cos_data, 0.0, f.phase.hyper, false), gs(f.phase.sin_data, 0.0, f.phase.hyper, false);
      for (size_t i = 0; i < t.cells.size(); ++i) {
        const double x = f.lo_m + static_cast<double>(i) * step_m_;
        const double pc = gc.predict_mean_local(x), ps = gs.predict_mean_local(x);
        const double r = std::sqrt(pc * pc + ps * ps);
        if (r >= f.phase.resultant_min) {
          t.cells[i].psi = static_cast<float>(std::atan2(ps, pc));
          t.cells[i].pvar = static_cast<float>(-2.0 * std::log(std::min(r, 1.0)));
        }
      }
    }
  }
}

int GpModel::channel(const std::string& epc, int antenna) const {
  auto it = index_.find({epc, antenna});
  return it == index_.end() ? -1 : it->second;
}

std::pair<double, double> GpModel::support_m(int c) const {
  const ChannelFit& f = fits_.at(static_cast<size_t>(c));
  return {f.lo_m, f.hi_m};
}

SignalPrediction GpModel::predict(int c, double chainage_m, double freq_khz) const {
  SignalPrediction p;
  if (c < 0 || c >= static_cast<int>(tables_.size())) return p;
  const Table& t = tables_[static_cast<size_t>(c)];
  const ChannelFit& f = fits_[static_cast<size_t>(c)];
  if (!(chainage_m >= f.lo_m && chainage_m <= f.hi_m)) return p;
  const double u = (chainage_m - t.lo) / step_m_;
  size_t i = static_cast<size_t>(u);
  if (i + 1 >= t.cells.size()) i = t.cells.size() - 2;
  const float w = static_cast<float>(u - static_cast<double>(i));
  const Cell& a = t.cells[i];
  const Cell& b = t.cells[i + 1];
  p.in_support = true;
  p.rssi_mean_dbm = a.mean + w * (b.mean - a.mean);
  p.rssi_var_db2 = a.var + w * (b.var - a.var);
  if (a.pvar >= 0 && b.pvar >= 0 && freq_khz > 0 && std::isfinite(freq_khz)) {
    // Interpolate the angle along the short way round.
    float d = b.psi - a.psi;
    if (d > static_cast<float>(kPi)) d -= static_cast<float>(kTwoPi);
    else if (d < -static_cast<float>(kPi)) d += static_cast<float>(kTwoPi);
    p.has_phase = true;
    p.phase_mean_rad = wrap(static_cast<double>(a.psi + w * d) + f.phase.demod(chainage_m, freq_khz));
    p.phase_var_rad2 = a.pvar + w * (b.pvar - a.pvar);
  }
  return p;
}

// ---------- the file ----------

GpModel GpModel::from_fits(std::vector<ChannelFit> fits, double grid_step_m, nlohmann::json provenance) {
  GpModel m;
  m.fits_ = std::move(fits);
  m.step_m_ = grid_step_m;
  m.provenance_ = std::move(provenance);
  m.tabulate();
  return m;
}

GpModel GpModel::moved_onto_tags(const std::map<std::string, double>& tag_chainage_m, const std::string& note) const {
  // A shift moves every input of a channel's GPs and its phase centre alike, so its tables are
  // the same cells from a start moved by d: copied, not rebuilt.
  GpModel m;
  m.step_m_ = step_m_;
  m.provenance_ = provenance_.is_object() ? provenance_ : json{{"original", provenance_}};
  m.provenance_["moved_onto_tags"] = note;
  if (!pipe_id_.empty()) m.provenance_["moved_from_pipe_id"] = pipe_id_;
  for (size_t c = 0; c < fits_.size(); ++c) {
    ChannelFit f = fits_[c];
    if (!std::isfinite(f.tag_chainage_m)) continue;
    std::string epc = f.epc;
    std::transform(epc.begin(), epc.end(), epc.begin(), [](unsigned char ch) { return static_cast<char>(std::toupper(ch)); });
    const auto it = tag_chainage_m.find(epc);
    if (it == tag_chainage_m.end()) continue;
    const double d = it->second - f.tag_chainage_m;
    auto shift = [d](std::vector<double>& v) {
      for (double& x : v) x += d;
    };
    f.tag_chainage_m = it->second;
    f.lo_m += d;
    f.hi_m += d;
    shift(f.data.x);
    if (f.phase.ok) {
      f.phase.x0_m += d;
      shift(f.phase.cos_data.x);
      shift(f.phase.sin_data.x);
    }
    Table t = tables_[c];
    t.lo += d;
    m.index_[{f.epc, f.antenna}] = static_cast<int>(m.fits_.size());
    m.fits_.push_back(std::move(f));
    m.tables_.push_back(std::move(t));
  }
  return m;
}

namespace {
json data_json(const GpData& d, const char* ykey) {
  return json{{"x_m", d.x}, {ykey, d.y}, {"count", d.count}};
}
}  // namespace

nlohmann::json GpModel::to_json() const {
  json channels = json::array();
  for (const ChannelFit& f : fits_) {
    json rssi = data_json(f.data, "y_dbm");
    rssi["mean_dbm"] = f.mean_dbm;
    rssi["sigma_f_db"] = f.hyper.sigma_f;
    rssi["length_m"] = f.hyper.length_m;
    rssi["sigma_n_db"] = f.hyper.sigma_n;
    rssi["lml"] = f.lml;
    json ch{{"epc", f.epc},
            {"antenna", f.antenna},
            {"tag_chainage_m", std::isfinite(f.tag_chainage_m) ? json(f.tag_chainage_m) : json(nullptr)},
            {"support_m", {f.lo_m, f.hi_m}},
            {"rssi", rssi},
            {"summary",
             {{"n_reads", f.n_reads},
              {"n_outliers", f.n_outliers},
              {"n_points", f.data.size()},
              {"rms_residual_db", f.rms_residual_db}}}};
    if (f.phase.ok) {
      json ph{{"x_m", f.phase.cos_data.x},
              {"cos", f.phase.cos_data.y},
              {"sin", f.phase.sin_data.y},
              {"count", f.phase.cos_data.count},
              {"kappa", f.phase.kappa},
              {"x0_m", f.phase.x0_m},
              {"a_rad_per_mhz", f.phase.a_rad_per_mhz},
              {"b_rad_per_mhz_m", f.phase.b_rad_per_mhz_m},
              {"f0_khz", f.phase.f0_khz},
              {"sigma_f", f.phase.hyper.sigma_f},
              {"length_m", f.phase.hyper.length_m},
              {"sigma_n", f.phase.hyper.sigma_n},
              {"resultant_min", f.phase.resultant_min},
              {"pair_coherence", f.phase.pair_coherence},
              {"circ_rms_rad", f.phase.circ_rms_rad}};
      ch["phase"] = ph;
    } else {
      ch["phase"] = nullptr;
    }
    channels.push_back(ch);
  }
  return json{{"format", kGpModelFormat},
              {"version", kGpModelVersion},
              {"description",
               "pipescan RFID measurement model (docs/rfid-gp.md): per (EPC, antenna) GP of RSSI vs chainage "
               "(SE kernel + noise, constant mean; points with count c have noise sigma_n^2/c) and a phase map"},
              {"grid_step_m", step_m_},
              {"pipe_id", pipe_id_.empty() ? json(nullptr) : json(pipe_id_)},
              {"provenance", provenance_},
              {"channels", channels}};
}

void GpModel::save(const std::string& path) const {
  const std::string text = to_json().dump(1) + "\n";
  io::ensure_parent_dir(path);
  io::AtomicFile f(path, true);
  f.write(text);
  f.commit();
}

GpModel GpModel::load(const std::string& path) {
  const json j = json::parse(io::read_json_text(path), nullptr, false);  // DataError naming the file and errno
  if (j.is_discarded() || !j.is_object())
    throw DataError(path, std::string("a JSON object (a ") + kGpModelFormat + " file written by gptrain)");
  const std::string fmt = j.contains("format") && j["format"].is_string() ? j["format"].get<std::string>() : "";
  if (fmt != kGpModelFormat)
    throw DataError(path, std::string("format '") + kGpModelFormat + "', got " +
                              (fmt.empty() ? std::string("no format key") : "'" + fmt + "'"));
  if (!j.contains("version") || !j["version"].is_number_integer())
    throw DataError(path, "an integer 'version'");
  const int version = j["version"].get<int>();
  if (version != kGpModelVersion)
    throw DataError(path, std::string(kGpModelFormat) + " version " + std::to_string(kGpModelVersion) +
                              " (this build reads only that), got version " + std::to_string(version) +
                              ": retrain with this gptrain");
  GpModel m;
  m.step_m_ = need_pos(j, "grid_step_m", path, "model");
  if (m.step_m_ < 1e-5 || m.step_m_ > 1) throw DataError(path, "grid_step_m: expected 1e-5..1 m");
  if (j.contains("provenance")) m.provenance_ = j["provenance"];
  // Optional within version 1: files written before models carried their pipe have none.
  if (j.contains("pipe_id") && !j["pipe_id"].is_null()) {
    if (!j["pipe_id"].is_string() || j["pipe_id"].get<std::string>().empty())
      throw DataError(path, "pipe_id: expected a non-empty string (deployment.yml's pipe_id) or null");
    m.pipe_id_ = j["pipe_id"].get<std::string>();
  }
  const json& chans = need(j, "channels", path, "model");
  if (!chans.is_array()) throw DataError(path, "channels: expected an array");
  for (size_t i = 0; i < chans.size(); ++i) {
    const std::string where = "channels[" + std::to_string(i) + "]";
    const json& c = chans[i];
    ChannelFit f;
    const json& epc = need(c, "epc", path, where);
    if (!epc.is_string() || epc.get<std::string>().empty()) throw DataError(path, where + ".epc: expected a string");
    f.epc = epc.get<std::string>();
    const json& ant = need(c, "antenna", path, where);
    if (!ant.is_number_integer() || ant.get<int>() < 1) throw DataError(path, where + ".antenna: expected an integer >= 1");
    f.antenna = ant.get<int>();
    const json& tc = need(c, "tag_chainage_m", path, where);
    f.tag_chainage_m = tc.is_null() ? std::numeric_limits<double>::quiet_NaN() : need_num(c, "tag_chainage_m", path, where);
    const std::vector<double> sup = need_array(c, "support_m", path, where);
    if (sup.size() != 2 || !(sup[1] > sup[0])) throw DataError(path, where + ".support_m: expected [lo, hi] with lo < hi");
    f.lo_m = sup[0];
    f.hi_m = sup[1];
    check_support(path, where, f.lo_m, f.hi_m, m.step_m_);
    const json& r = need(c, "rssi", path, where);
    const std::string rw = where + ".rssi";
    f.data = need_data(r, "y_dbm", path, rw);
    f.mean_dbm = need_num(r, "mean_dbm", path, rw);
    f.hyper = need_hyper(r, "_db", path, rw);
    if (c.contains("summary") && c["summary"].is_object()) {
      const json& s = c["summary"];
      f.n_reads = s.value("n_reads", 0L);
      f.n_outliers = s.value("n_outliers", 0L);
      f.rms_residual_db = s.value("rms_residual_db", 0.0);
    }
    if (c.contains("phase") && !c["phase"].is_null()) {
      const json& p = c["phase"];
      const std::string pw = where + ".phase";
      f.phase.ok = true;
      f.phase.cos_data = need_data(p, "cos", path, pw);
      f.phase.sin_data = need_data(p, "sin", path, pw);
      if (f.phase.sin_data.x != f.phase.cos_data.x) throw DataError(path, pw + ": cos and sin must share x_m");
      f.phase.kappa = need_num(p, "kappa", path, pw);
      f.phase.x0_m = need_num(p, "x0_m", path, pw);
      f.phase.a_rad_per_mhz = need_num(p, "a_rad_per_mhz", path, pw);
      f.phase.b_rad_per_mhz_m = need_num(p, "b_rad_per_mhz_m", path, pw);
      f.phase.f0_khz = need_pos(p, "f0_khz", path, pw);
      f.phase.hyper = need_hyper(p, "", path, pw);
      f.phase.resultant_min = need_num(p, "resultant_min", path, pw);
      f.phase.circ_rms_rad = p.value("circ_rms_rad", 0.0);
      f.phase.pair_coherence = p.value("pair_coherence", 0.0);
    }
    m.fits_.push_back(std::move(f));
  }
  for (size_t i = 0; i < m.fits_.size(); ++i)
    for (size_t k = 0; k < i; ++k)
      if (m.fits_[k].epc == m.fits_[i].epc && m.fits_[k].antenna == m.fits_[i].antenna)
        throw DataError(path, "channels[" + std::to_string(i) + "]: duplicate (epc, antenna) " + m.fits_[i].epc + "/" +
                                  std::to_string(m.fits_[i].antenna));
  try {
    m.tabulate();
  } catch (const std::runtime_error& e) {
    throw DataError(path, std::string("a model whose GPs rebuild: ") + e.what());
  }
  return m;
}

}  // namespace pipescan::rfid
