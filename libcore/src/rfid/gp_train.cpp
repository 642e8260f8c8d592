// gptrain's training: runs (laser ground truth + reads) -> per-channel GP fits -> GpModel.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <atomic>
#include <set>
#include <thread>

#include "pipescan/core/log.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/rfid/gp_model.hpp"
#include "pipescan/rfid/gp_phase.hpp"
#include "pipescan/core/threads.hpp"

namespace pipescan::rfid {

using json = nlohmann::json;

namespace {

struct ChannelReads {
  std::vector<double> x, rssi, phase, freq;
};

double weighted_mean(const GpData& d) {
  double s = 0, w = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    s += d.weight(i) * d.y[i];
    w += d.weight(i);
  }
  return s / w;
}

// Laser distance at t by linear interpolation; NaN outside the laser log's time span.
double laser_distance_at(const std::vector<deploy::OdomSample>& laser, double t) {
  if (laser.empty() || t < laser.front().t_s || t > laser.back().t_s) return std::numeric_limits<double>::quiet_NaN();
  return deploy::distance_at(laser, t);
}

ChannelFit fit_channel(const std::string& epc, int antenna, const ChannelReads& r, double tag_chainage,
                       const GpTrainOptions& opt) {
  ChannelFit f;
  f.epc = epc;
  f.antenna = antenna;
  f.tag_chainage_m = tag_chainage;
  f.n_reads = static_cast<long>(r.x.size());
  GpFitOptions fo;
  fo.max_iterations = opt.max_iterations;
  std::vector<char> keep(r.x.size(), 1);

  GpData d = bin_points(r.x, r.rssi, keep, opt.max_points);
  double mean = weighted_mean(d);
  GpFitResult fit = gp_fit_hyper(d, mean, fo);
  Gp gp(d, mean, fit.hyper);
  // Outliers against the first fit's predictive distribution of a single read.
  const double sn2 = fit.hyper.sigma_n * fit.hyper.sigma_n;
  long dropped = 0;
  for (size_t i = 0; i < r.x.size(); ++i) {
    double m, v;
    gp.predict_local(r.x[i], m, v);
    if (std::abs(r.rssi[i] - m) > opt.outlier_sigma * std::sqrt(v + sn2)) {
      keep[i] = 0;
      ++dropped;
    }
  }
  if (dropped > 0) {
    d = bin_points(r.x, r.rssi, keep, opt.max_points);
    mean = weighted_mean(d);
    fit = gp_fit_hyper(d, mean, fo, &fit.hyper);
    gp = Gp(d, mean, fit.hyper);
  }
  log::debug(epc + " antenna " + std::to_string(antenna) + ": " + std::to_string(d.size()) + " points, " +
             std::to_string(fit.evaluations) + " LML evaluations, " + std::to_string(fit.iterations) + " iterations");
  f.n_outliers = dropped;
  f.data = d;
  f.mean_dbm = mean;
  f.hyper = fit.hyper;
  f.lml = gp.log_marginal_likelihood();
  double ss = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  long n = 0;
  for (size_t i = 0; i < r.x.size(); ++i) {
    if (!keep[i]) continue;
    double m, v;
    gp.predict_local(r.x[i], m, v);
    ss += (r.rssi[i] - m) * (r.rssi[i] - m);
    ++n;
    lo = std::min(lo, r.x[i]);
    hi = std::max(hi, r.x[i]);
  }
  f.rms_residual_db = std::sqrt(ss / std::max(1L, n));
  f.lo_m = lo;
  f.hi_m = hi;
  if (!opt.no_phase) {
    // Centre of the demodulation search: the tag, or where the RSSI peaks when the tag is not listed.
    double centre = tag_chainage;
    if (!std::isfinite(centre)) {
      double best = -std::numeric_limits<double>::infinity();
      for (double xq = lo; xq <= hi; xq += 0.01) {
        double m, v;
        gp.predict_local(xq, m, v);
        if (m > best) {
          best = m;
          centre = xq;
        }
      }
    }
    f.phase = fit_phase(r.x, r.phase, r.freq, keep, centre, opt.max_points, fo);
  }
  return f;
}

struct RunReads {
  std::vector<deploy::RfidRead> reads;
  std::vector<double> chainage;  // NaN outside the laser log's time span
};
RunReads run_reads(const deploy::Deployment& dep) {
  RunReads out;
  out.chainage = read_chainages(dep, out.reads);
  return out;
}

}  // namespace

