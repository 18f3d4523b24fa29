// Checks of the renderer against its own ground truth: geometry where it is projected, stereo
// consistency with the calibration, honest frame flags, determinism, the capture layout.
#include "modeling/synth/synth.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/image_file.h"
#include "io/numeric.h"
#include "io/progress.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

SynthOptions Small(SynthKind kind, int frames, int width = 640, int height = 360) {
  SynthOptions o;
  o.kind = kind;
  o.frames = frames;
  o.width = width;
  o.height = height;
  return o;
}

bool CanLabelAvailable() {
  for (const char* dir : {"../shared/data/textures", "samples/textures"}) {
    if (fs::exists(fs::path(dir) / "realtime_pose_estimate_cylinder_side.png")) return true;
  }
  return false;
}

Eigen::Isometry3d RightFromObject(const StereoCalibration& c, const Eigen::Isometry3d& left) {
  Eigen::Isometry3d right_from_left = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) right_from_left.linear()(r, k) = c.right_from_left_R(r, k);
    right_from_left.translation()[r] = c.right_from_left_t[r];
  }
  return right_from_left * left;
}

// cv::projectPoints of object points into a camera with pose cam_from_object.
std::vector<cv::Point2d> Project(const CameraIntrinsics& intr,
                                 const Eigen::Isometry3d& cam_from_object,
                                 const std::vector<Eigen::Vector3d>& points) {
  std::vector<cv::Point3d> in_cam;
  for (const auto& p : points) {
    const Eigen::Vector3d q = cam_from_object * p;
    in_cam.emplace_back(q.x(), q.y(), q.z());
  }
  std::vector<cv::Point2d> uv;
  cv::projectPoints(in_cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), intr.K(), intr.DistortionMat(),
                    uv);
  return uv;
}

// Gray (io/image_file.h) as CV_32F.
cv::Mat GrayFloat(const cv::Mat& image) {
  cv::Mat f;
  Gray(image).convertTo(f, CV_32F);
  return f;
}

cv::Mat GradientMagnitude(const cv::Mat& gray) {
  cv::Mat gx, gy, mag;
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, mag);
  return mag;
}

float At(const cv::Mat& m, double x, double y) {
  cv::Mat out;
  cv::getRectSubPix(m, cv::Size(1, 1), cv::Point2f(static_cast<float>(x), static_cast<float>(y)),
                    out);
  return out.at<float>(0, 0);
}

// The q quantile (0-1) of `v` (io/numeric.h's Percentile, NaN for no values).
double Quantile(const std::vector<double>& v, double q) {
  return Percentile(v, static_cast<int>(q * 100 + 0.5), static_cast<double>(NAN));
}

// Samples the gradient magnitude along the image normal of a projected 3D edge segment (its
// middle 70%), every 0.25 px over +-4 px. Appends each sample's peak offset to `offsets` and
// returns the sub-pixel peak of the profile averaged along the whole edge (texture next to the
// edge averages out, the silhouette does not), or NAN when no sample is inside the image.
double EdgePeak(const cv::Mat& grad, const CameraIntrinsics& intr,
                const Eigen::Isometry3d& cam_from_object, const Eigen::Vector3d& a,
                const Eigen::Vector3d& b, std::vector<double>* offsets) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 20; ++i) {
    const double t = 0.15 + 0.7 * i / 20.0;
    pts.push_back(a + t * (b - a));
    pts.push_back(a + (t + 0.01) * (b - a));
  }
  const std::vector<cv::Point2d> uv = Project(intr, cam_from_object, pts);
  std::vector<double> mean(33, 0.0);
  int used = 0;
  for (size_t i = 0; i + 1 < uv.size(); i += 2) {
    cv::Point2d tangent = uv[i + 1] - uv[i];
    const double len = std::hypot(tangent.x, tangent.y);
    if (len < 1e-6) continue;
    const cv::Point2d n(-tangent.y / len, tangent.x / len);
    const cv::Point2d p = uv[i];
    if (p.x < 6 || p.y < 6 || p.x > grad.cols - 7 || p.y > grad.rows - 7) continue;
    double best = -1, best_s = 0;
    for (int k = -16; k <= 16; ++k) {
      const double s = 0.25 * k, g = At(grad, p.x + s * n.x, p.y + s * n.y);
      mean[k + 16] += g;
      if (g > best) best = g, best_s = s;
    }
    offsets->push_back(best_s);
    ++used;
  }
  if (used == 0) return NAN;
  const int k = static_cast<int>(std::max_element(mean.begin(), mean.end()) - mean.begin());
  if (k == 0 || k == 32) return 0.25 * (k - 16);
  const double d = 0.5 * (mean[k - 1] - mean[k + 1]) / (mean[k - 1] - 2 * mean[k] + mean[k + 1]);
  return 0.25 * (k - 16 + d);
}

// Box edges as pairs of corner indices (ObjectCorners order) with their two adjacent faces, given
// as outward normals.
struct BoxEdge {
  int a, b;
  Eigen::Vector3d n1, n2;
};
std::vector<BoxEdge> BoxEdges() {
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  // Corners: 0(-,-,0) 1(+,-,0) 2(+,+,0) 3(-,+,0), 4..7 the same on top.
  return {{0, 1, -Y, -Z}, {1, 2, X, -Z}, {2, 3, Y, -Z}, {3, 0, -X, -Z},
          {4, 5, -Y, Z},  {5, 6, X, Z},  {6, 7, Y, Z},  {7, 4, -X, Z},
          {0, 4, -X, -Y}, {1, 5, X, -Y}, {2, 6, X, Y},  {3, 7, -X, Y}};
}

bool FrontFacing(const Eigen::Vector3d& camera_in_object, const Eigen::Vector3d& point,
                 const Eigen::Vector3d& n) {
  return (camera_in_object - point).dot(n) > 0;
}

