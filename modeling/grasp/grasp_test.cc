#include "modeling/grasp/grasp.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <filesystem>

#include "io/capture.h"
#include "io/error.h"
#include "io/options.h"
#include "modeling/build.h"
#include "modeling/synth/synth.h"

namespace aerograsp {
namespace {

// Points on the five faces of the synth box the cameras can see (not the bottom, which stands on
// the floor), every `step` metres, with Gaussian noise of `sigma` metres along the face normal.
std::vector<Eigen::Vector3d> SampleBoxFaces(const Eigen::Vector3d& size, double step, double sigma,
                                            int seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, sigma);
  const Eigen::Vector3d h = 0.5 * size;
  std::vector<Eigen::Vector3d> points;
  auto grid = [&](int axis, double value) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const Eigen::Vector3d lo(-h.x(), -h.y(), 0), hi(h.x(), h.y(), size.z());
    for (double a = lo[u]; a <= hi[u] + 1e-9; a += step) {
      for (double b = lo[v]; b <= hi[v] + 1e-9; b += step) {
        Eigen::Vector3d p;
        p[axis] = value + noise(rng);
        p[u] = a;
        p[v] = b;
        points.push_back(p);
      }
    }
  };
  grid(0, -h.x());
  grid(0, h.x());
  grid(1, -h.y());
  grid(1, h.y());
  grid(2, size.z());
  return points;
}

// The box as the camera sees it at the end of the rendered approach (samples/box_approach frame
// 000029: 30 deg down onto the box), moved to where the arm can reach: the box centre at
// arm-frame (0.1, 0, 0.3) m, i.e. in front of and slightly right of the camera.
Eigen::Matrix4d GraspReadyCameraFromObject(const ArmOptions& arm, const Eigen::Vector3d& centre) {
  Eigen::Matrix3d R;
  R << -0.9960475214501194, 0.08526374920250997, 0.02488831221688998,  //
      0.061499061338313996, 0.8641974852656722, -0.4993801877477667,   //
      -0.06408744391517114, -0.49587579042782465, -0.8660254037844386;
  const Eigen::Matrix4d camera_from_arm = arm.CameraFromArm();
  const Eigen::Vector3d centre_in_camera =
      camera_from_arm.block<3, 3>(0, 0) * Eigen::Vector3d(0.1, 0, 0.3) +
      camera_from_arm.block<3, 1>(0, 3);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = R;
  T.block<3, 1>(0, 3) = centre_in_camera - R * centre;
  return T;
}

