#include "modeling/runtime/detector.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"

namespace aerograsp {
namespace {

const std::vector<std::string>& PnpMethodNames() {
  static const std::vector<std::string> names = {
      "iterative",     "epnp",      "p3p",           "ap3p",        "sqpnp",      "usac_default",
      "usac_parallel", "usac_fast", "usac_accurate", "usac_prosac", "usac_magsac"};
  return names;
}

int PnpFlags(const std::string& method) {
  static const std::map<std::string, int> flags = {{"iterative", cv::SOLVEPNP_ITERATIVE},
                                                   {"epnp", cv::SOLVEPNP_EPNP},
                                                   {"p3p", cv::SOLVEPNP_P3P},
                                                   {"ap3p", cv::SOLVEPNP_AP3P},
                                                   {"sqpnp", cv::SOLVEPNP_SQPNP},
                                                   {"usac_default", cv::USAC_DEFAULT},
                                                   {"usac_parallel", cv::USAC_PARALLEL},
                                                   {"usac_fast", cv::USAC_FAST},
                                                   {"usac_accurate", cv::USAC_ACCURATE},
                                                   {"usac_prosac", cv::USAC_PROSAC},
                                                   {"usac_magsac", cv::USAC_MAGSAC}};
  auto it = flags.find(method);
  if (it == flags.end()) throw Error("detect.pnp_method: unknown method '" + method + "'");
  return it->second;
}

Eigen::Matrix4d ToEigen(const cv::Matx44d& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) e(r, c) = m(r, c);
  }
  return e;
}

Eigen::Matrix4d Pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = R;
  T.block<3, 1>(0, 3) = t;
  return T;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// The rectified stereo pinhole: left camera at the origin, right camera at +baseline along x.
struct StereoPinhole {
  double f = 0, cx = 0, cy = 0, b = 0;
  Eigen::Vector2d Left(const Eigen::Vector3d& p) const {
    return {f * p.x() / p.z() + cx, f * p.y() / p.z() + cy};
  }
  Eigen::Vector2d Right(const Eigen::Vector3d& p) const {
    return {f * (p.x() - b) / p.z() + cx, f * p.y() / p.z() + cy};
  }
};

// One scene-to-model correspondence.
struct Correspondence {
  Eigen::Vector3d point_in_object;
  Eigen::Vector3d point_in_cam;  // Stereo-triangulated, rectified left camera.
  Eigen::Vector2d left_px, right_px;
  uint32_t point = 0;  // Model point.
  int scene = -1;      // Scene stereo feature.
  double weight = 1;   // Of its residuals in the refinement: 1 / (keypoint scale)^2.
  bool stereo = true;  // False: a left keypoint without a right partner (left_px only).
  // Weight of the disparity residual (stereo pairs): weight / 2 when the disparity is the
  // difference of the two corners, more when patch alignment measured it (AlignedDisparityWeight).
  double disparity_weight = 0.5;
};

constexpr double kHuberPx = 1.0;

// Gauss-Newton with Huber weights on the reprojection errors; the pose update is left-multiplied
// (cam_from_object <- exp(delta) * cam_from_object). A left-only correspondence contributes its
// left pixel. A stereo pair contributes what the two images measure: the midpoint of its two
// pixels and its row (weight 2 * weight: two corners), and its disparity (disparity_weight). For
// corners located independently in each image this is the same cost as both reprojection errors;
// a disparity measured by patch alignment is far more precise than the corners' positions (a
// coarse-scale ORB corner is off by 1-3 px, in both images alike), and weighting it as such lets
// the depths fix the out-of-plane rotation of a far or one-face view.
void RefinePose(const std::vector<Correspondence>& c, const std::vector<int>& use,
                const StereoPinhole& cam, Eigen::Matrix3d* R, Eigen::Vector3d* t,
                Eigen::Matrix<double, 6, 6>* information = nullptr) {
  for (int iteration = 0; iteration < 10; ++iteration) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i : use) {
      const Eigen::Vector3d p = *R * c[i].point_in_object + *t;
      if (p.z() < 1e-6) continue;
      Eigen::Matrix<double, 3, 6> dp;
      dp.leftCols<3>().setIdentity();
      dp.rightCols<3>() = -Skew(p);
      const double iz = 1.0 / p.z();
      // d(left pixel)/dp; the right pixel's differs only in u: -f (x - b) / z^2 for -f x / z^2.
      Eigen::Matrix<double, 2, 3> duv;
      duv << cam.f * iz, 0, -cam.f * p.x() * iz * iz, 0, cam.f * iz, -cam.f * p.y() * iz * iz;
      auto add = [&](const auto& J, const auto& r, double weight) {
        const double n = r.norm();
        const double huber = kHuberPx / std::sqrt(weight);  // In units of the residual's noise.
        const double w = n <= huber ? 1.0 : huber / n;
        H += weight * w * J.transpose() * J;
        g += weight * w * J.transpose() * r;
      };
      const Eigen::Vector2d left = cam.Left(p);
      if (!c[i].stereo) {
        add(Eigen::Matrix<double, 2, 6>(duv * dp), Eigen::Vector2d(left - c[i].left_px),
            c[i].weight);
        continue;
      }
      // Disparity f b / z: d/dp = (0, 0, -f b / z^2).
      const double disparity = cam.f * cam.b * iz;
      const Eigen::Matrix<double, 1, 3> dd(0, 0, -disparity * iz);
      Eigen::Matrix<double, 2, 3> dmid = duv;
      dmid(0, 2) -= 0.5 * dd(0, 2);
      const Eigen::Vector2d mid(left.x() - 0.5 * disparity, left.y());
      const Eigen::Vector2d observed_mid = 0.5 * (c[i].left_px + c[i].right_px);
      add(Eigen::Matrix<double, 2, 6>(dmid * dp), Eigen::Vector2d(mid - observed_mid),
          2 * c[i].weight);
      add(Eigen::Matrix<double, 1, 6>(dd * dp),
          Eigen::Matrix<double, 1, 1>(disparity - (c[i].left_px.x() - c[i].right_px.x())),
          c[i].disparity_weight);
    }
    if (information) *information = H;
    const Eigen::Matrix<double, 6, 1> delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) return;
    const Eigen::Vector3d w = delta.tail<3>();
    const Eigen::Matrix3d dR = w.norm() > 0
                                   ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                   : Eigen::Matrix3d::Identity();
    *R = dR * *R;
    *t = dR * *t + delta.head<3>();
    if (delta.norm() < 1e-10) break;
  }
  // Re-orthonormalise against drift.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(*R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  *R = svd.matrixU() * svd.matrixV().transpose();
}

// Least-squares rigid transform (Kabsch/Umeyama without scale) with cam ~ R * object + t.
bool RigidFromPairs(const std::vector<Correspondence>& c, const std::vector<int>& use,
                    Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  if (use.size() < 3) return false;
  Eigen::Vector3d mo = Eigen::Vector3d::Zero(), mc = Eigen::Vector3d::Zero();
  for (int i : use) {
    mo += c[i].point_in_object;
    mc += c[i].point_in_cam;
  }
  mo /= use.size();
  mc /= use.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : use) cov += (c[i].point_in_cam - mc) * (c[i].point_in_object - mo).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) S(2, 2) = -1;
  *R = svd.matrixU() * S * svd.matrixV().transpose();
  *t = mc - *R * mo;
  return R->allFinite() && t->allFinite();
}

// A float copy of `descriptors` with every row scaled to unit L2 norm (zero rows stay zero).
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

// Hamming distance of two binary descriptor rows, or L2 of two unit-normalised float rows.
double RowDistance(const cv::Mat& a, const cv::Mat& b, bool binary) {
  if (binary) return HammingDistance(a.ptr<uint8_t>(0), b.ptr<uint8_t>(0), a.cols);
  return cv::norm(a, b, cv::NORM_L2);
}