TEST(SynthTest, CalibrationIsZedLike) {
  SynthOptions o;
  const StereoCalibration c = MakeSynthCalibration(o);
  EXPECT_NO_THROW(c.Validate());
  EXPECT_NEAR(c.BaselineM(), 0.12, 0.002);
  EXPECT_LT(c.right_from_left_t[0], 0);  // Right camera at +x of the left one.
  cv::Vec3d rvec;
  cv::Rodrigues(cv::Mat(c.right_from_left_R), rvec);
  const double angle_deg = cv::norm(rvec) * 180 / CV_PI;
  EXPECT_GE(angle_deg, 0.3);
  EXPECT_LE(angle_deg, 0.5);
  EXPECT_NEAR(c.left.fx, 700, 5);
  EXPECT_NE(c.left.fx, c.right.fx);
  EXPECT_NE(c.left.cx, c.right.cx);
  EXPECT_NE(c.left.distortion[0], c.right.distortion[0]);
  EXPECT_NE(c.left.distortion[2], 0);  // Tangential terms present.
  EXPECT_EQ(c.left.width, 1280);
  EXPECT_EQ(c.left.height, 720);
}

TEST(SynthTest, GeometryHelpers) {
  const SynthObject box = MakeSynthObject(SynthObjectKind::kBox);
  const std::vector<Eigen::Vector3d> corners = ObjectCorners(box);
  ASSERT_EQ(corners.size(), 8u);
  for (const auto& c : corners) EXPECT_NEAR(DistanceToObjectSurface(box, c), 0, 1e-12);
  EXPECT_NEAR((corners[6] - corners[0]).cwiseAbs().x(), 0.16, 1e-12);  // x is the longest side
  EXPECT_NEAR(corners[0].z(), 0, 1e-12);                               // base on the floor
  EXPECT_NEAR(DistanceToObjectSurface(box, box.Centre()), 0.035, 1e-12);
  EXPECT_NEAR(DistanceToObjectSurface(box, Eigen::Vector3d(0.0, 0.0, 0.17)), 0.10, 1e-12);
  EXPECT_NEAR(DistanceToObjectSurface(box, Eigen::Vector3d(0.11, 0.09, 0.07)), 0.05, 1e-12);
  const SynthObject can = MakeSynthObject(SynthObjectKind::kCan);
  EXPECT_NEAR(DistanceToObjectSurface(can, Eigen::Vector3d(0.05, 0, 0.06)), 0.017, 1e-12);
  EXPECT_NEAR(DistanceToObjectSurface(can, Eigen::Vector3d(0.0, 0.02, 0.06)), 0.013, 1e-12);
  EXPECT_NEAR(DistanceToObjectSurface(can, Eigen::Vector3d(0.0, 0.0, 0.15)), 0.03, 1e-12);
  EXPECT_NEAR(DistanceToObjectSurface(can, Eigen::Vector3d(0.036, 0.0, 0.124)), 0.005, 1e-12);
  EXPECT_EQ(ObjectCorners(can).size(), 16u);
}

TEST(SynthTest, OptionsCheckRejectsBadValues) {
  SynthOptions o;
  std::string error;
  EXPECT_TRUE(o.Check(&error)) << error;
  o.kind = static_cast<SynthKind>(9);  // None of its names.
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("synth.kind"), std::string::npos) << error;
  o = SynthOptions();
  o.occluded_ratio = 0.7;
  o.absent_ratio = 0.5;
  EXPECT_FALSE(o.Check(&error));
  o = SynthOptions();
  o.format = static_cast<ImageFormat>(2);
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("synth.format"), std::string::npos) << error;
  EXPECT_THROW(SynthRenderer{o}, Error);
}

// Projected silhouette edges of the box land on the rendered edges, in both cameras.
TEST(SynthTest, BoxSilhouetteEdgesMatchProjection) {
  SynthRenderer renderer(Small(SynthKind::kModel, 8));
  const StereoCalibration& calib = renderer.calibration();
  const std::vector<Eigen::Vector3d> corners = ObjectCorners(renderer.object());
  std::vector<double> offsets, edge_peaks;
  for (size_t i : {0u, 1u, 3u, 6u}) {
    const SynthFrameTruth& f = renderer.frame(i);
    const SynthStereoImages images = renderer.RenderFrame(i);
    for (int cam = 0; cam < 2; ++cam) {
      const Eigen::Isometry3d cam_from_object =
          cam == 0 ? f.left_from_object : RightFromObject(calib, f.left_from_object);
      const Eigen::Vector3d centre = cam_from_object.inverse().translation();
      const cv::Mat grad = GradientMagnitude(GrayFloat(cam == 0 ? images.left : images.right));
      for (const BoxEdge& e : BoxEdges()) {
        const Eigen::Vector3d mid = 0.5 * (corners[e.a] + corners[e.b]);
        if (FrontFacing(centre, mid, e.n1) == FrontFacing(centre, mid, e.n2)) continue;
        const double peak = EdgePeak(grad, cam == 0 ? calib.left : calib.right, cam_from_object,
                                     corners[e.a], corners[e.b], &offsets);
        if (!std::isnan(peak)) edge_peaks.push_back(std::abs(peak));
      }
    }
  }
  ASSERT_GT(offsets.size(), 200u);
  ASSERT_GT(edge_peaks.size(), 20u);
  std::vector<double> abs_offsets;
  for (double o : offsets) abs_offsets.push_back(std::abs(o));
  const double median = Quantile(abs_offsets, 0.5), p75 = Quantile(abs_offsets, 0.75);
  const double worst_edge = *std::max_element(edge_peaks.begin(), edge_peaks.end());
  std::printf(
      "box silhouette: %zu samples on %zu edges, per-sample |offset| median %.3f px, 75%% %.3f px; "
      "edge-averaged |offset| median %.3f px, worst %.3f px\n",
      offsets.size(), edge_peaks.size(), median, p75, Quantile(edge_peaks, 0.5), worst_edge);
  EXPECT_LE(median, 0.3);
  EXPECT_LE(p75, 1.0);
  EXPECT_LE(Quantile(edge_peaks, 0.5), 0.25);
  EXPECT_LE(worst_edge, 0.75);
}

// Textured surface points seen by both cameras: the left patch is found in the right image where
// the calibration projects the point, and triangulating the match lands on the true surface.
struct StereoStats {
  std::vector<double> errors, surface_mm, ncc_true, ncc_shifted;
};