std::vector<double> read_chainages(const deploy::Deployment& dep, std::vector<deploy::RfidRead>& reads) {
  dep.require(deploy::Part::Laser, "gptrain (the laser meter is the training ground truth)");
  dep.require(deploy::Part::Reads, "gptrain");
  const deploy::DeploymentMeta meta = dep.meta();
  const std::vector<deploy::OdomSample> laser = dep.laser();
  if (laser.size() < 2) throw DataError(dep.path(deploy::Part::Laser), "at least 2 samples (the training ground truth)");
  reads = dep.reads();
  std::vector<double> out;
  out.reserve(reads.size());
  for (const deploy::RfidRead& r : reads)
    out.push_back(meta.start_chainage_m + meta.direction * laser_distance_at(laser, r.t_s));
  return out;
}

nlohmann::json evaluate_gp_model(const GpModel& model, const std::string& deployment) {
  const deploy::Deployment dep = deploy::Deployment::open(deployment);
  const RunReads rr = run_reads(dep);
  long n = 0, unknown = 0, outside = 0, in_support = 0, with_phase = 0;
  double se = 0, sz = 0, sp = 0;
  for (size_t i = 0; i < rr.reads.size(); ++i) {
    const deploy::RfidRead& r = rr.reads[i];
    if (!std::isfinite(rr.chainage[i])) continue;
    ++n;
    const int c = model.channel(r.epc, r.antenna);
    if (c < 0) {
      ++unknown;
      continue;
    }
    const SignalPrediction p = model.predict(c, rr.chainage[i], std::isfinite(r.freq_khz) ? r.freq_khz : 0.0);
    if (!p.in_support) {
      ++outside;
      continue;
    }
    ++in_support;
    const double e = r.rssi_dbm - p.rssi_mean_dbm;
    se += e * e;
    sz += e * e / p.rssi_var_db2;
    if (p.has_phase) {
      ++with_phase;
      const double pe = wrap_pi(r.phase_rad - p.phase_mean_rad);
      sp += pe * pe;
    }
  }
  auto rms = [](double s, long k) { return k > 0 ? json(std::sqrt(s / static_cast<double>(k))) : json(nullptr); };
  return {{"deployment", deployment},
          {"reads", n},
          {"unknown_channel_reads", unknown},
          {"outside_support_reads", outside},
          {"in_support_reads", in_support},
          {"rssi_rms_db", rms(se, in_support)},
          {"rssi_z_rms", rms(sz, in_support)},
          {"phase_reads", with_phase},
          {"phase_circ_rms_rad", rms(sp, with_phase)}};
}