// 3D-3D RANSAC on the stereo points: minimal samples of three correspondences whose pairwise
// distances agree in the object and the camera (drawn along that consistency graph), a rigid fit,
// and as inliers the correspondences
// that agree in 3D (within `tolerance`) and reproject within `reprojection_px` in both images.
// Adaptive number of iterations; deterministic (fixed seed). Returns the best inlier set (empty
// when no sample fits) with its least-squares pose.
std::vector<int> StereoRansac(const std::vector<Correspondence>& c,
                              const std::vector<double>& tolerance, const StereoPinhole& cam,
                              double reprojection_px, int max_iterations, double confidence,
                              Eigen::Matrix3d* R_best, Eigen::Vector3d* t_best) {
  const int n = static_cast<int>(c.size());
  std::vector<int> best;
  if (n < 3) return best;
  const double thr2 = reprojection_px * reprojection_px;
  auto inliers_of = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& t, std::vector<int>* in) {
    in->clear();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d p = R * c[i].point_in_object + t;
      if (p.z() <= 1e-6 || (p - c[i].point_in_cam).norm() > tolerance[i]) continue;
      if ((cam.Left(p) - c[i].left_px).squaredNorm() > thr2) continue;
      if ((cam.Right(p) - c[i].right_px).squaredNorm() > thr2) continue;
      in->push_back(i);
    }
  };
  // Pairwise consistency: two correspondences can both be right only when their distance is the
  // same in the object and in the camera.
  std::vector<std::vector<int>> neighbours(n);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const double in_object = (c[i].point_in_object - c[j].point_in_object).norm();
      const double in_cam = (c[i].point_in_cam - c[j].point_in_cam).norm();
      if (in_object > 0.01 && std::abs(in_object - in_cam) <= tolerance[i] + tolerance[j]) {
        neighbours[i].push_back(j);
        neighbours[j].push_back(i);
      }
    }
  }
  // Samples: a random correspondence, a random consistent neighbour of it, and a random
  // correspondence consistent with both; far more often all right than three independent picks.
  std::mt19937 rng(12345u + static_cast<uint32_t>(n));
  std::vector<int> in, common;
  double needed = max_iterations;
  for (int iteration = 0; iteration < max_iterations && iteration < needed; ++iteration) {
    const int a = std::uniform_int_distribution<int>(0, n - 1)(rng);
    if (neighbours[a].size() < 2) continue;
    const int b =
        neighbours[a][std::uniform_int_distribution<size_t>(0, neighbours[a].size() - 1)(rng)];
    common.clear();
    std::set_intersection(neighbours[a].begin(), neighbours[a].end(), neighbours[b].begin(),
                          neighbours[b].end(), std::back_inserter(common));
    if (common.empty()) continue;
    const int d = common[std::uniform_int_distribution<size_t>(0, common.size() - 1)(rng)];
    // Not (nearly) collinear: the triangle's height over its longest side is at least 5 mm.
    const Eigen::Vector3d u = c[b].point_in_object - c[a].point_in_object;
    const Eigen::Vector3d v = c[d].point_in_object - c[a].point_in_object;
    const double longest =
        std::max({u.norm(), v.norm(), (c[d].point_in_object - c[b].point_in_object).norm()});
    if (u.cross(v).norm() / longest < 0.005) continue;
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (!RigidFromPairs(c, {a, b, d}, &R, &t)) continue;
    inliers_of(R, t, &in);
    if (in.size() <= best.size()) continue;
    best = in;
    *R_best = R;
    *t_best = t;
    // Stop when a sample of the best set's size would have been drawn with `confidence`
    // (counted as for independent picks: conservative).
    const double w = static_cast<double>(best.size()) / n;
    const double all_in = w * w * w;
    needed = all_in >= 1 ? 0 : std::log(1 - confidence) / std::log(1 - all_in);
  }
  // Least-squares fit on the inliers, twice, keeping the larger set.
  for (int round = 0; round < 2 && best.size() >= 3; ++round) {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (!RigidFromPairs(c, best, &R, &t)) break;
    inliers_of(R, t, &in);
    if (in.size() < best.size()) break;
    best = in;
    *R_best = R;
    *t_best = t;
  }
  return best;
}

// A pose from OpenCV's rotation and translation vectors.
void PoseFromCv(const cv::Mat& rvec, const cv::Mat& tvec, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  cv::cv2eigen(Rcv, *R);
  *t << tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2);
}

// The model points and left pixels of the correspondences `subset` of `c`, as OpenCV's PnP
// solvers take them.
void ToCvPoints(const std::vector<Correspondence>& c, const std::vector<int>& subset,
                std::vector<cv::Point3f>* object_points, std::vector<cv::Point2f>* image_points) {
  for (int i : subset) {
    const Eigen::Vector3d& p = c[i].point_in_object;
    object_points->emplace_back(p.x(), p.y(), p.z());
    image_points->emplace_back(c[i].left_px.x(), c[i].left_px.y());
  }
}

// cv::solvePnPRansac on the left pixels of the correspondences `subset` of `c`; the inliers as
// indices into `c`. False when it fails or throws (degenerate samples, e.g. collinear points).
bool PnpRansac(const std::vector<Correspondence>& c, const std::vector<int>& subset,
               const cv::Matx33d& K, int iterations, double reprojection_px, double confidence,
               int flags, Eigen::Matrix3d* R, Eigen::Vector3d* t, std::vector<int>* inliers) {
  std::vector<cv::Point3f> object_points;
  std::vector<cv::Point2f> image_points;
  ToCvPoints(c, subset, &object_points, &image_points);
  cv::Mat rvec, tvec;
  inliers->clear();
  bool ok = false;
  try {
    ok = cv::solvePnPRansac(object_points, image_points, cv::Mat(K), cv::noArray(), rvec, tvec,
                            false, iterations, static_cast<float>(reprojection_px), confidence,
                            *inliers, flags);
  } catch (const cv::Exception&) {
    ok = false;
  }
  for (int& i : *inliers) i = subset[static_cast<size_t>(i)];
  if (ok) PoseFromCv(rvec, tvec, R, t);
  return ok;
}

// Residual weight of scene feature q: 1 / (its keypoint size over the detector's base size)^2,
// at most 1 (coarse pyramid levels locate keypoints less precisely).
double ScaleWeight(double size, double base_size) {
  if (base_size <= 0 || size <= 0) return 1;
  const double scale = std::max(1.0, size / base_size);
  return 1.0 / (scale * scale);
}
double ScaleWeight(const StereoFeatures& f, int q, double base_size) {
  return q < static_cast<int>(f.size.size()) ? ScaleWeight(f.size[q], base_size) : 1.0;
}

// The pixels, stereo point and weights of scene stereo pair q in `c`; `aligned_weight` is the
// disparity weight of a pair whose disparity patch alignment measured.
void TakePair(const StereoFeatures& f, int q, double base_size, double aligned_weight,
              Correspondence* c) {
  c->scene = q;
  c->stereo = true;
  c->point_in_cam = f.point_in_cam[q];
  c->left_px = {f.left_px[q].x, f.left_px[q].y};
  c->right_px = {f.right_px[q].x, f.right_px[q].y};
  c->weight = ScaleWeight(f, q, base_size);
  const bool aligned = !f.refined.empty() && f.refined[q] == 2;
  c->disparity_weight = aligned ? aligned_weight : 0.5 * c->weight;
}

// Brute-force Hamming matching of binary descriptors (`words` 64-bit words per row): for each
// query its nearest model row and the nearest distance among rows of OTHER model points (for the
// ratio test). About ten times faster than cv::BFMatcher::knnMatch on 32-byte descriptors with a
// hardware popcount, which x86 builds select at run time.
struct HammingMatch {
  int row = -1;
  int best = std::numeric_limits<int>::max();
  int second_other = std::numeric_limits<int>::max();
};

template <int kWords>
inline __attribute__((always_inline)) void MatchHammingBody(const uint64_t* query, int num_queries,
                                                            const uint64_t* model, int num_rows,
                                                            int words, const uint32_t* point_of,
                                                            HammingMatch* out) {
  const int w = kWords > 0 ? kWords : words;
  for (int q = 0; q < num_queries; ++q) {
    const uint64_t* a = query + static_cast<size_t>(q) * w;
    HammingMatch h;
    uint32_t best_point = 0;
    for (int r = 0; r < num_rows; ++r) {
      const uint64_t* b = model + static_cast<size_t>(r) * w;
      int d = 0;
      for (int k = 0; k < w; ++k) d += __builtin_popcountll(a[k] ^ b[k]);
      if (d >= h.second_other) continue;
      const uint32_t point = point_of[r];
      if (d < h.best) {
        if (h.row >= 0 && point != best_point) h.second_other = h.best;
        h.best = d;
        h.row = r;
        best_point = point;
      } else if (point != best_point) {
        h.second_other = d;
      }
    }
    out[q] = h;
  }
}

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
__attribute__((target("popcnt"))) void MatchHammingPopcnt(const uint64_t* query, int num_queries,
                                                          const uint64_t* model, int num_rows,
                                                          int words, const uint32_t* point_of,
                                                          HammingMatch* out) {
  if (words == 4) return MatchHammingBody<4>(query, num_queries, model, num_rows, 4, point_of, out);
  MatchHammingBody<0>(query, num_queries, model, num_rows, words, point_of, out);
}
#endif

