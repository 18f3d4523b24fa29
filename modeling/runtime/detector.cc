#include "modeling/runtime/detector.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include <Eigen/Cholesky>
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
};

// Gauss-Newton with Huber weights on the reprojection errors in both rectified images; the pose
// update is left-multiplied (cam_from_object <- exp(delta) * cam_from_object).
void RefinePose(const std::vector<Correspondence>& c, const std::vector<int>& use,
                const StereoPinhole& cam, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  constexpr double kHuberPx = 1.0;
  for (int iteration = 0; iteration < 10; ++iteration) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i : use) {
      const Eigen::Vector3d p = *R * c[i].point_in_object + *t;
      if (p.z() < 1e-6) continue;
      Eigen::Matrix<double, 3, 6> dp;
      dp.leftCols<3>().setIdentity();
      dp.rightCols<3>() = -Skew(p);
      for (int side = 0; side < 2; ++side) {
        const Eigen::Vector3d q = side == 0 ? p : Eigen::Vector3d(p.x() - cam.b, p.y(), p.z());
        const Eigen::Vector2d r =
            (side == 0 ? cam.Left(p) : cam.Right(p)) - (side == 0 ? c[i].left_px : c[i].right_px);
        Eigen::Matrix<double, 2, 3> duv;
        const double iz = 1.0 / q.z();
        duv << cam.f * iz, 0, -cam.f * q.x() * iz * iz, 0, cam.f * iz, -cam.f * q.y() * iz * iz;
        const Eigen::Matrix<double, 2, 6> J = duv * dp;
        const double n = r.norm();
        const double w = n <= kHuberPx ? 1.0 : kHuberPx / n;
        H += w * J.transpose() * J;
        g += w * J.transpose() * r;
      }
    }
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
  if (max_features < 0) return fail("detect.max_features must not be negative");
  if (!(pnp_reprojection_px > 0)) return fail("detect.pnp_reprojection_px must be positive");
  if (!(pnp_confidence > 0 && pnp_confidence < 1)) {
    return fail("detect.pnp_confidence must be in (0, 1)");
  }
  if (pnp_iterations < 1) return fail("detect.pnp_iterations must be at least 1");
  if (std::find(PnpMethodNames().begin(), PnpMethodNames().end(), pnp_method) ==
      PnpMethodNames().end()) {
    return fail("detect.pnp_method: unknown method '" + pnp_method + "'");
  }
  if (min_inliers < 4) return fail("detect.min_inliers must be at least 4");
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
  return true;
}

void DetectorOptions::Register(OptionRegistry* r) {
  r->Add("detect.match_ratio", &match_ratio, "Lowe ratio for scene-to-model matching")
      .Range(0.1, 1.0);
  r->AddChoice("detect.matcher", &matcher, {"auto", "brute", "flann"},
               "Descriptor matcher (auto: brute force for binary, FLANN for float)");
  r->Add("detect.max_features", &max_features, "Most keypoints per image (0 = the model's)").Min(0);
  r->Add("detect.pnp_reprojection_px", &pnp_reprojection_px,
         "PnP RANSAC: largest inlier reprojection error, px")
      .Range(0.1, 100);
  r->Add("detect.pnp_confidence", &pnp_confidence, "PnP RANSAC confidence").Range(0.5, 0.999999);
  r->Add("detect.pnp_iterations", &pnp_iterations, "PnP RANSAC: most iterations").Min(1);
  r->AddChoice("detect.pnp_method", &pnp_method, PnpMethodNames(),
               "PnP method (classic RANSAC with a solver, or an OpenCV USAC variant)");
  r->Add("detect.min_inliers", &min_inliers, "Fewest final inliers for a detection").Min(4);
  r->Add("detect.min_agreement_ratio", &min_agreement_ratio,
         "Fraction of RANSAC inliers that must agree with their stereo points in 3D")
      .Range(0, 1);
  r->Add("detect.agreement_m", &agreement_m, "3D-3D agreement tolerance: fixed part, m")
      .Range(1e-4, 1);
  r->Add("detect.agreement_disparity_px", &agreement_disparity_px,
         "3D-3D agreement tolerance: disparity uncertainty turned into depth, px")
      .Range(0, 20);
  r->Add("detect.refine", &refine, "Refine the pose on both rectified images");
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
  r->Add("detect.retry_full_frame", &retry_full_frame,
         "When the windowed search fails, search the whole frame at once");
}

