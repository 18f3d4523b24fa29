#include "modeling/runtime/detector.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <numeric>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/options.h"
#include "modeling/runtime/annotate.h"
#include "modeling/runtime/test_model_fixture.h"
#include "modeling/synth/synth.h"

namespace aerograsp {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

struct FrameOutcome {
  SynthFrameTruth truth;
  Detection detection;
  double distance_m = 0;      // Camera to object centre.
  double centre_error_m = 0;  // Valid when found.
  double rotation_error_deg = 0;
};

// Model built once per feature type for the whole test binary: three orbits of 8 frames, every
// descriptor kept (a ground-truth model; see test_model_fixture.h).
const Model& TruthModel(const std::string& type, SynthObjectKind object = SynthObjectKind::kBox) {
  static std::map<std::string, Model> models;
  const std::string key = type + "/" + ChoiceName(object);
  auto it = models.find(key);
  if (it == models.end()) {
    TruthModelOptions o;
    o.feature_type = type;
    o.object = object;
    o.width = 960;
    o.height = 540;
    o.frames = 8;
    o.max_descriptors_per_point = 0;
    it = models.emplace(key, BuildTruthModel(o)).first;
  }
  return it->second;
}

// A rendered capture, rendered once per test binary (rendering dominates the test's time).
struct RenderedCapture {
  std::unique_ptr<SynthRenderer> renderer;
  std::vector<SynthStereoImages> images;
};

const RenderedCapture& Rendered(const SynthOptions& so) {
  static std::map<std::string, RenderedCapture> captures;
  OptionRegistry registry;
  SynthOptions copy = so;
  copy.Register(&registry);
  const std::string key = ChoiceName(so.kind) + "/" + ChoiceName(so.object) + "/" +
                          std::to_string(so.frames) + "/" + std::to_string(so.width) + "x" +
                          std::to_string(so.height) + "/" + std::to_string(so.seed) + "/" +
                          registry.ToJson().dump();
  auto it = captures.find(key);
  if (it == captures.end()) {
    RenderedCapture c;
    c.renderer = std::make_unique<SynthRenderer>(so);
    for (size_t i = 0; i < c.renderer->size(); ++i) c.images.push_back(c.renderer->RenderFrame(i));
    it = captures.emplace(key, std::move(c)).first;
  }
  return it->second;
}

std::vector<FrameOutcome> RenderAndDetect(const SynthOptions& so, const std::vector<Model>& models,
                                          const DetectorOptions& options = DetectorOptions()) {
  const RenderedCapture& capture = Rendered(so);
  const SynthRenderer& renderer = *capture.renderer;
  Detector detector(models, renderer.calibration(), options);
  const Eigen::Vector3d centre = renderer.object().Centre();
  std::vector<FrameOutcome> out;
  for (size_t i = 0; i < renderer.size(); ++i) {
    const SynthStereoImages& images = capture.images[i];
    const FrameDetections fd = detector.Process(renderer.frame(i).name, images.left, images.right);
    FrameOutcome o;
    o.truth = renderer.frame(i);
    o.detection = fd.detections.at(0);
    const Eigen::Matrix4d truth = o.truth.left_from_object.matrix();
    const Eigen::Vector3d c_true = truth.block<3, 3>(0, 0) * centre + truth.block<3, 1>(0, 3);
    o.distance_m = c_true.norm();
    if (o.detection.found) {
      const Eigen::Matrix4d& est = o.detection.camera_from_object;
      const Eigen::Vector3d c_est = est.block<3, 3>(0, 0) * centre + est.block<3, 1>(0, 3);
      o.centre_error_m = (c_est - c_true).norm();
      const Eigen::Matrix3d dR = est.block<3, 3>(0, 0).transpose() * truth.block<3, 3>(0, 0);
      o.rotation_error_deg = Eigen::AngleAxisd(dR).angle() * kRadToDeg;
    }
    out.push_back(o);
  }
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Summary {
  int unoccluded = 0, unoccluded_found = 0, occluded = 0, occluded_found = 0, absent = 0,
      absent_found = 0;
  std::vector<double> centre_mm, rotation_deg;
};

Summary Summarise(const std::vector<FrameOutcome>& outcomes) {
  Summary s;
  for (const FrameOutcome& o : outcomes) {
    if (!o.truth.object_present) {
      ++s.absent;
      s.absent_found += o.detection.found;
      continue;
    }
    if (o.distance_m < 0.3 - 0.02 || o.distance_m > 1.0 + 0.02) continue;
    if (o.truth.occluded) {
      ++s.occluded;
      s.occluded_found += o.detection.found;
    } else {
      ++s.unoccluded;
      s.unoccluded_found += o.detection.found;
    }
    if (o.detection.found) {
      s.centre_mm.push_back(1000 * o.centre_error_m);
      s.rotation_deg.push_back(o.rotation_error_deg);
    }
  }
  return s;
}

// The goals, asserted as they are, except the occluded detection rate (see below).
void ExpectAccuracy(const Summary& s, const std::string& what) {
  ASSERT_GT(s.unoccluded, 0);
  ASSERT_FALSE(s.centre_mm.empty());
  const double max_centre = *std::max_element(s.centre_mm.begin(), s.centre_mm.end());
  const double max_rot = *std::max_element(s.rotation_deg.begin(), s.rotation_deg.end());
  std::printf(
      "%s: unoccluded %d/%d found, occluded %d/%d, absent %d/%d false detections; "
      "centre error median %.2f mm max %.2f mm; rotation median %.3f deg max %.3f deg\n",
      what.c_str(), s.unoccluded_found, s.unoccluded, s.occluded_found, s.occluded, s.absent_found,
      s.absent, Median(s.centre_mm), max_centre, Median(s.rotation_deg), max_rot);
  EXPECT_GE(s.unoccluded_found, 0.98 * s.unoccluded) << what;
  // Goal: 90 % of the occluded frames. Met on this capture (seed 11: 19/19 with the left-only
  // fallback, 17/19 without); not on larger samples (96 frames, seeds 5, 7 and 11, this model:
  // 29, 32 and 36 of 38, 85 % in all). The misses are mostly 0.8-1.0 m away, where what the
  // occluder leaves of the box is under 6000 pixels and most of the matches are wrong (README,
  // "Online detection").
  if (s.occluded > 0) {
    EXPECT_GE(s.occluded_found, 0.9 * s.occluded) << what;
  }
  EXPECT_EQ(s.absent_found, 0) << what;
  EXPECT_LT(Median(s.centre_mm), 3.0) << what;
  EXPECT_LT(Median(s.rotation_deg), 1.0) << what;
  EXPECT_LT(max_centre, 20.0) << what;
  EXPECT_LT(max_rot, 5.0) << what;
}

SynthOptions Random(int frames, int seed) {
  SynthOptions so;
  so.kind = SynthKind::kRandom;
  so.frames = frames;
  so.width = 960;
  so.height = 540;
  so.seed = seed;
  return so;
}

// 48 independent views 0.3-1.0 m away: 22 clear, 19 with 20-40 % of the object hidden, 7 without
// the object.
TEST(Detector, RandomCaptureOrbAccuracy) {
  const Model& model = TruthModel("orb+orb");
  ASSERT_GT(model.num_points(), 500u);
  SynthOptions so = Random(48, 11);
  so.occluded_ratio = 0.4;
  const auto outcomes = RenderAndDetect(so, {model});
  ExpectAccuracy(Summarise(outcomes), "orb random 960x540");
  // The reported pose uncertainty: finite, positive, and growing with the distance (fewer, less
  // precise features on a smaller object).
  std::vector<double> near_deg, far_deg;
  for (const FrameOutcome& o : outcomes) {
    if (!o.detection.found) continue;
    EXPECT_GT(o.detection.rotation_std_deg, 0);
    EXPECT_LT(o.detection.rotation_std_deg, 5);
    EXPECT_GT(o.detection.translation_std_m, 0);
    EXPECT_LT(o.detection.translation_std_m, 0.05);
    (o.distance_m < 0.6 ? near_deg : far_deg).push_back(o.detection.rotation_std_deg);
  }
  std::printf("rotation std median: %.3f deg nearer than 0.6 m, %.3f deg farther\n",
              Median(near_deg), Median(far_deg));
  EXPECT_LT(Median(near_deg), Median(far_deg));
}

// Float descriptors (SIFT on FAST corners) through the same detector: the scene and model
// descriptors are compared unit-normalised, as the L2 bounds expect.
TEST(Detector, RandomCaptureFastSiftAccuracy) {
  const Model& model = TruthModel("fast+sift");
  ASSERT_EQ(model.descriptors.type(), CV_32F);
  SynthOptions so = Random(48, 11);
  so.occluded_ratio = 0.4;
  const Summary s = Summarise(RenderAndDetect(so, {model}));
  ASSERT_FALSE(s.centre_mm.empty());
  std::printf(
      "fast+sift random 960x540: unoccluded %d/%d, occluded %d/%d, absent %d/%d; centre "
      "median %.2f mm, rotation median %.3f deg\n",
      s.unoccluded_found, s.unoccluded, s.occluded_found, s.occluded, s.absent_found, s.absent,
      Median(s.centre_mm), Median(s.rotation_deg));
  // Measured: 21/22 clear and 12/19 occluded frames, no false detection, medians 0.75 mm and
  // 0.70 deg. FAST is single-scale, so SIFT on its corners is not scale invariant and the views
  // far from the model's orbits are missed; ORB is the detector of the accuracy goals above.
  EXPECT_GE(s.unoccluded_found, 0.9 * s.unoccluded);
  EXPECT_GE(s.occluded_found, 0.4 * s.occluded);
  EXPECT_EQ(s.absent_found, 0);
  EXPECT_LT(Median(s.centre_mm), 3.0);
  EXPECT_LT(Median(s.rotation_deg), 1.0);
}

// The paper's pipeline (PnP RANSAC on every match, no guided matching) on the same frames: the
// 3D-3D hypotheses and guided matching are what find the far and occluded views.
TEST(Detector, StereoHypothesesFindMoreThanPnpAlone) {
  SynthOptions so = Random(48, 11);
  so.occluded_ratio = 0.4;
  DetectorOptions ours;
  ours.left_only = ours.right_only = false;  // The stereo pairs only, in both.
  DetectorOptions paper = ours;
  paper.hypotheses = Hypotheses::kPnp;
  paper.guided_radius_px = 0;
  const Summary with = Summarise(RenderAndDetect(so, {TruthModel("orb+orb")}, ours));
  const Summary without = Summarise(RenderAndDetect(so, {TruthModel("orb+orb")}, paper));
  std::printf("found: stereo+pnp with guided matching %d, PnP alone %d of %d frames\n",
              with.unoccluded_found + with.occluded_found,
              without.unoccluded_found + without.occluded_found, with.unoccluded + with.occluded);
  EXPECT_EQ(without.absent_found, 0);
  EXPECT_GE(with.unoccluded_found + with.occluded_found,
            without.unoccluded_found + without.occluded_found + 3);
}

// The left-only fallback: behind a near occluder the right camera sees little of the box, so
// few of its keypoints keep a stereo partner; matching every left keypoint finds those views.
// Its poses have few stereo points to check them, so each one is checked against the truth.
TEST(Detector, LeftOnlyFallbackFindsOccludedViews) {
  SynthOptions so = Random(48, 11);
  so.occluded_ratio = 0.4;
  DetectorOptions stereo_only;
  stereo_only.left_only = stereo_only.right_only = false;
  const auto with = RenderAndDetect(so, {TruthModel("orb+orb")});
  const auto without = RenderAndDetect(so, {TruthModel("orb+orb")}, stereo_only);
  const Summary a = Summarise(with), b = Summarise(without);
  int left_only = 0;
  for (const FrameOutcome& o : with) {
    if (!o.detection.found || !o.detection.left_only) continue;
    ++left_only;
    ASSERT_TRUE(o.truth.object_present) << o.truth.name;
    EXPECT_LT(o.centre_error_m, 0.02) << o.truth.name;
    EXPECT_LT(o.rotation_error_deg, 5.0) << o.truth.name;
    EXPECT_GE(o.detection.inliers, DetectorOptions().left_only_min_inliers) << o.truth.name;
    EXPECT_LE(o.detection.stereo_inliers, o.detection.inliers) << o.truth.name;
  }
  std::printf(
      "occluded found: %d/%d with the left-only fallback (%d left-only poses), %d/%d "
      "without\n",
      a.occluded_found, a.occluded, left_only, b.occluded_found, b.occluded);
  EXPECT_GE(left_only, 2);
  EXPECT_GE(a.occluded_found, b.occluded_found + 2);
  EXPECT_EQ(a.absent_found, 0);
  EXPECT_EQ(b.absent_found, 0);
  for (const FrameOutcome& o : without) {
    EXPECT_FALSE(o.detection.left_only);
    EXPECT_FALSE(o.detection.right_only);
    if (o.detection.found) {
      EXPECT_EQ(o.detection.stereo_inliers, o.detection.inliers);
    }
  }
}

// Both one-camera fallbacks on views hidden from one camera: the object's pixels in the other
// image (the renderer's labels, grown by 6 px) painted flat grey, so no stereo pair lies on it.
// The left-only fallback finds the view hidden from the right camera, the right-camera fallback
// the one hidden from the left (its pose moved to the left camera), both against the truth; with
// both fallbacks off neither is found.
TEST(Detector, OneCameraFallbacksFindViewsHiddenFromTheOtherCamera) {
  SynthOptions so = Random(48, 11);
  so.occluded_ratio = 0.4;
  const RenderedCapture& capture = Rendered(so);
  const SynthRenderer& renderer = *capture.renderer;
  const std::vector<Model> models = {TruthModel("orb+orb")};
  Detector detector(models, renderer.calibration());
  DetectorOptions off;
  off.left_only = off.right_only = false;
  Detector stereo_only(models, renderer.calibration(), off);
  const Eigen::Vector3d centre = renderer.object().Centre();
  auto hide = [](const cv::Mat& image, const cv::Mat& labels) {
    cv::Mat mask = labels == kSynthObject, out = image.clone();
    cv::dilate(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(13, 13)));
    out.setTo(cv::Scalar::all(128), mask);
    return out;
  };
  int views = 0, left_found = 0, right_found = 0;
  for (size_t i = 0; i < renderer.size() && views < 6; ++i) {
    const SynthFrameTruth& truth = renderer.frame(i);
    const Eigen::Matrix4d T = truth.left_from_object.matrix();
    const Eigen::Vector3d c_true = T.block<3, 3>(0, 0) * centre + T.block<3, 1>(0, 3);
    if (!truth.object_present || truth.occluded || c_true.norm() > 0.7) continue;
    ++views;
    const SynthStereoImages& images = capture.images[i];
    const cv::Mat right_hidden = hide(images.right, images.right_labels);
    const cv::Mat left_hidden = hide(images.left, images.left_labels);
    for (const bool hidden_left : {false, true}) {
      const cv::Mat& left = hidden_left ? left_hidden : images.left;
      const cv::Mat& right = hidden_left ? images.right : right_hidden;
      const std::string what = truth.name + (hidden_left ? " hidden from the left camera"
                                                         : " hidden from the right camera");
      detector.Reset();
      stereo_only.Reset();
      const Detection d = detector.Process(truth.name, left, right).detections.at(0);
      EXPECT_FALSE(stereo_only.Process(truth.name, left, right).detections.at(0).found) << what;
      if (!d.found) continue;
      (hidden_left ? right_found : left_found) += 1;
      EXPECT_EQ(d.left_only, !hidden_left) << what;
      EXPECT_EQ(d.right_only, hidden_left) << what;
      const Eigen::Matrix4d& est = d.camera_from_object;
      const Eigen::Vector3d c_est = est.block<3, 3>(0, 0) * centre + est.block<3, 1>(0, 3);
      const Eigen::Matrix3d dR = est.block<3, 3>(0, 0).transpose() * T.block<3, 3>(0, 0);
      std::printf("%s: %d inliers, centre error %.2f mm, rotation error %.2f deg\n", what.c_str(),
                  d.inliers, 1000 * (c_est - c_true).norm(),
                  Eigen::AngleAxisd(dR).angle() * kRadToDeg);
      EXPECT_LT((c_est - c_true).norm(), 0.01) << what;
      EXPECT_LT(Eigen::AngleAxisd(dR).angle() * kRadToDeg, 3.0) << what;
    }
  }
  ASSERT_EQ(views, 6);
  EXPECT_GE(left_found, 5);
  EXPECT_GE(right_found, 5);
}

// Two views from the larger sample (scripts/eval_detect.sh, seed 19) that once gave wrong poses,
// rendered alone and checked against the truth:
// - frame 4 right after frame 3: frame 3's box is 0.40 m away, frame 4's 0.95 m at the same
//   place in the image. The window searched the right image over frame 3's depth range only,
//   which clamped frame 4's stereo pairs to 0.93 m and gave a pose 99 deg off (its box centre
//   70 mm off); a pose whose box leaves the searched depth range is now searched again in the
//   whole frame;
// - frame 34 alone: the right camera sees little of the box, the stereo pairs gave a weak
//   8-inlier pose 6.5 deg off, and the left-only fallback, now run after weak detections too,
//   finds the photo face the left camera sees.
TEST(Detector, ViewsThatOnceGaveWrongPoses) {
  SynthOptions so = Random(96, 19);
  so.occluded_ratio = 0.4;
  const SynthRenderer renderer(so);
  const Eigen::Vector3d centre = renderer.object().Centre();
  auto expect_near_truth = [&](const Detection& d, size_t i) {
    ASSERT_TRUE(d.found) << renderer.frame(i).name;
    const Eigen::Matrix4d T = renderer.frame(i).left_from_object.matrix();
    const Eigen::Matrix4d& E = d.camera_from_object;
    const double centre_mm = 1000 * ((E.block<3, 3>(0, 0) * centre + E.block<3, 1>(0, 3)) -
                                     (T.block<3, 3>(0, 0) * centre + T.block<3, 1>(0, 3)))
                                        .norm();
    const double rotation_deg =
        Eigen::AngleAxisd(E.block<3, 3>(0, 0).transpose() * T.block<3, 3>(0, 0)).angle() *
        kRadToDeg;
    std::printf("%s: %d inliers (%s), centre error %.2f mm, rotation error %.2f deg\n",
                renderer.frame(i).name.c_str(), d.inliers,
                d.left_only    ? "left-only"
                : d.right_only ? "right-only"
                               : "stereo",
                centre_mm, rotation_deg);
    EXPECT_LT(centre_mm, 20.0) << renderer.frame(i).name;
    EXPECT_LT(rotation_deg, 5.0) << renderer.frame(i).name;
  };
  Detector detector({TruthModel("orb+orb")}, renderer.calibration());
  for (const size_t i : {3, 4}) {
    const SynthStereoImages images = renderer.RenderFrame(i);
    expect_near_truth(
        detector.Process(renderer.frame(i).name, images.left, images.right).detections.at(0), i);
  }
  detector.Reset();
  const SynthStereoImages images = renderer.RenderFrame(34);
  const Detection d =
      detector.Process(renderer.frame(34).name, images.left, images.right).detections.at(0);
  expect_near_truth(d, 34);
  EXPECT_GE(d.inliers, DetectorOptions().left_only_min_inliers);
}

TEST(Detector, OptionsCheck) {
  std::string error;
  EXPECT_TRUE(DetectorOptions().Check(&error)) << error;
  DetectorOptions o;
  o.hypotheses = static_cast<Hypotheses>(7);  // None of its names.
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("detect.hypotheses"), std::string::npos) << error;
  o = DetectorOptions();
  o.guided_radius_px = -1;
  EXPECT_FALSE(o.Check(&error));
  o = DetectorOptions();
  o.min_hypothesis_inliers = 3;
  EXPECT_FALSE(o.Check(&error));
  o = DetectorOptions();
  o.stereo_ransac_iterations = 0;
  EXPECT_FALSE(o.Check(&error));
  o = DetectorOptions();
  o.left_only_pnp_method = static_cast<PnpMethod>(-1);
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("detect.left_only_pnp_method"), std::string::npos) << error;
  o = DetectorOptions();
  o.left_only_min_inliers = 5;
  EXPECT_FALSE(o.Check(&error));
  o = DetectorOptions();
  o.max_rotation_std_deg = 0;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("detect.max_rotation_std_deg"), std::string::npos) << error;
  // Too few features for the extractor: named as the option the user gave, not features.*.
  o = DetectorOptions();
  o.max_features = 5;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("detect.max_features"), std::string::npos) << error;
  o.max_features = 0;
  EXPECT_TRUE(o.Check(&error)) << error;
}