void MatchHamming(const uint64_t* query, int num_queries, const uint64_t* model, int num_rows,
                  int words, const uint32_t* point_of, HammingMatch* out) {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  static const bool popcnt = cv::checkHardwareSupport(CV_CPU_POPCNT);
  if (popcnt) return MatchHammingPopcnt(query, num_queries, model, num_rows, words, point_of, out);
#endif
  if (words == 4) return MatchHammingBody<4>(query, num_queries, model, num_rows, 4, point_of, out);
  MatchHammingBody<0>(query, num_queries, model, num_rows, words, point_of, out);
}

std::string FeatureKey(const FeatureOptions& options) {
  FeatureOptions copy = options;
  OptionRegistry registry;
  copy.Register(&registry);
  return registry.ToJson().dump();
}

}  // namespace

bool DetectorOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(match_ratio > 0 && match_ratio <= 1)) return fail("detect.match_ratio must be in (0, 1]");
  if (matcher != "auto" && matcher != "brute" && matcher != "flann") {
    return fail("detect.matcher must be auto, brute or flann");
  }
  // The extractor needs at least 10 (features.max_features); say so under this option's name.
  if (max_features != 0 && max_features < 10) {
    return fail("detect.max_features must be 0 (the model's) or at least 10");
  }
  if (!(pnp_reprojection_px > 0)) return fail("detect.pnp_reprojection_px must be positive");
  if (!(pnp_confidence > 0 && pnp_confidence < 1)) {
    return fail("detect.pnp_confidence must be in (0, 1)");
  }
  if (pnp_iterations < 1) return fail("detect.pnp_iterations must be at least 1");
  if (!(disparity_noise_px > 0)) return fail("detect.disparity_noise_px must be positive");
  if (std::find(PnpMethodNames().begin(), PnpMethodNames().end(), pnp_method) ==
      PnpMethodNames().end()) {
    return fail("detect.pnp_method: unknown method '" + pnp_method + "'");
  }
  if (hypotheses != "stereo+pnp" && hypotheses != "stereo" && hypotheses != "pnp") {
    return fail("detect.hypotheses must be stereo+pnp, stereo or pnp");
  }
  if (stereo_ransac_iterations < 1) return fail("detect.stereo_ransac_iterations must be >= 1");
  if (guided_radius_px < 0 || !(guided_max_hamming > 0) || !(guided_max_l2 > 0)) {
    return fail("detect.guided_radius_px must be >= 0 and detect.guided_max_* positive");
  }
  if (min_inliers < 4) return fail("detect.min_inliers must be at least 4");
  if (min_hypothesis_inliers < 4) return fail("detect.min_hypothesis_inliers must be at least 4");
  if (!(min_agreement_ratio >= 0 && min_agreement_ratio <= 1)) {
    return fail("detect.min_agreement_ratio must be in [0, 1]");
  }
  if (!(agreement_m > 0) || agreement_disparity_px < 0) {
    return fail("detect.agreement_m must be positive and detect.agreement_disparity_px >= 0");
  }
  if (window_margin_px < 0 || window_margin_ratio < 0 || window_motion_gain < 0) {
    return fail("detect.window_margin_px/_ratio and detect.window_motion_gain must be >= 0");
  }
  if (window_min_px < 8) return fail("detect.window_min_px must be at least 8");
  if (!(window_depth_ratio >= 0)) return fail("detect.window_depth_ratio must be >= 0");
  if (window_max_features != 0 && window_max_features < 10) {
    return fail("detect.window_max_features must be 0 or at least 10");
  }
  if (!(max_rotation_std_deg > 0)) return fail("detect.max_rotation_std_deg must be positive");
  if (left_only_min_inliers < 6) return fail("detect.left_only_min_inliers must be at least 6");
  if (std::find(PnpMethodNames().begin(), PnpMethodNames().end(), left_only_pnp_method) ==
      PnpMethodNames().end()) {
    return fail("detect.left_only_pnp_method: unknown method '" + left_only_pnp_method + "'");
  }
  if (left_only_iterations < 1) return fail("detect.left_only_iterations must be at least 1");
  if (!(left_only_max_rotation_std_deg > 0)) {
    return fail("detect.left_only_max_rotation_std_deg must be positive");
  }
  if (!(left_only_max_influence_deg > 0)) {
    return fail("detect.left_only_max_influence_deg must be positive");
  }
  if (!(left_only_min_ambiguity_gain >= 0)) {
    return fail("detect.left_only_min_ambiguity_gain must be >= 0");
  }
  return true;
}

void DetectorOptions::Register(OptionRegistry* r) {
  r->Add("detect.match_ratio", &match_ratio, "Lowe ratio for scene-to-model matching")
      .Range(0.1, 1.0);
  r->AddChoice("detect.matcher", &matcher, {"auto", "brute", "flann"},
               "Descriptor matcher (auto = brute: exact; flann: LSH or k-d trees, approximate)");
  r->Add("detect.max_features", &max_features, "Most keypoints per image (0 = the model's)").Min(0);
  r->Add("detect.pnp_reprojection_px", &pnp_reprojection_px,
         "PnP RANSAC: largest inlier reprojection error, px")
      .Range(0.1, 100);
  r->Add("detect.pnp_confidence", &pnp_confidence, "PnP RANSAC confidence").Range(0.5, 0.999999);
  r->Add("detect.pnp_iterations", &pnp_iterations, "PnP RANSAC: most iterations").Min(1);
  r->AddChoice("detect.pnp_method", &pnp_method, PnpMethodNames(),
               "PnP method (classic RANSAC with a solver, or an OpenCV USAC variant)");
  r->AddChoice("detect.hypotheses", &hypotheses, {"stereo+pnp", "stereo", "pnp"},
               "Pose hypotheses: 3D-3D RANSAC on the stereo points then PnP RANSAC on its "
               "inliers, 3D-3D only, or PnP RANSAC on every match");
  r->Add("detect.stereo_ransac_iterations", &stereo_ransac_iterations,
         "3D-3D RANSAC: most iterations")
      .Min(1);
  r->Add("detect.guided_radius_px", &guided_radius_px,
         "Guided matching radius around projected model points, px (0 = off)")
      .Range(0, 100);
  r->Add("detect.guided_max_hamming", &guided_max_hamming,
         "Guided matching: largest Hamming distance (binary descriptors)")
      .Range(1, 512);
  r->Add("detect.guided_max_l2", &guided_max_l2,
         "Guided matching: largest L2 distance of unit-normalised float descriptors")
      .Range(0.01, 2);
  r->Add("detect.min_inliers", &min_inliers, "Fewest final inliers for a detection").Min(4);
  r->Add("detect.min_hypothesis_inliers", &min_hypothesis_inliers,
         "Fewest inliers of a pose hypothesis before guided matching (at most min_inliers)")
      .Min(4);
  r->Add("detect.min_agreement_ratio", &min_agreement_ratio,
         "Fraction of RANSAC inliers that must agree with their stereo points in 3D")
      .Range(0, 1);
  r->Add("detect.agreement_m", &agreement_m, "3D-3D agreement tolerance: fixed part, m")
      .Range(1e-4, 1);
  r->Add("detect.agreement_disparity_px", &agreement_disparity_px,
         "3D-3D agreement tolerance: disparity uncertainty turned into depth, px")
      .Range(0, 20);
  r->Add("detect.refine", &refine, "Refine the pose on both rectified images");
  r->Add("detect.subpixel_disparity", &subpixel_disparity,
         "Refine the matched stereo pairs' disparity by patch alignment along the row");
  r->Add("detect.disparity_noise_px", &disparity_noise_px,
         "Noise of a patch-aligned disparity in the pose refinement, px")
      .Range(0.01, 5);
  r->Add("detect.moving_window", &moving_window, "Moving search window after a detection");
  r->Add("detect.window_margin_px", &window_margin_px, "Window margin: fixed part, px").Min(0);
  r->Add("detect.window_margin_ratio", &window_margin_ratio,
         "Window margin: fraction of the projected model box's larger side")
      .Range(0, 10);
  r->Add("detect.window_motion_gain", &window_motion_gain,
         "Window margin: multiple of the last inter-frame image motion")
      .Range(0, 20);
  r->Add("detect.predict_motion", &predict_motion,
         "Shift the window by the last inter-frame motion");
  r->Add("detect.window_min_px", &window_min_px, "Smallest window side, px").Min(8);
  r->Add("detect.window_max_features", &window_max_features,
         "Most keypoints per image inside a search window (0 = as in the whole frame)")
      .Min(0);
  r->Add("detect.window_depth_ratio", &window_depth_ratio,
         "Window depth range: the object's last depth range widened by this fraction (0 = the "
         "stereo depth limits)")
      .Range(0, 10);
  r->Add("detect.max_rotation_std_deg", &max_rotation_std_deg,
         "Largest 1-sigma rotation uncertainty of a detection, degrees");
  r->Add("detect.left_only", &left_only,
         "When the stereo pairs find the object weakly or not at all, also match the left "
         "keypoints without a right partner (what a near occluder hides from the right camera)");
  r->Add("detect.right_only", &right_only,
         "The same fallback with the right image's keypoints (an occluder may hide the object "
         "from the left camera instead)");
  r->Add("detect.left_only_min_inliers", &left_only_min_inliers,
         "One-camera fallbacks: fewest final inliers")
      .Min(6);
  r->AddChoice("detect.left_only_pnp_method", &left_only_pnp_method, PnpMethodNames(),
               "One-camera fallbacks: PnP RANSAC method");
  r->Add("detect.left_only_iterations", &left_only_iterations,
         "One-camera fallbacks: most PnP RANSAC iterations")
      .Min(1);
  r->Add("detect.left_only_max_rotation_std_deg", &left_only_max_rotation_std_deg,
         "One-camera fallbacks: largest 1-sigma rotation uncertainty, degrees");
  r->Add("detect.left_only_max_influence_deg", &left_only_max_influence_deg,
         "One-camera fallbacks: largest rotation of the pose refined without any one inlier, deg")
      .Range(0.1, 180);
  r->Add("detect.left_only_min_ambiguity_gain", &left_only_min_ambiguity_gain,
         "One-camera fallbacks: least extra squared error of the mirrored planar pose, in units of "
         "the pose's mean squared residual")
      .Min(0);
  r->Add("detect.retry_full_frame", &retry_full_frame,
         "When the windowed search fails, search the whole frame at once");
}