struct Detector::Impl {
  struct ModelState {
    std::shared_ptr<FeatureExtractor> extractor;
    std::string feature_key;
    cv::Ptr<cv::DescriptorMatcher> matcher;
    int knn = 2;
    std::vector<Eigen::Vector3d> corners_in_object;
    // Moving window state.
    cv::Rect window;
    bool has_last = false;
    Eigen::Vector2d last_centre_px = Eigen::Vector2d::Zero();
    Eigen::Vector2d motion_px = Eigen::Vector2d::Zero();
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

  Detection DetectModel(size_t m, const StereoFeatures& features) const;
  void UpdateWindow(size_t m, const Detection& detection);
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
    const bool binary = extractor->binary();
    if (binary != (model.descriptors.type() == CV_8U)) {
      throw Error(who + ": descriptors of type " + std::to_string(model.descriptors.type()) +
                  " do not fit its feature type " + fo.type);
    }
    const bool flann = options.matcher == "flann" || (options.matcher == "auto" && !binary);
    if (flann) {
      if (binary) {
        s.matcher =
            cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::LshIndexParams>(12, 20, 2),
                                               cv::makePtr<cv::flann::SearchParams>(32));
      } else {
        s.matcher = cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::KDTreeIndexParams>(4),
                                                       cv::makePtr<cv::flann::SearchParams>(64));
      }
    } else {
      s.matcher = cv::makePtr<cv::BFMatcher>(extractor->norm_type());
    }
    s.matcher->add(std::vector<cv::Mat>{model.descriptors});
    s.matcher->train();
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
    s.has_last = false;
    s.motion_px.setZero();
  }
}

FrameDetections Detector::Process(const StereoFrame& frame) {
  return Process(frame.name, frame.left, frame.right);
}

FrameDetections Detector::Process(const std::string& name, const cv::Mat& left,
                                  const cv::Mat& right) {
  Stopwatch clock;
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
  cv::Mat left_rect, right_rect;
  r.Rectify(gray[0], gray[1], &left_rect, &right_rect);
  const double rectify_ms = clock.ElapsedMs();
  FrameDetections out = ProcessRectified(name, left_rect, right_rect);
  out.rectify_ms = rectify_ms;
  out.total_ms = clock.ElapsedMs();
  return out;
}

FrameDetections Detector::ProcessRectified(const std::string& name, const cv::Mat& left_rect,
                                           const cv::Mat& right_rect) {
  Impl& d = *impl_;
  Stopwatch clock;
  if (left_rect.type() != CV_8UC1 || right_rect.type() != CV_8UC1 ||
      left_rect.size() != right_rect.size() || left_rect.cols != d.rectified.width ||
      left_rect.rows != d.rectified.height) {
    throw Error("frame " + name + ": rectified images must be grey (CV_8UC1) and of the " +
                "rectified size " + std::to_string(d.rectified.width) + "x" +
                std::to_string(d.rectified.height));
  }
  FrameDetections out;
  out.frame = name;
  // Stereo features shared by models of the same feature type and window.
  struct Cached {
    StereoFeatures features;
    StereoTimings timings;
  };
  std::map<std::string, Cached> cache;
  for (size_t m = 0; m < d.models.size(); ++m) {
    Impl::ModelState& s = d.states[m];
    Stopwatch model_clock;
    auto run = [&](const cv::Rect& window) {
      std::ostringstream key;
      key << s.feature_key << "|" << window.x << "," << window.y << "," << window.width << ","
          << window.height;
      auto it = cache.find(key.str());
      bool computed = false;
      if (it == cache.end()) {
        Cached c;
        const cv::Rect roi = window == d.full ? cv::Rect() : window;
        c.features = ComputeStereoFeatures(left_rect, right_rect, d.rectified, *s.extractor,
                                           d.stereo_options, roi, &c.timings);
        it = cache.emplace(key.str(), std::move(c)).first;
        computed = true;
      }
      Detection det = d.DetectModel(m, it->second.features);
      det.window = window;
      if (computed) {
        det.time.features_ms = it->second.timings.features_ms;
        det.time.stereo_ms = it->second.timings.matching_ms;
      }
      return det;
    };
    const cv::Rect window = d.options.moving_window ? s.window : d.full;
    Detection det = run(window);
    if (!det.found && window != d.full && d.options.retry_full_frame) {
      const DetectionTimings windowed = det.time;
      det = run(d.full);
      det.time.features_ms += windowed.features_ms;
      det.time.stereo_ms += windowed.stereo_ms;
      det.time.matching_ms += windowed.matching_ms;
      det.time.pnp_ms += windowed.pnp_ms;
    }
    det.time.total_ms = model_clock.ElapsedMs();
    d.UpdateWindow(m, det);
    out.detections.push_back(std::move(det));
  }
  out.total_ms = clock.ElapsedMs();
  return out;
}

