// The detector on real stereo frames (EuRoC V1_01, ../shared/data): a model of the room is built
// from every third frame with the modeling pipeline, the detector runs on the frames in between,
// and since the vehicle stands still the poses must hold steady (only this test links the
// modeling library; the runtime itself does not).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "io/capture.h"
#include "modeling/build.h"
#include "modeling/runtime/detector.h"

namespace aerograsp {
namespace {

const char* kEuroc = "../shared/data/euroc_v1_01_micro";
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

TEST(DetectorEuroc, PoseIsSteadyOnAStaticScene) {
  if (!std::filesystem::exists(kEuroc)) GTEST_SKIP() << kEuroc << " is absent (shared data)";
  auto capture = Capture::Open(kEuroc);
  BuildOptions build;
  build.frame_step = 3;
  build.segment.mode = SegmentMode::kNone;  // A room, not an object on a table.
  // The camera is (nearly) still over a still room: to auto that is a moving-object capture with
  // nothing moving, and to the quality report views that do not turn around an object. Both are
  // right; this test wants the room itself.
  build.scene.mode = SceneMode::kStaticObject;
  build.quality.allow_partial = true;
  const Model model = BuildModel(*capture, build, nullptr).model;
  ASSERT_GT(model.num_points(), 500u);

  Detector detector({model}, capture->calibration());
  std::vector<Eigen::Matrix4d> poses;  // camera_from_object of the frames the model did not use.
  int frames = 0;
  for (size_t i = 0; i < capture->size(); ++i) {
    if (i % 3 == 0) continue;
    ++frames;
    const Detection d = detector.Process(capture->Read(i)).detections.at(0);
    if (d.found) poses.push_back(d.camera_from_object);
  }
  ASSERT_GT(frames, 40);
  EXPECT_EQ(static_cast<int>(poses.size()), frames) << "the static room is lost in some frames";
  ASSERT_GE(poses.size(), 2u);

  // Jitter: RMS distance of the translations from their mean, and RMS angle of the rotations from
  // their chordal mean; also of the camera centre in the model (what the vehicle's motion moves).
  Eigen::Vector3d mean_t = Eigen::Vector3d::Zero(), mean_centre = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> centres;
  for (const auto& T : poses) {
    centres.push_back(-T.block<3, 3>(0, 0).transpose() * T.block<3, 1>(0, 3));
    mean_centre += centres.back() / poses.size();
  }
  double c2 = 0;
  for (const auto& c : centres) c2 += (c - mean_centre).squaredNorm();
  const double centre_jitter_mm = 1000 * std::sqrt(c2 / poses.size());
  Eigen::Matrix3d sum_R = Eigen::Matrix3d::Zero();
  for (const auto& T : poses) {
    mean_t += T.block<3, 1>(0, 3) / poses.size();
    sum_R += T.block<3, 3>(0, 0);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum_R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d mean_R = svd.matrixU() * svd.matrixV().transpose();
  if (mean_R.determinant() < 0) {
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    S(2, 2) = -1;
    mean_R = svd.matrixU() * S * svd.matrixV().transpose();
  }
  double t2 = 0, r2 = 0, worst_t = 0, worst_r = 0;
  for (const auto& T : poses) {
    const double dt = (T.block<3, 1>(0, 3) - mean_t).norm();
    const double dr =
        Eigen::AngleAxisd(Eigen::Matrix3d(mean_R.transpose() * T.block<3, 3>(0, 0))).angle() *
        kRadToDeg;
    t2 += dt * dt;
    r2 += dr * dr;
    worst_t = std::max(worst_t, dt);
    worst_r = std::max(worst_r, dr);
  }
  const double jitter_mm = 1000 * std::sqrt(t2 / poses.size());
  const double jitter_deg = std::sqrt(r2 / poses.size());
  std::printf(
      "EuRoC detect: %zu/%d frames found, %zu model points, object origin %.1f m away; pose "
      "jitter %.2f mm (worst %.2f mm), %.3f deg (worst %.3f deg); camera centre jitter %.2f mm\n",
      poses.size(), frames, model.num_points(), mean_t.norm(), jitter_mm, 1000 * worst_t,
      jitter_deg, worst_r, centre_jitter_mm);
  // The vehicle moves about 2 mm over these frames (the modeling test measures it). The object
  // origin lies about 3 m away, so 0.07 deg of rotation noise alone moves it by about 4 mm.
  EXPECT_LT(centre_jitter_mm, 3.0);
  EXPECT_LT(jitter_mm, 6.0);
  EXPECT_LT(1000 * worst_t, 15.0);
  EXPECT_LT(jitter_deg, 0.1);
  EXPECT_LT(worst_r, 0.3);
}

}  // namespace
}  // namespace aerograsp
