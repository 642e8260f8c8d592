#pragma once
// The deployment folder contract (docs/layout.md):
// readers and writers of every part, each validated key by key, and a Deployment object
// that knows which parts a folder holds and says precisely which one a tool is missing.
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace pipescan::deploy {

// ---------- deployment.yml ----------
struct DeploymentMeta {
  std::string pipe_id;
  std::string stage = "survey";   // pre | post | survey | lab
  std::string date;               // YYYY-MM-DD
  double nominal_diameter_mm = 0;
  double start_chainage_m = 0;    // chainage where distance_m = 0
  int direction = 1;              // +1 toward increasing chainage, -1 the other way
  std::string liner;              // free text, may be empty
};
DeploymentMeta read_deployment_yml(const std::string& path);
void write_deployment_yml(const std::string& path, const DeploymentMeta& meta);

// ---------- calib/stereo.yml ----------
// A conical laser sheet (a ring projector's cone mirror): apex, unit axis (the cone opens
// along +axis) and half-angle between the axis and the cone's surface, in the left IR frame.
struct LaserCone {
  cv::Vec3d apex_mm;
  cv::Vec3d axis;             // unit after reading
  double half_angle_deg = 0;  // (0, 90); 90 would be a plane (use laser_plane)
};

struct StereoCalib {
  int image_width = 0, image_height = 0;  // IR cameras
  int rgb_width = 0, rgb_height = 0;
  cv::Matx33d K1, K2, K3;
  cv::Mat D1, D2, D3;                     // 1xN CV_64F, N in {4,5,8,12,14}
  cv::Matx33d R, R3;                      // right_from_left, rgb_from_left (rotations)
  cv::Vec3d T, T3;                        // mm
  std::optional<cv::Vec4d> laser_plane;   // a x + b y + c z + d = 0 in the left IR frame, mm
  std::optional<LaserCone> laser_cone;    // stored as `laser_cone` 1x7: apex xyz, axis xyz, half-angle deg
  // `mono: 1`: one camera (K1 D1, frames/left) and a laser surface; no right camera (K2 D2 R
  // T absent, left here as defaults). The colour camera keys are optional then: absent, the
  // colour is the mono camera itself (K3 = K1, D3 = D1, R3 = I, T3 = 0, its image size).
  bool mono = false;
};
StereoCalib read_stereo_yml(const std::string& path);
void write_stereo_yml(const std::string& path, const StereoCalib& calib);

// ---------- CSV logs ----------
struct FrameStamp { long frame; double t_s; };
struct OdomSample { double t_s; double distance_m; };   // encoder.csv, laser.csv
struct SpeedCmd { double t_s; double speed_mps; };      // cmd.csv
// imu.csv (optional, pipescan's extension): the robot's inclinometer, angles to gravity. roll_deg:
// rotation about the camera's forward axis, positive turning the camera's up (-y) toward its
// right (+x), as sim::pipe_from_camera's roll; pitch_deg: nose up positive.
struct ImuSample { double t_s; double roll_deg; double pitch_deg; };
struct RfidRead {
  double t_s;
  std::string epc;      // hex text, upper case after reading
  int antenna;          // reader port, >= 1
  double rssi_dbm;
  double phase_rad;     // [0, 2 pi)
  double freq_khz;      // NaN when the optional column is absent
};
struct TagPosition { std::string epc; double chainage_m; };

// Readers check header, strict numbers, finiteness, plausible ranges, and time order
// (t_s non-decreasing; frame numbers strictly increasing). Errors name file:line:column.
std::vector<FrameStamp> read_frames_csv(const std::string& path);
std::vector<OdomSample> read_odometry_csv(const std::string& path);
std::vector<SpeedCmd> read_cmd_csv(const std::string& path);
std::vector<ImuSample> read_imu_csv(const std::string& path);
std::vector<RfidRead> read_reads_csv(const std::string& path);
std::vector<TagPosition> read_tags_csv(const std::string& path);

void write_frames_csv(const std::string& path, const std::vector<FrameStamp>& rows);
void write_odometry_csv(const std::string& path, const std::vector<OdomSample>& rows);
void write_cmd_csv(const std::string& path, const std::vector<SpeedCmd>& rows);
void write_imu_csv(const std::string& path, const std::vector<ImuSample>& rows);
void write_reads_csv(const std::string& path, const std::vector<RfidRead>& rows, bool with_freq);
void write_tags_csv(const std::string& path, const std::vector<TagPosition>& rows);

// ---------- the folder ----------
enum class Part { Meta, Calib, Checkerboard, Frames, Encoder, Laser, Cmd, Reads, Tags, Truth, Imu };
enum class Camera { Left, Right, Rgb };

const char* part_name(Part p);              // "deployment.yml", "frames", ...
std::string frame_file_name(long frame);    // "000123.png"

class Deployment {
 public:
  // Throws DataError when `dir` does not exist or is not a directory.
  static Deployment open(const std::string& dir);

  const std::string& dir() const { return dir_; }
  bool has(Part p) const;
  // Throws DataError: "<dir>: no <part> (missing <file>), which <needed_by> needs".
  void require(Part p, const std::string& needed_by) const;
  std::string path(Part p) const;           // file (or folder) that holds the part
  std::string frame_path(Camera cam, long frame) const;
  std::string camera_dir(Camera cam) const; // frames/left etc.

  // Loaders (each requires its part and validates fully).
  DeploymentMeta meta() const;
  StereoCalib calib() const;
  std::vector<FrameStamp> frames() const;
  std::vector<OdomSample> encoder() const;
  std::vector<OdomSample> laser() const;
  std::vector<SpeedCmd> cmd() const;
  std::vector<ImuSample> imu() const;
  std::vector<RfidRead> reads() const;
  std::vector<TagPosition> tags() const;

  // One line per part: present or not, for `checkdeploy` and logs.
  std::vector<std::string> describe() const;

 private:
  std::string dir_;
};

}  // namespace pipescan::deploy