TEST(GraspSuggest, TopSuggestionOnTheTrueBoxGripsOppositeFacesAtTheBoxWidth) {
  const SynthObject box = MakeSynthObject(SynthObjectKind::kBox);
  ASSERT_NEAR(box.size_m.x(), 0.16, 1e-12);
  ASSERT_NEAR(box.size_m.y(), 0.10, 1e-12);
  const std::vector<Eigen::Vector3d> points = SampleBoxFaces(box.size_m, 0.003, 0.0005, 5);
  GraspSuggestOptions options;  // 0.12 m opening: only the 0.10 m sides fit.
  const ArmOptions arm;
  const Eigen::Matrix4d camera_from_object = GraspReadyCameraFromObject(arm, box.Centre());
  const GraspSuggestResult result =
      SuggestGrasps(points, options, nullptr, &camera_from_object, arm);
  ASSERT_FALSE(result.suggestions.empty());
  EXPECT_GT(result.antipodal_pairs, 100);
  const GraspSuggestion& top = result.suggestions[0];
  std::printf(
      "top of %zu: width %.2f mm, contacts y %.2f / %.2f mm, cone %.1f deg, centre off "
      "%.1f mm, score %.3f, joints %.1f %.1f %.1f deg; %d contacts, %d pairs, %.2f s\n",
      result.suggestions.size(), 1000 * top.width_m, 1000 * top.contact_a.y(),
      1000 * top.contact_b.y(), top.cone_angle_deg,
      1000 * (top.grasp.position_in_object - box.Centre()).norm(), top.score.total,
      top.arm.theta1_rad * 180 / M_PI, top.arm.theta2_rad * 180 / M_PI,
      top.arm.theta3_rad * 180 / M_PI, result.contact_candidates, result.antipodal_pairs,
      result.seconds);

  // Contacts on the two y faces, on opposite sides.
  EXPECT_NEAR(std::abs(top.contact_a.y()), 0.05, 0.002);
  EXPECT_NEAR(std::abs(top.contact_b.y()), 0.05, 0.002);
  EXPECT_LT(top.contact_a.y() * top.contact_b.y(), 0);
  EXPECT_NEAR(top.width_m, box.size_m.y(), 0.002);
  EXPECT_GT(std::abs(top.grasp.closing_in_object.y()), 0.97);
  // Outward normals of the contacts: the faces' normals.
  EXPECT_GT(std::abs(top.normal_a.y()), 0.97);
  EXPECT_LT(top.normal_a.dot(top.normal_b), -0.9);
  // From above, near the centre of mass, with the opening that fits the box plus clearance.
  EXPECT_LT(top.grasp.approach_in_object.z(), -0.97);
  EXPECT_LT((top.grasp.position_in_object - box.Centre()).norm(), 0.015);
  EXPECT_NEAR(top.grasp.opening_width_m, 0.10 + 2 * options.finger_clearance_m, 0.002);
  EXPECT_LE(top.grasp.opening_width_m, options.gripper.max_opening_m);
  EXPECT_GT(top.grasp.quality, 0.6);
  EXPECT_NO_THROW(top.grasp.Validate());
  // Reachable by the configured arm, and every suggestion checked.
  EXPECT_TRUE(top.arm.reachable) << top.arm.reason;
  EXPECT_TRUE(GraspReach(top.grasp, camera_from_object, arm).reachable);
  // The gripper stays above the support plane.
  for (const Eigen::Vector3d& c : GripperCornersInObject(top.grasp, options.gripper)) {
    EXPECT_GE(c.z(), options.plane_clearance_m - 1e-12);
  }
  // Ranked, named, and no two near-duplicates.
  for (size_t i = 1; i < result.suggestions.size(); ++i) {
    EXPECT_GE(result.suggestions[i - 1].score.total, result.suggestions[i].score.total);
    EXPECT_EQ(result.suggestions[i].grasp.name, "suggested-" + std::to_string(i + 1));
  }
}

TEST(GraspSuggest, WiderGripperPrefersTheBoxCentreAndNarrowGripperFindsNothing) {
  const SynthObject box = MakeSynthObject(SynthObjectKind::kBox);
  const std::vector<Eigen::Vector3d> points = SampleBoxFaces(box.size_m, 0.004, 0.0005, 6);
  GraspSuggestOptions wide;
  wide.gripper.max_opening_m = 0.2;  // Both the 0.10 and the 0.16 m sides fit now.
  wide.top = 20;
  const GraspSuggestResult r = SuggestGrasps(points, wide);
  ASSERT_FALSE(r.suggestions.empty());
  bool saw_x = false;
  for (const GraspSuggestion& s : r.suggestions) {
    if (std::abs(s.grasp.closing_in_object.x()) > 0.97) {
      saw_x = true;
      EXPECT_NEAR(s.width_m, box.size_m.x(), 0.002);
    }
  }
  EXPECT_TRUE(saw_x) << "the 0.16 m sides should give suggestions with a 0.2 m gripper";
  EXPECT_NEAR(r.suggestions[0].width_m, box.size_m.y(), 0.002);  // Wider margin wins.

  GraspSuggestOptions narrow;
  narrow.gripper.max_opening_m = 0.06;  // Narrower than every side of the box but its height,
  const GraspSuggestResult none = SuggestGrasps(points, narrow);  // and the bottom is unseen.
  EXPECT_TRUE(none.suggestions.empty());
}

