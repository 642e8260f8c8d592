#pragma once
// calib/stereo.yml from the bag's CameraInfo messages: intrinsics K and D of each camera and
// the IR pair's extrinsics from their rectification rotations R and projections P (ROS's
// stereo convention: P_right's Tx = -fx' B, B in metres).
#include <array>
#include <optional>
#include <string>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/ingest/decode.hpp"
#include "pipescan/ingest/frames.hpp"
#include "pipescan/ingest/topics.hpp"

namespace pipescan::ingest {

// Throws DataError naming the topic when a camera's CameraInfo is missing, has a distortion
// model other than plumb_bob / rational_polynomial, or P_right gives no baseline. Without RGB
// frames (or RGB CameraInfo) the RGB block repeats the left camera's, with a warning; the RGB
// camera's extrinsics (R3, T3) are not in CameraInfo: identity and zero, with a warning.
deploy::StereoCalib stereo_from_camera_info(const std::array<std::optional<CameraInfo>, kCameras>& info,
                                            const std::array<std::string, kRoles>& topics, bool have_rgb);

}  // namespace pipescan::ingest