// `detect.matcher flann` (LSH for ORB's binary descriptors) finds the object in the clear views as
// brute force does, with poses as good. It used to fail on the first frame: the right-camera
// fallback's matcher was a clone, and a FLANN index cannot be cloned.
TEST(Detector, FlannMatcherFindsTheObjectLikeBruteForce) {
  SynthOptions so = Random(12, 11);
  so.width = 640;
  so.height = 360;
  DetectorOptions flann;
  flann.matcher = MatcherKind::kFlann;
  ASSERT_TRUE(flann.Check(nullptr));
  const auto brute = RenderAndDetect(so, {TruthModel("orb+orb")});
  const auto approx = RenderAndDetect(so, {TruthModel("orb+orb")}, flann);
  int clear = 0, found_brute = 0, found_flann = 0, false_flann = 0;
  for (size_t i = 0; i < brute.size(); ++i) {
    const FrameOutcome& o = approx[i];
    if (!o.truth.object_present) {
      false_flann += o.detection.found;
      continue;
    }
    if (o.truth.occluded) continue;
    ++clear;
    found_brute += brute[i].detection.found;
    found_flann += o.detection.found;
    if (o.detection.found) {
      EXPECT_LT(1000 * o.centre_error_m, 20.0) << "frame " << i;
      EXPECT_LT(o.rotation_error_deg, 5.0) << "frame " << i;
    }
  }
  std::printf("flann: %d of %d clear views found (brute force %d), %d false detections\n",
              found_flann, clear, found_brute, false_flann);
  ASSERT_GT(clear, 0);
  EXPECT_GT(found_brute, 0);
  EXPECT_GE(found_flann, found_brute - 1);
  EXPECT_EQ(false_flann, 0);
}