TEST(GraspSuggest, LowFrictionNarrowsTheConeAndUnreachablePosesAreDropped) {
  const SynthObject box = MakeSynthObject(SynthObjectKind::kBox);
  const std::vector<Eigen::Vector3d> points = SampleBoxFaces(box.size_m, 0.004, 0.0005, 7);
  GraspSuggestOptions high, low;
  high.friction = 0.8;
  low.friction = 0.1;
  const GraspSuggestResult rh = SuggestGrasps(points, high);
  const GraspSuggestResult rl = SuggestGrasps(points, low);
  EXPECT_GT(rh.antipodal_pairs, 2 * rl.antipodal_pairs);
  for (const GraspSuggestion& s : rl.suggestions) {
    EXPECT_LE(s.cone_angle_deg, std::atan(0.1) * 180 / M_PI + 1e-9);
  }
  // The object far behind the arm: nothing reachable.
  Eigen::Matrix4d far = Eigen::Matrix4d::Identity();
  far(2, 3) = 3.0;
  const ArmOptions arm;
  const GraspSuggestResult rf = SuggestGrasps(points, high, nullptr, &far, arm);
  EXPECT_TRUE(rf.suggestions.empty());
  EXPECT_GT(rf.rejected_reach, 0);
}

TEST(GraspSuggest, NormalsArePlaneNormalsPointingOutwards) {
  const SynthObject box = MakeSynthObject(SynthObjectKind::kBox);
  const std::vector<Eigen::Vector3d> points = SampleBoxFaces(box.size_m, 0.004, 0.0, 8);
  const std::vector<Eigen::Vector3d> normals = EstimateNormals(points, 0.012, 6, box.Centre());
  int checked = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    // Away from the edges: the face normal.
    if (std::abs(p.z() - 0.07) < 1e-9 && std::abs(p.x()) < 0.06 && std::abs(p.y()) < 0.03) {
      EXPECT_GT(normals[i].z(), 0.999);
      ++checked;
    }
    if (std::abs(p.y() + 0.05) < 1e-9 && std::abs(p.x()) < 0.06 && p.z() > 0.015 && p.z() < 0.055) {
      EXPECT_LT(normals[i].y(), -0.999);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(GraspSuggest, TooFewPointsAndBadOptionsThrow) {
  std::vector<Eigen::Vector3d> few(5, Eigen::Vector3d::Zero());
  EXPECT_THROW(SuggestGrasps(few, GraspSuggestOptions()), Error);
  GraspSuggestOptions bad;
  bad.friction = 0;
  std::string error;
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("grasp.friction"), std::string::npos);
  GraspSuggestOptions o;
  OptionRegistry registry;
  o.Register(&registry);
  registry.FromJson({{"grasp", {{"friction", 0.7}}}, {"gripper", {{"max_opening_m", 0.09}}}}, "t");
  EXPECT_DOUBLE_EQ(o.friction, 0.7);
  EXPECT_DOUBLE_EQ(o.gripper.max_opening_m, 0.09);
}

TEST(GripperGeometry, FingersFrameTheOpeningAndThePalmSitsBehind) {
  GripperOptions o;
  const std::vector<GripperBox> boxes = GripperBoxes(0.08, o);
  ASSERT_EQ(boxes.size(), 3u);
  // Inner faces of the fingers at +-opening/2, fingertips at z = 0.
  EXPECT_NEAR(boxes[0].centre_in_grasp.x() + 0.5 * boxes[0].size.x(), -0.04, 1e-12);
  EXPECT_NEAR(boxes[1].centre_in_grasp.x() - 0.5 * boxes[1].size.x(), 0.04, 1e-12);
  EXPECT_NEAR(boxes[0].centre_in_grasp.z() + 0.5 * boxes[0].size.z(), 0.0, 1e-12);
  EXPECT_NEAR(boxes[2].centre_in_grasp.z() + 0.5 * boxes[2].size.z(), -o.finger_length_m, 1e-12);
  // A grasp from above at height 0.05: every corner at or above the fingertips.
  const Grasp g = MakeGrasp("g", {0, 0, 0.05}, {0, 0, -1}, {1, 0, 0}, 0.08);
  for (const Eigen::Vector3d& c : GripperCornersInObject(g, o)) EXPECT_GE(c.z(), 0.05 - 1e-12);
}

TEST(GraspEdit, MakeAddRemoveAndUniqueNames) {
  Model model;
  model.name = "box";
  const Grasp g = MakeGrasp("top", {0, 0, 0.07}, {0, 0, -2}, {1, 0.01, 0}, 0.09);
  EXPECT_NEAR(g.approach_in_object.norm(), 1, 1e-12);
  EXPECT_NEAR(g.closing_in_object.dot(g.approach_in_object), 0, 1e-12);
  AddGrasp(&model, g);
  EXPECT_THROW(AddGrasp(&model, g), Error);
  EXPECT_EQ(UniqueGraspName(model, "top"), "top-2");
  EXPECT_EQ(UniqueGraspName(model, "side"), "side");
  EXPECT_EQ(FindGrasp(model, "top"), 0);
  try {
    RemoveGrasp(&model, "nope");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("grasps: top"), std::string::npos) << e.what();
  }
  RemoveGrasp(&model, "top");
  EXPECT_TRUE(model.grasps.empty());
  EXPECT_THROW(MakeGrasp("skew", {0, 0, 0}, {0, 0, -1}, {0, 0.2, -1}, 0.05), Error);
  EXPECT_THROW(MakeGrasp("zero", {0, 0, 0}, {0, 0, 0}, {1, 0, 0}, 0.05), Error);
  EXPECT_THROW(MakeGrasp("w", {0, 0, 0}, {0, 0, -1}, {1, 0, 0}, 0.0), Error);
}

