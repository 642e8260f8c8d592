#pragma once
// calib/stereo.yml from the bag's CameraInfo messages: intrinsics K and D of each camera and
// the IR pair's extrinsics from their rectification rotations R and projections P (ROS's
// stereo convention: P_right's Tx = -fx' B, B in metres).
#include <array>
#include <map>
#include <optional>
#include <string>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/ingest/decode.hpp"
#include "pipescan/ingest/frames.hpp"
#include "pipescan/ingest/topics.hpp"

namespace pipescan::ingest {

// Throws DataError naming the topic when a camera's CameraInfo is missing, has a distortion
// model other than plumb_bob / rational_polynomial, or neither P_right nor tf gives the pair's
// extrinsics. The RGB camera's pose (R3, T3) comes from tf (/tf_static) between the CameraInfo
// frame_ids; without it identity and zero, with a warning. Without RGB frames the RGB block
// repeats the left camera's.
deploy::StereoCalib stereo_from_camera_info(const std::array<std::optional<CameraInfo>, kCameras>& info,
                                            const std::array<std::string, kRoles>& topics, bool have_rgb,
                                            const std::map<std::string, TfLink>& tf);

// The pose of frame `from` in frame `to` through the tf tree (X_to = R X_from + t, t in m);
// nullopt when they are not linked.
std::optional<TfLink> tf_between(const std::map<std::string, TfLink>& tf, const std::string& to,
                                 const std::string& from);

}  // namespace pipescan::ingest