struct Detector::Impl {
  struct ModelState {
    std::shared_ptr<FeatureExtractor> extractor;
    std::string feature_key;
    // The extractor used inside a search window (fewer features: window_max_features).
    std::shared_ptr<FeatureExtractor> window_extractor;
    std::string window_feature_key;
    cv::Ptr<cv::DescriptorMatcher> matcher;
    // A second matcher for the right-camera fallback, which runs at the same time as the left one
    // (an OpenCV matcher is not safe to share between threads). Made and trained on its own, not
    // cloned: a FLANN index cannot be cloned.
    cv::Ptr<cv::DescriptorMatcher> right_matcher;
    int knn = 2;
    std::vector<Eigen::Vector3d> corners_in_object;
    // Descriptor rows of each model point, and the descriptors as compared by guided matching
    // (float descriptors unit-normalised).
    std::vector<std::vector<int>> point_descriptors;
    cv::Mat guided_descriptors;
    bool binary = true;
    // Built-in Hamming matcher (binary descriptors of whole 64-bit words, brute force): the
    // descriptors as one continuous matrix and the words per row; 0 = use `matcher`.
    cv::Mat hamming_model;
    int hamming_words = 0;
    // Keypoint size at the finest scale (ORB's patch size); 0 = do not weight by scale.
    double base_size = 0;
    // Moving window state: the window and depth range of the current frame (PredictWindow), and
    // from the last detection (UpdateWindow) the projected box, its depths, its time and the
    // image velocity of its centre (px per time unit, from the detection before it).
    cv::Rect window;
    double window_min_depth_m = 0, window_max_depth_m = 0;  // 0 = the stereo depth limits.
    bool tracked = false;  // The last frame found the object: the box below is valid.
    double box_x0 = 0, box_y0 = 0, box_x1 = 0, box_y1 = 0, box_z0 = 0, box_z1 = 0;
    bool has_last = false;
    double last_time = 0;
    Eigen::Vector2d last_centre_px = Eigen::Vector2d::Zero();
    Eigen::Vector2d velocity_px = Eigen::Vector2d::Zero();
  };

  std::vector<Model> models;
  DetectorOptions options;
  StereoMatchOptions stereo_options;
  ArmOptions arm_options;
  RectifiedStereo rectified;
  Eigen::Matrix4d left_from_left_rect = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d arm_from_camera = Eigen::Matrix4d::Identity();
  StereoPinhole pinhole;
  cv::Rect full;
  std::vector<ModelState> states;
  // Time of the last frame (Process's timestamp, or the frame count for untimed calls).
  bool has_time = false;
  double last_time = 0;

