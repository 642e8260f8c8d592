// rfidslam's file side: read the deployment, solve (slam.cpp), write poses, tags and the PNG.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipescan/cli/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/rfid/slam.hpp"

namespace pipescan::rfid {

namespace {

// Matches along the pipe: robot chainage of each match (x) against the robot's offset from the
// tag it matched (y), coloured by confidence; outliers red, injected false matches magenta;
// the mapped tags as ticks on top.
void write_match_plot(const std::string& path, const SlamResult& res) {
  const int W = 1600, H = 600, L = 70, R = 20, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double x0 = 1e300, x1 = -1e300, y0 = -1, y1 = 1;
  for (const auto& p : res.poses) x0 = std::min(x0, p.chainage_m), x1 = std::max(x1, p.chainage_m);
  for (const auto& m : res.matches) y0 = std::min(y0, m.offset_m), y1 = std::max(y1, m.offset_m);
  if (!(x1 > x0)) x1 = x0 + 1;
  y0 = std::floor(y0), y1 = std::ceil(y1);
  auto px = [&](double x) { return int(std::lround(L + (x - x0) / (x1 - x0) * (W - L - R))); };
  auto py = [&](double y) { return int(std::lround(H - B - (y - y0) / (y1 - y0) * (H - T - B))); };
  const cv::Scalar grey(200, 200, 200), black(0, 0, 0);
  for (double y = y0; y <= y1 + 1e-9; y += 1) {
    cv::line(img, {L, py(y)}, {W - R, py(y)}, grey, 1);
    cv::putText(img, io::format_fixed(y, 0), {5, py(y) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  }
  const double step = std::max(1.0, std::pow(10.0, std::floor(std::log10(x1 - x0))) / 2);
  for (double x = std::ceil(x0 / step) * step; x <= x1; x += step) {
    cv::line(img, {px(x), T}, {px(x), H - B}, grey, 1);
    cv::putText(img, io::format_fixed(x, 0), {px(x) - 10, H - B + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                cv::LINE_AA);
  }
  for (const auto& t : res.tags) cv::line(img, {px(t.chainage_m), T - 10}, {px(t.chainage_m), T}, {120, 60, 0}, 2);
  // Robot chainage of a match from the solved poses.
  auto x_at = [&](double t) {
    auto it = std::lower_bound(res.poses.begin(), res.poses.end(), t,
                               [](const deploy::PoseSample& p, double v) { return p.t_s < v; });
    if (it == res.poses.end()) return res.poses.back().chainage_m;
    return it->chainage_m;
  };
  double cmax = 1e-9;
  for (const auto& m : res.matches)
    if (!m.injected) cmax = std::max(cmax, m.confidence);
  for (const auto& m : res.matches) {
    cv::Scalar c;
    if (m.injected) c = {200, 0, 200};
    else if (m.outlier) c = {0, 0, 230};
    else {
      const double f = std::clamp(std::sqrt(m.confidence / cmax), 0.0, 1.0);  // dark green = confident
      c = {40 * (1 - f) + 20, 220 - 120 * f, 40 * (1 - f) + 20};
    }
    cv::circle(img, {px(x_at(m.t_s)), py(m.offset_m)}, m.antenna == 1 ? 2 : 3, c, m.antenna == 1 ? cv::FILLED : 1,
               cv::LINE_AA);
  }
  cv::putText(img,
              "rfidslam matches: robot chainage (m) vs offset from the matched tag (m); green = inlier (darker = "
              "more confident), red = outlier, magenta = injected; filled = antenna 1; ticks = mapped tags",
              {L, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  io::write_atomically(
      path,
      [&](const std::string& tmp) {
        if (!cv::imwrite(tmp, img, {cv::IMWRITE_PNG_COMPRESSION, 6})) throw DataError(path, "cannot write the PNG image");
      },
      /*sync=*/false);
}

}  // namespace

nlohmann::json run_rfidslam(const std::string& dir, const std::string& lab_model, const std::string& poses_out,
                            const std::string& tags_out, const std::string& plot_path, const SlamOptions& opt) {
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
  if (!opt.matches_csv.empty()) {
    io::CsvWriter w(opt.matches_csv, {"t_s", "epc", "antenna", "offset_m", "ncc", "eta", "confidence", "std_m", "reads",
                                      "residual_m", "outlier", "injected"});
    for (const auto& m : res.matches)
      w.row({io::format_fixed(m.t_s, 3), res.all_epcs[size_t(m.tag)], std::to_string(m.antenna),
             io::format_fixed(m.offset_m, 4), io::format_fixed(m.ncc, 4), io::format_double(m.eta),
             io::format_double(m.confidence), io::format_fixed(m.std_m, 4), std::to_string(m.reads),
             io::format_fixed(m.residual_m, 4), m.outlier ? "1" : "0", m.injected ? "1" : "0"});
    w.commit();
  }
  nlohmann::json s = res.summary;
  s["tag_prior_file"] = prior_file;
  log::info("rfidslam: " + std::to_string(res.poses.size()) + " poses, " + std::to_string(res.tags.size()) + " of " +
            std::to_string(res.all_epcs.size()) + " tags mapped from " + std::to_string(res.summary["matches"].get<size_t>()) +
            " signal matches (" + std::to_string(res.summary["outliers"].get<size_t>()) + " outliers), " +
            io::format_fixed(res.summary["total_s"].get<double>(), 2) + " s");
  return s;
}

}  // namespace pipescan::rfid
