// COLMAP model files: round trips, COLMAP's conventions, and clear errors.
#include "io/colmap_io.h"

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "io/error.h"
#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

using testing_util::ErrorOf;

std::string Fresh(const std::string& name) {
  return testing_util::FreshDir("aerograsp_colmap_io_" + name);
}

ColmapReconstruction SmallModel() {
  ColmapReconstruction m;
  ColmapCamera c;
  c.id = 1;
  c.model_id = static_cast<int>(ColmapCameraModel::kOpenCv);
  c.width = 640;
  c.height = 480;
  c.params = {500.25, 501.5, 320.5, 240.5, -0.1, 0.01, 0.001, -0.002};
  m.cameras[1] = c;
  for (uint32_t id : {1u, 2u}) {
    ColmapImage im;
    im.id = id;
    im.camera_id = 1;
    im.name = "left/00000" + std::to_string(id) + ".png";
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() =
        Eigen::AngleAxisd(0.1 * id, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.1 * id, -0.2, 1.0 / 3.0);
    im.SetCamFromWorld(T);
    im.points2D = {{10.5, 20.25}, {100.125, 200.5}};
    im.point3D_ids = {7, -1};
    m.images[id] = im;
  }
  ColmapPoint3D p;
  p.id = 7;
  p.xyz = Eigen::Vector3d(0.1, 0.2, 2.0 / 3.0);
  p.rgb = {255, 128, 0};
  p.error = 0.25;
  p.track = {{1, 0}, {2, 0}};
  m.points[7] = p;
  return m;
}

TEST(ColmapIo, TextRoundTripKeepsEverythingExactly) {
  const std::string dir = Fresh("text");
  const ColmapReconstruction m = SmallModel();
  WriteColmapModelText(m, dir);
  const ColmapReconstruction r = ReadColmapModel(dir);
  ASSERT_EQ(r.cameras.size(), 1u);
  EXPECT_EQ(r.cameras.at(1).params, m.cameras.at(1).params);
  EXPECT_EQ(ColmapCameraModelName(r.cameras.at(1).model_id), "OPENCV");
  ASSERT_EQ(r.images.size(), 2u);
  for (const auto& [id, im] : m.images) {
    const ColmapImage& back = r.images.at(id);
    EXPECT_EQ(back.name, im.name);
    EXPECT_EQ(back.points2D, im.points2D);
    EXPECT_EQ(back.point3D_ids, im.point3D_ids);
    EXPECT_LT((back.CamFromWorld().matrix() - im.CamFromWorld().matrix()).norm(), 1e-15);
  }
  EXPECT_EQ(r.points.at(7).xyz, m.points.at(7).xyz);
  EXPECT_EQ(r.points.at(7).track, m.points.at(7).track);
  EXPECT_EQ(r.points.at(7).rgb, m.points.at(7).rgb);
}

TEST(ColmapIo, ImageWithoutObservationsAndCommentsRead) {
  const std::string dir = Fresh("empty_points2d");
  std::ofstream(dir + "/cameras.txt") << "# c\n1 PINHOLE 640 480 500 500 320 240\n";
  std::ofstream(dir + "/images.txt")
      << "# header\n1 1 0 0 0 0 0 0 1 a.png\n\n2 1 0 0 0 1 0 0 1 b.png\n\n";
  std::ofstream(dir + "/points3D.txt") << "# none\n";
  const ColmapReconstruction r = ReadColmapModel(dir);
  ASSERT_EQ(r.images.size(), 2u);
  EXPECT_EQ(r.images.at(2).name, "b.png");
  EXPECT_TRUE(r.images.at(2).points2D.empty());
  EXPECT_NEAR(r.images.at(2).CamFromWorld().translation().x(), 1.0, 1e-15);
}