StereoStats MeasureStereo(const SynthOptions& options) {
  SynthRenderer renderer(options);
  const StereoCalibration& calib = renderer.calibration();
  const SynthObject& box = renderer.object();
  const int r = 7;  // 15x15 patches
  StereoStats st;
  std::vector<double>&errors = st.errors, &surface_mm = st.surface_mm, &ncc_true = st.ncc_true,
  &ncc_shifted = st.ncc_shifted;
  for (size_t i : {0u, 2u, 5u}) {
    const SynthFrameTruth& f = renderer.frame(i);
    const Eigen::Isometry3d right_from_object = RightFromObject(calib, f.left_from_object);
    const Eigen::Vector3d cl = f.left_from_object.inverse().translation();
    const Eigen::Vector3d cr = right_from_object.inverse().translation();
    const SynthStereoImages images = renderer.RenderFrame(i);
    const cv::Mat gl = GrayFloat(images.left), gr = GrayFloat(images.right);
    // Points on every face both cameras see, inset from the edges.
    std::vector<Eigen::Vector3d> pts, normals;
    const Eigen::Vector3d h = 0.5 * box.size_m, c = box.Centre();
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        n[axis] = sign;
        const Eigen::Vector3d fc = c + sign * h[axis] * n.cwiseAbs();
        if (!FrontFacing(cl, fc, n) || !FrontFacing(cr, fc, n)) continue;
        const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
        for (int u = 0; u < 9; ++u) {
          for (int v = 0; v < 9; ++v) {
            Eigen::Vector3d p = fc;
            p[a1] += (-0.8 + 1.6 * u / 8.0) * h[a1];
            p[a2] += (-0.8 + 1.6 * v / 8.0) * h[a2];
            pts.push_back(p);
            normals.push_back(n);
          }
        }
      }
    }
    const std::vector<cv::Point2d> ul = Project(calib.left, f.left_from_object, pts);
    const std::vector<cv::Point2d> ur = Project(calib.right, right_from_object, pts);
    for (size_t k = 0; k < pts.size(); ++k) {
      cv::Mat lp;
      cv::getRectSubPix(gl, cv::Size(2 * r + 1, 2 * r + 1), cv::Point2f(ul[k]), lp);
      cv::Scalar mean, stddev;
      cv::meanStdDev(lp, mean, stddev);
      if (stddev[0] < 8) continue;  // Too little texture to match.
      // Where each pixel of the left patch shows up in the right image according to the
      // calibration and the face's plane (the patch is warped by the perspective change).
      std::vector<cv::Point2d> patch_pixels, rays;
      for (int y = -r; y <= r; ++y) {
        for (int x = -r; x <= r; ++x) patch_pixels.push_back(ul[k] + cv::Point2d(x, y));
      }
      cv::undistortPoints(patch_pixels, rays, calib.left.K(), calib.left.DistortionMat(),
                          cv::noArray(), cv::noArray(),
                          cv::TermCriteria(cv::TermCriteria::COUNT, 50, 0));
      const Eigen::Vector3d n_left = f.left_from_object.linear() * normals[k];
      const double plane = n_left.dot(f.left_from_object * pts[k]);
      std::vector<Eigen::Vector3d> on_face;
      for (const cv::Point2d& q : rays) {
        const Eigen::Vector3d d(q.x, q.y, 1);
        on_face.push_back(f.left_from_object.inverse() * (d * (plane / n_left.dot(d))));
      }
      const std::vector<cv::Point2d> in_right = Project(calib.right, right_from_object, on_face);
      auto ncc_at = [&](double dx, double dy) {
        cv::Mat mx(2 * r + 1, 2 * r + 1, CV_32F), my(2 * r + 1, 2 * r + 1, CV_32F), rp;
        for (int i = 0; i < mx.rows * mx.cols; ++i) {
          mx.at<float>(i / mx.cols, i % mx.cols) = static_cast<float>(in_right[i].x + dx);
          my.at<float>(i / mx.cols, i % mx.cols) = static_cast<float>(in_right[i].y + dy);
        }
        cv::remap(gr, rp, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
        cv::Mat score;
        cv::matchTemplate(rp, lp, score, cv::TM_CCOEFF_NORMED);
        return static_cast<double>(score.at<float>(0, 0));
      };
      const int s = 3;
      double grid[2 * s + 1][2 * s + 1];
      int bx = 0, by = 0;
      for (int y = -s; y <= s; ++y) {
        for (int x = -s; x <= s; ++x) {
          grid[y + s][x + s] = ncc_at(x, y);
          if (grid[y + s][x + s] > grid[by + s][bx + s]) bx = x, by = y;
        }
      }
      ncc_true.push_back(grid[s][s]);
      ncc_shifted.push_back(grid[s][s + 3]);
      if (std::abs(bx) == s || std::abs(by) == s) {
        errors.push_back(s);  // Peak at the border of the search: counts as a miss.
        continue;
      }
      auto peak = [](double a, double b, double c) { return 0.5 * (a - c) / (a - 2 * b + c); };
      const double dx =
          bx + peak(grid[by + s][bx + s - 1], grid[by + s][bx + s], grid[by + s][bx + s + 1]);
      const double dy =
          by + peak(grid[by + s - 1][bx + s], grid[by + s][bx + s], grid[by + s + 1][bx + s]);
      errors.push_back(std::hypot(dx, dy));
      // Triangulate the match with the calibration and compare with the true surface.
      std::vector<cv::Point2d> nl, nr;
      cv::undistortPoints(std::vector<cv::Point2d>{ul[k]}, nl, calib.left.K(),
                          calib.left.DistortionMat(), cv::noArray(), cv::noArray(),
                          cv::TermCriteria(cv::TermCriteria::COUNT, 50, 0));
      cv::undistortPoints(std::vector<cv::Point2d>{ur[k] + cv::Point2d(dx, dy)}, nr,
                          calib.right.K(), calib.right.DistortionMat(), cv::noArray(),
                          cv::noArray(), cv::TermCriteria(cv::TermCriteria::COUNT, 50, 0));
      cv::Matx34d P1 = cv::Matx34d::eye(), P2;
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) P2(a, b) = calib.right_from_left_R(a, b);
        P2(a, 3) = calib.right_from_left_t[a];
      }
      cv::Mat X;
      cv::triangulatePoints(P1, P2, nl, nr, X);
      X.convertTo(X, CV_64F);
      const Eigen::Vector3d in_left(X.at<double>(0) / X.at<double>(3),
                                    X.at<double>(1) / X.at<double>(3),
                                    X.at<double>(2) / X.at<double>(3));
      surface_mm.push_back(1000 *
                           DistanceToObjectSurface(box, f.left_from_object.inverse() * in_left));
    }
  }
  return st;
}

