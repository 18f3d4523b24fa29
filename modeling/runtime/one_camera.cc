// The one-camera fallbacks (DetectorOptions::left_only, right_only; step 8 in detector.h): the
// keypoints of one image matched whether they have a stereo partner or not, a pose from PnP
// RANSAC on them, and the stricter tests such a pose must pass since few stereo points check it.
// For the right camera the correspondences' left_px are right-image pixels and the pose is
// right_rect_from_object until Conclude moves it to the left camera.
#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "io/progress.h"
#include "modeling/runtime/detector_impl.h"

namespace aerograsp {
namespace {

// Sum of squared reprojection errors of the inliers `use` under cam_from_object R, t (this
// camera's image, and the other one for stereo pairs) and their number.
double SquaredError(const std::vector<Correspondence>& corr, const std::vector<int>& use,
                    const StereoPinhole& cam, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                    int* count) {
  double sum = 0;
  *count = 0;
  for (int i : use) {
    const Eigen::Vector3d p = R * corr[i].point_in_object + t;
    sum += (cam.Left(p) - corr[i].left_px).squaredNorm();
    ++*count;
    if (corr[i].stereo) {
      sum += (cam.Right(p) - corr[i].right_px).squaredNorm();
      ++*count;
    }
  }
  return sum;
}

// No single correspondence may decide the pose: refined without any one inlier, the pose must
// stay within `max_influence_deg` of R.
bool NoInlierDecides(const std::vector<Correspondence>& corr, const std::vector<int>& use,
                     const StereoPinhole& cam, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                     double max_influence_deg) {
  for (size_t k = 0; k < use.size(); ++k) {
    std::vector<int> rest = use;
    rest.erase(rest.begin() + static_cast<std::ptrdiff_t>(k));
    Eigen::Matrix3d R2 = R;
    Eigen::Vector3d t2 = t;
    RefinePose(corr, rest, cam, &R2, &t2);
    const double angle = Eigen::AngleAxisd(R2 * R.transpose()).angle() * 180 / M_PI;
    if (angle > max_influence_deg) return false;
  }
  return true;
}

// The planar ambiguity: IPPE's two poses of the inliers as a plane, each refined on the same
// inliers; a different pose (5 degrees or more away) that explains them nearly as well (less
// than `min_gain` times this pose's mean squared residual worse) makes this one a guess.
// `K`: the camera matrix of the image the correspondences' left_px are in.
bool PlanarAmbiguityResolved(const std::vector<Correspondence>& corr, const std::vector<int>& use,
                             const StereoPinhole& cam, const cv::Matx33d& K,
                             const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double min_gain) {
  std::vector<cv::Point3f> op;
  std::vector<cv::Point2f> ip;
  ToCvPoints(corr, use, &op, &ip);
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    cv::solvePnPGeneric(op, ip, cv::Mat(K), cv::noArray(), rvecs, tvecs, false, cv::SOLVEPNP_IPPE);
  } catch (const cv::Exception&) {
    rvecs.clear();
  }
  int count = 0;
  const double own = SquaredError(corr, use, cam, R, t, &count);
  for (size_t k = 0; k < rvecs.size(); ++k) {
    Eigen::Matrix3d R2;
    Eigen::Vector3d t2;
    PoseFromCv(rvecs[k], tvecs[k], &R2, &t2);
    RefinePose(corr, use, cam, &R2, &t2);
    const double angle = Eigen::AngleAxisd(R2 * R.transpose()).angle() * 180 / M_PI;
    if (angle < 5) continue;  // The same pose.
    const double other = SquaredError(corr, use, cam, R2, t2, &count);
    // The other pose's extra squared error in units of this pose's mean squared residual.
    const double gain = count > 0 && own > 0 ? (other - own) / (own / count) : 0;
    if (gain < min_gain) return false;
  }
  return true;
}

}  // namespace