TEST(ColmapIo, MalformedFilesNameFileAndLine) {
  const std::string dir = Fresh("bad");
  std::ofstream(dir + "/cameras.txt") << "# c\n1 PINHOLE 640 480 500 500 320\n";
  std::ofstream(dir + "/images.txt") << "";
  std::ofstream(dir + "/points3D.txt") << "";
  std::string msg = ErrorOf([&] { ReadColmapModel(dir); });
  EXPECT_NE(msg.find("cameras.txt:2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("has 3 parameters, the model needs 4"), std::string::npos) << msg;

  std::ofstream(dir + "/cameras.txt") << "1 NOT_A_MODEL 640 480 1\n";
  msg = ErrorOf([&] { ReadColmapModel(dir); });
  EXPECT_NE(msg.find("unknown COLMAP camera model 'NOT_A_MODEL'"), std::string::npos) << msg;

  std::ofstream(dir + "/cameras.txt") << "1 PINHOLE 640 480 500 500 320 240\n";
  std::ofstream(dir + "/images.txt") << "1 1 0 0 0 0 0 0 3 a.png\n\n";
  msg = ErrorOf([&] { ReadColmapModel(dir); });
  EXPECT_NE(msg.find("refers to camera 3"), std::string::npos) << msg;

  std::ofstream(dir + "/images.txt") << "1 1 0 0 0 0 0 0 1 a.png\n1.0 2.0\n";
  msg = ErrorOf([&] { ReadColmapModel(dir); });
  EXPECT_NE(msg.find("images.txt:2"), std::string::npos) << msg;

  msg = ErrorOf([&] { ReadColmapModel(Fresh("nothing")); });
  EXPECT_NE(msg.find("not a COLMAP sparse model"), std::string::npos) << msg;
}

TEST(ColmapIo, TruncatedBinaryIsRefused) {
  const std::string dir = Fresh("bin");
  {
    std::ofstream out(dir + "/cameras.bin", std::ios::binary);
    const uint64_t n = 1000000;  // Claims far more cameras than the file holds.
    out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  }
  const std::string msg = ErrorOf([&] { ReadColmapModel(dir); });
  EXPECT_NE(msg.find("cameras.bin"), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not fit"), std::string::npos) << msg;
}

// The header lines' means and every number that is not a short fraction need all 17 digits.
TEST(ColmapIo, TextHasSeventeenSignificantDigits) {
  const std::string dir = Fresh("digits");
  ColmapReconstruction m = SmallModel();
  m.points.at(7).error = 0.1;
  WriteColmapModelText(m, dir);
  std::ifstream in(dir + "/points3D.txt");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find(" 0.66666666666666663 "), std::string::npos) << text;  // 2/3
  EXPECT_NE(text.find(" 0.10000000000000001 "), std::string::npos) << text;  // 0.1
  EXPECT_EQ(ReadColmapModel(dir).points.at(7).error, 0.1);
}

TEST(ColmapIo, RigConfigIsColmapsJson) {
  const std::string path = Fresh("rig") + "/rig.json";
  ColmapRig rig;
  rig.ref_camera_id = 1;
  ColmapRigCamera left, right;
  left.camera_id = 1;
  left.image_prefix = "left/";
  right.camera_id = 2;
  right.image_prefix = "right/";
  right.rel_t = Eigen::Vector3d(-0.12, 0, 0);
  rig.cameras = {left, right};
  WriteColmapRigConfig({rig}, path);
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0].at("ref_camera_id"), 1);
  ASSERT_EQ(j[0].at("cameras").size(), 2u);
  const nlohmann::json& r = j[0].at("cameras")[1];
  EXPECT_EQ(r.at("camera_id"), 2);
  EXPECT_EQ(r.at("image_prefix"), "right/");
  EXPECT_EQ(r.at("rel_tvec"), nlohmann::json({-0.12, 0.0, 0.0}));
  EXPECT_EQ(r.at("rel_qvec"), nlohmann::json({1.0, 0.0, 0.0, 0.0}));
}

}  // namespace
}  // namespace aerograsp
