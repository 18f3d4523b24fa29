#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/core/utility.hpp>

#include "io/progress.h"
#include "modeling/runtime/detector_impl.h"
#include "modeling/runtime/hamming.h"

namespace aerograsp {
namespace {

// Hamming distance of two binary descriptor rows, or L2 of two unit-normalised float rows.
double RowDistance(const cv::Mat& a, const cv::Mat& b, bool binary) {
  if (binary) return HammingDistance(a.ptr<uint8_t>(0), b.ptr<uint8_t>(0), a.cols);
  return cv::norm(a, b, cv::NORM_L2);
}

double PairScaleWeight(const StereoFeatures& f, int q, double base_size) {
  return q < static_cast<int>(f.size.size()) ? ScaleWeight(f.size[q], base_size) : 1.0;
}

}  // namespace

cv::Mat UnitRows(const cv::Mat& descriptors) {
  cv::Mat out;
  descriptors.convertTo(out, CV_32F);
  if (out.data == descriptors.data) out = out.clone();
  for (int i = 0; i < out.rows; ++i) {
    const double n = cv::norm(out.row(i));
    if (n > 0) out.row(i) *= 1.0 / n;
  }
  return out;
}

double ScaleWeight(double size, double base_size) {
  if (base_size <= 0 || size <= 0) return 1;
  const double scale = std::max(1.0, size / base_size);
  return 1.0 / (scale * scale);
}

void TakePair(const StereoFeatures& f, int q, double base_size, double aligned_weight,
              Correspondence* c) {
  c->scene = q;
  c->stereo = true;
  c->point_in_cam = f.point_in_cam[q];
  c->left_px = {f.left_px[q].x, f.left_px[q].y};
  c->right_px = {f.right_px[q].x, f.right_px[q].y};
  c->weight = PairScaleWeight(f, q, base_size);
  const bool aligned = !f.refined.empty() && f.refined[q] == 2;
  c->disparity_weight = aligned ? aligned_weight : 0.5 * c->weight;
}

PointMatches Detector::Impl::MatchToModel(size_t m, const cv::Mat& descriptors,
                                          bool right_matcher) const {
  const Model& model = models[m];
  const ModelState& s = states[m];
  PointMatches best_for_point;
  if (descriptors.rows > 0) {
    auto keep = [&](uint32_t point, float distance, int query) {
      auto [pos, inserted] = best_for_point.emplace(point, std::make_pair(distance, query));
      if (!inserted && distance < pos->second.first) pos->second = {distance, query};
    };
    if (s.hamming_words > 0) {
      const cv::Mat& q = descriptors.isContinuous() ? descriptors : descriptors.clone();
      std::vector<HammingMatch> matches(static_cast<size_t>(q.rows));
      // The queries in two halves on two workers.
      cv::parallel_for_(
          cv::Range(0, 2),
          [&](const cv::Range& parts) {
            for (int part = parts.start; part < parts.end; ++part) {
              const int begin = q.rows * part / 2, end = q.rows * (part + 1) / 2;
              if (end > begin) {
                MatchHamming(q.ptr<uint64_t>(begin), end - begin, s.hamming_model.ptr<uint64_t>(0),
                             s.hamming_model.rows, s.hamming_words, model.descriptor_point.data(),
                             matches.data() + begin);
              }
            }
          },
          2);
      for (int i = 0; i < q.rows; ++i) {
        const HammingMatch& h = matches[static_cast<size_t>(i)];
        if (h.row < 0) continue;
        if (h.second_other < std::numeric_limits<int>::max() &&
            !(h.best < options.match_ratio * h.second_other)) {
          continue;
        }
        keep(model.descriptor_point[h.row], static_cast<float>(h.best), i);
      }
    } else {
      std::vector<std::vector<cv::DMatch>> knn;
      // As the matcher was trained: binary descriptors as they are, float ones unit-normalised.
      const cv::Mat query = s.binary ? descriptors : UnitRows(descriptors);
      (right_matcher ? s.right_matcher : s.matcher)->knnMatch(query, knn, s.knn);
      for (const auto& candidates : knn) {
        if (candidates.empty()) continue;
        const cv::DMatch& best = candidates[0];
        const uint32_t point = model.descriptor_point[best.trainIdx];
        bool pass = true;
        for (size_t k = 1; k < candidates.size(); ++k) {
          if (model.descriptor_point[candidates[k].trainIdx] == point) continue;
          pass = best.distance < options.match_ratio * candidates[k].distance;
          break;
        }
        if (pass) keep(point, best.distance, best.queryIdx);
      }
    }
  }
  return best_for_point;
}

Detection Detector::Impl::DescribeSearch(size_t m, const StereoFeatures& f) const {
  Detection det;
  det.model = models[m].name;
  det.candidates = static_cast<int>(f.left_keypoints.size());
  det.stereo_features = static_cast<int>(f.size_pairs());
  det.candidate_px.reserve(f.left_keypoints.size());
  for (const auto& kp : f.left_keypoints) {
    det.candidate_px.push_back(kp.pt);
    det.candidate_size.push_back(kp.size);
  }
  det.stereo_px = f.left_px;
  return det;
}

std::vector<Correspondence> Detector::Impl::MatchPairs(size_t m, const StereoFeatures& f,
                                                       PointMatches* pair_matches) const {
  const Model& model = models[m];
  const ModelState& s = states[m];
  std::vector<Correspondence> corr;
  if (f.size_pairs() == 0) return corr;
  PointMatches best_for_point = MatchToModel(m, f.descriptors);
  corr.reserve(best_for_point.size());
  for (const auto& [point, match] : best_for_point) {
    const int q = match.second;
    Correspondence c;
    c.point_in_object = model.points_in_object[point].cast<double>();
    c.point = point;
    TakePair(f, q, s.base_size, AlignedDisparityWeight(), &c);
    corr.push_back(c);
  }
  if (pair_matches) *pair_matches = std::move(best_for_point);
  return corr;
}

void Detector::Impl::RefinePixels(size_t m, const cv::Mat& left_rect, const cv::Mat& right_rect,
                                  StereoFeatures* f, std::vector<Correspondence>* cs) const {
  if (f->refined.empty()) return;
  std::vector<int> scene;
  for (const Correspondence& c : *cs) scene.push_back(c.scene);
  RefineStereoPairs(left_rect, right_rect, rectified, stereo_options, scene, f,
                    options.subpixel_disparity);
  for (Correspondence& c : *cs) {
    TakePair(*f, c.scene, states[m].base_size, AlignedDisparityWeight(), &c);
  }
}

bool Detector::Impl::Hypothesise(const std::vector<Correspondence>& corr, int min_inliers,
                                 Eigen::Matrix3d* R, Eigen::Vector3d* t, std::vector<int>* use,
                                 int* ransac_inliers) const {
  const double thr = options.pnp_reprojection_px;
  const bool stereo_hypotheses = options.hypotheses != Hypotheses::kPnp;
  const bool pnp_hypotheses = options.hypotheses != Hypotheses::kStereo;
  // The correspondences PnP RANSAC runs on: every match, or the 3D-3D RANSAC's inliers.
  std::vector<int> candidates(corr.size());
  std::iota(candidates.begin(), candidates.end(), 0);
  use->clear();
  if (stereo_hypotheses) {
    std::vector<double> tolerance(corr.size());
    for (size_t i = 0; i < corr.size(); ++i) {
      tolerance[i] = AgreementTolerance(corr[i].point_in_cam.z());
    }
    candidates = StereoRansac(corr, tolerance, pinhole, thr, options.stereo_ransac_iterations,
                              options.pnp_confidence, R, t);
    *ransac_inliers = static_cast<int>(candidates.size());
    *use = candidates;
    if (*ransac_inliers < min_inliers) return false;
  }
  if (pnp_hypotheses) {
    Eigen::Matrix3d Rp;
    Eigen::Vector3d tp;
    std::vector<int> pnp_inliers;
    const bool ok =
        PnpRansac(corr, candidates, rectified.K(), options.pnp_iterations, thr,
                  options.pnp_confidence, PnpFlags(options.pnp_method), &Rp, &tp, &pnp_inliers);
    if (!stereo_hypotheses) *ransac_inliers = static_cast<int>(pnp_inliers.size());
    if (ok && static_cast<int>(pnp_inliers.size()) >= min_inliers) {
      std::vector<int> agreeing = StereoCheck(corr, pnp_inliers, &Rp, &tp);
      const bool enough_agree = agreeing.size() >= options.min_agreement_ratio * pnp_inliers.size();
      // Keep the PnP pose unless the stereo hypothesis explains more correspondences.
      if (enough_agree && agreeing.size() >= use->size()) {
        *R = Rp;
        *t = tp;
        use->swap(agreeing);
      }
    }
  }
  return static_cast<int>(use->size()) >= min_inliers;
}

std::vector<int> Detector::Impl::StereoCheck(const std::vector<Correspondence>& corr,
                                             const std::vector<int>& pnp_inliers,
                                             Eigen::Matrix3d* R, Eigen::Vector3d* t) const {
  auto agreeing_with = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    std::vector<int> agreeing;
    for (int i : pnp_inliers) {
      if (Agrees(corr[i], R * corr[i].point_in_object + t)) agreeing.push_back(i);
    }
    return agreeing;
  };
  std::vector<int> agreeing = agreeing_with(*R, *t);
  // Planar-looking inlier sets can make the PnP solve flip; the stereo points fix the pose
  // without that ambiguity.
  Eigen::Matrix3d R3;
  Eigen::Vector3d t3;
  if (agreeing.size() < pnp_inliers.size() && RigidFromPairs(corr, pnp_inliers, &R3, &t3)) {
    std::vector<int> agreeing3 = agreeing_with(R3, t3);
    if (agreeing3.size() > agreeing.size()) {
      agreeing.swap(agreeing3);
      *R = R3;
      *t = t3;
    }
  }
  return agreeing;
}

