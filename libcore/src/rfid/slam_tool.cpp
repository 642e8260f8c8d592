// rfidslam's file side: read the deployment, solve (slam.cpp), write poses, tags and the PNG.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/report/plot.hpp"
#include "pipescan/rfid/gp_model.hpp"
#include "pipescan/rfid/slam.hpp"

namespace pipescan::rfid {

namespace {

// Matches along the pipe: robot chainage of each match (x) against the robot's offset from the
// tag it matched (y); inliers, outliers and injected false matches apart. A match sits on the
// line y = x - tag (forward) of its tag, so each tag draws a short diagonal stroke.
void write_match_plot(const std::string& path, const SlamResult& res) {
  report::Series in{"inlier matches", {}, {}, report::SeriesStyle::Points, 2, 2};
  report::Series out{"outliers (> 3 std)", {}, {}, report::SeriesStyle::Points, 1, 3};
  report::Series inj{"injected false matches", {}, {}, report::SeriesStyle::Points, 4, 3};
  auto x_at = [&](double t) {
    auto it = std::lower_bound(res.poses.begin(), res.poses.end(), t,
                               [](const deploy::PoseSample& p, double v) { return p.t_s < v; });
    return it == res.poses.end() ? res.poses.back().chainage_m : it->chainage_m;
  };
  for (const auto& m : res.matches) {
    report::Series& s = m.injected ? inj : m.outlier ? out : in;
    s.x.push_back(x_at(m.t_s));
    s.y.push_back(m.offset_m);
  }
  report::ChartSpec spec;
  spec.title = "rfidslam: signal matches along the pipe (" + std::to_string(res.tags.size()) + " tags mapped)";
  spec.x_label = "robot chainage (m)";
  spec.y_label = "offset from the matched tag (m)";
  spec.width_px = 1400;
  spec.height_px = 500;
  std::vector<report::Series> series;
  for (auto* s : {&in, &out, &inj})
    if (!s->x.empty()) series.push_back(*s);
  report::write_line_chart(path, spec, series);
}

}  // namespace

size_t write_handover_model(const std::string& lab_model_file, const std::vector<SlamTag>& map, const std::string& out) {
  if (std::filesystem::is_directory(lab_model_file))
    throw UsageError("--handover-model needs a gptrain model file as the lab model (pflocalise reads only that), not "
                     "the lab deployment folder " + lab_model_file);
  std::map<std::string, double> at;
  for (const auto& t : map) at[t.epc] = t.chainage_m;  // EPCs upper-case since reads.csv was read
  const GpModel moved = GpModel::load(lab_model_file).moved_onto_tags(at, "an rfidslam tag map (hand-over)");
  if (moved.channel_count() == 0)
    throw DataError(lab_model_file, "none of the model's channels is a tag of the solved map");
  moved.save(out);
  return static_cast<size_t>(moved.channel_count());
}

nlohmann::json run_rfidslam(const std::string& dir, const std::string& lab_model, const std::string& poses_out,
                            const std::string& tags_out, const std::string& plot_path, const SlamOptions& opt) {
  if (opt.loss != "cauchy" && opt.loss != "huber" && opt.loss != "none")
    throw UsageError("--loss: expected cauchy, huber or none, got '" + opt.loss + "'");
  if (opt.window_step_m > opt.window_m) throw UsageError("--window-step-m must not exceed --window-m");
  if (!opt.handover_model.empty() && std::filesystem::is_directory(lab_model))
    throw UsageError("--handover-model needs a gptrain model file as the lab model (pflocalise reads only that), not "
                     "the lab deployment folder " + lab_model);
  auto dep = deploy::Deployment::open(dir);
  dep.require(deploy::Part::Meta, "rfidslam");
  dep.require(deploy::Part::Reads, "rfidslam");
  dep.require(deploy::Part::Cmd, "rfidslam (the commanded speed is its motion model)");
  SlamInput in;
  in.meta = dep.meta();
  in.reads = dep.reads();
  in.cmd = dep.cmd();
  in.reads_path = dep.path(deploy::Part::Reads);
  if (opt.encoder) in.encoder = dep.encoder();
  std::string prior_file;
  if (opt.tag_prior == "auto") {
    if (dep.has(deploy::Part::Tags)) prior_file = dep.path(deploy::Part::Tags);
  } else if (opt.tag_prior != "none") {
    prior_file = opt.tag_prior;
  }
  if (!prior_file.empty()) in.tag_priors = read_tag_priors(prior_file, opt.tag_prior_std_m);
  if (in.reads.empty()) throw DataError(in.reads_path, "no reads: nothing to localise with");

  const auto model = load_lab_model(lab_model);
  SlamResult res = run_slam(in, *model, opt);

  deploy::write_poses_csv(poses_out, res.poses);
  {
    io::CsvWriter w(tags_out, {"epc", "chainage_m", "std_m"});
    for (const auto& t : res.tags) w.row({t.epc, io::format_fixed(t.chainage_m, 4), io::format_fixed(t.std_m, 4)});
    w.commit();
  }
  if (!plot_path.empty()) write_match_plot(plot_path, res);
  size_t handover = 0;
  if (!opt.handover_model.empty()) handover = write_handover_model(lab_model, res.tags, opt.handover_model);
  if (!opt.matches_csv.empty()) {
    io::CsvWriter w(opt.matches_csv, {"t_s", "epc", "antenna", "offset_m", "ncc", "eta", "confidence", "std_m", "reads",
                                      "residual_m", "outlier", "injected", "phase"});
    for (const auto& m : res.matches)
      w.row({io::format_fixed(m.t_s, 3), res.all_epcs[size_t(m.tag)], std::to_string(m.antenna),
             io::format_fixed(m.offset_m, 4), io::format_fixed(m.ncc, 4), io::format_double(m.eta),
             io::format_double(m.confidence), io::format_fixed(m.std_m, 5), std::to_string(m.reads),
             io::format_fixed(m.residual_m, 4), m.outlier ? "1" : "0", m.injected ? "1" : "0", m.phase ? "1" : "0"});
    w.commit();
  }
  nlohmann::json s = res.summary;
  s["tag_prior_file"] = prior_file;
  s["handover_channels"] = handover;
  log::info("rfidslam: " + std::to_string(res.poses.size()) + " poses, " + std::to_string(res.tags.size()) + " of " +
            std::to_string(res.all_epcs.size()) + " tags mapped from " + std::to_string(res.summary["matches"].get<size_t>()) +
            " signal matches (" + std::to_string(res.summary["outliers"].get<size_t>()) + " outliers), " +
            io::format_fixed(res.summary["total_s"].get<double>(), 2) + " s");
  return s;
}

}  // namespace pipescan::rfid
