#include "viewer/scene.h"

#include <cstdlib>
#include <random>

#include <gtest/gtest.h>
#include <vtkCamera.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include "io/error.h"

namespace aerograsp {
namespace {

// Points on the top (z = 0.07) and the +y side of a 0.16 x 0.10 x 0.07 box, one view, one grasp.
Model SmallModel() {
  Model m;
  m.name = "box";
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int i = 0; i < 400; ++i) {
    if (i % 2) {
      m.points_in_object.emplace_back(0.08f * u(rng), 0.05f * u(rng), 0.07f);
    } else {
      m.points_in_object.emplace_back(0.08f * u(rng), 0.05f, 0.035f + 0.035f * u(rng));
    }
    m.colors.push_back({uint8_t(i % 255), 100, 200});
    m.observation_counts.push_back(1 + i % 7);
  }
  m.bbox_min_in_object = {-0.08, -0.05, 0};
  m.bbox_max_in_object = {0.08, 0.05, 0.07};
  m.camera = {640, 360, 400, 320, 180, 0.12};
  ModelingView v;
  v.cam_from_object << 1, 0, 0, 0, 0, -1, 0, 0.02, 0, 0, -1, 0.5, 0, 0, 0, 1;
  m.views.push_back(v);
  return m;
}

bool HaveDisplay() { return std::getenv("DISPLAY") != nullptr; }

TEST(ModelScene, PicksTheModelPointUnderTheCursorAndNothingElse) {
  if (!HaveDisplay()) GTEST_SKIP() << "no DISPLAY: run under xvfb-run";
  const Model model = SmallModel();
  ModelScene scene;
  scene.SetModel(model);
  EXPECT_EQ(scene.num_points(), 400);
  EXPECT_EQ(scene.num_frustums(), 1);
  GripperOptions gripper;
  const Grasp g = MakeGrasp("g", {0, 0, 0.035}, {0, 0, -1}, {0, 1, 0}, 0.11);
  scene.SetGrasps({g}, 0, gripper);
  EXPECT_EQ(scene.num_grasp_actors(), 1);
  auto window = vtkSmartPointer<vtkRenderWindow>::New();
  window->SetOffScreenRendering(1);
  window->SetSize(640, 480);
  window->AddRenderer(scene.renderer());
  scene.ResetView();
  window->Render();

  int picked = 0, exact = 0;
  for (int i = 0; i < 400; i += 17) {
    const Eigen::Vector3d p = model.points_in_object[i].cast<double>();
    const Eigen::Vector2d d = scene.WorldToDisplay(p);
    if (d.x() < 5 || d.y() < 5 || d.x() > 635 || d.y() > 475) continue;
    const int k = scene.PickPoint(d.x(), d.y());
    ASSERT_GE(k, 0) << "nothing picked at point " << i;
    ++picked;
    // The picked index is a model point under the cursor (maybe one in front of point i).
    const Eigen::Vector2d dk = scene.WorldToDisplay(model.points_in_object[k].cast<double>());
    EXPECT_LT((dk - d).norm(), 2 * scene.point_size() + 3);
    if (k == i) ++exact;
  }
  EXPECT_GT(picked, 15);
  EXPECT_GT(exact, picked / 2);
  // Far off the object (a corner of the window): no point.
  EXPECT_EQ(scene.PickPoint(3, 3), -1);
}

TEST(ModelScene, CropKeepsPointsInTheBoxAndRenumbersEverything) {
  Model model = SmallModel();
  model.descriptors = cv::Mat(400, 32, CV_8U, cv::Scalar(7));
  for (uint32_t i = 0; i < 400; ++i) model.descriptor_point.push_back(i);
  model.observations.push_back({0, 0, 0, 10, 10});
  model.observations.push_back({1, 0, 0, 11, 11});
  size_t inside = 0;
  for (const auto& p : model.points_in_object) inside += p.z() > 0.06f && p.y() < 0.049f;
  const size_t removed = CropModelToBox(&model, {-1, -1, 0.06}, {1, 0.049, 1});  // The top only.
  EXPECT_EQ(model.num_points(), inside);
  EXPECT_EQ(removed, 400 - inside);
  EXPECT_EQ(model.descriptors.rows, static_cast<int>(inside));
  // Point 1 (odd: on top) is kept as the new point 0; point 0 (side) is gone.
  ASSERT_EQ(model.observations.size(), 1u);
  EXPECT_EQ(model.observations[0].point, 0u);
  EXPECT_NEAR(model.bbox_min_in_object.z(), 0.07, 1e-6);
  EXPECT_NO_THROW(model.Validate());
  EXPECT_THROW(CropModelToBox(&model, {5, 5, 5}, {6, 6, 6}), Error);
}

}  // namespace
}  // namespace aerograsp