  // `features` may have sub-pixel refinement pending (refined in place for the pairs used).
  // `pair_matches` (optional) receives the scene-to-model matches of the stereo pairs
  // (MatchToModel of the pairs' descriptors).
  Detection DetectModel(size_t m, StereoFeatures& features, const cv::Mat& left_rect,
                        const cv::Mat& right_rect,
                        std::map<uint32_t, std::pair<float, int>>* pair_matches = nullptr) const;
  // The one-camera fallback (DetectorOptions::left_only, right_only): every keypoint of the left
  // (or the right) image matched, stereo pair or not, with `pair_matches` from DetectModel (only
  // the keypoints without a partner are matched again; DetectModel refined those pairs).
  // Reads `features` only, so the two cameras' fallbacks may run at once.
  Detection DetectModelOneCamera(size_t m, const StereoFeatures& features,
                                 const std::map<uint32_t, std::pair<float, int>>& pair_matches,
                                 bool right_camera) const;
  // Scene-to-model matching of `descriptors` (ratio test against the best descriptor of another
  // model point): model point -> (descriptor distance, query row), the closest query per point.
  // `right_matcher`: use the right-camera fallback's copy of an OpenCV matcher.
  std::map<uint32_t, std::pair<float, int>> MatchToModel(size_t m, const cv::Mat& descriptors,
                                                         bool right_matcher = false) const;
  // Disparity weight of a pair whose disparity patch alignment measured (RefinePose's weights
  // are relative to 0.5 px of keypoint noise at the base scale).
  double AlignedDisparityWeight() const {
    const double ratio = 0.5 / options.disparity_noise_px;
    return ratio * ratio;
  }
  // 3D agreement of a stereo point with a posed model point: a fixed part plus the depth
  // uncertainty of `agreement_disparity_px` at depth z.
  double AgreementTolerance(double z) const {
    return options.agreement_m +
           options.agreement_disparity_px * z * z / (rectified.f * rectified.baseline_m);
  }
  bool Agrees(const Correspondence& c, const Eigen::Vector3d& point_in_cam) const {
    return point_in_cam.z() > 0 &&
           (point_in_cam - c.point_in_cam).norm() <= AgreementTolerance(c.point_in_cam.z());
  }
  // The correspondences of `cs` that the pose R, t explains: the left reprojection within
  // pnp_reprojection_px and, for a stereo pair, the right one too and its 3D point agreeing.
  // `disagreeing` (optional): the stereo pairs that pass in the left image only, except those
  // whose stereo point lies nearer than the posed model point: there the other camera's view of
  // the point is blocked (by an occluder) and its partner is a feature of what blocks it, which
  // neither confirms nor contradicts the pose.
  // `cam`: the rig seen from the camera the correspondences' left_px are in (default the left).
  std::vector<int> CollectInliers(const std::vector<Correspondence>& cs, const Eigen::Matrix3d& R,
                                  const Eigen::Vector3d& t, int* disagreeing = nullptr,
                                  const StereoPinhole* cam = nullptr) const {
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
  // Fills the pose, its uncertainty (from the refinement's `information`), the inliers and the
  // grasps of `det` from the final pose R, t and inliers `use` of `corr`; found when `accept` and
  // the rotation uncertainty is at most `max_rotation_std_deg`. With `right_camera` the pose and
  // the correspondences are those of the right-camera fallback (RightCamera()).
  void Conclude(size_t m, const std::vector<Correspondence>& corr, const std::vector<int>& use,
                const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                const Eigen::Matrix<double, 6, 6>& information, bool accept,
                double max_rotation_std_deg, Detection* det, bool right_camera = false) const;
  // The rig seen from the rectified right camera: the left camera at -baseline along x.
  StereoPinhole RightCamera() const {
    StereoPinhole cam = pinhole;
    cam.b = -pinhole.b;
    return cam;
  }
  std::vector<Correspondence> GuidedMatches(size_t m, const StereoFeatures& features,
                                            const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                                            const std::vector<Correspondence>& matched) const;
  // After a frame at time t: the state the next window is predicted from.
  void UpdateWindow(size_t m, const Detection& detection, double t);
  // The window and depth range of model m for a frame at time t.
  void PredictWindow(size_t m, double t);
  // The cache key of a search: feature type, window, depth range.
  static std::string SearchKey(const std::string& feature_key, const cv::Rect& window,
                               const StereoMatchOptions& stereo) {
    std::ostringstream key;
    key << feature_key << "|" << window.x << "," << window.y << "," << window.width << ","
        << window.height << "|" << stereo.min_depth_m << "," << stereo.max_depth_m;
    return key.str();
  }
  // Whether every corner of model m's bounding box lies between depths z0 and z1 under the pose.
  bool ObjectWithinDepths(size_t m, const Eigen::Matrix4d& left_rect_from_object, double z0,
                          double z1) const {
    for (const auto& corner : states[m].corners_in_object) {
      const double z = (left_rect_from_object.block<3, 3>(0, 0) * corner +
                        left_rect_from_object.block<3, 1>(0, 3))
                           .z();
      if (z < z0 || z > z1) return false;
    }
    return true;
  }
};

Detector::Detector(std::vector<Model> models, const StereoCalibration& calibration,
                   const DetectorOptions& options, const StereoMatchOptions& stereo_options,
                   const ArmOptions& arm_options)
    : impl_(std::make_unique<Impl>()) {
  std::string error;
  if (!options.Check(&error)) throw Error("detector options: " + error);
  if (!stereo_options.Check(&error)) throw Error("detector options: " + error);
  if (!arm_options.Check(&error)) throw Error("detector options: " + error);
  if (models.empty()) throw Error("detector: no model given");
  calibration.Validate();
  Impl& d = *impl_;
  d.models = std::move(models);
  d.options = options;
  d.stereo_options = stereo_options;
  d.arm_options = arm_options;
  d.rectified = RectifiedStereo::Compute(calibration);
  d.left_from_left_rect = ToEigen(d.rectified.LeftFromLeftRect());
  d.arm_from_camera = arm_options.ArmFromCamera();
  d.pinhole = {d.rectified.f, d.rectified.cx, d.rectified.cy, d.rectified.baseline_m};
  d.full = cv::Rect(0, 0, d.rectified.width, d.rectified.height);

  std::map<std::string, std::shared_ptr<FeatureExtractor>> extractors;
  for (const Model& model : d.models) {
    const std::string who = "model '" + model.name + "'";
    if (model.num_points() < 4) throw Error(who + " has fewer than 4 points");
    if (model.descriptors.empty() ||
        model.descriptors.rows != static_cast<int>(model.descriptor_point.size())) {
      throw Error(who + " has no descriptors or descriptor_point does not match them");
    }
    Impl::ModelState s;
    FeatureOptions fo = FeatureOptions::FromConfig(model.features);
    if (options.max_features > 0) fo.max_features = options.max_features;
    s.feature_key = FeatureKey(fo);
    auto& extractor = extractors[s.feature_key];
    if (!extractor) extractor = std::make_shared<FeatureExtractor>(fo);
    s.extractor = extractor;
    s.window_extractor = extractor;
    s.window_feature_key = s.feature_key;
    if (options.window_max_features > 0 && options.window_max_features < fo.max_features) {
      FeatureOptions window_fo = fo;
      window_fo.max_features = options.window_max_features;
      s.window_feature_key = FeatureKey(window_fo);
      auto& window_extractor = extractors[s.window_feature_key];
      if (!window_extractor) window_extractor = std::make_shared<FeatureExtractor>(window_fo);
      s.window_extractor = window_extractor;
    }
    const bool binary = extractor->binary();
    if (binary != (model.descriptors.type() == CV_8U)) {
      throw Error(who + ": descriptors of type " + std::to_string(model.descriptors.type()) +
                  " do not fit its feature type " + fo.type);
    }
    const bool flann = options.matcher == "flann";
    // A FLANN index cannot be cloned, so each matcher is made (and trained) on its own.
    auto make_matcher = [&]() -> cv::Ptr<cv::DescriptorMatcher> {
      if (!flann) return cv::makePtr<cv::BFMatcher>(extractor->norm_type());
      if (binary) {
        return cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::LshIndexParams>(12, 20, 2),
                                                  cv::makePtr<cv::flann::SearchParams>(32));
      }
      return cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::KDTreeIndexParams>(4),
                                                cv::makePtr<cv::flann::SearchParams>(64));
    };
    s.binary = binary;
    if (binary && !flann && model.descriptors.cols % 8 == 0) {
      s.hamming_model = model.descriptors.clone();
      s.hamming_words = model.descriptors.cols / 8;
    }
    if (fo.detector() == "orb") s.base_size = 31;
    s.point_descriptors.resize(model.num_points());
    for (int i = 0; i < model.descriptors.rows; ++i) {
      const uint32_t point = model.descriptor_point[i];
      if (point >= model.num_points()) {
        throw Error(who + ": descriptor " + std::to_string(i) + " names point " +
                    std::to_string(point) + " of " + std::to_string(model.num_points()));
      }
      s.point_descriptors[point].push_back(i);
    }
    // Float descriptors are matched unit-normalised, in the units of the L2 bounds; the model's
    // own descriptors stay as they are.
    s.guided_descriptors = binary ? model.descriptors : UnitRows(model.descriptors);
    s.matcher = make_matcher();
    s.right_matcher = make_matcher();
    for (auto* matcher : {&s.matcher, &s.right_matcher}) {
      (*matcher)->add(std::vector<cv::Mat>{s.guided_descriptors});
      (*matcher)->train();
    }
    // Several descriptors per point: look further for the best of another point.
    s.knn = model.descriptors.rows > static_cast<int>(model.num_points()) ? 4 : 2;

    Eigen::Vector3d lo = model.bbox_min_in_object, hi = model.bbox_max_in_object;
    if (!((hi - lo).array() > 0).all()) {
      lo = hi = model.points_in_object[0].cast<double>();
      for (const auto& p : model.points_in_object) {
        lo = lo.cwiseMin(p.cast<double>());
        hi = hi.cwiseMax(p.cast<double>());
      }
    }
    for (int i = 0; i < 8; ++i) {
      s.corners_in_object.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                                       i & 4 ? hi.z() : lo.z());
    }
    s.window = d.full;
    d.states.push_back(std::move(s));
  }
}

Detector::~Detector() = default;

const RectifiedStereo& Detector::rectified() const { return impl_->rectified; }
const std::vector<Model>& Detector::models() const { return impl_->models; }
const DetectorOptions& Detector::options() const { return impl_->options; }

void Detector::Reset() {
  for (auto& s : impl_->states) {
    s.window = impl_->full;
    s.window_min_depth_m = s.window_max_depth_m = 0;
    s.tracked = false;
    s.has_last = false;
    s.velocity_px.setZero();
  }
}

bool Detector::NextSearchIsWholeFrame() const {
  if (!impl_->options.moving_window) return true;
  for (const auto& s : impl_->states) {
    if (s.tracked) return false;
  }
  return true;
}

PrecomputedFeatures Detector::ExtractWholeFrame(const cv::Mat& left_rect,
                                                const cv::Mat& right_rect) const {
  // Reads only what the constructor set (extractors, rectification, options).
  const Impl& d = *impl_;
  PrecomputedFeatures out;
  for (const auto& s : d.states) {
    const std::string key = Impl::SearchKey(s.feature_key, d.full, d.stereo_options);
    bool have = false;
    for (const auto& e : out.entries) have = have || e.key == key;
    if (have) continue;
    PrecomputedFeatures::Entry e;
    e.key = key;
    e.features = ComputeStereoFeatures(left_rect, right_rect, d.rectified, *s.extractor,
                                       d.stereo_options, cv::Rect(), &e.timings,
                                       /*defer_subpixel=*/true);
    out.entries.push_back(std::move(e));
  }
  return out;
}

FrameDetections Detector::Process(const StereoFrame& frame) {
  return Process(frame.name, frame.left, frame.right);
}

FrameDetections Detector::Process(const std::string& name, const cv::Mat& left,
                                  const cv::Mat& right) {
  return Process(name, left, right, impl_->has_time ? impl_->last_time + 1 : 0);
}

FrameDetections Detector::Process(const std::string& name, const cv::Mat& left,
                                  const cv::Mat& right, double timestamp_s) {
  Stopwatch clock;
  cv::Mat left_rect, right_rect;
  Rectify(name, left, right, &left_rect, &right_rect);
  const double rectify_ms = clock.ElapsedMs();
  FrameDetections out = ProcessRectified(name, left_rect, right_rect, timestamp_s);
  out.rectify_ms = rectify_ms;
  out.total_ms = clock.ElapsedMs();
  return out;
}

