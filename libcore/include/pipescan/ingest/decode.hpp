#pragma once
// Decoded messages -> the deployment's quantities: stamps, images, camera intrinsics,
// odometry samples and RFID reads. Each function names the message in its errors.
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/ingest/message.hpp"
#include "pipescan/ingest/topics.hpp"

namespace pipescan::ingest {

// The header stamp in ns since the epoch, or `log_time_ns` when the message has no header or
// its stamp is zero (a driver that does not stamp).
int64_t message_stamp_ns(const Fields& f, int64_t log_time_ns);

// An image message's pixels, not yet decoded: sensor_msgs/Image (raw) or CompressedImage.
struct ImageData {
  bool compressed = false;
  std::string encoding;  // Image: "mono8", "bgr8", ...; CompressedImage: its format ("png", "jpeg", ...)
  int width = 0, height = 0, step = 0;
  bool big_endian = false;
  std::vector<uint8_t> bytes;
};
ImageData image_data(const Fields& f, bool compressed, const std::string& what);

// The pixels as pipescan's PNGs hold them: 8- or 16-bit grey for the IR cameras (`grey`),
// BGR (or grey) for the RGB camera. Throws DataError(what, ...) on an unknown encoding, a size
// past io/png.hpp's limits or data shorter than its rows.
cv::Mat decode_image(const ImageData& img, bool grey, const std::string& what);

// sensor_msgs/CameraInfo.
struct CameraInfo {
  std::string frame_id;  // its header's: the camera's frame in tf
  int width = 0, height = 0;
  std::string distortion_model;
  std::vector<double> D, K, R, P;
};
CameraInfo camera_info(const Fields& f, const std::string& what);

// One transform of tf2_msgs/TFMessage: the child frame's pose in its parent,
// X_parent = R X_child + t (t in m).
struct TfLink {
  std::string parent;
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d t;
};
std::vector<std::pair<std::string, TfLink>> transforms(const Fields& f, const std::string& what);

// One number of a message: `field` (a path such as "pose.pose.position.x"), or when empty the
// first of `defaults` the message has.
double scalar(const Fields& f, const std::string& field, const std::vector<std::string>& defaults,
              const std::string& what);

// sensor_msgs/JointState: the wheel joint's angle (rad) x the map's wheel_radius_mm, in m. The
// joint is the map's encoder_joint, or the message's only one.
double wheel_distance_m(const Fields& f, const TopicMap& map, const std::string& what);

// sensor_msgs/Imu orientation -> pipescan's roll and pitch (docs/ingest.md): REP-103 body axes
// (x forward, y left, z up); roll positive turning the camera's up toward its right; pitch
// positive nose up.
deploy::ImuSample imu_angles(const Fields& f, double t_s, const std::string& what);

// The reads of one RFID message (one read, or an array of reads each with the mapped fields).
std::vector<deploy::RfidRead> rfid_reads(const Fields& f, const TopicMap& map, double t_s, bool* with_freq,
                                         const std::string& what);

}  // namespace pipescan::ingest