bool Detector::Impl::MatchOneCamera(size_t m, const StereoFeatures& f,
                                    const PointMatches& pair_matches, bool right_camera,
                                    std::vector<Correspondence>* corr) const {
  const Model& model = models[m];
  const ModelState& s = states[m];
  // This camera's keypoints.
  const std::vector<cv::KeyPoint>& keypoints = right_camera ? f.right_keypoints : f.left_keypoints;
  const cv::Mat& descriptors =
      right_camera ? f.right_keypoint_descriptors : f.left_keypoint_descriptors;
  const std::vector<int>& index = right_camera ? f.right_index : f.left_index;
  const int n = static_cast<int>(keypoints.size());
  if (descriptors.rows != n) return false;
  std::vector<int> pair_of(static_cast<size_t>(n), -1);
  for (size_t q = 0; q < index.size() && q < f.size_pairs(); ++q) {
    pair_of[static_cast<size_t>(index[q])] = static_cast<int>(q);
  }
  // The pairs were matched already: match this image's other keypoints, then keep the closest
  // keypoint per model point of both (the same as matching every keypoint at once).
  std::vector<int> unpaired;
  cv::Mat unpaired_descriptors;
  for (int k = 0; k < n; ++k) {
    if (pair_of[static_cast<size_t>(k)] >= 0) continue;
    unpaired.push_back(k);
    unpaired_descriptors.push_back(descriptors.row(k));
  }
  PointMatches best;  // point -> (distance, keypoint)
  for (const auto& [point, match] : pair_matches) {
    best[point] = {match.first, index[static_cast<size_t>(match.second)]};
  }
  for (const auto& [point, match] : MatchToModel(m, unpaired_descriptors, right_camera)) {
    const int k = unpaired[static_cast<size_t>(match.second)];
    auto [it, inserted] = best.emplace(point, std::make_pair(match.first, k));
    if (!inserted && match.first < it->second.first) it->second = {match.first, k};
  }
  for (const auto& [point, match] : best) {
    const cv::KeyPoint& kp = keypoints[static_cast<size_t>(match.second)];
    Correspondence c;
    c.point_in_object = model.points_in_object[point].cast<double>();
    c.point_in_cam.setZero();
    c.left_px = {kp.pt.x, kp.pt.y};
    c.right_px.setZero();
    c.point = point;
    c.scene = pair_of[static_cast<size_t>(match.second)];
    c.stereo = c.scene >= 0;
    c.weight = ScaleWeight(kp.size, s.base_size);
    corr->push_back(c);
  }
  for (Correspondence& c : *corr) {
    if (!c.stereo) continue;
    TakePair(f, c.scene, s.base_size, AlignedDisparityWeight(), &c);
    if (right_camera) {  // This camera's pixel first, its stereo point in its frame.
      std::swap(c.left_px, c.right_px);
      c.point_in_cam.x() -= pinhole.b;
    }
  }
  return true;
}

Detection Detector::Impl::DetectModelOneCamera(size_t m, const StereoFeatures& f,
                                               const PointMatches& pair_matches,
                                               bool right_camera) const {
  Detection det;
  det.model = models[m].name;
  det.left_only = !right_camera;
  det.right_only = right_camera;
  // The rig seen from this camera.
  const StereoPinhole cam = right_camera ? RightCamera() : pinhole;
  Stopwatch clock;
  const int min_inliers = std::max(options.min_inliers, options.left_only_min_inliers);
  std::vector<Correspondence> corr;
  if (!MatchOneCamera(m, f, pair_matches, right_camera, &corr)) return det;
  det.matches = static_cast<int>(corr.size());
  det.time.matching_ms = clock.ElapsedMs();
  clock.Restart();
  auto done = [&]() {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  };
  if (det.matches < min_inliers) return done();

  // Hypothesis: PnP RANSAC on every match.
  int disagreeing = 0;  // The stereo pairs that contradict the pose (CollectInliers).
  auto collect = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    return CollectInliers(corr, R, t, &disagreeing, &cam);
  };
  std::vector<int> all(corr.size());
  std::iota(all.begin(), all.end(), 0);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  std::vector<int> ransac_inliers;
  const bool ok = PnpRansac(corr, all, rectified.K(), options.left_only_iterations,
                            options.pnp_reprojection_px, options.pnp_confidence,
                            PnpFlags(options.left_only_pnp_method), &R, &t, &ransac_inliers);
  det.ransac_inliers = static_cast<int>(ransac_inliers.size());
  if (!ok || det.ransac_inliers < min_inliers) return done();
  // Refine.
  std::vector<int> use = collect(R, t);
  for (int round = 0; round < 3 && static_cast<int>(use.size()) >= min_inliers; ++round) {
    RefinePose(corr, use, cam, &R, &t);
    use = collect(R, t);
  }
  // Stereo check: the stereo pairs that reproject in this image must mostly agree in 3D too.
  const int stereo_checked =
      disagreeing + static_cast<int>(std::count_if(use.begin(), use.end(),
                                                   [&](int i) { return corr[i].stereo; }));
  bool accept = static_cast<int>(use.size()) >= min_inliers;
  accept = accept && (stereo_checked < 3 ||
                      disagreeing <= (1 - options.min_agreement_ratio) * stereo_checked);
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  if (accept) RefinePose(corr, use, cam, &R, &t, &information);
  // The tests of a pose that few stereo points check.
  accept = accept && NoInlierDecides(corr, use, cam, R, t, options.left_only_max_influence_deg);
  accept = accept && PlanarAmbiguityResolved(corr, use, cam, rectified.K(), R, t,
                                             options.left_only_min_ambiguity_gain);
  Conclude(m, corr, use, R, t, information, accept,
           std::min(options.max_rotation_std_deg, options.left_only_max_rotation_std_deg), &det,
           right_camera);
  return done();
}

}  // namespace aerograsp