void Detector::Rectify(const std::string& name, const cv::Mat& left, const cv::Mat& right,
                       cv::Mat* left_rect, cv::Mat* right_rect) const {
  const RectifiedStereo& r = impl_->rectified;
  for (const cv::Mat* image : {&left, &right}) {
    if (image->empty() || image->cols != r.width || image->rows != r.height) {
      std::ostringstream m;
      m << "frame " << name << ": " << (image == &left ? "left" : "right") << " image is "
        << image->cols << "x" << image->rows << ", the calibration expects " << r.width << "x"
        << r.height;
      throw Error(m.str());
    }
  }
  cv::Mat gray[2];
  const cv::Mat* in[2] = {&left, &right};
  for (int i = 0; i < 2; ++i) {
    if (in[i]->channels() == 3) {
      cv::cvtColor(*in[i], gray[i], cv::COLOR_BGR2GRAY);
    } else if (in[i]->channels() == 4) {
      cv::cvtColor(*in[i], gray[i], cv::COLOR_BGRA2GRAY);
    } else {
      gray[i] = *in[i];
    }
  }
  r.Rectify(gray[0], gray[1], left_rect, right_rect);
}

FrameDetections Detector::ProcessRectified(const std::string& name, const cv::Mat& left_rect,
                                           const cv::Mat& right_rect) {
  return ProcessRectified(name, left_rect, right_rect, impl_->has_time ? impl_->last_time + 1 : 0);
}

FrameDetections Detector::ProcessRectified(const std::string& name, const cv::Mat& left_rect,
                                           const cv::Mat& right_rect, double timestamp_s,
                                           PrecomputedFeatures* precomputed) {
  Impl& d = *impl_;
  Stopwatch clock;
  if (!std::isfinite(timestamp_s)) {
    throw Error("frame " + name + ": timestamp " + std::to_string(timestamp_s) +
                " is not a finite number of seconds");
  }
  if (left_rect.type() != CV_8UC1 || right_rect.type() != CV_8UC1 ||
      left_rect.size() != right_rect.size() || left_rect.cols != d.rectified.width ||
      left_rect.rows != d.rectified.height) {
    throw Error("frame " + name + ": rectified images must be grey (CV_8UC1) and of the " +
                "rectified size " + std::to_string(d.rectified.width) + "x" +
                std::to_string(d.rectified.height));
  }
  // A time that does not increase: nothing can be predicted from the last frames.
  if (d.has_time && !(timestamp_s > d.last_time)) Reset();
  d.has_time = true;
  d.last_time = timestamp_s;
  FrameDetections out;
  out.frame = name;
  out.timestamp_s = timestamp_s;
  // Stereo features shared by models of the same feature type and window (and those computed
  // ahead); `reported`: a model's timings already count them.
  struct Cached {
    StereoFeatures features;
    StereoTimings timings;
    bool reported = false;
  };
  std::map<std::string, Cached> cache;
  if (precomputed) {
    for (auto& e : precomputed->entries) {
      cache[e.key] = Cached{std::move(e.features), e.timings, false};
    }
    precomputed->entries.clear();
  }
  for (size_t m = 0; m < d.models.size(); ++m) {
    Impl::ModelState& s = d.states[m];
    Stopwatch model_clock;
    d.PredictWindow(m, timestamp_s);
    // `last`: no full-frame retry follows, so the left-only fallback may run.
    auto run = [&](const cv::Rect& window, bool last) {
      const bool whole = window == d.full;
      StereoMatchOptions stereo = d.stereo_options;
      bool band = false;  // Stereo pairs searched in the last pose's depth range only.
      if (!whole && s.window_max_depth_m > 0) {
        stereo.min_depth_m = std::max(stereo.min_depth_m, s.window_min_depth_m);
        stereo.max_depth_m = std::min(stereo.max_depth_m, s.window_max_depth_m);
        band = true;
        if (stereo.max_depth_m <= stereo.min_depth_m) stereo = d.stereo_options, band = false;
      }
      const std::string key =
          Impl::SearchKey(whole ? s.feature_key : s.window_feature_key, window, stereo);
      auto it = cache.find(key);
      if (it == cache.end()) {
        Cached c;
        c.features = ComputeStereoFeatures(
            left_rect, right_rect, d.rectified, whole ? *s.extractor : *s.window_extractor, stereo,
            whole ? cv::Rect() : window, &c.timings, /*defer_subpixel=*/true);
        it = cache.emplace(key, std::move(c)).first;
      }
      const bool computed = !it->second.reported;
      it->second.reported = true;
      std::map<uint32_t, std::pair<float, int>> pair_matches;
      Detection det = d.DetectModel(m, it->second.features, left_rect, right_rect, &pair_matches);
      const bool use_left = d.options.left_only, use_right = d.options.right_only;
      // Also after a weak stereo detection (fewer inliers than the fallback needs): a view the
      // right camera barely sees can give a few stereo inliers and many more in one image.
      const bool weak = det.found && det.inliers < d.options.left_only_min_inliers;
      if ((!det.found || weak) && last && (use_left || use_right)) {
        // The left and the right camera's fallbacks, at once when both run.
        Detection one[2];
        auto run_one = [&](int k) {
          one[k] = d.DetectModelOneCamera(m, it->second.features, pair_matches, k == 1);
        };
        if (use_left && use_right) {
          cv::parallel_for_(
              cv::Range(0, 2),
              [&](const cv::Range& r) {
                for (int k = r.start; k < r.end; ++k) run_one(k);
              },
              2);
        } else {
          if (use_left) run_one(0);
          if (use_right && !one[0].found) run_one(1);
        }
        Detection* found = one[0].found ? &one[0] : one[1].found ? &one[1] : nullptr;
        if (found && det.found && found->inliers <= det.inliers) found = nullptr;
        // Wall time: the longer of the two when they ran at once, their sum otherwise.
        const bool together = use_left && use_right;
        const double matching_ms = together
                                       ? std::max(one[0].time.matching_ms, one[1].time.matching_ms)
                                       : one[0].time.matching_ms + one[1].time.matching_ms;
        const double pnp_ms = together ? std::max(one[0].time.pnp_ms, one[1].time.pnp_ms)
                                       : one[0].time.pnp_ms + one[1].time.pnp_ms;
        if (found) {
          found->candidates = det.candidates;
          found->stereo_features = det.stereo_features;
          found->candidate_px = std::move(det.candidate_px);
          found->candidate_size = std::move(det.candidate_size);
          found->stereo_px = std::move(det.stereo_px);
          found->time = det.time;
          det = std::move(*found);
        }
        det.time.matching_ms += matching_ms;
        det.time.pnp_ms += pnp_ms;
      }
      // A pose whose object reaches out of the searched depth range contradicts the search: its
      // stereo pairs were cut to that range (the object moved farther in depth than the range
      // allows), so the pose rests on pairs at the wrong depth. Searched again in full instead.
      if (det.found && band &&
          !d.ObjectWithinDepths(m, det.left_rect_from_object, stereo.min_depth_m,
                                stereo.max_depth_m)) {
        det.found = false;
        det.grasps.clear();
        det.inlier_px.clear();
      }
      det.window = window;
      if (computed) {
        det.time.features_ms = it->second.timings.features_ms;
        det.time.stereo_ms = it->second.timings.matching_ms;
      }
      return det;
    };
    const cv::Rect window = d.options.moving_window ? s.window : d.full;
    const bool retry = window != d.full && d.options.retry_full_frame;
    Detection det = run(window, !retry);
    if (!det.found && retry) {
      const DetectionTimings windowed = det.time;
      det = run(d.full, true);
      det.time.features_ms += windowed.features_ms;
      det.time.stereo_ms += windowed.stereo_ms;
      det.time.matching_ms += windowed.matching_ms;
      det.time.pnp_ms += windowed.pnp_ms;
    }
    det.time.total_ms = model_clock.ElapsedMs();
    d.UpdateWindow(m, det, timestamp_s);
    out.detections.push_back(std::move(det));
  }
  out.total_ms = clock.ElapsedMs();
  return out;
}