bool Detector::Impl::RefineOnInliers(const std::vector<Correspondence>& corr, int min_inliers,
                                     Eigen::Matrix3d* R, Eigen::Vector3d* t,
                                     std::vector<int>* use) const {
  for (int round = 0; round < 2; ++round) {
    if (options.refine) RefinePose(corr, *use, pinhole, R, t);
    *use = CollectInliers(corr, *R, *t);
    if (static_cast<int>(use->size()) < min_inliers) break;
  }
  return static_cast<int>(use->size()) >= min_inliers;
}

void Detector::Impl::GuidedMatching(size_t m, const cv::Mat& left_rect, const cv::Mat& right_rect,
                                    StereoFeatures* f, Eigen::Matrix3d* R, Eigen::Vector3d* t,
                                    std::vector<Correspondence>* corr,
                                    std::vector<int>* use) const {
  std::vector<Correspondence> guided = GuidedMatches(m, *f, *R, *t, *corr);
  RefinePixels(m, left_rect, right_rect, f, &guided);
  if (guided.size() <= use->size()) return;
  std::vector<int> again = CollectInliers(guided, *R, *t);
  if (again.size() < use->size()) return;
  corr->swap(guided);
  use->swap(again);
  for (int round = 0; round < 2; ++round) {
    if (options.refine) RefinePose(*corr, *use, pinhole, R, t);
    std::vector<int> next = CollectInliers(*corr, *R, *t);
    if (next.size() < use->size() * 0.9) break;
    use->swap(next);
  }
}