TEST(SynthTest, StereoMatchesObeyCalibration) {
  const StereoStats st = MeasureStereo(Small(SynthKind::kModel, 8));
  const std::vector<double>&errors = st.errors, &surface_mm = st.surface_mm,
        &ncc_true = st.ncc_true, &ncc_shifted = st.ncc_shifted;
  ASSERT_GT(errors.size(), 100u);
  const double median = Quantile(errors, 0.5), p90 = Quantile(errors, 0.9);
  std::printf(
      "stereo: %zu matches, |right - projected| median %.3f px, 90%% %.3f px; NCC at truth %.3f vs "
      "3 px off "
      "%.3f; distance to surface median %.3f mm, 90%% %.3f mm\n",
      errors.size(), median, p90, Quantile(ncc_true, 0.5), Quantile(ncc_shifted, 0.5),
      Quantile(surface_mm, 0.5), Quantile(surface_mm, 0.9));
  EXPECT_LE(median, 0.15);
  EXPECT_LE(p90, 0.5);
  EXPECT_GT(Quantile(ncc_true, 0.5), 0.97);
  EXPECT_LT(Quantile(ncc_shifted, 0.5), Quantile(ncc_true, 0.5) - 0.2);
  EXPECT_LE(Quantile(surface_mm, 0.5), 0.4);
  EXPECT_LE(Quantile(surface_mm, 0.9), 1.5);
}

TEST(SynthTest, SameSeedSameBytes) {
  SynthOptions o = Small(SynthKind::kRandom, 6, 320, 180);
  SynthRenderer a(o), b(o);
  EXPECT_EQ(a.GroundTruthJson().dump(), b.GroundTruthJson().dump());
  for (size_t i = 0; i < a.size(); i += 2) {
    const SynthStereoImages x = a.RenderFrame(i), y = b.RenderFrame(i);
    EXPECT_EQ(cv::norm(x.left, y.left, cv::NORM_INF), 0) << "frame " << i;
    EXPECT_EQ(cv::norm(x.right, y.right, cv::NORM_INF), 0) << "frame " << i;
  }
  o.seed = 2;
  SynthRenderer c(o);
  EXPECT_NE(a.GroundTruthJson().dump(), c.GroundTruthJson().dump());
  EXPECT_GT(cv::norm(a.RenderFrame(0).left, c.RenderFrame(0).left, cv::NORM_L1), 0);
}

TEST(SynthTest, RandomFramesFlagsAreHonest) {
  SynthRenderer renderer(Small(SynthKind::kRandom, 40, 320, 180));
  const StereoCalibration& calib = renderer.calibration();
  int occluded = 0, absent = 0, checked_occluded = 0, checked_absent = 0;
  for (size_t i = 0; i < renderer.size(); ++i) {
    const SynthFrameTruth& f = renderer.frame(i);
    const double distance = (f.left_from_object * renderer.object().Centre()).norm();
    EXPECT_GE(distance, 0.29);
    EXPECT_LE(distance, 1.01);
    if (!f.object_present) {
      ++absent;
      EXPECT_FALSE(f.occluded);
      EXPECT_EQ(f.object_pixels, 0);
      if (checked_absent++ < 2) {
        // Nothing of the object is drawn; putting it back changes exactly its pixels.
        const SynthStereoImages img = renderer.RenderFrame(i);
        EXPECT_EQ(cv::countNonZero(img.left_labels == kSynthObject), 0);
        EXPECT_EQ(cv::countNonZero(img.right_labels == kSynthObject), 0);
        SynthFrameTruth with = f;
        with.object_present = true;
        const SynthStereoImages back = renderer.Render(with);
        const cv::Mat object_mask = back.left_labels == kSynthObject;
        ASSERT_GT(cv::countNonZero(object_mask), 200);
        cv::Mat diff;
        cv::absdiff(img.left, back.left, diff);
        cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
        cv::Mat grown;
        cv::dilate(object_mask, grown, cv::Mat(), cv::Point(-1, -1), 2);
        EXPECT_GT(cv::mean(diff, object_mask)[0], 8.0) << "frame " << i;
        EXPECT_EQ(cv::countNonZero(diff & ~grown), 0) << "frame " << i;
      }
      continue;
    }
    // The object is fully inside the left image.
    for (const cv::Point2d& p :
         Project(calib.left, f.left_from_object, ObjectCorners(renderer.object()))) {
      EXPECT_TRUE(p.x >= 0 && p.y >= 0 && p.x < calib.left.width && p.y < calib.left.height)
          << "frame " << i;
    }
    EXPECT_GT(f.object_pixels, 0);
    if (!f.occluded) {
      EXPECT_LT(f.occluded_fraction, 0.06) << "frame " << i;
      continue;
    }
    ++occluded;
    EXPECT_GE(f.occluded_fraction, 0.15) << "frame " << i;
    EXPECT_LE(f.occluded_fraction, 0.45) << "frame " << i;
    // The occluder is between the camera and the object.
    const double occluder_depth =
        (f.left_from_object * f.occluder.object_from_box).translation().z();
    double nearest_object_depth = 1e9;
    for (const auto& c : ObjectCorners(renderer.object())) {
      nearest_object_depth = std::min(nearest_object_depth, (f.left_from_object * c).z());
    }
    EXPECT_LT(occluder_depth + 0.5 * f.occluder.size_m.z(), nearest_object_depth) << "frame " << i;
    if (checked_occluded++ < 3) {
      // The pixels it hides are object pixels when it is taken away, and as many as the truth says.
      const SynthStereoImages img = renderer.RenderFrame(i);
      SynthFrameTruth without = f;
      without.occluded = false;
      const SynthStereoImages clear = renderer.Render(without);
      const int object_clear = cv::countNonZero(clear.left_labels == kSynthObject);
      const int hidden = cv::countNonZero((clear.left_labels == kSynthObject) &
                                          (img.left_labels == kSynthOccluder));
      ASSERT_GT(object_clear, 0);
      const double measured = static_cast<double>(hidden) / object_clear;
      std::printf("frame %zu: occluded_fraction %.3f, measured from the images %.3f\n", i,
                  f.occluded_fraction, measured);
      EXPECT_NEAR(measured, f.occluded_fraction, 0.04) << "frame " << i;
    }
  }
  EXPECT_EQ(occluded, 8);  // 20% of 40
  EXPECT_EQ(absent, 6);    // 15% of 40
  EXPECT_EQ(renderer.distractors().size(), 4u);
}