Detection Detector::Impl::DetectModel(size_t m, const StereoFeatures& f) const {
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
    std::vector<std::vector<cv::DMatch>> knn;
    s.matcher->knnMatch(f.descriptors, knn, s.knn);
    std::map<uint32_t, std::pair<float, int>> best_for_point;  // point -> (distance, scene index)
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
      if (!pass) continue;
      auto [pos, inserted] =
          best_for_point.emplace(point, std::make_pair(best.distance, best.queryIdx));
      if (!inserted && best.distance < pos->second.first)
        pos->second = {best.distance, best.queryIdx};
    }
    corr.reserve(best_for_point.size());
    for (const auto& [point, match] : best_for_point) {
      const int q = match.second;
      Correspondence c;
      c.point_in_object = model.points_in_object[point].cast<double>();
      c.point_in_cam = f.point_in_cam[q];
      c.left_px = {f.left_px[q].x, f.left_px[q].y};
      c.right_px = {f.right_px[q].x, f.right_px[q].y};
      corr.push_back(c);
    }
  }
  det.matches = static_cast<int>(corr.size());
  det.time.matching_ms = clock.ElapsedMs();
  clock.Restart();
  if (det.matches < std::max(options.min_inliers, 6)) {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  }

  std::vector<cv::Point3f> object_points;
  std::vector<cv::Point2f> image_points;
  for (const auto& c : corr) {
    object_points.emplace_back(c.point_in_object.x(), c.point_in_object.y(), c.point_in_object.z());
    image_points.emplace_back(c.left_px.x(), c.left_px.y());
  }
  cv::Mat rvec, tvec;
  std::vector<int> ransac_inliers;
  bool ok = false;
  try {
    ok = cv::solvePnPRansac(object_points, image_points, cv::Mat(rectified.K()), cv::noArray(),
                            rvec, tvec, false, options.pnp_iterations,
                            static_cast<float>(options.pnp_reprojection_px), options.pnp_confidence,
                            ransac_inliers, PnpFlags(options.pnp_method));
  } catch (const cv::Exception&) {
    ok = false;  // Degenerate sample sets (e.g. all points collinear) are "not found".
  }
  det.ransac_inliers = static_cast<int>(ransac_inliers.size());
  if (!ok || det.ransac_inliers < options.min_inliers) {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  }
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  cv::cv2eigen(Rcv, R);
  t << tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2);

  const double fb = rectified.f * rectified.baseline_m;
  auto agrees = [&](const Correspondence& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    const Eigen::Vector3d p = R * c.point_in_object + t;
    const double z = c.point_in_cam.z();
    const double tol = options.agreement_m + options.agreement_disparity_px * z * z / fb;
    return p.z() > 0 && (p - c.point_in_cam).norm() <= tol;
  };
  std::vector<int> use;
  for (int i : ransac_inliers) {
    if (agrees(corr[i], R, t)) use.push_back(i);
  }
  // Planar-looking inlier sets can make the final PnP solve flip; the stereo points fix the
  // pose without that ambiguity. Keep whichever pose more inliers agree with.
  Eigen::Matrix3d R3;
  Eigen::Vector3d t3;
  if (static_cast<int>(use.size()) < det.ransac_inliers &&
      RigidFromPairs(corr, ransac_inliers, &R3, &t3)) {
    std::vector<int> use3;
    for (int i : ransac_inliers) {
      if (agrees(corr[i], R3, t3)) use3.push_back(i);
    }
    if (use3.size() > use.size()) {
      use.swap(use3);
      R = R3;
      t = t3;
    }
  }
  if (static_cast<int>(use.size()) < options.min_inliers ||
      use.size() < options.min_agreement_ratio * ransac_inliers.size()) {
    det.time.pnp_ms = clock.ElapsedMs();
    return det;
  }
  // Refine, collect the inliers again from every match, refine once more.
  const double thr = options.pnp_reprojection_px;
  for (int round = 0; round < 2; ++round) {
    if (options.refine) RefinePose(corr, use, pinhole, &R, &t);
    std::vector<int> again;
    for (int i = 0; i < static_cast<int>(corr.size()); ++i) {
      const Eigen::Vector3d p = R * corr[i].point_in_object + t;
      if (p.z() <= 1e-6) continue;
      if ((pinhole.Left(p) - corr[i].left_px).norm() > thr) continue;
      if ((pinhole.Right(p) - corr[i].right_px).norm() > thr) continue;
      if (!agrees(corr[i], R, t)) continue;
      again.push_back(i);
    }
    use.swap(again);
    if (static_cast<int>(use.size()) < options.min_inliers) break;
  }
  if (options.refine && static_cast<int>(use.size()) >= options.min_inliers) {
    RefinePose(corr, use, pinhole, &R, &t);
  }
  det.inliers = static_cast<int>(use.size());
  double error_sum = 0;
  for (int i : use) {
    error_sum += (pinhole.Left(R * corr[i].point_in_object + t) - corr[i].left_px).norm();
    det.inlier_px.emplace_back(static_cast<float>(corr[i].left_px.x()),
                               static_cast<float>(corr[i].left_px.y()));
  }
  det.reprojection_error_px = use.empty() ? 0 : error_sum / use.size();
  det.found = det.inliers >= options.min_inliers;
  det.left_rect_from_object = Pose(R, t);
  det.camera_from_object = left_from_left_rect * det.left_rect_from_object;
  if (det.found) {
    for (const Grasp& g : model.grasps) {
      GraspDetection gd;
      gd.name = g.name;
      gd.camera_from_grasp = det.camera_from_object * g.ObjectFromGrasp();
      gd.arm_from_grasp = arm_from_camera * gd.camera_from_grasp;
      gd.arm = SolveArmIk(gd.arm_from_grasp.block<3, 1>(0, 3), arm_options);
      det.grasps.push_back(std::move(gd));
    }
  } else {
    det.inlier_px.clear();
  }
  det.time.pnp_ms = clock.ElapsedMs();
  return det;
}