Detection Detector::Impl::DetectModel(size_t m, StereoFeatures& f, const cv::Mat& left_rect,
                                      const cv::Mat& right_rect, PointMatches* pair_matches) const {
  Detection det = DescribeSearch(m, f);
  // Match: scene-to-model matching, one scene feature per model point (the closest).
  Stopwatch clock;
  std::vector<Correspondence> corr = MatchPairs(m, f, pair_matches);
  RefinePixels(m, left_rect, right_rect, &f, &corr);
  det.matches = static_cast<int>(corr.size());
  det.time.matching_ms = clock.ElapsedMs();
  clock.Restart();
  auto done = [&]() {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  };
  // A hypothesis needs `min_hypothesis_inliers` (at most min_inliers) before guided matching may
  // add correspondences; the detection needs `min_inliers` after it.
  const int hypothesis_inliers = options.guided_radius_px > 0
                                     ? std::min(options.min_hypothesis_inliers, options.min_inliers)
                                     : options.min_inliers;
  if (det.matches < hypothesis_inliers) return done();
  // Hypothesise (3D-3D and/or PnP RANSAC, with the stereo check).
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::vector<int> use;
  if (!Hypothesise(corr, hypothesis_inliers, &R, &t, &use, &det.ransac_inliers)) return done();
  // Refine, collect the inliers again from every match, refine once more.
  const bool verified = RefineOnInliers(corr, hypothesis_inliers, &R, &t, &use);
  // Guided matching: more correspondences near the projected model points, then refine again.
  if (verified && options.guided_radius_px > 0) {
    GuidedMatching(m, left_rect, right_rect, &f, &R, &t, &corr, &use);
  }
  // Conclude on the final refinement's uncertainty.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  if (options.refine && verified) RefinePose(corr, use, pinhole, &R, &t, &information);
  Conclude(m, corr, use, R, t, information,
           verified && static_cast<int>(use.size()) >= options.min_inliers,
           options.max_rotation_std_deg, &det);
  return done();
}