TEST(Detector, ApproachWindowKeepsTheObjectOnceFound) {
  SynthOptions so;
  so.kind = SynthKind::kApproach;
  so.frames = 20;
  so.width = 960;
  so.height = 540;
  so.seed = 9;
  const auto outcomes = RenderAndDetect(so, {TruthModel("orb+orb")});
  size_t first = outcomes.size();
  for (size_t i = 0; i < outcomes.size(); ++i) {
    if (outcomes[i].detection.found) {
      first = i;
      break;
    }
  }
  ASSERT_LT(first, 3u) << "the object is not found at the start of the approach";
  int windowed = 0;
  double worst_mm = 0;
  for (size_t i = first; i < outcomes.size(); ++i) {
    const Detection& d = outcomes[i].detection;
    EXPECT_TRUE(d.found) << "lost at frame " << i;
    // After a detection the search covers only part of the image (until the object, close up,
    // fills the frame).
    if (i > first) windowed += d.window.area() < 960 * 540;
    worst_mm = std::max(worst_mm, 1000 * outcomes[i].centre_error_m);
  }
  std::printf("approach: found from frame %zu on, %d windowed frames, worst centre error %.2f mm\n",
              first, windowed, worst_mm);
  EXPECT_GE(windowed, static_cast<int>(0.75 * (outcomes.size() - first - 1)));
  EXPECT_LT(worst_mm, 20.0);
}

}  // namespace
}  // namespace aerograsp