TEST(SynthTest, ApproachDescendsTowardsTheObject) {
  SynthRenderer renderer(Small(SynthKind::kApproach, 30, 320, 180));
  ASSERT_EQ(renderer.size(), 30u);
  double last = 1e9;
  for (size_t i = 0; i < renderer.size(); ++i) {
    const SynthFrameTruth& f = renderer.frame(i);
    const Eigen::Vector3d camera = f.left_from_object.inverse().translation();
    const double distance = (camera - renderer.object().Centre()).norm();
    EXPECT_LE(distance, last + 1e-9);
    last = distance;
    EXPECT_TRUE(f.object_present);
    EXPECT_FALSE(f.occluded);
    EXPECT_GT(f.object_pixels, 0);
    EXPECT_LT(f.occluded_fraction, 0.05) << "frame " << i;
    EXPECT_GT(camera.z(), 0.1);
  }
  EXPECT_NEAR((renderer.frame(0).left_from_object * renderer.object().Centre()).norm(), 1.0, 1e-6);
  EXPECT_NEAR(last, 0.3, 1e-6);
  EXPECT_GT(renderer.frame(29).object_pixels, 5 * renderer.frame(0).object_pixels);
}

TEST(SynthTest, PlainBoxHasNoTexture) {
  SynthOptions o = Small(SynthKind::kModel, 4);
  o.noise_sigma = 0;
  auto texture = [&](SynthObjectKind object) {
    o.object = object;
    SynthRenderer r(o);
    const SynthStereoImages img = r.RenderFrame(1);
    cv::Mat mask;
    cv::erode(img.left_labels == kSynthObject, mask, cv::Mat(), cv::Point(-1, -1), 3);
    const cv::Mat grad = GradientMagnitude(GrayFloat(img.left));
    // Gradient inside the object away from its edges, excluding the few face edges.
    std::vector<double> values;
    for (int y = 0; y < grad.rows; ++y) {
      for (int x = 0; x < grad.cols; ++x) {
        if (mask.at<uint8_t>(y, x)) values.push_back(grad.at<float>(y, x));
      }
    }
    return Quantile(values, 0.75);
  };
  const double plain = texture(SynthObjectKind::kPlainBox),
               textured = texture(SynthObjectKind::kBox);
  std::printf("gradient 75th percentile inside the object: plainbox %.2f, box %.2f\n", plain,
              textured);
  EXPECT_LT(plain, 1.0);
  EXPECT_GT(textured, 20.0);
}

TEST(SynthTest, CanSilhouetteMatchesProjection) {
  if (!CanLabelAvailable()) GTEST_SKIP() << "../shared/data/textures (can label) not found";
  SynthOptions o = Small(SynthKind::kModel, 8);
  o.object = SynthObjectKind::kCan;
  SynthRenderer renderer(o);
  const SynthObject& can = renderer.object();
  std::vector<double> offsets, edge_peaks;
  for (size_t i : {0u, 3u}) {
    const SynthFrameTruth& f = renderer.frame(i);
    const Eigen::Vector3d c = f.left_from_object.inverse().translation();
    const cv::Mat grad = GradientMagnitude(GrayFloat(renderer.RenderFrame(i).left));
    // The two vertical lines where the view grazes the cylinder.
    const double rho = std::hypot(c.x(), c.y()), base = std::atan2(c.y(), c.x());
    for (double sign : {-1.0, 1.0}) {
      const double phi = base + sign * std::acos(can.radius_m / rho);
      const Eigen::Vector3d p(can.radius_m * std::cos(phi), can.radius_m * std::sin(phi), 0);
      edge_peaks.push_back(
          std::abs(EdgePeak(grad, renderer.calibration().left, f.left_from_object, p,
                            p + Eigen::Vector3d(0, 0, can.height_m), &offsets)));
    }
  }
  ASSERT_GT(offsets.size(), 40u);
  std::vector<double> abs_offsets;
  for (double v : offsets) abs_offsets.push_back(std::abs(v));
  const double worst_edge = *std::max_element(edge_peaks.begin(), edge_peaks.end());
  std::printf(
      "can silhouette: %zu samples, per-sample |offset| median %.3f px, 75%% %.3f px; "
      "edge-averaged worst %.3f px\n",
      offsets.size(), Quantile(abs_offsets, 0.5), Quantile(abs_offsets, 0.75), worst_edge);
  EXPECT_LE(Quantile(abs_offsets, 0.5), 0.3);
  EXPECT_LE(Quantile(abs_offsets, 0.75), 1.0);
  EXPECT_LE(worst_edge, 0.75);
}

