// A laser line on a rendered chessboard (sim/laser_board.hpp): every pixel's ray through the
// left lens meets the board; the sheet lights it by that point's distance to the laser plane.
#include "pipescan/sim/laser_board.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>

namespace pipescan::sim {

void add_laser_line(cv::Mat& grey, const deploy::StereoCalib& calib, const BoardPose& pose, const ChessboardSpec& board,
                    const cv::Vec4d& plane, double peak, double sigma_mm, double white) {
  std::vector<cv::Point2d> px, np;
  px.reserve(size_t(grey.total()));
  for (int y = 0; y < grey.rows; ++y)
    for (int x = 0; x < grey.cols; ++x) px.emplace_back(x, y);
  cv::undistortPoints(px, np, calib.K1, calib.D1);
  const cv::Vec3d n(pose.R(0, 2), pose.R(1, 2), pose.R(2, 2));
  const double lo_x = -board.square_mm - board.margin_mm, hi_x = board.inner_cols * board.square_mm + board.margin_mm;
  const double lo_y = -board.square_mm - board.margin_mm, hi_y = board.inner_rows * board.square_mm + board.margin_mm;
  const cv::Vec3d lp(plane[0], plane[1], plane[2]);
  const double scale = 1.0 / cv::norm(lp);
  for (size_t i = 0; i < np.size(); ++i) {
    const cv::Vec3d ray(np[i].x, np[i].y, 1.0);
    const double den = n.dot(ray);
    if (std::abs(den) < 1e-9) continue;
    const cv::Vec3d X = (n.dot(pose.t) / den) * ray;
    const double d = (lp.dot(X) + plane[3]) * scale;
    // The sheet's own profile across its plane: on an oblique board the trace widens by itself.
    if (std::abs(d) > 6 * sigma_mm) continue;
    const cv::Vec3d b = pose.R.t() * (X - pose.t);
    if (b[0] < lo_x || b[0] > hi_x || b[1] < lo_y || b[1] > hi_y) continue;
    uchar& v = grey.at<uchar>(int(px[i].y), int(px[i].x));
    const double paper = std::min(1.0, v / white);
    v = cv::saturate_cast<uchar>(v + peak * paper * std::exp(-0.5 * d * d / (sigma_mm * sigma_mm)));
  }
}

}  // namespace pipescan::sim
