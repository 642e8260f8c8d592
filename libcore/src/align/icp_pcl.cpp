// align-scans' ICP: the one translation unit with PCL headers (slow to compile).
// PCL's templates are instantiated here, not taken from its libraries: libpcl_kdtree's FLANN
// search opens an OpenMP parallel region (two futex calls) for every single-point query, which
// was most of align-scans' CPU (millions of queries); compiled here without OpenMP the same
// single-threaded search runs without it, to the same results.
#define PCL_NO_PRECOMPILE
// PCL's headers are not system headers here (their include path is this source's own): its
// estimators' Eigen code trips -Warray-bounds and -Wuse-after-free when instantiated (the
// warnings point into Eigen's headers, hence from the first include on).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#pragma GCC diagnostic ignored "-Wuse-after-free"
#include "pipescan/align/icp.hpp"

#include <cmath>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_lm.h>
#include <pcl/registration/warp_point_rigid.h>
#pragma GCC diagnostic pop

namespace pipescan::align {

namespace {
// Axial translation and rotation about the axis only: p = (tz, rz).
template <class PS, class PT, class S = float>
class WarpPointAxialRoll : public pcl::registration::WarpPointRigid<PS, PT, S> {
 public:
  using Base = pcl::registration::WarpPointRigid<PS, PT, S>;
  using typename Base::Matrix4;
  using typename Base::VectorX;
  WarpPointAxialRoll() : Base(2) {}
  void setParam(const VectorX& p) override {
    Matrix4& t = this->transform_matrix_;
    t = Matrix4::Identity();
    const S c = std::cos(p[1]), s = std::sin(p[1]);
    t(0, 0) = c;
    t(0, 1) = -s;
    t(1, 0) = s;
    t(1, 1) = c;
    t(2, 3) = p[0];
  }
};

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Cloud::Ptr to_cloud(const std::vector<Eigen::Vector3f>& pts) {
  Cloud::Ptr c(new Cloud);
  c->reserve(pts.size());
  for (const auto& p : pts) c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return c;
}

// RMS and inlier fraction of nearest-neighbour distances within max_d.
void nn_stats(const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, const Cloud& src, double max_d, double& rms, double& inl) {
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  double s = 0;
  size_t n = 0;
  for (const auto& p : src) {
    if (tree.nearestKSearch(p, 1, idx, d2) < 1) continue;
    if (d2[0] > max_d * max_d) continue;
    s += d2[0];
    ++n;
  }
  rms = n ? std::sqrt(s / double(n)) : 0;
  inl = src.empty() ? 0 : double(n) / double(src.size());
}
}  // namespace

IcpResult icp_axial_roll(const std::vector<Eigen::Vector3f>& target, const std::vector<Eigen::Vector3f>& source,
                         double max_distance_mm, int iterations) {
  IcpResult r;
  r.target_points = target.size();
  r.source_points = source.size();
  if (target.size() < 10 || source.size() < 10) return r;
  Cloud::Ptr tgt = to_cloud(target), src = to_cloud(source);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(tgt);
  nn_stats(tree, *src, max_distance_mm, r.rms_before_mm, r.inliers_before);

  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  using Est = pcl::registration::TransformationEstimationLM<pcl::PointXYZ, pcl::PointXYZ>;
  auto est = pcl::make_shared<Est>();
  est->setWarpFunction(pcl::make_shared<WarpPointAxialRoll<pcl::PointXYZ, pcl::PointXYZ>>());
  icp.setTransformationEstimation(est);
  icp.setInputSource(src);
  icp.setInputTarget(tgt);
  icp.setMaxCorrespondenceDistance(max_distance_mm);
  icp.setMaximumIterations(iterations);
  icp.setTransformationEpsilon(1e-10);
  icp.setEuclideanFitnessEpsilon(1e-8);
  Cloud out;
  icp.align(out);
  r.converged = icp.hasConverged();
  const Eigen::Matrix4f T = icp.getFinalTransformation();
  r.tz_mm = T(2, 3);
  r.roll_deg = std::atan2(double(T(1, 0)), double(T(0, 0))) * 180 / M_PI;
  nn_stats(tree, out, max_distance_mm, r.rms_after_mm, r.inliers_after);
  r.iterations = iterations;
  return r;
}

}  // namespace pipescan::align