// Turntable: the rig stands still in the room, the object (and its disc) turns about the vertical
// axis through its base centre by orbit_span_deg / frames per frame.
TEST(SynthTest, TurntableTurnsTheObjectAboutItsBaseAxisUnderAFixedRig) {
  SynthRenderer renderer(Small(SynthKind::kTurntable, 8, 320, 180));
  ASSERT_TRUE(renderer.moving_object());
  ASSERT_EQ(renderer.size(), 8u);
  const Eigen::Isometry3d room_from_left = renderer.left_from_room().inverse();
  const Eigen::Vector3d axis_low = renderer.frame(0).left_from_object * Eigen::Vector3d(0, 0, 0);
  const Eigen::Vector3d axis_high = renderer.frame(0).left_from_object * Eigen::Vector3d(0, 0, 0.1);
  double worst_axis_m = 0, worst_tilt = 0, worst_step_deg = 0, worst_lift_m = 0;
  double previous_yaw = 0, previous_azimuth = 0;
  for (size_t i = 0; i < renderer.size(); ++i) {
    const SynthFrameTruth& f = renderer.frame(i);
    // The object's pose in the room, from the constant rig pose and the frame's camera pose.
    const Eigen::Isometry3d room_from_object = room_from_left * f.left_from_object;
    EXPECT_LT((room_from_object.matrix() - f.room_from_object.matrix()).cwiseAbs().maxCoeff(),
              1e-12);
    worst_tilt =
        std::max(worst_tilt, (room_from_object.linear().col(2) - Eigen::Vector3d::UnitZ()).norm());
    worst_lift_m = std::max(
        worst_lift_m,
        (room_from_object.translation() - Eigen::Vector3d(0, 0, kSynthDiscThicknessM)).norm());
    // The turning axis stays put in the camera.
    worst_axis_m =
        std::max({worst_axis_m, (f.left_from_object * Eigen::Vector3d(0, 0, 0) - axis_low).norm(),
                  (f.left_from_object * Eigen::Vector3d(0, 0, 0.1) - axis_high).norm()});
    const double yaw = std::atan2(room_from_object.linear()(1, 0), room_from_object.linear()(0, 0));
    // Seen from the object, the camera goes round at the model kind's radius and elevation.
    const Eigen::Vector3d camera = f.left_from_object.inverse().translation();
    const Eigen::Vector3d from_centre = camera - renderer.object().Centre();
    EXPECT_NEAR(from_centre.norm(), 0.5, 1e-9);
    EXPECT_NEAR(std::asin(from_centre.z() / from_centre.norm()) * 180 / CV_PI, 35, 1e-9);
    const double azimuth = std::atan2(camera.y(), camera.x());
    if (i > 0) {
      const double step = std::remainder(yaw - previous_yaw, 2 * CV_PI) * 180 / CV_PI;
      const double seen = std::remainder(azimuth - previous_azimuth, 2 * CV_PI) * 180 / CV_PI;
      worst_step_deg = std::max({worst_step_deg, std::abs(step + 45), std::abs(seen - 45)});
    }
    previous_yaw = yaw;
    previous_azimuth = azimuth;
  }
  std::printf(
      "turntable: axis moves %.2g m in the camera, tilt %.2g, lift error %.2g m, worst turn "
      "step error %.2g deg (expected -45 deg per frame)\n",
      worst_axis_m, worst_tilt, worst_lift_m, worst_step_deg);
  EXPECT_LT(worst_axis_m, 1e-12);
  EXPECT_LT(worst_tilt, 1e-12);
  EXPECT_LT(worst_lift_m, 1e-12);
  EXPECT_LT(worst_step_deg, 1e-9);
  // gt.json: the constant room pose, each frame's object pose in the room, the scene key.
  const nlohmann::json gt = renderer.GroundTruthJson();
  EXPECT_EQ(gt["scene"], "moving-object");
  ASSERT_TRUE(gt.contains("T_left_from_room"));
  Eigen::Matrix4d left_from_room;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) left_from_room(r, c) = gt["T_left_from_room"][r][c];
  }
  EXPECT_LT((left_from_room - renderer.left_from_room().matrix()).cwiseAbs().maxCoeff(), 1e-15);
  for (const auto& fj : gt["frames"]) {
    Eigen::Matrix4d left_from_object, room_from_object;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) {
        left_from_object(r, c) = fj["T_left_from_object"][r][c];
        room_from_object(r, c) = fj["T_room_from_object"][r][c];
      }
    }
    EXPECT_LT((left_from_room * room_from_object - left_from_object).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_EQ(gt["distractors"].size(), 4u);
  EXPECT_TRUE(gt["distractors"][0].contains("T_room_from_box"));
  const nlohmann::json model =
      SynthRenderer(Small(SynthKind::kModel, 2, 160, 96)).GroundTruthJson();
  EXPECT_EQ(model["scene"], "static-object");
  EXPECT_FALSE(model.contains("T_left_from_room"));
  EXPECT_FALSE(model["frames"][0].contains("T_room_from_object"));
}