std::vector<int> Detector::Impl::CollectInliers(const std::vector<Correspondence>& cs,
                                                const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                                                int* disagreeing, const StereoPinhole* cam) const {
  const StereoPinhole& pinhole = cam ? *cam : this->pinhole;
  const double thr = options.pnp_reprojection_px;
  std::vector<int> in;
  if (disagreeing) *disagreeing = 0;
  for (int i = 0; i < static_cast<int>(cs.size()); ++i) {
    const Correspondence& c = cs[i];
    const Eigen::Vector3d p = R * c.point_in_object + t;
    if (p.z() <= 1e-6 || (pinhole.Left(p) - c.left_px).norm() > thr) continue;
    if (c.stereo && ((pinhole.Right(p) - c.right_px).norm() > thr || !Agrees(c, p))) {
      const bool blocked = c.point_in_cam.z() < p.z() - AgreementTolerance(p.z());
      if (disagreeing && !blocked) ++*disagreeing;
      continue;
    }
    in.push_back(i);
  }
  return in;
}

void Detector::Impl::Conclude(size_t m, const std::vector<Correspondence>& corr,
                              const std::vector<int>& use, const Eigen::Matrix3d& R,
                              const Eigen::Vector3d& t,
                              const Eigen::Matrix<double, 6, 6>& information, bool accept,
                              double max_rotation_std_deg, Detection* det,
                              bool right_camera) const {
  const Model& model = models[m];
  const StereoPinhole cam = right_camera ? RightCamera() : pinhole;
  {
    // 1-sigma pose uncertainty for 0.5 px of keypoint noise: the largest axis of the rotation
    // and translation blocks of the inverse information.
    // The origin moves by delta_t + w x t under the update, hence J = [I, -[t]x].
    const Eigen::Matrix<double, 6, 6> cov = 0.25 * information.inverse();
    if (information.any() && cov.allFinite()) {
      Eigen::Matrix<double, 3, 6> J;
      J.leftCols<3>().setIdentity();
      J.rightCols<3>() = -SkewMatrix(t);
      const Eigen::Matrix3d origin_cov = J * cov * J.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> origin(origin_cov);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> rot(cov.bottomRightCorner<3, 3>());
      det->translation_std_m = std::sqrt(std::max(0.0, origin.eigenvalues().maxCoeff()));
      det->rotation_std_deg = std::sqrt(std::max(0.0, rot.eigenvalues().maxCoeff())) * 180 / M_PI;
    }
  }
  det->inliers = static_cast<int>(use.size());
  det->stereo_inliers = 0;
  double error_sum = 0;
  det->inlier_px.clear();
  for (int i : use) {
    det->stereo_inliers += corr[i].stereo ? 1 : 0;
    const Eigen::Vector3d p = R * corr[i].point_in_object + t;
    error_sum += (cam.Left(p) - corr[i].left_px).norm();
    // Drawn in the left image: a right-camera keypoint without a left partner where the pose
    // projects it.
    const Eigen::Vector2d drawn = !right_camera    ? corr[i].left_px
                                  : corr[i].stereo ? corr[i].right_px
                                                   : cam.Right(p);
    det->inlier_px.emplace_back(static_cast<float>(drawn.x()), static_cast<float>(drawn.y()));
  }
  det->reprojection_error_px = use.empty() ? 0 : error_sum / use.size();
  det->found = accept && det->rotation_std_deg <= max_rotation_std_deg;
  // The right camera's pose moved to the left camera (p_left = p_right + (baseline, 0, 0)).
  det->left_rect_from_object =
      PoseMatrix(R, right_camera ? Eigen::Vector3d(t - Eigen::Vector3d(cam.b, 0, 0)) : t);
  det->camera_from_object = left_from_left_rect * det->left_rect_from_object;
  det->grasps.clear();
  if (det->found) {
    for (const Grasp& g : model.grasps) {
      GraspDetection gd;
      gd.name = g.name;
      gd.camera_from_grasp = det->camera_from_object * g.ObjectFromGrasp();
      gd.arm_from_grasp = arm_from_camera * gd.camera_from_grasp;
      gd.arm = SolveArmIk(gd.arm_from_grasp.block<3, 1>(0, 3), arm_options);
      det->grasps.push_back(std::move(gd));
    }
  } else {
    det->inlier_px.clear();
  }
}