std::map<uint32_t, std::pair<float, int>> Detector::Impl::MatchToModel(size_t m,
                                                                       const cv::Mat& descriptors,
                                                                       bool right_matcher) const {
  const Model& model = models[m];
  const ModelState& s = states[m];
  std::map<uint32_t, std::pair<float, int>> best_for_point;  // point -> (distance, query)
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

Detection Detector::Impl::DetectModel(
    size_t m, StereoFeatures& f, const cv::Mat& left_rect, const cv::Mat& right_rect,
    std::map<uint32_t, std::pair<float, int>>* pair_matches) const {
  const Model& model = models[m];
  const ModelState& s = states[m];
  Detection det;
  det.model = model.name;
  det.candidates = static_cast<int>(f.left_keypoints.size());
  det.stereo_features = static_cast<int>(f.size_pairs());
  det.candidate_px.reserve(f.left_keypoints.size());
  for (const auto& kp : f.left_keypoints) {
    det.candidate_px.push_back(kp.pt);
    det.candidate_size.push_back(kp.size);
  }
  det.stereo_px = f.left_px;

  // Scene-to-model matching, one scene feature per model point (the closest).
  Stopwatch clock;
  std::vector<Correspondence> corr;
  if (f.size_pairs() > 0) {
    std::map<uint32_t, std::pair<float, int>> best_for_point = MatchToModel(m, f.descriptors);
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
  }
  // Sub-pixel refinement of the scene features in `cs` (when pending), and their pixels and
  // stereo points taken again.
  auto refine_pixels = [&](std::vector<Correspondence>* cs) {
    if (f.refined.empty()) return;
    std::vector<int> scene;
    for (const Correspondence& c : *cs) scene.push_back(c.scene);
    RefineStereoPairs(left_rect, right_rect, rectified, stereo_options, scene, &f,
                      options.subpixel_disparity);
    for (Correspondence& c : *cs) TakePair(f, c.scene, s.base_size, AlignedDisparityWeight(), &c);
  };
  refine_pixels(&corr);
  det.matches = static_cast<int>(corr.size());
  det.time.matching_ms = clock.ElapsedMs();
  clock.Restart();
  // A hypothesis needs `min_hypothesis_inliers` (at most min_inliers) before guided matching may
  // add correspondences; the detection needs `min_inliers` after it.
  const int hypothesis_inliers = options.guided_radius_px > 0
                                     ? std::min(options.min_hypothesis_inliers, options.min_inliers)
                                     : options.min_inliers;
  if (det.matches < hypothesis_inliers) {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  }

  auto agrees = [&](const Correspondence& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    return Agrees(c, R * c.point_in_object + t);
  };
  const double thr = options.pnp_reprojection_px;

  // Hypothesis: 3D-3D RANSAC on the stereo points and/or PnP RANSAC.
  const bool stereo_hypotheses = options.hypotheses != "pnp";
  const bool pnp_hypotheses = options.hypotheses != "stereo";
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::vector<int> candidates(corr.size());
  std::iota(candidates.begin(), candidates.end(), 0);
  std::vector<int> use;
  if (stereo_hypotheses) {
    std::vector<double> tolerance(corr.size());
    for (size_t i = 0; i < corr.size(); ++i) {
      tolerance[i] = AgreementTolerance(corr[i].point_in_cam.z());
    }
    candidates = StereoRansac(corr, tolerance, pinhole, thr, options.stereo_ransac_iterations,
                              options.pnp_confidence, &R, &t);
    det.ransac_inliers = static_cast<int>(candidates.size());
    use = candidates;
    if (det.ransac_inliers < hypothesis_inliers) {
      det.time.pnp_ms = clock.ElapsedMs();
      return det;
    }
  }
  if (pnp_hypotheses) {
    Eigen::Matrix3d Rp;
    Eigen::Vector3d tp;
    std::vector<int> pnp_inliers;
    const bool ok =
        PnpRansac(corr, candidates, rectified.K(), options.pnp_iterations, thr,
                  options.pnp_confidence, PnpFlags(options.pnp_method), &Rp, &tp, &pnp_inliers);
    if (!stereo_hypotheses) det.ransac_inliers = static_cast<int>(pnp_inliers.size());
    if (ok && static_cast<int>(pnp_inliers.size()) >= hypothesis_inliers) {
      std::vector<int> agreeing;
      for (int i : pnp_inliers) {
        if (agrees(corr[i], Rp, tp)) agreeing.push_back(i);
      }
      // Planar-looking inlier sets can make the PnP solve flip; the stereo points fix the pose
      // without that ambiguity.
      Eigen::Matrix3d R3;
      Eigen::Vector3d t3;
      if (agreeing.size() < pnp_inliers.size() && RigidFromPairs(corr, pnp_inliers, &R3, &t3)) {
        std::vector<int> agreeing3;
        for (int i : pnp_inliers) {
          if (agrees(corr[i], R3, t3)) agreeing3.push_back(i);
        }
        if (agreeing3.size() > agreeing.size()) {
          agreeing.swap(agreeing3);
          Rp = R3;
          tp = t3;
        }
      }
      const bool enough_agree = agreeing.size() >= options.min_agreement_ratio * pnp_inliers.size();
      // Keep the PnP pose unless the stereo hypothesis explains more correspondences.
      if (enough_agree && agreeing.size() >= use.size()) {
        R = Rp;
        t = tp;
        use.swap(agreeing);
      }
    }
  }
  if (static_cast<int>(use.size()) < hypothesis_inliers) {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  }
  // Refine, collect the inliers again from every match, refine once more.
  for (int round = 0; round < 2; ++round) {
    if (options.refine) RefinePose(corr, use, pinhole, &R, &t);
    use = CollectInliers(corr, R, t);
    if (static_cast<int>(use.size()) < hypothesis_inliers) break;
  }
  const bool verified = static_cast<int>(use.size()) >= hypothesis_inliers;
  // Guided matching: more correspondences near the projected model points, then refine again.
  if (verified && options.guided_radius_px > 0) {
    std::vector<Correspondence> guided = GuidedMatches(m, f, R, t, corr);
    refine_pixels(&guided);
    if (guided.size() > use.size()) {
      std::vector<int> again = CollectInliers(guided, R, t);
      if (again.size() >= use.size()) {
        corr.swap(guided);
        use.swap(again);
        for (int round = 0; round < 2; ++round) {
          if (options.refine) RefinePose(corr, use, pinhole, &R, &t);
          std::vector<int> next = CollectInliers(corr, R, t);
          if (next.size() < use.size() * 0.9) break;
          use.swap(next);
        }
      }
    }
  }
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  if (options.refine && verified) RefinePose(corr, use, pinhole, &R, &t, &information);
  Conclude(m, corr, use, R, t, information,
           verified && static_cast<int>(use.size()) >= options.min_inliers,
           options.max_rotation_std_deg, &det);
  det.time.pnp_ms = clock.ElapsedMs();
  return det;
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
      J.rightCols<3>() = -Skew(t);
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
      Pose(R, right_camera ? Eigen::Vector3d(t - Eigen::Vector3d(cam.b, 0, 0)) : t);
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

Detection Detector::Impl::DetectModelOneCamera(
    size_t m, const StereoFeatures& f,
    const std::map<uint32_t, std::pair<float, int>>& pair_matches, bool right_camera) const {
  const Model& model = models[m];
  const ModelState& s = states[m];
  Detection det;
  det.model = model.name;
  det.left_only = !right_camera;
  det.right_only = right_camera;
  // This camera's keypoints, and the rig seen from it.
  const std::vector<cv::KeyPoint>& keypoints = right_camera ? f.right_keypoints : f.left_keypoints;
  const cv::Mat& descriptors =
      right_camera ? f.right_keypoint_descriptors : f.left_keypoint_descriptors;
  const std::vector<int>& index = right_camera ? f.right_index : f.left_index;
  const StereoPinhole cam = right_camera ? RightCamera() : pinhole;
  Stopwatch clock;
  const int min_inliers = std::max(options.min_inliers, options.left_only_min_inliers);
  const int n = static_cast<int>(keypoints.size());
  if (descriptors.rows != n) return det;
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
  std::map<uint32_t, std::pair<float, int>> best;  // point -> (distance, keypoint)
  for (const auto& [point, match] : pair_matches) {
    best[point] = {match.first, index[static_cast<size_t>(match.second)]};
  }
  for (const auto& [point, match] : MatchToModel(m, unpaired_descriptors, right_camera)) {
    const int k = unpaired[static_cast<size_t>(match.second)];
    auto [it, inserted] = best.emplace(point, std::make_pair(match.first, k));
    if (!inserted && match.first < it->second.first) it->second = {match.first, k};
  }
  std::vector<Correspondence> corr;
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
    corr.push_back(c);
  }
  for (Correspondence& c : corr) {
    if (!c.stereo) continue;
    TakePair(f, c.scene, s.base_size, AlignedDisparityWeight(), &c);
    if (right_camera) {  // This camera's pixel first, its stereo point in its frame.
      std::swap(c.left_px, c.right_px);
      c.point_in_cam.x() -= pinhole.b;
    }
  }
  det.matches = static_cast<int>(corr.size());
  det.time.matching_ms = clock.ElapsedMs();
  clock.Restart();
  auto done = [&]() {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  };
  if (det.matches < min_inliers) return done();

  int disagreeing = 0;  // The stereo pairs that contradict the pose (CollectInliers).
  auto collect = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    return CollectInliers(corr, R, t, &disagreeing, &cam);
  };
  // Sum of squared reprojection errors of the inliers `use` (left image, and right for stereo
  // pairs) and their number.
  auto squared_error = [&](const std::vector<int>& use, const Eigen::Matrix3d& R,
                           const Eigen::Vector3d& t, int* count) {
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
  std::vector<int> use = collect(R, t);
  for (int round = 0; round < 3 && static_cast<int>(use.size()) >= min_inliers; ++round) {
    RefinePose(corr, use, cam, &R, &t);
    use = collect(R, t);
  }
  const int stereo_checked =
      disagreeing + static_cast<int>(std::count_if(use.begin(), use.end(),
                                                   [&](int i) { return corr[i].stereo; }));
  bool accept = static_cast<int>(use.size()) >= min_inliers;
  // The stereo pairs that reproject in the left image must mostly agree in 3D too.
  accept = accept && (stereo_checked < 3 ||
                      disagreeing <= (1 - options.min_agreement_ratio) * stereo_checked);
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  if (accept) RefinePose(corr, use, cam, &R, &t, &information);
  // No single correspondence may decide the pose: refined without any one inlier, the pose must
  // stay within left_only_max_influence_deg.
  for (size_t k = 0; accept && k < use.size(); ++k) {
    std::vector<int> rest = use;
    rest.erase(rest.begin() + static_cast<std::ptrdiff_t>(k));
    Eigen::Matrix3d R2 = R;
    Eigen::Vector3d t2 = t;
    RefinePose(corr, rest, cam, &R2, &t2);
    const double angle = Eigen::AngleAxisd(R2 * R.transpose()).angle() * 180 / M_PI;
    if (angle > options.left_only_max_influence_deg) accept = false;
  }
  // The planar ambiguity: IPPE's two poses of the inliers as a plane, each refined on the same
  // inliers; a different pose that explains them nearly as well makes this one a guess.
  if (accept) {
    std::vector<cv::Point3f> op;
    std::vector<cv::Point2f> ip;
    ToCvPoints(corr, use, &op, &ip);
    std::vector<cv::Mat> rvecs, tvecs;
    try {
      cv::solvePnPGeneric(op, ip, cv::Mat(rectified.K()), cv::noArray(), rvecs, tvecs, false,
                          cv::SOLVEPNP_IPPE);
    } catch (const cv::Exception&) {
      rvecs.clear();
    }
    int count = 0;
    const double own = squared_error(use, R, t, &count);
    for (size_t k = 0; k < rvecs.size(); ++k) {
      Eigen::Matrix3d R2;
      Eigen::Vector3d t2;
      PoseFromCv(rvecs[k], tvecs[k], &R2, &t2);
      RefinePose(corr, use, cam, &R2, &t2);
      const double angle = Eigen::AngleAxisd(R2 * R.transpose()).angle() * 180 / M_PI;
      if (angle < 5) continue;  // The same pose.
      const double other = squared_error(use, R2, t2, &count);
      // The other pose's extra squared error in units of this pose's mean squared residual.
      const double gain = count > 0 && own > 0 ? (other - own) / (own / count) : 0;
      if (gain < options.left_only_min_ambiguity_gain) accept = false;
    }
  }
  Conclude(m, corr, use, R, t, information, accept,
           std::min(options.max_rotation_std_deg, options.left_only_max_rotation_std_deg), &det,
           right_camera);
  return done();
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

void Detector::Impl::UpdateWindow(size_t m, const Detection& det, double time) {
  ModelState& s = states[m];
  if (!det.found) {
    s.tracked = false;
    s.has_last = false;
    s.velocity_px.setZero();
    return;
  }
  const Eigen::Matrix3d R = det.left_rect_from_object.block<3, 3>(0, 0);
  const Eigen::Vector3d t = det.left_rect_from_object.block<3, 1>(0, 3);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300, z0 = 1e300, z1 = 0;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& corner : s.corners_in_object) {
    const Eigen::Vector3d p = R * corner + t;
    if (p.z() < 0.02) {
      s.tracked = false;
      s.has_last = false;
      return;
    }
    z0 = std::min(z0, p.z());
    z1 = std::max(z1, p.z());
    const Eigen::Vector2d u = pinhole.Left(p);
    x0 = std::min(x0, u.x());
    y0 = std::min(y0, u.y());
    x1 = std::max(x1, u.x());
    y1 = std::max(y1, u.y());
    centre += u / 8.0;
  }
  const double dt = time - s.last_time;
  s.velocity_px = s.has_last && dt > 0 ? Eigen::Vector2d((centre - s.last_centre_px) / dt)
                                       : Eigen::Vector2d::Zero();
  s.last_centre_px = centre;
  s.last_time = time;
  s.has_last = true;
  s.tracked = true;
  s.box_x0 = x0, s.box_y0 = y0, s.box_x1 = x1, s.box_y1 = y1, s.box_z0 = z0, s.box_z1 = z1;
}

void Detector::Impl::PredictWindow(size_t m, double time) {
  ModelState& s = states[m];
  s.window_min_depth_m = s.window_max_depth_m = 0;
  s.window = full;
  if (!s.tracked) return;
  // The image motion since the last detection (constant velocity): over one frame of an evenly
  // spaced stream the motion between the last two detections, further over a gap.
  const Eigen::Vector2d motion_px = s.velocity_px * (time - s.last_time);
  double x0 = s.box_x0, y0 = s.box_y0, x1 = s.box_x1, y1 = s.box_y1;
  if (options.predict_motion) {
    x0 += motion_px.x();
    x1 += motion_px.x();
    y0 += motion_px.y();
    y1 += motion_px.y();
  }
  const double margin = options.window_margin_px +
                        options.window_margin_ratio * std::max(x1 - x0, y1 - y0) +
                        options.window_motion_gain * motion_px.norm();
  x0 -= margin;
  y0 -= margin;
  x1 += margin;
  y1 += margin;
  const double min_side = options.window_min_px;
  if (x1 - x0 < min_side) {
    const double c = 0.5 * (x0 + x1);
    x0 = c - 0.5 * min_side;
    x1 = c + 0.5 * min_side;
  }
  if (y1 - y0 < min_side) {
    const double c = 0.5 * (y0 + y1);
    y0 = c - 0.5 * min_side;
    y1 = c + 0.5 * min_side;
  }
  const cv::Rect window(cv::Point(static_cast<int>(std::floor(std::max(x0, -1e6))),
                                  static_cast<int>(std::floor(std::max(y0, -1e6)))),
                        cv::Point(static_cast<int>(std::ceil(std::min(x1, 1e6))),
                                  static_cast<int>(std::ceil(std::min(y1, 1e6)))));
  s.window = window & full;
  if (s.window.width < 8 || s.window.height < 8) s.window = full;
  if (options.window_depth_ratio > 0 && s.window != full) {
    s.window_min_depth_m = s.box_z0 / (1 + options.window_depth_ratio);
    s.window_max_depth_m = s.box_z1 * (1 + options.window_depth_ratio);
  }
}

nlohmann::json MatrixToJson(const Eigen::Matrix4d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  }
  return rows;
}

