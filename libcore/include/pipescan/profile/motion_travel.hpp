#pragma once
// Visual odometry along the pipe (docs/profiling.md#travel-from-the-cameras-motion): the
// tracks of the motion axis (motion_axis.hpp) give each pair's direction only; the scale comes
// from the measured wall. A track's bearing meets the pipe wall (a cylinder of the ring's mean
// radius about the axis through the ring's centre) at a point at frame a and again at frame b;
// the wall does not move, so the two points differ by the camera's travel, whose component
// along the axis each track measures; the pair's travel is their median. Chained pair to pair,
// the travels give a chainage independent of the wheels (slip), written as a pose file
// (t_s,chainage_m,std_m) that fuseposes --vo takes beside the encoder and RFID.
#include <Eigen/Core>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/profile/motion_axis.hpp"

namespace pipescan::profile {

// The pipe wall at one frame, in the left IR camera's frame (raycast's ring).
struct WallAtFrame {
  Eigen::Vector3d axis{0, 0, 1};  // unit
  Eigen::Vector3d centre{0, 0, 0};  // a point of the axis (mm)
  double radius_mm = 0;
};

struct TravelStep {
  long frame_a = 0, frame_b = 0;
  double t_a_s = 0, t_b_s = 0;
  bool ok = false;
  double travel_mm = 0;  // along the axis, signed (+: the camera's +z)
  double std_mm = 0;     // of the median: 1.4826 MAD / sqrt(tracks)
  int tracks = 0;
};

// Stage: each pair's travel. R3, T3: calib/stereo.yml's rgb_from_left. Only tracks meeting the
// wall within max_ahead_radii radii ahead of the camera count: a far track's flow is small, so
// its travel carries the tracking's bias many times over (on a smooth wall whose only texture is
// far ahead, -4 %). A pair without both frames' walls, or with fewer than 20 such tracks, is not
// ok.
std::vector<TravelStep> pair_travels(const MotionAxes& motion, const std::map<long, WallAtFrame>& walls,
                                     const Eigen::Matrix3d& R3, const Eigen::Vector3d& T3, double max_ahead_radii = 2.0);

// The chain's uncertainty beside the pairs' spread (docs/profiling.md#travel-from-the-cameras-motion).
struct VoChainOptions {
  // 1-sigma scale error of the wall-scaled travel: the bound measured on pipesim's slip run
  // (tests/e2e/test_vo_drift.cpp), so std_m covers the chain's drift, not only its noise.
  double scale_std = 0.01;
  // 1-sigma of a bridged link, as a fraction of the fallback's travel over it: where nothing is
  // tracked (a texture-poor stretch) the encoder may be slipping, and nothing sees it.
  double bridge_std = 0.25;
  // The file's rows start at the pose source's chainage at the first frame, which is only known
  // as well as that source: 1-sigma start_std_m + source_scale_std x its travel from the run's
  // start (fuseposes' start and encoder scale priors), added to every row: VO anchors nothing
  // the pose source does not already.
  double start_std_m = 0.05;
  double source_scale_std = 0.017;
};

// Stage: the chain of pairs from the first ok one, each starting where the last ended; a link
// missing is bridged by `fallback_travel_mm(frame_a, frame_b)` (the encoder's) and counted, its
// sigma bridge_std of that travel. A row's std_mm: the pairs' spread, the bridges' and the scale
// error over the travel so far, in quadrature.
struct VoChain {
  struct Row { long frame; double t_s, travel_mm, std_mm; bool bridged; };  // bridged: reached by a bridge
  std::vector<Row> rows;  // cumulative travel from the first row
  int links = 0, bridged = 0;
  double bridged_mm = 0;  // travel over the bridges (the fallback's)
};
VoChain chain_travels(const std::vector<TravelStep>& steps,
                      const std::function<double(const TravelStep&)>& fallback_travel_mm, const VoChainOptions& opt = {});

// The run: the chain written to `path` as a pose file t_s,chainage_m,std_m (std_m: the chain's
// accumulated per-pair spread, not its scale error), starting at cam_chainage_m(t) of its first
// frame (raycast's pose source) and bridging missing links by it. Returns the summary. Without
// a chain: DataError (naming `deployment`), or with `skip_when_none` skip_vo_poses's file and
// summary. `start_chainage_m` (deployment.yml's) is where the start's offset is reckoned from.
nlohmann::json write_vo_poses(const std::string& deployment, double start_chainage_m, const MotionAxes& motion,
                              const std::map<long, WallAtFrame>& walls, const std::function<double(double)>& cam_chainage_m,
                              int dir_sign, const std::string& source, const std::string& path, bool skip_when_none = false);

// No travel from the colour frames (`why`): a pose file without rows at `path` (fuseposes --vo
// then leaves the source out, saying why) and the summary {"skipped": why}, with a warning.
nlohmann::json skip_vo_poses(const std::string& path, const std::string& why);

}  // namespace pipescan::profile