// Points just inside the box's corners project (cv::projectPoints, calibration, left_from_object)
// onto pixels labelled object, and points on the disc's front rim onto the disc, while it turns.
TEST(SynthTest, TurntableObjectProjectsOntoItsPixels) {
  SynthRenderer renderer(Small(SynthKind::kTurntable, 8, 480, 270));
  const StereoCalibration& calib = renderer.calibration();
  const SynthObject& box = renderer.object();
  int object_hits = 0, object_points = 0, disc_hits = 0, disc_points = 0;
  for (size_t i = 0; i < renderer.size(); i += 2) {
    const SynthFrameTruth& f = renderer.frame(i);
    const SynthStereoImages images = renderer.RenderFrame(i);
    for (int cam = 0; cam < 2; ++cam) {
      const Eigen::Isometry3d cam_from_object =
          cam == 0 ? f.left_from_object : RightFromObject(calib, f.left_from_object);
      const cv::Mat& labels = cam == 0 ? images.left_labels : images.right_labels;
      std::vector<Eigen::Vector3d> inside;
      for (const auto& c : ObjectCorners(box))
        inside.push_back(box.Centre() + 0.9 * (c - box.Centre()));
      for (const cv::Point2d& p :
           Project(cam == 0 ? calib.left : calib.right, cam_from_object, inside)) {
        ++object_points;
        object_hits += labels.at<uint8_t>(cv::Point(cvRound(p.x), cvRound(p.y))) == kSynthObject;
      }
      // The disc's rim nearest to the rig and to either side, in the room (it turns with the
      // object, so in the object frame these points go round).
      std::vector<Eigen::Vector3d> rim;
      for (double deg : {-90.0, -45.0, -135.0, 0.0, 180.0}) {
        const Eigen::Vector3d in_room(0.9 * kSynthDiscRadiusM * std::cos(deg * CV_PI / 180),
                                      0.9 * kSynthDiscRadiusM * std::sin(deg * CV_PI / 180),
                                      kSynthDiscThicknessM);
        rim.push_back(f.room_from_object.inverse() * in_room);
      }
      for (const cv::Point2d& p :
           Project(cam == 0 ? calib.left : calib.right, cam_from_object, rim)) {
        ++disc_points;
        disc_hits += labels.at<uint8_t>(cv::Point(cvRound(p.x), cvRound(p.y))) == kSynthSupport;
      }
    }
    // The label image agrees with the frame's measured object pixels (majority of 4 rays vs the
    // first ray of each pixel).
    const int labelled = cv::countNonZero(images.left_labels == kSynthObject);
    EXPECT_NEAR(labelled, f.object_pixels, 0.03 * f.object_pixels) << "frame " << i;
  }
  std::printf(
      "turntable: %d/%d inner corner points on object pixels, %d/%d rim points on disc pixels\n",
      object_hits, object_points, disc_hits, disc_points);
  EXPECT_EQ(object_hits, object_points);
  EXPECT_EQ(disc_hits, disc_points);
}

// Most of the image is room that does not change at all between two frames (no noise, no
// exposure change), while the object's pixels do.
TEST(SynthTest, TurntableRoomStandsStillWhileTheObjectTurns) {
  SynthOptions o = Small(SynthKind::kTurntable, 8, 320, 180);
  o.noise_sigma = 0;
  o.exposure_jitter = 0;
  SynthRenderer renderer(o);
  ASSERT_FALSE(renderer.frame(0).mover_present);
  ASSERT_FALSE(renderer.frame(1).mover_present);
  const SynthStereoImages a = renderer.RenderFrame(0), b = renderer.RenderFrame(1);
  auto room = [](const cv::Mat& labels) {
    return (labels == kSynthFloor) | (labels == kSynthDistractor);
  };
  cv::Mat diff;
  cv::absdiff(a.left, b.left, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  const cv::Mat room_both = room(a.left_labels) & room(b.left_labels);
  const cv::Mat still = room_both & (diff == 0);
  const double total = a.left.rows * a.left.cols;
  const double still_fraction = cv::countNonZero(still) / total;
  const double room_unchanged =
      static_cast<double>(cv::countNonZero(still)) / std::max(1, cv::countNonZero(room_both));
  const cv::Mat object = a.left_labels == kSynthObject;
  const double object_changed = static_cast<double>(cv::countNonZero(object & (diff > 10))) /
                                std::max(1, cv::countNonZero(object));
  const cv::Mat disc = (a.left_labels == kSynthSupport) & (b.left_labels == kSynthSupport);
  const double disc_changed = static_cast<double>(cv::countNonZero(disc & (diff > 10))) /
                              std::max(1, cv::countNonZero(disc));
  const double object_overlap =
      static_cast<double>(cv::countNonZero(object & (b.left_labels == kSynthObject))) /
      cv::countNonZero(object | (b.left_labels == kSynthObject));
  std::printf(
      "turntable frames 0 and 1: %.1f%% of the image is unchanged room (%.2f%% of the room pixels "
      "unchanged); object %.1f%% of the image, %.1f%% of its pixels changed, silhouette IoU "
      "%.2f; disc %.1f%% changed\n",
      100 * still_fraction, 100 * room_unchanged, 100 * cv::countNonZero(object) / total,
      100 * object_changed, object_overlap, 100 * disc_changed);
  EXPECT_GT(still_fraction, 0.3);
  EXPECT_GT(room_unchanged, 0.98);
  EXPECT_GT(object_changed, 0.5);
  EXPECT_LT(object_overlap, 0.9);
  EXPECT_GT(disc_changed, 0.3);
  EXPECT_GT(cv::countNonZero(a.left_labels == kSynthDistractor), 0.02 * total);
}

// The "hand" is in the scene in part of the frames only, moves through the view (neither with
// the room nor with the object) and hides little of the object.
TEST(SynthTest, TurntableMoverPassesThroughSomeFrames) {
  SynthRenderer renderer(Small(SynthKind::kTurntable, 12, 320, 180));
  std::vector<cv::Point2d> centroids;
  std::vector<Eigen::Vector3d> in_room, in_object;
  int with_mover = 0;
  double worst_occlusion = 0;
  for (size_t i = 0; i < renderer.size(); ++i) {
    const SynthFrameTruth& f = renderer.frame(i);
    worst_occlusion = std::max(worst_occlusion, f.occluded_fraction);
    const cv::Mat labels = renderer.RenderFrame(i).left_labels;
    const cv::Mat mover = labels == kSynthMover;
    const int pixels = cv::countNonZero(mover);
    if (!f.mover_present) {
      EXPECT_EQ(pixels, 0) << "frame " << i;
      continue;
    }
    ++with_mover;
    in_room.push_back(f.mover.object_from_box.translation());
    in_object.push_back(f.room_from_object.inverse() * f.mover.object_from_box.translation());
    if (pixels < 50) continue;
    const cv::Moments m = cv::moments(mover, true);
    centroids.emplace_back(m.m10 / m.m00, m.m01 / m.m00);
  }
  ASSERT_GE(centroids.size(), 2u);
  double longest_px = 0;
  for (size_t k = 1; k < centroids.size(); ++k) {
    longest_px = std::max(longest_px, cv::norm(centroids[k] - centroids[0]));
  }
  const double room_m = (in_room.back() - in_room.front()).norm();
  const double object_m = (in_object.back() - in_object.front()).norm();
  std::printf(
      "turntable mover: in %d of %zu frames, visible in %zu, its image centroid moves up to %.0f "
      "px, %.2f m in the room, %.2f m in the object frame; worst occluded fraction %.3f\n",
      with_mover, renderer.size(), centroids.size(), longest_px, room_m, object_m, worst_occlusion);
  EXPECT_GE(with_mover, 3);
  EXPECT_LE(with_mover, 6);
  EXPECT_GT(longest_px, 30);
  EXPECT_GT(room_m, 0.2);
  EXPECT_GT(object_m, 0.2);
  EXPECT_LT(worst_occlusion, 0.1);
}

// synth.turntable_room_dominates: the object is small, the static room fills the image.
TEST(SynthTest, TurntableRoomDominatesMakesTheObjectSmall) {
  SynthOptions o = Small(SynthKind::kTurntable, 4, 320, 180);
  const SynthRenderer near(o);
  o.turntable_room_dominates = true;
  const SynthRenderer far(o);
  const cv::Mat labels = far.RenderFrame(0).left_labels;
  const double total = labels.rows * labels.cols;
  const double room =
      cv::countNonZero((labels == kSynthFloor) | (labels == kSynthDistractor)) / total;
  std::printf(
      "room dominates: object %d px (default %d px), room %.1f%% of the image, %zu distractors\n",
      far.frame(0).object_pixels, near.frame(0).object_pixels, 100 * room,
      far.distractors().size());
  EXPECT_LT(far.frame(0).object_pixels, 0.25 * near.frame(0).object_pixels);
  EXPECT_GT(room, 0.9);
  EXPECT_EQ(far.distractors().size(), 8u);
  EXPECT_NEAR((far.frame(0).left_from_object * far.object().Centre()).norm(), 1.2, 1e-9);
  std::string error;
  o.kind = SynthKind::kModel;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("turntable_room_dominates"), std::string::npos);
}