namespace {

// ---- train_gp_model's stages

// Every training run's reads by (EPC, antenna) with their chainage, the known tags' chainages,
// and per run what was used and ignored.
struct TrainingReads {
  std::map<std::pair<std::string, int>, ChannelReads> channels;
  std::map<std::string, double> tag_chainage;  // EPC -> chainage, from the first run listing it
  json runs = json::array();
  std::string pipe_id;  // deployment.yml's, the same in every run
};

TrainingReads gather_training_reads(const std::vector<std::string>& deployments) {
  TrainingReads out;
  std::map<std::pair<std::string, int>, ChannelReads>& reads = out.channels;
  std::map<std::string, double>& tag_chainage = out.tag_chainage;
  json& runs = out.runs;
  for (const std::string& dir : deployments) {
    const deploy::Deployment dep = deploy::Deployment::open(dir);
    // A model describes the tags of one pipe: runs of two pipes would merge unrelated patterns.
    const std::string pipe = dep.meta().pipe_id;
    if (out.pipe_id.empty()) {
      out.pipe_id = pipe;
    } else if (pipe != out.pipe_id) {
      throw DataError(dep.path(deploy::Part::Meta), "pipe_id '" + out.pipe_id + "' like the first training run (" +
                                                        deployments.front() + "), got '" + pipe +
                                                        "': a model is trained on runs of one pipe");
    }
    const RunReads run = run_reads(dep);
    std::set<std::string> known;
    const bool has_tags = dep.has(deploy::Part::Tags);
    if (has_tags)
      for (const deploy::TagPosition& t : dep.tags()) {
        known.insert(t.epc);
        auto it = tag_chainage.find(t.epc);
        if (it == tag_chainage.end()) {
          tag_chainage[t.epc] = t.chainage_m;
        } else if (std::abs(it->second - t.chainage_m) > 0.05) {
          log::warn(dep.path(deploy::Part::Tags) + ": tag " + t.epc + " at " + std::to_string(t.chainage_m) +
                    " m, another training run has it at " + std::to_string(it->second) + " m (keeping the first)");
        }
      }
    const std::vector<deploy::RfidRead>& rr = run.reads;
    long unknown = 0, outside = 0, used = 0;
    std::set<std::string> unknown_epcs;
    for (size_t i = 0; i < rr.size(); ++i) {
      const deploy::RfidRead& r = rr[i];
      if (has_tags && !known.count(r.epc)) {
        ++unknown;
        unknown_epcs.insert(r.epc);
        continue;
      }
      if (!std::isfinite(run.chainage[i])) {
        ++outside;
        continue;
      }
      ChannelReads& c = reads[{r.epc, r.antenna}];
      c.x.push_back(run.chainage[i]);
      c.rssi.push_back(r.rssi_dbm);
      c.phase.push_back(r.phase_rad);
      c.freq.push_back(std::isfinite(r.freq_khz) ? r.freq_khz : 0.0);
      ++used;
    }
    if (unknown > 0)
      log::info(dir + ": " + std::to_string(unknown) + " reads of " + std::to_string(unknown_epcs.size()) +
                " EPCs not in rfid/tags.csv ignored (stray tags)");
    // A read or two after the laser log's last sample is normal (the logs stop together); more is not.
    if (outside > 0 && outside * 100 > static_cast<long>(rr.size()))
      log::warn(dir + ": " + std::to_string(outside) + " reads outside odometry/laser.csv's time span ignored");
    else if (outside > 0)
      log::info(dir + ": " + std::to_string(outside) + " reads outside odometry/laser.csv's time span ignored");
    runs.push_back({{"deployment", dir},
                    {"reads", rr.size()},
                    {"used", used},
                    {"unknown_epc_reads", unknown},
                    {"unknown_epcs", unknown_epcs.size()},
                    {"outside_laser_reads", outside},
                    {"tags_csv", has_tags}});
  }
  return out;
}

// The channels with --min-reads reads fitted on --threads workers (results in key order: the
// same bytes whatever the count); the others listed in `skipped`.
std::vector<ChannelFit> fit_channels(const TrainingReads& tr, const std::vector<std::string>& deployments,
                                     const GpTrainOptions& opt, json& skipped) {
  const std::map<std::pair<std::string, int>, ChannelReads>& reads = tr.channels;
  const std::map<std::string, double>& tag_chainage = tr.tag_chainage;
  std::vector<ChannelFit> fits;
  log::Progress progress("gptrain", reads.size(), "channels");
  // Channels are independent: fitted on --threads workers, results kept in key order (same bytes).
  std::vector<std::pair<const std::pair<std::string, int>*, const ChannelReads*>> todo;
  for (const auto& [key, r] : reads) {
    if (static_cast<long>(r.x.size()) < opt.min_reads) {
      skipped.push_back({{"epc", key.first}, {"antenna", key.second}, {"n_reads", r.x.size()}});
      progress.skip("fewer than " + std::to_string(opt.min_reads) + " reads");
      continue;
    }
    todo.push_back({&key, &r});
  }
  std::vector<ChannelFit> slots(todo.size());
  std::vector<std::string> errors(todo.size());
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t k; (k = next++) < todo.size();) {
      const auto& key = *todo[k].first;
      auto tc = tag_chainage.find(key.first);
      try {
        slots[k] = fit_channel(key.first, key.second, *todo[k].second,
                               tc == tag_chainage.end() ? std::numeric_limits<double>::quiet_NaN() : tc->second, opt);
      } catch (const std::exception& e) {
        errors[k] = e.what();
      }
      progress.tick();
    }
  };
  const int threads = core::worker_threads(opt.threads);
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(threads, static_cast<int>(todo.size())); ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  for (size_t k = 0; k < todo.size(); ++k) {
    if (!errors[k].empty())
      throw DataError(deployments.front(), "fitting " + todo[k].first->first + " antenna " +
                                               std::to_string(todo[k].first->second) + ": " + errors[k]);
    fits.push_back(std::move(slots[k]));
  }
  progress.finish();
  for (const json& s : skipped)
    log::warn("no GP for " + s["epc"].get<std::string>() + " antenna " + std::to_string(s["antenna"].get<int>()) +
              ": only " + std::to_string(s["n_reads"].get<size_t>()) + " reads (--min-reads " +
              std::to_string(opt.min_reads) + ")");
  if (fits.empty()) throw DataError(deployments.front(), "at least one (EPC, antenna) channel with --min-reads reads");
  return fits;
}

