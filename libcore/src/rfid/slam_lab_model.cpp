#include "pipescan/rfid/slam_lab_model.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"

namespace pipescan::rfid {

LabSignalModel::LabSignalModel(std::vector<Channel> channels, double grid_m) : ch_(std::move(channels)), grid_m_(grid_m) {}

int LabSignalModel::channel(const std::string& epc, int antenna) const {
  // Channels are few (2 per tag); sorted by (epc, antenna) for a binary search.
  auto it = std::lower_bound(ch_.begin(), ch_.end(), std::make_pair(epc, antenna), [](const Channel& c, const auto& k) {
    return std::tie(c.epc, c.antenna) < std::tie(k.first, k.second);
  });
  if (it == ch_.end() || it->epc != epc || it->antenna != antenna) return -1;
  return int(it - ch_.begin());
}

std::pair<double, double> LabSignalModel::support_m(int c) const {
  const Channel& ch = ch_[size_t(c)];
  return {ch.lo_m, ch.lo_m + double(ch.rssi_dbm.size() - 1) * grid_m_};
}

SignalPrediction LabSignalModel::predict(int c, double chainage_m, double) const {
  SignalPrediction p;
  const Channel& ch = ch_[size_t(c)];
  const double u = (chainage_m - ch.lo_m) / grid_m_;
  const double n = double(ch.rssi_dbm.size() - 1);
  if (!(u >= 0 && u <= n)) return p;
  const size_t i = std::min(size_t(u), ch.rssi_dbm.size() - 2);
  const double f = u - double(i);
  p.in_support = true;
  p.rssi_mean_dbm = ch.rssi_dbm[i] * (1 - f) + ch.rssi_dbm[i + 1] * f;
  p.rssi_var_db2 = ch.var_db2[i] * (1 - f) + ch.var_db2[i + 1] * f;
  return p;
}

std::unique_ptr<LabSignalModel> train_lab_model(const std::string& dir, const LabModelOptions& opt) {
  auto dep = deploy::Deployment::open(dir);
  const std::string who = "the lab model (rfidslam)";
  dep.require(deploy::Part::Reads, who);
  dep.require(deploy::Part::Tags, who);
  const deploy::DeploymentMeta meta = dep.meta();
  std::vector<deploy::OdomSample> od;
  if (dep.has(deploy::Part::Laser)) {
    od = dep.laser();
  } else {
    dep.require(deploy::Part::Encoder, who + " (odometry/laser.csv or encoder.csv)");
    od = dep.encoder();
  }
  if (od.empty()) throw DataError(dir, "the lab run's odometry is empty");
  std::map<std::string, double> tag_at;
  for (const auto& t : dep.tags()) tag_at[t.epc] = t.chainage_m;

  std::map<std::pair<std::string, int>, std::vector<std::pair<double, double>>> by_channel;  // (chainage, rssi)
  for (const auto& r : dep.reads()) {
    if (!tag_at.count(r.epc)) continue;  // stray tag: no known position, no signature
    const double x = meta.start_chainage_m + meta.direction * deploy::distance_at(od, r.t_s);
    by_channel[{r.epc, r.antenna}].push_back({x, r.rssi_dbm});
  }
  std::vector<LabSignalModel::Channel> out;
  const double h = opt.bandwidth_m;
  for (auto& [key, pts] : by_channel) {
    if (int(pts.size()) < opt.min_reads) continue;
    std::sort(pts.begin(), pts.end());
    LabSignalModel::Channel ch;
    ch.epc = key.first;
    ch.antenna = key.second;
    ch.tag_chainage_m = tag_at[key.first];
    ch.lo_m = pts.front().first;
    const size_t n = size_t(std::floor((pts.back().first - ch.lo_m) / opt.grid_m)) + 1;
    if (n < 2) continue;
    ch.rssi_dbm.resize(n);
    ch.var_db2.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const double x = ch.lo_m + double(i) * opt.grid_m;
      // Nadaraya-Watson with a Gaussian kernel; where reads are sparse (gap >> h) widen the
      // kernel so the value bridges the gap instead of snapping to one read.
      for (double hh = h;; hh *= 2) {
        auto k = std::lower_bound(pts.begin(), pts.end(), std::make_pair(x - 4 * hh, -1e300));
        double sw = 0, swy = 0, swy2 = 0;
        for (; k != pts.end() && k->first <= x + 4 * hh; ++k) {
          const double d = (k->first - x) / hh;
          const double w = std::exp(-0.5 * d * d);
          sw += w;
          swy += w * k->second;
          swy2 += w * k->second * k->second;
        }
        if (sw >= 2.0 || hh > 1.0) {
          const double m = sw > 0 ? swy / sw : pts.front().second;
          ch.rssi_dbm[i] = m;
          ch.var_db2[i] = std::max(0.25, sw > 0 ? swy2 / sw - m * m : 4.0);
          break;
        }
      }
    }
    out.push_back(std::move(ch));
  }
  if (out.empty())
    throw DataError(dep.path(deploy::Part::Reads), "no (EPC, antenna) channel of a listed tag has " +
                                                       std::to_string(opt.min_reads) + " reads: nothing to train");
  std::sort(out.begin(), out.end(),
            [](const auto& x, const auto& y) { return std::tie(x.epc, x.antenna) < std::tie(y.epc, y.antenna); });
  return std::make_unique<LabSignalModel>(std::move(out), opt.grid_m);
}

}  // namespace pipescan::rfid
