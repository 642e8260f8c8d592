#pragma once
// The pose behind each defect's chainage (docs/trajectory.md): when raycast ran on a pose file
// with std_m (rings.csv `chainage_std_m`) and fuseposes' encoder-only chainage (rings.csv
// `encoder_chainage_m`), each defect gets its chainage's 1-sigma and where the encoder alone
// would have put it.
#include <string>
#include <vector>

#include "pipescan/map/defect_detection.hpp"

namespace pipescan::map {

// rings.csv's pose columns, ring by ring in file order.
struct RingPoses {
  bool has_std = false, has_encoder = false;
  std::vector<double> t_s, chainage_m, std_m, encoder_chainage_m;
  bool any() const { return has_std || has_encoder; }
};
// Reads t_s, chainage_m and, when present, chainage_std_m and encoder_chainage_m; an empty
// result (any() false) when rings.csv has neither.
RingPoses read_ring_poses(const std::string& rings_csv);

struct DefectPose {
  double chainage_std_m = 0;      // 1-sigma of the defect's chainage (NaN without has_std)
  double encoder_chainage_m = 0;  // the encoder-only chainage (NaN without has_encoder)
};
// At each defect's centre_chainage_m: the time the rings were there (interpolated between the
// two rings whose chainages bracket it, the nearest ring outside), then the 1-sigma and the
// encoder-only chainage at that time. The encoder-only chainage carries the same offset from
// the ring as the defect's chainage, so encoder_chainage_m - chainage is the encoder's error there.
struct DefectPoses {
  bool has_std = false, has_encoder = false;  // the columns rings.csv had
  std::vector<DefectPose> rows;               // one per defect, in the defects' order
};
DefectPoses defect_poses(const RingPoses& rings, const std::vector<Defect>& defects);

}  // namespace pipescan::map