TEST(SynthTest, TurntableSameSeedSameBytes) {
  const SynthOptions o = Small(SynthKind::kTurntable, 8, 160, 96);
  SynthRenderer a(o), b(o);
  EXPECT_EQ(a.GroundTruthJson().dump(), b.GroundTruthJson().dump());
  for (size_t i : {0u, 3u}) {
    const SynthStereoImages x = a.RenderFrame(i), y = b.RenderFrame(i);
    EXPECT_EQ(cv::norm(x.left, y.left, cv::NORM_INF), 0) << "frame " << i;
    EXPECT_EQ(cv::norm(x.right_labels, y.right_labels, cv::NORM_INF), 0) << "frame " << i;
  }
}

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(SynthTest, WritesTheCaptureLayoutAtomically) {
  const fs::path root =
      fs::temp_directory_path() / ("aerograsp_synth_test_" + std::to_string(::getpid()));
  fs::remove_all(root);
  SynthOptions o = Small(SynthKind::kRandom, 5, 160, 96);
  o.format = ImageFormat::kJpg;
  const fs::path out = root / "cap", again = root / "again";
  const SynthCaptureSummary s = RenderSynthCapture(o, out.string(), false, nullptr);
  EXPECT_EQ(s.frames, 5);
  const StereoCalibration read = ReadCalibrationYaml((out / "calibration.yaml").string());
  const StereoCalibration truth = MakeSynthCalibration(o);
  EXPECT_EQ(read.left.width, 160);
  EXPECT_NEAR(read.left.fx, truth.left.fx, 1e-9);
  EXPECT_NEAR(read.right.cx, truth.right.cx, 1e-9);
  EXPECT_NEAR(read.right_from_left_t[0], truth.right_from_left_t[0], 1e-12);
  EXPECT_NEAR(cv::norm(read.right_from_left_R, truth.right_from_left_R), 0, 1e-12);
  std::ifstream gt_file(out / "gt.json");
  const nlohmann::json gt = nlohmann::json::parse(gt_file);
  EXPECT_EQ(gt["kind"], "random");
  EXPECT_EQ(gt["object"]["kind"], "box");
  ASSERT_EQ(gt["frames"].size(), 5u);
  for (const auto& f : gt["frames"]) {
    const std::string name = f["name"];
    EXPECT_EQ(name.size(), 10u);
    EXPECT_TRUE(fs::is_regular_file(out / "left" / name)) << name;
    EXPECT_TRUE(fs::is_regular_file(out / "right" / name)) << name;
    EXPECT_EQ(f["T_left_from_object"].size(), 4u);
  }
  // The capture reader pairs the images by name and reads the calibration we wrote.
  const std::unique_ptr<Capture> capture = Capture::Open(out.string());
  ASSERT_EQ(capture->size(), 5u);
  for (size_t i = 0; i < capture->size(); ++i)
    EXPECT_EQ(capture->frame_name(i), gt["frames"][i]["name"]);
  const StereoFrame frame = capture->Read(2);
  EXPECT_EQ(frame.left.cols, 160);
  EXPECT_EQ(frame.right.rows, 96);
  EXPECT_NEAR(capture->calibration().BaselineM(), truth.BaselineM(), 1e-9);
  // Same options, same bytes.
  RenderSynthCapture(o, again.string(), false, nullptr);
  for (const char* file : {"calibration.yaml", "gt.json", "left/000003.jpg", "right/000004.jpg"}) {
    EXPECT_EQ(ReadBytes(out / file), ReadBytes(again / file)) << file;
  }
  // A non-empty folder is refused unless overwriting; nothing temporary is left behind.
  EXPECT_THROW(RenderSynthCapture(o, out.string(), false, nullptr), Error);
  Progress cancelled;
  cancelled.RequestCancel();
  EXPECT_THROW(RenderSynthCapture(o, out.string(), true, &cancelled), CancelledError);
  EXPECT_TRUE(fs::is_regular_file(out / "gt.json"));
  o.seed = 7;
  RenderSynthCapture(o, out.string(), true, nullptr);
  EXPECT_NE(ReadBytes(out / "gt.json"), ReadBytes(again / "gt.json"));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(root)) entries += e.is_directory() ? 1 : 0;
  EXPECT_EQ(entries, 2);
  fs::remove_all(root);
}

}  // namespace
}  // namespace aerograsp