// The fit summary: per channel and overall (residual RMS weighted by the reads kept).
json fit_summary(const GpModel& model, const json& skipped, const json& runs) {
  json chans = json::array();
  long n_reads = 0, n_out = 0;
  double ss = 0, pss = 0;
  long pn = 0;
  for (const ChannelFit& f : model.fits()) {
    chans.push_back({{"epc", f.epc},
                     {"antenna", f.antenna},
                     {"n_reads", f.n_reads},
                     {"n_outliers", f.n_outliers},
                     {"n_points", f.data.size()},
                     {"sigma_f_db", f.hyper.sigma_f},
                     {"length_m", f.hyper.length_m},
                     {"sigma_n_db", f.hyper.sigma_n},
                     {"lml", f.lml},
                     {"rms_residual_db", f.rms_residual_db},
                     {"phase_circ_rms_rad", f.phase.ok ? json(f.phase.circ_rms_rad) : json(nullptr)}});
    n_reads += f.n_reads;
    n_out += f.n_outliers;
    ss += f.rms_residual_db * f.rms_residual_db * static_cast<double>(f.n_reads - f.n_outliers);
    if (f.phase.ok) {
      pss += f.phase.circ_rms_rad * f.phase.circ_rms_rad * static_cast<double>(f.n_reads - f.n_outliers);
      pn += f.n_reads - f.n_outliers;
    }
  }
  return {{"channels", model.channel_count()},
          {"skipped_channels", skipped},
          {"reads", n_reads},
          {"outliers", n_out},
          {"rms_residual_db", std::sqrt(ss / std::max(1L, n_reads - n_out))},
          {"phase_circ_rms_rad", pn > 0 ? json(std::sqrt(pss / static_cast<double>(pn))) : json(nullptr)},
          {"runs", runs},
          {"per_channel", chans}};
}

}  // namespace

TrainResult train_gp_model(const std::vector<std::string>& deployments, const GpTrainOptions& opt) {
  if (deployments.empty()) throw UsageError("gptrain: at least one training deployment");
  const TrainingReads tr = gather_training_reads(deployments);
  json skipped = json::array();
  std::vector<ChannelFit> fits = fit_channels(tr, deployments, opt, skipped);
  json prov{{"training_runs", tr.runs}, {"options", {{"min_reads", opt.min_reads}, {"max_points", opt.max_points},
                                                      {"outlier_sigma", opt.outlier_sigma}, {"no_phase", opt.no_phase}}}};
  TrainResult res{GpModel::from_fits(std::move(fits), opt.grid_step_mm * 1e-3, prov), json::object()};
  res.model.set_pipe_id(tr.pipe_id);
  res.summary = fit_summary(res.model, skipped, tr.runs);
  return res;
}

}  // namespace pipescan::rfid