TEST(GraspEdit, AimingTheAxesKeepsThemOrthonormal) {
  const Grasp g = MakeGrasp("g", {0.01, 0.02, 0.05}, {0, 0, -1}, {1, 0, 0}, 0.06);
  // The stand-off 30 deg off vertical in the x-z plane: the approach tilts by 30 deg and the
  // closing axis turns with it about y.
  const double t = 30 * M_PI / 180;
  const Eigen::Vector3d standoff =
      g.position_in_object + 0.1 * Eigen::Vector3d(std::sin(t), 0, std::cos(t));
  const Grasp a = AimGraspApproach(g, standoff);
  EXPECT_LT((a.approach_in_object - Eigen::Vector3d(-std::sin(t), 0, -std::cos(t))).norm(), 1e-12);
  EXPECT_LT((a.closing_in_object - Eigen::Vector3d(std::cos(t), 0, -std::sin(t))).norm(), 1e-12);
  EXPECT_EQ(a.position_in_object, g.position_in_object);
  EXPECT_EQ(a.opening_width_m, g.opening_width_m);
  // The closing handle anywhere above the grasp's y axis: closing = +y.
  const Grasp c = AimGraspClosing(g, g.position_in_object + Eigen::Vector3d(0, 0.05, 0.03));
  EXPECT_LT((c.closing_in_object - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
  EXPECT_EQ(c.approach_in_object, g.approach_in_object);
  EXPECT_THROW(AimGraspApproach(g, g.position_in_object), Error);
  EXPECT_THROW(AimGraspClosing(g, g.position_in_object + Eigen::Vector3d(0, 0, 0.04)), Error);
}

// The model built from the bundled sample (36 views at 35 deg elevation, 960x540) has few points
// on some faces: 11 on +x and a single one on +y below the top edge, against 137 on -y. The
// antipodal pairs of PCA normals find nothing there; the pad contacts pair the -y face with the
// +y top edge that the finger pad sweeps over.
TEST(GraspSuggest, BuiltSampleModelTopSuggestionGripsOppositeFacesAtTheBoxWidth) {
  if (!std::filesystem::exists("samples/box_orbit/calibration.yaml")) {
    GTEST_SKIP() << "samples/box_orbit missing";
  }
  const std::unique_ptr<Capture> capture = Capture::Open("samples/box_orbit");
  const BuildResult built = BuildModel(*capture, BuildOptions(), nullptr);
  const Model& model = built.model;
  const SynthObject box =
      MakeSynthObject(SynthObjectKind::kBox);  // The renderer's box: 0.16 x 0.10 x 0.07 m.
  const ArmOptions arm;
  const Eigen::Matrix4d camera_from_object = GraspReadyCameraFromObject(arm, box.Centre());
  const GraspSuggestResult r =
      SuggestGrasps(model, GraspSuggestOptions(), nullptr, &camera_from_object, arm);
  ASSERT_FALSE(r.suggestions.empty());
  const GraspSuggestion& top = r.suggestions[0];
  std::printf(
      "built sample: %zu points; top of %zu: width %.2f mm (box %.0f mm), contacts y %.1f / %.1f "
      "mm, closing (%.3f, %.3f, %.3f), cone %.1f deg, score %.3f, reachable %d; %d contacts, %d "
      "pairs, %.2f s\n",
      model.num_points(), r.suggestions.size(), 1000 * top.width_m, 1000 * box.size_m.y(),
      1000 * top.contact_a.y(), 1000 * top.contact_b.y(), top.grasp.closing_in_object.x(),
      top.grasp.closing_in_object.y(), top.grasp.closing_in_object.z(), top.cone_angle_deg,
      top.score.total, top.arm.reachable, r.contact_candidates, r.antipodal_pairs, r.seconds);
  // Opposite faces: the contacts lie on the +-y faces, one on each, closing across them.
  const double half_y = 0.5 * box.size_m.y();
  EXPECT_NEAR(std::abs(top.contact_a.y()), half_y, 0.004);
  EXPECT_NEAR(std::abs(top.contact_b.y()), half_y, 0.004);
  EXPECT_LT(top.contact_a.y() * top.contact_b.y(), 0);
  EXPECT_GT(std::abs(top.grasp.closing_in_object.y()), std::cos(10 * M_PI / 180));
  EXPECT_NEAR(top.width_m, box.size_m.y(), 0.002);
  EXPECT_TRUE(top.arm.reachable);
  // The contacts are on the box, above the support plane.
  for (const Eigen::Vector3d& c : {top.contact_a, top.contact_b}) {
    EXPECT_LT(std::abs(c.x()), 0.5 * box.size_m.x() + 0.003);
    EXPECT_GT(c.z(), 0);
    EXPECT_LT(c.z(), box.size_m.z() + 0.003);
  }
}

// A grasp moved or turned by hand is scored as the suggestions are: the top suggestion on the
// true box scores its own score again; moved along the box it keeps holding (lower centre
// score); turned to close across the 160 mm length (wider than the 120 mm gripper) or moved off
// the box it holds nothing.
TEST(GraspScore, AMovedOrTurnedGraspIsScoredAsTheSuggestionsAre) {
  const SynthObject box = MakeSynthObject(SynthObjectKind::kBox);
  const std::vector<Eigen::Vector3d> points = SampleBoxFaces(box.size_m, 0.003, 0.0005, 5);
  const GraspSuggestOptions options;
  const GraspSuggestResult result = SuggestGrasps(points, options);
  ASSERT_FALSE(result.suggestions.empty());
  const GraspSuggestion& top = result.suggestions[0];
  const GraspScore again = ScoreGrasp(points, top.grasp, options);
  std::printf(
      "top %.3f (friction %.3f, centre %.3f), scored again %.3f (friction %.3f, centre %.3f)\n",
      top.score.total, top.score.friction, top.score.centre, again.total, again.friction,
      again.centre);
  EXPECT_NEAR(again.total, top.score.total, 0.03);
  EXPECT_NEAR(again.width, top.score.width, 1e-9);
  EXPECT_NEAR(again.approach, top.score.approach, 1e-9);
  EXPECT_NEAR(again.centre, top.score.centre, 1e-9);

  Grasp moved = top.grasp;
  moved.position_in_object.x() += 0.05;  // Along the 160 mm length, still on the box.
  const GraspScore moved_score = ScoreGrasp(points, moved, options);
  EXPECT_GT(moved_score.total, 0.3);
  EXPECT_LT(moved_score.centre, again.centre - 0.1);

  Grasp turned = top.grasp;  // Closing across the length: the box does not fit.
  turned.closing_in_object = turned.approach_in_object.cross(turned.closing_in_object).normalized();
  EXPECT_LT(ScoreGrasp(points, turned, options).total, 0);

  Grasp off = top.grasp;
  off.position_in_object.x() += 0.3;  // Beside the box: nothing under the fingers.
  EXPECT_LT(ScoreGrasp(points, off, options).total, 0);
}

}  // namespace
}  // namespace aerograsp