std::vector<Correspondence> Detector::Impl::GuidedMatches(
    size_t m, const StereoFeatures& f, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
    const std::vector<Correspondence>& matched) const {
  const Model& model = models[m];
  const ModelState& s = states[m];
  const double radius = options.guided_radius_px;
  const double max_distance = s.binary ? options.guided_max_hamming : options.guided_max_l2;
  // Scene features bucketed by cells of the search radius.
  const int cols = static_cast<int>(std::ceil(full.width / radius)) + 1;
  const int rows = static_cast<int>(std::ceil(full.height / radius)) + 1;
  std::vector<std::vector<int>> cells(static_cast<size_t>(cols * rows));
  for (size_t q = 0; q < f.size_pairs(); ++q) {
    const int cx = std::clamp(static_cast<int>(f.left_px[q].x / radius), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(f.left_px[q].y / radius), 0, rows - 1);
    cells[static_cast<size_t>(cy * cols + cx)].push_back(static_cast<int>(q));
  }
  const cv::Mat scene = s.binary ? f.descriptors : UnitRows(f.descriptors);
  // Best (distance, model point) for every scene feature.
  std::vector<std::pair<double, int>> best(f.size_pairs(), {max_distance, -1});
  for (size_t point = 0; point < model.num_points(); ++point) {
    const Eigen::Vector3d p = R * model.points_in_object[point].cast<double>() + t;
    if (p.z() < 0.02) continue;
    const Eigen::Vector2d u = pinhole.Left(p);
    if (u.x() < -radius || u.y() < -radius || u.x() > full.width + radius ||
        u.y() > full.height + radius) {
      continue;
    }
    const double tol = AgreementTolerance(p.z());
    const int cx = static_cast<int>(std::floor(u.x() / radius));
    const int cy = static_cast<int>(std::floor(u.y() / radius));
    for (int y = std::max(0, cy - 1); y <= std::min(rows - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(cols - 1, cx + 1); ++x) {
        for (int q : cells[static_cast<size_t>(y * cols + x)]) {
          const Eigen::Vector2d d(f.left_px[q].x - u.x(), f.left_px[q].y - u.y());
          if (d.squaredNorm() > radius * radius) continue;
          if ((f.point_in_cam[q] - p).norm() > tol) continue;
          for (int row : s.point_descriptors[point]) {
            const double distance =
                RowDistance(scene.row(q), s.guided_descriptors.row(row), s.binary);
            if (distance < best[q].first) best[q] = {distance, static_cast<int>(point)};
          }
        }
      }
    }
  }
  // One scene feature per model point (the closest descriptor), then the ratio-test matches whose
  // point and scene feature are both still free.
  std::map<int, std::pair<double, int>> by_point;  // point -> (distance, scene feature)
  for (size_t q = 0; q < best.size(); ++q) {
    if (best[q].second < 0) continue;
    auto [it, inserted] = by_point.emplace(best[q].second, std::make_pair(best[q].first, int(q)));
    if (!inserted && best[q].first < it->second.first) it->second = {best[q].first, int(q)};
  }
  std::vector<Correspondence> out;
  std::vector<char> scene_used(f.size_pairs(), 0);
  for (const auto& [point, match] : by_point) {
    const int q = match.second;
    Correspondence c;
    c.point_in_object = model.points_in_object[point].cast<double>();
    c.point = static_cast<uint32_t>(point);
    TakePair(f, q, s.base_size, AlignedDisparityWeight(), &c);
    scene_used[q] = 1;
    out.push_back(c);
  }
  for (const Correspondence& c : matched) {
    if (by_point.count(static_cast<int>(c.point)) || scene_used[c.scene]) continue;
    out.push_back(c);
  }
  return out;
}

}  // namespace aerograsp