void Detector::Impl::UpdateWindow(size_t m, const Detection& det) {
  ModelState& s = states[m];
  if (!det.found) {
    s.window = full;
    s.has_last = false;
    s.motion_px.setZero();
    return;
  }
  const Eigen::Matrix3d R = det.left_rect_from_object.block<3, 3>(0, 0);
  const Eigen::Vector3d t = det.left_rect_from_object.block<3, 1>(0, 3);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& corner : s.corners_in_object) {
    const Eigen::Vector3d p = R * corner + t;
    if (p.z() < 0.02) {
      s.window = full;
      s.has_last = false;
      return;
    }
    const Eigen::Vector2d u = pinhole.Left(p);
    x0 = std::min(x0, u.x());
    y0 = std::min(y0, u.y());
    x1 = std::max(x1, u.x());
    y1 = std::max(y1, u.y());
    centre += u / 8.0;
  }
  s.motion_px = s.has_last ? Eigen::Vector2d(centre - s.last_centre_px) : Eigen::Vector2d::Zero();
  s.last_centre_px = centre;
  s.has_last = true;
  if (options.predict_motion) {
    x0 += s.motion_px.x();
    x1 += s.motion_px.x();
    y0 += s.motion_px.y();
    y1 += s.motion_px.y();
  }
  const double margin = options.window_margin_px +
                        options.window_margin_ratio * std::max(x1 - x0, y1 - y0) +
                        options.window_motion_gain * s.motion_px.norm();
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
  j["matches"] = d.matches;
  j["stereo_features"] = d.stereo_features;
  j["T_camera_object"] = d.found ? MatrixToJson(d.camera_from_object) : nlohmann::json();
  j["reprojection_error_px"] = d.reprojection_error_px;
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