nlohmann::json DetectionToJson(const Detection& d, const std::string& frame) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  nlohmann::json j;
  j["frame"] = frame;
  j["model"] = d.model;
  j["found"] = d.found;
  j["inliers"] = d.inliers;
  j["stereo_inliers"] = d.stereo_inliers;
  j["left_only"] = d.left_only;
  j["right_only"] = d.right_only;
  j["matches"] = d.matches;
  j["stereo_features"] = d.stereo_features;
  j["T_camera_object"] = d.found ? MatrixToJson(d.camera_from_object) : nlohmann::json();
  j["reprojection_error_px"] = d.reprojection_error_px;
  if (d.found) {
    j["rotation_std_deg"] = d.rotation_std_deg;
    j["translation_std_m"] = d.translation_std_m;
  }
  j["window"] = {d.window.x, d.window.y, d.window.width, d.window.height};
  j["time_ms"] = {{"features", d.time.features_ms},
                  {"stereo", d.time.stereo_ms},
                  {"matching", d.time.matching_ms},
                  {"pnp", d.time.pnp_ms},
                  {"total", d.time.total_ms}};
  nlohmann::json grasps = nlohmann::json::array();
  for (const GraspDetection& g : d.grasps) {
    grasps.push_back({{"name", g.name},
                      {"T_camera_grasp", MatrixToJson(g.camera_from_grasp)},
                      {"T_arm_grasp", MatrixToJson(g.arm_from_grasp)},
                      {"joints_deg",
                       {g.arm.theta1_rad * kDeg, g.arm.theta2_rad * kDeg, g.arm.theta3_rad * kDeg}},
                      {"reachable", g.arm.reachable},
                      {"reason", g.arm.reason}});
  }
  j["grasps"] = grasps;
  return j;
}

}  // namespace aerograsp
