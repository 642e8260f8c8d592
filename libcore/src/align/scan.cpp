// align-scans, step 1: each scan's rings, pose source and grid (align/scan.hpp, align/stages.hpp).
#include "pipescan/align/scan.hpp"

#include <algorithm>
#include <filesystem>

#include "pipescan/align/stages.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/csv.hpp"

namespace fs = std::filesystem;

namespace pipescan::align {

namespace {
// The ring's chainage by the scan's pose source, plus a correction `shift_m`.
map::RingChainage chainage_fn(const Scan& s, double shift_m) {
  const int dir = s.meta.direction < 0 ? -1 : 1;
  return [&s, dir, shift_m](long, double t_s, double ahead_mm, double) {
    return s.track.chainage_at(t_s) + dir * ahead_mm / 1000.0 + shift_m;
  };
}

}  // namespace

PoseSource best_pose_source(const std::string& deployment, const std::string& derived, const std::string& explicit_file) {
  if (!explicit_file.empty()) {
    if (!fs::exists(explicit_file)) throw DataError(explicit_file, "a pose file (t_s,chainage_m[,std_m])");
    return {"file", explicit_file};
  }
  for (const char* name : {"pf", "slam"}) {
    const std::string p = derived + "/poses/" + name + ".csv";
    if (fs::exists(p)) return {name, p};
  }
  const deploy::Deployment d = deploy::Deployment::open(deployment);
  if (d.has(deploy::Part::Encoder)) return {"encoder", d.path(deploy::Part::Encoder)};
  throw DataError(deployment, "a pose source for its rings: none of " + derived + "/poses/pf.csv, " + derived +
                                  "/poses/slam.csv or " + d.path(deploy::Part::Encoder) +
                                  " exists (give one with --poses-a/--poses-b)");
}

Scan open_scan(const std::string& deployment, const std::string& derived_opt, const std::string& poses_opt) {
  Scan s;
  s.deployment = deployment;
  s.derived = derived_opt.empty() ? deployment + "/derived" : derived_opt;
  s.rings_dir = s.derived + "/rings";
  const deploy::Deployment d = deploy::Deployment::open(deployment);
  s.meta = d.meta();
  for (const char* f : {"rings.csv", "profiles.csv"})
    if (!fs::exists(s.rings_dir + "/" + f))
      throw DataError(s.rings_dir + "/" + f,
                      "raycast's ring profiles (run the deployment pipeline first: make -f pipelines/deployment.mk "
                      "DEPLOY=" + deployment + ")");
  s.pose = best_pose_source(deployment, s.derived, poses_opt);
  if (d.has(deploy::Part::Encoder))
    s.encoder.samples = deploy::poses_from_encoder(d.encoder(), s.meta.start_chainage_m, s.meta.direction);
  if (fs::exists(deployment + "/truth/pose.csv")) {
    io::CsvReader t(deployment + "/truth/pose.csv", {"t_s", "chainage_m"});
    while (t.next()) s.truth.samples.push_back({t.number(0), t.number(1), 0});
  }
  if (s.pose.name == "encoder") {
    s.track.samples = deploy::poses_from_encoder(d.encoder(), s.meta.start_chainage_m, s.meta.direction);
    s.track.has_std = true;
    if (s.track.samples.empty()) throw DataError(s.pose.path, "at least one encoder row");
  } else {
    s.track = deploy::read_poses_csv(s.pose.path);
  }
  // Ring times (and rings.csv's own chainage, to move the cloud's points).
  io::CsvReader r(s.rings_dir + "/rings.csv", {"frame", "t_s", "distance_m", "chainage_m"});
  double sum = 0;
  while (r.next()) {
    const long f = long(r.integer(0));
    const double t = r.number(1);
    s.t_of_frame[f] = t;
    s.file_chainage[f] = r.number(3);
    const int ca = r.column_index("ahead_mm");
    s.ahead_of_frame[f] = ca >= 0 && !r.empty_cell(size_t(ca)) ? r.number(size_t(ca)) : 0.0;
    const double sd = s.track.std_at(t);
    s.std_max_m = std::max(s.std_max_m, sd);
    sum += sd;
  }
  if (s.t_of_frame.empty()) throw DataError(s.rings_dir + "/rings.csv", "at least one ring");
  s.std_mean_m = sum / double(s.t_of_frame.size());
  return s;
}

map::Grid load_scan_grid(const Scan& s, const AlignOptions& o, double shift_m) {
  return map::load_grid(s.deployment, s.rings_dir, o.grid, {}, chainage_fn(s, shift_m));
}

LoadedScans load_scans(const std::string& deployment_a, const std::string& deployment_b, const AlignOptions& o) {
  LoadedScans r;
  r.a = open_scan(deployment_a, o.derived_a, o.poses_a);
  r.b = open_scan(deployment_b, o.derived_b, o.poses_b);
  const Scan &A = r.a, &B = r.b;
  if (A.meta.pipe_id != B.meta.pipe_id) {
    if (!o.force)
      throw DataError(deployment_b + "/deployment.yml",
                      "pipe_id '" + A.meta.pipe_id + "' (as " + deployment_a + "), got '" + B.meta.pipe_id +
                          "': two different pipes are not compared (--force to compare anyway)");
    log::warn("pipe_id differs ('" + A.meta.pipe_id + "' and '" + B.meta.pipe_id + "'): compared because of --force");
  }
  r.inputs = {deployment_a + "/deployment.yml", A.rings_dir + "/rings.csv", A.rings_dir + "/profiles.csv",
              deployment_b + "/deployment.yml", B.rings_dir + "/rings.csv", B.rings_dir + "/profiles.csv", A.pose.path,
              B.pose.path};
  log::info("scan a: " + deployment_a + " (" + A.meta.stage + ", " + A.meta.date + "), poses from " + A.pose.name + " (" +
            A.pose.path + ")");
  log::info("scan b: " + deployment_b + " (" + B.meta.stage + ", " + B.meta.date + "), poses from " + B.pose.name + " (" +
            B.pose.path + ")");
  r.grid_a = load_scan_grid(A, o, 0);
  r.grid_b = load_scan_grid(B, o, 0);
  const map::Grid &ga = r.grid_a, &gb = r.grid_b;
  r.a_lo_m = ga.chainage_m(0), r.a_hi_m = ga.chainage_m(ga.rows() - 1);
  r.b_lo_m = gb.chainage_m(0), r.b_hi_m = gb.chainage_m(gb.rows() - 1);
  const double gap_m = std::max(r.b_lo_m - r.a_hi_m, r.a_lo_m - r.b_hi_m);
  if (gap_m + o.min_overlap_m > o.max_shift_m)
    throw DataError(deployment_b, "a chainage range overlapping scan a's by at least --min-overlap-m " +
                                      io::format_double(o.min_overlap_m) + " m within --max-shift-m " +
                                      io::format_double(o.max_shift_m) + " m: scan a covers " +
                                      io::format_fixed(r.a_lo_m, 3) + " .. " + io::format_fixed(r.a_hi_m, 3) +
                                      " m, scan b " + io::format_fixed(r.b_lo_m, 3) + " .. " +
                                      io::format_fixed(r.b_hi_m, 3) + " m (disjoint chainage ranges: nothing to compare)");
  return r;
}

std::string compared_quantity(const LoadedScans& s) {
  return (s.a.meta.stage == "pre" && s.b.meta.stage == "post") ? "liner thickness (pre - post radius)"
                                                               : "radius difference (a - b)";
}

}  // namespace pipescan::align
