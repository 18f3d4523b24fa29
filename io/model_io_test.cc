#include "io/model_io.h"
#include "io/model_export.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "io/error.h"
#include "io/testing/test_util.h"
#include "io/text.h"

namespace aerograsp {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

std::string ModelIoDir(const std::string& name) {
  return testing_util::FreshDir("aerograsp_model_io_" + name);
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Expects `f` to throw aerograsp::Error whose message contains `part`.
template <typename F>
void ExpectError(F&& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "expected an Error containing \"" << part << "\"";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

Eigen::Matrix3d RandomRotation(std::mt19937* rng, double max_angle) {
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(u(*rng), u(*rng), u(*rng)).normalized();
  return Eigen::AngleAxisd(max_angle * u(*rng), axis).toRotationMatrix();
}

// A model with every field set to something other than its default.
Model MakeModel(int num_points, bool float_descriptors, bool with_observations = true) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  Model m;
  m.name = "drill";
  m.features.detector = "fast";
  m.features.descriptor = float_descriptors ? "sift" : "orb";
  m.features.parameters = {{"threshold", 20}, {"nonmax", true}, {"scale", 1.2}};
  for (int i = 0; i < num_points; ++i) {
    m.points_in_object.emplace_back(u(rng), u(rng), u(rng) + 0.1f);
    m.colors.push_back(
        {static_cast<uint8_t>(i), static_cast<uint8_t>(3 * i), static_cast<uint8_t>(255 - i)});
    m.observation_counts.push_back(2 + i % 5);
    m.point_sigma_m.push_back(0.0005f + 1e-5f * static_cast<float>(i % 300));
  }
  const int rows = num_points + num_points / 2;
  if (float_descriptors) {
    m.descriptors.create(rows, 128, CV_32F);
    cv::randu(m.descriptors, -1.0, 1.0);
  } else {
    m.descriptors.create(rows, 32, CV_8U);
    cv::randu(m.descriptors, 0, 256);
  }
  for (int r = 0; r < rows; ++r) m.descriptor_point.push_back(r % num_points);

  m.camera = {1280, 720, 702.5, 640.25, 360.75, 0.12};
  m.calibration.left = {1280, 720, 700, 701, 641, 359, {-0.1, 0.02, 0.001, -0.002, 0.003}};
  m.calibration.right = {1280, 720, 705, 704, 639, 361, {-0.11, 0.025, -0.001, 0.001}};
  cv::Rodrigues(cv::Vec3d(0.01, -0.02, 0.005), m.calibration.right_from_left_R);
  m.calibration.right_from_left_t = {-0.12, 0.001, -0.002};
  m.calibration.source = "capture/calibration.yaml";
  m.left_rect_from_left_R = RandomRotation(&rng, 0.02);
  m.right_rect_from_right_R = RandomRotation(&rng, 0.02);
  m.bbox_min_in_object = {-0.1, -0.1, 0.0};
  m.bbox_max_in_object = {0.1, 0.1, 0.2};

  Grasp top;
  top.name = "top";
  top.position_in_object = {0.01, -0.02, 0.15};
  top.quality = 0.75;
  Grasp side;
  side.name = "side";
  side.approach_in_object = {1, 0, 0};
  side.closing_in_object = {0, 1, 0};
  side.opening_width_m = 0.05;
  side.approach_distance_m = 0.2;
  m.grasps = {top, side};

  for (int v = 0; v < 3; ++v) {
    ModelingView view;
    view.name = "00001" + std::to_string(v) + ".png";
    view.left_image = "left/" + view.name;
    view.right_image = "right/" + view.name;
    view.left_rect_from_object.topLeftCorner<3, 3>() = RandomRotation(&rng, 1.0);
    view.left_rect_from_object.topRightCorner<3, 1>() = Eigen::Vector3d(0.01 * v, -0.02, 0.6);
    view.num_observations = 10 + v;
    view.mean_reprojection_error_px = 0.25 * (v + 1);
    m.views.push_back(view);
  }
  if (with_observations) {
    for (int i = 0; i < num_points; ++i) {
      for (uint32_t v = 0; v < 3; ++v) {
        m.observations.push_back(
            {static_cast<uint32_t>(i), v, static_cast<uint8_t>(i % 2), 100.5f + i, 200.25f + v});
      }
    }
  }
  m.statistics = {{"frames", 40}, {"mean_reprojection_error_px", 0.31}, {"scale", 1.002}};
  m.build_options = {{"stereo", {{"max_row_diff_px", 1.5}}}};
  m.tool_version = "0.1.0";
  m.capture_path = "/data/drill";
  m.created_utc = "2024-05-01T12:00:00Z";
  return m;
}

void ExpectModelsEqual(const Model& a, const Model& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.features.detector, b.features.detector);
  EXPECT_EQ(a.features.descriptor, b.features.descriptor);
  EXPECT_EQ(a.features.parameters, b.features.parameters);
  ASSERT_EQ(a.num_points(), b.num_points());
  for (size_t i = 0; i < a.num_points(); ++i) {
    EXPECT_EQ(a.points_in_object[i], b.points_in_object[i]) << "point " << i;
    EXPECT_EQ(a.colors[i], b.colors[i]) << "point " << i;
    EXPECT_EQ(a.observation_counts[i], b.observation_counts[i]) << "point " << i;
  }
  EXPECT_EQ(a.point_sigma_m, b.point_sigma_m);
  ASSERT_EQ(a.descriptors.type(), b.descriptors.type());
  ASSERT_EQ(a.descriptors.size(), b.descriptors.size());
  if (!a.descriptors.empty()) {
    EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_INF), 0);
  }
  EXPECT_EQ(a.descriptor_point, b.descriptor_point);
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_EQ(a.camera.f, b.camera.f);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_EQ(a.camera.cy, b.camera.cy);
  EXPECT_EQ(a.camera.baseline_m, b.camera.baseline_m);
  for (const auto& [ca, cb] : {std::make_pair(&a.calibration.left, &b.calibration.left),
                               std::make_pair(&a.calibration.right, &b.calibration.right)}) {
    EXPECT_EQ(ca->width, cb->width);
    EXPECT_EQ(ca->height, cb->height);
    EXPECT_EQ(ca->fx, cb->fx);
    EXPECT_EQ(ca->fy, cb->fy);
    EXPECT_EQ(ca->cx, cb->cx);
    EXPECT_EQ(ca->cy, cb->cy);
    EXPECT_EQ(ca->distortion, cb->distortion);
  }
  EXPECT_EQ(cv::norm(a.calibration.right_from_left_R - b.calibration.right_from_left_R), 0);
  EXPECT_EQ(cv::norm(a.calibration.right_from_left_t - b.calibration.right_from_left_t), 0);
  EXPECT_EQ(a.calibration.source, b.calibration.source);
  EXPECT_EQ(a.left_rect_from_left_R, b.left_rect_from_left_R);
  EXPECT_EQ(a.right_rect_from_right_R, b.right_rect_from_right_R);
  EXPECT_EQ(a.bbox_min_in_object, b.bbox_min_in_object);
  EXPECT_EQ(a.bbox_max_in_object, b.bbox_max_in_object);
  ASSERT_EQ(a.grasps.size(), b.grasps.size());
  for (size_t i = 0; i < a.grasps.size(); ++i) {
    EXPECT_EQ(a.grasps[i].name, b.grasps[i].name);
    EXPECT_EQ(a.grasps[i].position_in_object, b.grasps[i].position_in_object);
    EXPECT_EQ(a.grasps[i].approach_in_object, b.grasps[i].approach_in_object);
    EXPECT_EQ(a.grasps[i].closing_in_object, b.grasps[i].closing_in_object);
    EXPECT_EQ(a.grasps[i].opening_width_m, b.grasps[i].opening_width_m);
    EXPECT_EQ(a.grasps[i].approach_distance_m, b.grasps[i].approach_distance_m);
    EXPECT_EQ(a.grasps[i].quality, b.grasps[i].quality);
  }
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(a.views[i].name, b.views[i].name);
    EXPECT_EQ(a.views[i].left_image, b.views[i].left_image);
    EXPECT_EQ(a.views[i].right_image, b.views[i].right_image);
    EXPECT_EQ(a.views[i].left_rect_from_object, b.views[i].left_rect_from_object);
    EXPECT_EQ(a.views[i].num_observations, b.views[i].num_observations);
    EXPECT_EQ(a.views[i].mean_reprojection_error_px, b.views[i].mean_reprojection_error_px);
  }
  ASSERT_EQ(a.observations.size(), b.observations.size());
  for (size_t i = 0; i < a.observations.size(); ++i) {
    EXPECT_EQ(a.observations[i].point, b.observations[i].point);
    EXPECT_EQ(a.observations[i].view, b.observations[i].view);
    EXPECT_EQ(a.observations[i].camera, b.observations[i].camera);
    EXPECT_EQ(a.observations[i].x, b.observations[i].x);
    EXPECT_EQ(a.observations[i].y, b.observations[i].y);
  }
  EXPECT_EQ(a.statistics, b.statistics);
  EXPECT_EQ(a.build_options, b.build_options);
  EXPECT_EQ(a.tool_version, b.tool_version);
  EXPECT_EQ(a.capture_path, b.capture_path);
  EXPECT_EQ(a.created_utc, b.created_utc);
}

// Builds a file from a payload: the header as docs/model-format.md describes it.
std::string Seal(const std::vector<uint8_t>& payload, uint32_t version = 1) {
  std::string bytes(kModelHeaderSize, '\0');
  std::memcpy(&bytes[0], "AGMODEL\0", 8);
  const uint32_t crc = Crc32(payload.data(), payload.size());
  const uint64_t size = payload.size();
  for (int i = 0; i < 4; ++i) bytes[8 + i] = static_cast<char>(version >> (8 * i));
  for (int i = 0; i < 4; ++i) bytes[12 + i] = static_cast<char>(crc >> (8 * i));
  for (int i = 0; i < 8; ++i) bytes[16 + i] = static_cast<char>(size >> (8 * i));
  bytes.append(payload.begin(), payload.end());
  return bytes;
}

json PayloadOf(const std::string& bytes) {
  return json::from_cbor(bytes.begin() + kModelHeaderSize, bytes.end());
}

TEST(ModelIo, RoundTripBinaryDescriptors) {
  const std::string path = ModelIoDir("roundtrip_binary") + "/drill.agm";
  const Model model = MakeModel(50, false);
  WriteModel(model, path);
  ExpectModelsEqual(model, ReadModel(path));
  // Nothing but the model is left in the folder (the temporary file was renamed).
  EXPECT_EQ(
      std::distance(fs::directory_iterator(fs::path(path).parent_path()), fs::directory_iterator()),
      1);
}

TEST(ModelIo, RoundTripFloatDescriptors) {
  const std::string path = ModelIoDir("roundtrip_float") + "/drill.agm";
  const Model model = MakeModel(40, true);
  WriteModel(model, path);
  const Model read = ReadModel(path);
  EXPECT_EQ(read.descriptors.type(), CV_32FC1);
  EXPECT_EQ(read.descriptors.cols, 128);
  ExpectModelsEqual(model, read);
}

TEST(ModelIo, RoundTripOfAnEmptyModel) {
  Model model;
  model.name = "empty";
  ExpectModelsEqual(model, DecodeModel(EncodeModel(model), "empty.agm"));
}

TEST(ModelIo, EncodingIsDeterministic) {
  const Model model = MakeModel(30, false);
  const std::string bytes = EncodeModel(model);
  EXPECT_EQ(bytes, EncodeModel(model));
  EXPECT_EQ(bytes, EncodeModel(DecodeModel(bytes, "m.agm")));
}

TEST(ModelIo, HeaderMatchesTheDocumentedLayout) {
  const std::string bytes = EncodeModel(MakeModel(10, false));
  EXPECT_EQ(std::memcmp(bytes.data(), "AGMODEL\0", 8), 0);
  const std::string resealed =
      Seal(std::vector<uint8_t>(bytes.begin() + kModelHeaderSize, bytes.end()));
  EXPECT_EQ(resealed, bytes);
  EXPECT_EQ(PayloadOf(bytes).at("format_version"), 1);
}

TEST(ModelIo, TenThousandOrbPointsStaySmall) {
  const int n = 10000;
  Model model = MakeModel(n, false, /*with_observations=*/false);
  model.descriptors = model.descriptors.rowRange(0, n).clone();
  model.descriptor_point.resize(n);
  const std::string path = ModelIoDir("size") + "/big.agm";
  WriteModel(model, path);
  const size_t file_size = fs::file_size(path);
  // xyz float32 + rgb + u32 observation count + float32 sigma + 32-byte descriptor + u32
  // descriptor->point.
  const size_t raw = n * (12 + 3 + 4 + 4 + 32 + 4);
  std::cout << "10k-point ORB model: " << file_size << " bytes, raw arrays " << raw << " bytes\n";
  EXPECT_LT(file_size, 600u * 1024u);
  EXPECT_GE(file_size, raw);
  EXPECT_LT(file_size, raw + 4096);  // Keys, views, calibration, grasps: a few KB at most.
}

// A model written by the version-1 writer (aerograsp 0.1.0), frozen: it must stay readable by
// every later aerograsp. Do not regenerate it when the format changes; add a new fixture instead.
Model Version1FixtureModel(int descriptor_cols = 4) {
  Model m;
  m.name = "fixture";
  m.features = {"orb", "orb", {{"nfeatures", 500}}};
  m.points_in_object = {{0.25f, -0.5f, 0.125f}, {-0.0625f, 0.75f, 0.0f}, {0.5f, 0.5f, 0.5f}};
  m.colors = {{{255, 0, 0}}, {{0, 255, 0}}, {{1, 2, 3}}};
  m.observation_counts = {2, 3, 4};
  m.descriptors = cv::Mat(4, descriptor_cols, CV_8U);
  for (int i = 0; i < 4 * descriptor_cols; ++i) {
    m.descriptors.data[i] = static_cast<uint8_t>(16 * i + 1);
  }
  m.descriptor_point = {0, 1, 2, 2};
  m.camera = {640, 480, 500.0, 320.0, 240.0, 0.12};
  m.calibration.left = {640, 480, 501.0, 502.0, 321.0, 239.0, {-0.125, 0.0625, 0.0, 0.0}};
  m.calibration.right = {640, 480, 503.0, 504.0, 319.0, 241.0, {-0.25, 0.125, 0.0, 0.0}};
  m.calibration.right_from_left_t = {-0.12, 0.0, 0.0};
  m.calibration.source = "calibration.yaml";
  m.right_rect_from_right_R << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  m.bbox_min_in_object = {-0.0625, -0.5, 0.0};
  m.bbox_max_in_object = {0.5, 0.75, 0.5};
  Grasp g;
  g.name = "handle";
  g.position_in_object = {0.0, 0.25, 0.125};
  g.opening_width_m = 0.04;
  g.approach_distance_m = 0.15;
  g.quality = 0.5;
  m.grasps = {g};
  ModelingView v;
  v.name = "000001.png";
  v.left_image = "left/000001.png";
  v.right_image = "right/000001.png";
  v.left_rect_from_object(2, 3) = 0.5;
  v.num_observations = 2;
  v.mean_reprojection_error_px = 0.25;
  m.views = {v};
  m.observations = {{0, 0, 0, 300.5f, 200.25f}, {1, 0, 1, 250.0f, 260.75f}};
  m.statistics = {{"frames", 1}};
  m.build_options = {{"stereo", {{"max_row_diff_px", 1.5}}}};
  m.tool_version = "0.1.0";
  m.capture_path = "captures/fixture";
  m.created_utc = "2024-05-01T00:00:00Z";
  return m;
}

// Base64 of the file WriteModel(Version1FixtureModel()) wrote with format version 1.
const char* const kVersion1Fixture =
    "QUdNT0RFTAABAAAAYdTz3fIFAAAAAAAAr25iYm94X2luX29iamVjdKJjbWF4g/o/AAAA+j9AAAD6PwAAAGNtaW6D+r"
    "2AAAD6vwAAAPoAAAAAbWJ1aWxkX29wdGlvbnOhZnN0ZXJlb6FvbWF4X3Jvd19kaWZmX3B4+j/AAABrY2FsaWJyYXRp"
    "b26lZGxlZnSnYmN4+kOggABiY3n6Q28AAGpkaXN0b3J0aW9uhPq+AAAA+j2AAAD6AAAAAPoAAAAAYmZ4+kP6gABiZn"
    "n6Q/sAAGZoZWlnaHQZAeBld2lkdGgZAoBlcmlnaHSnYmN4+kOfgABiY3n6Q3EAAGpkaXN0b3J0aW9uhPq+gAAA+j4A"
    "AAD6AAAAAPoAAAAAYmZ4+kP7gABiZnn6Q/wAAGZoZWlnaHQZAeBld2lkdGgZAoBxcmlnaHRfZnJvbV9sZWZ0X1KJ+j"
    "+AAAD6AAAAAPoAAAAA+gAAAAD6P4AAAPoAAAAA+gAAAAD6AAAAAPo/gAAAcXJpZ2h0X2Zyb21fbGVmdF90g/u/vrhR"
    "64UeuPoAAAAA+gAAAABmc291cmNlcGNhbGlicmF0aW9uLnlhbWxmY2FtZXJhpmpiYXNlbGluZV9t+z++uFHrhR64Ym"
    "N4+kOgAABiY3n6Q3AAAGFm+kP6AABmaGVpZ2h0GQHgZXdpZHRoGQKAa2Rlc2NyaXB0b3JzpWRjb2xzBGRkYXRhUAER"
    "ITFBUWFxgZGhscHR4fFlcG9pbnRQAAAAAAEAAAACAAAAAgAAAGRyb3dzBGR0eXBlZXVpbnQ4aGZlYXR1cmVzo2pkZX"
    "NjcmlwdG9yY29yYmhkZXRlY3RvcmNvcmJqcGFyYW1ldGVyc6FpbmZlYXR1cmVzGQH0bmZvcm1hdF92ZXJzaW9uAWZn"
    "cmFzcHOBp3NhcHByb2FjaF9kaXN0YW5jZV9t+z/DMzMzMzMzcmFwcHJvYWNoX2luX29iamVjdIP6AAAAAPoAAAAA+r"
    "+AAABxY2xvc2luZ19pbl9vYmplY3SD+j+AAAD6AAAAAPoAAAAAZG5hbWVmaGFuZGxlb29wZW5pbmdfd2lkdGhfbfs/"
    "pHrhR64Ue3Jwb3NpdGlvbl9pbl9vYmplY3SD+gAAAAD6PoAAAPo+AAAAZ3F1YWxpdHn6PwAAAGRuYW1lZ2ZpeHR1cm"
    "Vsb2JzZXJ2YXRpb25zpWZjYW1lcmFCAAFlY291bnQCZXBvaW50SAAAAAABAAAAZHZpZXdIAAAAAAAAAABieHlQAECW"
    "QwBASEMAAHpDAGCCQ2Zwb2ludHOkZWNvdW50A3JvYnNlcnZhdGlvbl9jb3VudHNMAgAAAAMAAAAEAAAAY3JnYkn/AA"
    "AA/wABAgNteHl6X2luX29iamVjdFgkAACAPgAAAL8AAAA+AACAvQAAQD8AAAAAAAAAPwAAAD8AAAA/anByb3ZlbmFu"
    "Y2WjbGNhcHR1cmVfcGF0aHBjYXB0dXJlcy9maXh0dXJla2NyZWF0ZWRfdXRjdDIwMjQtMDUtMDFUMDA6MDA6MDBabH"
    "Rvb2xfdmVyc2lvbmUwLjEuMG1yZWN0aWZpY2F0aW9uonVsZWZ0X3JlY3RfZnJvbV9sZWZ0X1KJ+j+AAAD6AAAAAPoA"
    "AAAA+gAAAAD6P4AAAPoAAAAA+gAAAAD6AAAAAPo/gAAAd3JpZ2h0X3JlY3RfZnJvbV9yaWdodF9SifoAAAAA+r+AAA"
    "D6AAAAAPo/gAAA+gAAAAD6AAAAAPoAAAAA+gAAAAD6P4AAAGpzdGF0aXN0aWNzoWZmcmFtZXMBZXZpZXdzgaZvY2Ft"
    "X2Zyb21fb2JqZWN0jPo/gAAA+gAAAAD6AAAAAPoAAAAA+gAAAAD6P4AAAPoAAAAA+gAAAAD6AAAAAPoAAAAA+j+AAA"
    "D6PwAAAGpsZWZ0X2ltYWdlb2xlZnQvMDAwMDAxLnBuZ3gabWVhbl9yZXByb2plY3Rpb25fZXJyb3JfcHj6PoAAAGRu"
    "YW1lajAwMDAwMS5wbmdwbnVtX29ic2VydmF0aW9ucwJrcmlnaHRfaW1hZ2VwcmlnaHQvMDAwMDAxLnBuZw==";

// The same model with ORB's real 32-byte descriptors, written by the version-1 writer after the
// reader began to check descriptor widths against the feature type. Frozen like the one above.
const char* const kVersion1FixtureOrb32 =
    "QUdNT0RFTAABAAAAH5HVsWQGAAAAAAAAr25iYm94X2luX29iamVjdKJjbWF4g/o/AAAA+j9AAAD6PwAAAGNtaW6D+r2A"
    "AAD6vwAAAPoAAAAAbWJ1aWxkX29wdGlvbnOhZnN0ZXJlb6FvbWF4X3Jvd19kaWZmX3B4+j/AAABrY2FsaWJyYXRpb26l"
    "ZGxlZnSnYmN4+kOggABiY3n6Q28AAGpkaXN0b3J0aW9uhPq+AAAA+j2AAAD6AAAAAPoAAAAAYmZ4+kP6gABiZnn6Q/sA"
    "AGZoZWlnaHQZAeBld2lkdGgZAoBlcmlnaHSnYmN4+kOfgABiY3n6Q3EAAGpkaXN0b3J0aW9uhPq+gAAA+j4AAAD6AAAA"
    "APoAAAAAYmZ4+kP7gABiZnn6Q/wAAGZoZWlnaHQZAeBld2lkdGgZAoBxcmlnaHRfZnJvbV9sZWZ0X1KJ+j+AAAD6AAAA"
    "APoAAAAA+gAAAAD6P4AAAPoAAAAA+gAAAAD6AAAAAPo/gAAAcXJpZ2h0X2Zyb21fbGVmdF90g/u/vrhR64UeuPoAAAAA"
    "+gAAAABmc291cmNlcGNhbGlicmF0aW9uLnlhbWxmY2FtZXJhpmpiYXNlbGluZV9t+z++uFHrhR64YmN4+kOgAABiY3n6"
    "Q3AAAGFm+kP6AABmaGVpZ2h0GQHgZXdpZHRoGQKAa2Rlc2NyaXB0b3JzpWRjb2xzGCBkZGF0YViAAREhMUFRYXGBkaGx"
    "wdHh8QERITFBUWFxgZGhscHR4fEBESExQVFhcYGRobHB0eHxAREhMUFRYXGBkaGxwdHh8QERITFBUWFxgZGhscHR4fEB"
    "ESExQVFhcYGRobHB0eHxAREhMUFRYXGBkaGxwdHh8QERITFBUWFxgZGhscHR4fFlcG9pbnRQAAAAAAEAAAACAAAAAgAA"
    "AGRyb3dzBGR0eXBlZXVpbnQ4aGZlYXR1cmVzo2pkZXNjcmlwdG9yY29yYmhkZXRlY3RvcmNvcmJqcGFyYW1ldGVyc6Fp"
    "bmZlYXR1cmVzGQH0bmZvcm1hdF92ZXJzaW9uAWZncmFzcHOBp3NhcHByb2FjaF9kaXN0YW5jZV9t+z/DMzMzMzMzcmFw"
    "cHJvYWNoX2luX29iamVjdIP6AAAAAPoAAAAA+r+AAABxY2xvc2luZ19pbl9vYmplY3SD+j+AAAD6AAAAAPoAAAAAZG5h"
    "bWVmaGFuZGxlb29wZW5pbmdfd2lkdGhfbfs/pHrhR64Ue3Jwb3NpdGlvbl9pbl9vYmplY3SD+gAAAAD6PoAAAPo+AAAA"
    "Z3F1YWxpdHn6PwAAAGRuYW1lZ2ZpeHR1cmVsb2JzZXJ2YXRpb25zpWZjYW1lcmFCAAFlY291bnQCZXBvaW50SAAAAAAB"
    "AAAAZHZpZXdIAAAAAAAAAABieHlQAECWQwBASEMAAHpDAGCCQ2Zwb2ludHOkZWNvdW50A3JvYnNlcnZhdGlvbl9jb3Vu"
    "dHNMAgAAAAMAAAAEAAAAY3JnYkn/AAAA/wABAgNteHl6X2luX29iamVjdFgkAACAPgAAAL8AAAA+AACAvQAAQD8AAAAA"
    "AAAAPwAAAD8AAAA/anByb3ZlbmFuY2WjbGNhcHR1cmVfcGF0aHBjYXB0dXJlcy9maXh0dXJla2NyZWF0ZWRfdXRjdDIw"
    "MjQtMDUtMDFUMDA6MDA6MDBabHRvb2xfdmVyc2lvbmUwLjEuMG1yZWN0aWZpY2F0aW9uonVsZWZ0X3JlY3RfZnJvbV9s"
    "ZWZ0X1KJ+j+AAAD6AAAAAPoAAAAA+gAAAAD6P4AAAPoAAAAA+gAAAAD6AAAAAPo/gAAAd3JpZ2h0X3JlY3RfZnJvbV9y"
    "aWdodF9SifoAAAAA+r+AAAD6AAAAAPo/gAAA+gAAAAD6AAAAAPoAAAAA+gAAAAD6P4AAAGpzdGF0aXN0aWNzoWZmcmFt"
    "ZXMBZXZpZXdzgaZvY2FtX2Zyb21fb2JqZWN0jPo/gAAA+gAAAAD6AAAAAPoAAAAA+gAAAAD6P4AAAPoAAAAA+gAAAAD6"
    "AAAAAPoAAAAA+j+AAAD6PwAAAGpsZWZ0X2ltYWdlb2xlZnQvMDAwMDAxLnBuZ3gabWVhbl9yZXByb2plY3Rpb25fZXJy"
    "b3JfcHj6PoAAAGRuYW1lajAwMDAwMS5wbmdwbnVtX29ic2VydmF0aW9ucwJrcmlnaHRfaW1hZ2VwcmlnaHQvMDAwMDAx"
    "LnBuZw==";

TEST(ModelIo, ReadsVersion1Fixture) {
  for (const char* fixture : {kVersion1Fixture, kVersion1FixtureOrb32}) {
    const std::string bytes = Base64Decode(fixture);
    ASSERT_GE(bytes.size(), kModelHeaderSize);
    uint32_t version = 0;
    for (int i = 0; i < 4; ++i) version |= static_cast<uint32_t>(uint8_t(bytes[8 + i])) << (8 * i);
    ASSERT_EQ(version, 1u);
  }
  ExpectModelsEqual(Version1FixtureModel(32),
                    DecodeModel(Base64Decode(kVersion1FixtureOrb32), "fixture-v1.agm"));
  // The first fixture's 4-byte "ORB" descriptors could never be matched against the detector's
  // 32-byte ones (OpenCV asserts in knnMatch); the reader now says so instead.
  ExpectError([] { DecodeModel(Base64Decode(kVersion1Fixture), "fixture-v1.agm"); },
              "fixture-v1.agm: model 'fixture': descriptors: 4 uint8 values per row, but 'orb' "
              "descriptors are 32 uint8 values");
}

TEST(ModelIo, RejectsANewerVersion) {
  std::string bytes = EncodeModel(MakeModel(5, false));
  bytes[8] = 7;
  const std::string path = ModelIoDir("newer") + "/future.agm";
  WriteBytes(path, bytes);
  ExpectError([&] { ReadModel(path); },
              path + ": model format version 7 is newer than this aerograsp (supports up to 1)");
  bytes[8] = 0;
  ExpectError([&] { DecodeModel(bytes, "zero.agm"); }, "zero.agm: invalid model format version 0");
}

TEST(ModelIo, RejectsFilesThatAreNotModels) {
  const std::string dir = ModelIoDir("not_models");
  ExpectError([&] { ReadModel(dir + "/missing.agm"); }, dir + "/missing.agm: model file not found");
  ExpectError([&] { ReadModel(dir); }, "is not a file");
  WriteBytes(dir + "/empty.agm", "");
  ExpectError([&] { ReadModel(dir + "/empty.agm"); }, "empty.agm: not an aerograsp model");
  WriteBytes(dir + "/text.agm", "ply\nformat ascii 1.0\nend_header\n");
  ExpectError([&] { ReadModel(dir + "/text.agm"); }, "text.agm: not an aerograsp model");
  ExpectError([&] { WriteModel(MakeModel(3, false), dir + "/no/such/folder/m.agm"); },
              "no/such/folder/m.agm: cannot write");
}

TEST(ModelIo, RejectsEveryTruncation) {
  const std::string bytes = EncodeModel(MakeModel(8, false));
  for (size_t size = 0; size < bytes.size(); ++size) {
    EXPECT_THROW(DecodeModel(bytes.substr(0, size), "cut.agm"), Error) << "size " << size;
  }
  // Through the file reader as well, and with the messages a user sees.
  const std::string dir = ModelIoDir("truncated");
  WriteBytes(dir + "/a.agm", bytes.substr(0, 12));
  ExpectError([&] { ReadModel(dir + "/a.agm"); }, "a.agm: truncated");
  WriteBytes(dir + "/b.agm", bytes.substr(0, bytes.size() - 100));
  ExpectError([&] { ReadModel(dir + "/b.agm"); },
              "b.agm: truncated: the header announces " +
                  std::to_string(bytes.size() - kModelHeaderSize) + " payload bytes but only " +
                  std::to_string(bytes.size() - kModelHeaderSize - 100) + " follow");
  WriteBytes(dir + "/c.agm", bytes + "xyz");
  ExpectError([&] { ReadModel(dir + "/c.agm"); }, "c.agm: 3 bytes of unexpected data");
}

TEST(ModelIo, RejectsEveryFlippedByte) {
  // The checksum catches every single-byte error in the payload; the header checks the rest.
  const std::string bytes = EncodeModel(MakeModel(8, true));
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::string damaged = bytes;
    damaged[i] = static_cast<char>(damaged[i] ^ (1 + i % 255));
    EXPECT_THROW(DecodeModel(damaged, "flip.agm"), Error) << "byte " << i;
  }
  std::string damaged = bytes;
  damaged[bytes.size() / 2] ^= 0x10;
  ExpectError([&] { DecodeModel(damaged, "flip.agm"); }, "flip.agm: checksum mismatch");
}

TEST(ModelIo, CorruptPayloadsWithAValidChecksumNeverCrash) {
  // Damage behind a correct checksum (as a buggy writer would produce) exercises the structural
  // checks: each result is an Error or a model that passes Validate — never a crash.
  const std::string bytes = EncodeModel(MakeModel(6, false));
  const std::vector<uint8_t> payload(bytes.begin() + kModelHeaderSize, bytes.end());
  std::mt19937 rng(11);
  int rejected = 0, accepted = 0;
  const int trials = 4000;
  for (int t = 0; t < trials; ++t) {
    std::vector<uint8_t> damaged = payload;
    const int edits = 1 + t % 3;
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % damaged.size();
      switch (rng() % 4) {
        case 0:
          damaged[at] = static_cast<uint8_t>(rng());
          break;
        case 1:
          damaged[at] ^= static_cast<uint8_t>(1u << (rng() % 8));
          break;
        case 2:
          damaged.erase(damaged.begin() + at);
          break;
        default:
          damaged.insert(damaged.begin() + at, static_cast<uint8_t>(rng()));
          break;
      }
    }
    try {
      const Model model = DecodeModel(Seal(damaged), "fuzz.agm");
      model.Validate();
      ++accepted;
    } catch (const Error&) {
      ++rejected;
    }
  }
  std::cout << "fuzz: " << rejected << " rejected, " << accepted << " accepted as valid\n";
  EXPECT_EQ(rejected + accepted, trials);
  EXPECT_GT(rejected, trials / 2);
}

TEST(ModelIo, RejectsInconsistentPayloads) {
  const std::string bytes = EncodeModel(MakeModel(6, false));
  const json good = PayloadOf(bytes);
  auto decode = [](const json& payload) {
    return DecodeModel(Seal(json::to_cbor(payload)), "m.agm");
  };
  ASSERT_NO_THROW(decode(good));

  json p = good;
  p["points"]["count"] = 7;
  ExpectError([&] { decode(p); }, "m.agm: key 'points.xyz_in_object' holds 72 bytes, expected 84");
  p = good;
  p["points"]["count"] = 1ull << 40;
  ExpectError([&] { decode(p); }, "key 'points.count' is 1099511627776, outside [0, 4294967295]");
  p = good;
  p["descriptors"]["rows"] = 8;
  ExpectError([&] { decode(p); }, "key 'descriptors.data' holds 288 bytes, expected 256");
  p = good;
  p["descriptors"]["cols"] = 1 << 20;
  ExpectError([&] { decode(p); }, "key 'descriptors.cols' is 1048576, outside [1, 65536]");
  p = good;
  p["descriptors"]["type"] = "float64";
  ExpectError([&] { decode(p); }, "key 'descriptors.type' is 'float64'");
  p = good;
  std::vector<uint8_t> index = p["descriptors"]["point"].get_binary();
  index[4] = 6;  // Descriptor row 1 -> point 6 of 6.
  p["descriptors"]["point"] = json::binary(index);
  ExpectError([&] { decode(p); },
              "key 'descriptors.point' entry 1 is point 6 but there are 6 points");
  p = good;
  std::vector<uint8_t> views = p["observations"]["view"].get_binary();
  views[0] = 3;
  p["observations"]["view"] = json::binary(views);
  ExpectError([&] { decode(p); }, "observation 0: view 3 but there are 3 views");
  p = good;
  p["grasps"][0]["approach_in_object"] = {0, 0, -2};
  ExpectError([&] { decode(p); }, "grasp 'top': approach axis is not a unit vector");
  p = good;
  p["views"][1]["cam_from_object"][0] = 5.0;
  ExpectError([&] { decode(p); },
              "view 1 ('000011.png'): cam_from_object is not a rigid transform");
  p = good;
  p.erase("bbox_in_object");
  ExpectError([&] { decode(p); }, "m.agm: key 'bbox_in_object' is missing");
  p = good;
  p["format_version"] = 2;
  ExpectError([&] { decode(p); }, "key 'format_version' is 2, outside [1, 1]");
  p = good;
  p["camera"]["f"] = "500";
  ExpectError([&] { decode(p); }, "key 'camera.f' is not a number");

  // Deep nesting is refused before the parser recurses.
  std::vector<uint8_t> deep(100000, 0x81);  // [[[[...
  deep.push_back(0x00);
  ExpectError([&] { DecodeModel(Seal(deep), "deep.agm"); }, "nested deeper than");
  ExpectError([&] { DecodeModel(Seal({0x01}), "int.agm"); }, "payload is not a CBOR map");
}

TEST(ModelIo, UnknownKeysAreIgnored) {
  // Forward compatibility within a version: optional keys may be added without a bump.
  const Model model = MakeModel(5, false);
  json p = PayloadOf(EncodeModel(model));
  p["future_key"] = {{"anything", 1}};
  ExpectModelsEqual(model, DecodeModel(Seal(json::to_cbor(p)), "m.agm"));
}

TEST(ModelValidate, RejectsBadGrasps) {
  const std::string dir = ModelIoDir("bad_grasps");
  Model model = MakeModel(5, false);
  model.grasps[1].closing_in_object = {0, 0.9, 0};
  ExpectError([&] { WriteModel(model, dir + "/m.agm"); },
              "m.agm: cannot write: model 'drill': grasp 'side': closing axis is not a unit vector "
              "(norm 0.9)");
  EXPECT_FALSE(fs::exists(dir + "/m.agm"));
  model.grasps[1].closing_in_object = Eigen::Vector3d(0.05, 1, 0).normalized();
  ExpectError([&] { model.Validate(); },
              "grasp 'side': approach and closing axes are not orthogonal");
  model.grasps[1].closing_in_object = Eigen::Vector3d(0.0005, 1, 0).normalized();
  EXPECT_NO_THROW(model.Validate());  // Within the 1e-3 tolerance.
  model.grasps[1].opening_width_m = 0;
  ExpectError([&] { model.Validate(); }, "grasp 'side': opening width 0 m must be positive");
  model.grasps[1].opening_width_m = 0.05;
  model.grasps[1].quality = 1.5;
  ExpectError([&] { model.Validate(); }, "grasp 'side': quality 1.5 must be in [0, 1]");
}

TEST(ModelValidate, RejectsInconsistentSizes) {
  Model model = MakeModel(5, false);
  model.colors.pop_back();
  ExpectError([&] { model.Validate(); }, "5 points but 4 colours");
  model = MakeModel(5, false);
  model.descriptor_point.pop_back();
  ExpectError([&] { model.Validate(); }, "7 descriptor rows but 6 descriptor point indices");
  model = MakeModel(5, false);
  model.descriptors.convertTo(model.descriptors, CV_16U);
  ExpectError([&] { model.Validate(); }, "CV_8UC1 or CV_32FC1");
  model = MakeModel(5, false);
  model.observations[2].camera = 2;
  ExpectError([&] { model.Validate(); }, "observation 2: camera 2");
  model = MakeModel(5, false);
  model.bbox_max_in_object.z() = -1;
  ExpectError([&] { model.Validate(); }, "bounding box max is below min");
  model = MakeModel(5, false);
  model.calibration.right_from_left_t = {0, 0, 0};
  ExpectError([&] { model.Validate(); }, "calibration: capture/calibration.yaml: baseline is zero");
}

// --- Hardening: bounded, valid, plausible content (hardening issue items 6, 7, 8, 10, 19). ------

json GoodPayload(int num_points = 6) {
  return PayloadOf(EncodeModel(MakeModel(num_points, false)));
}

Model DecodePayload(const json& payload) {
  return DecodeModel(Seal(json::to_cbor(payload)), "m.agm");
}

TEST(ModelHardening, AHugeNameIsRefusedAtOnce) {
  // 20 MB name and ~1000 observations: the old Validate copied the name for every observation.
  json p = GoodPayload(300);
  p["name"] = std::string(20 << 20, 'x');
  const auto start = std::chrono::steady_clock::now();
  ExpectError([&] { DecodePayload(p); }, "m.agm: key 'name' is 20971520 bytes long, at most 256");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 10.0);  // Mostly encoding the 20 MB test payload.

  p = GoodPayload();
  p["grasps"][1]["name"] = std::string(257, 'g');
  ExpectError([&] { DecodePayload(p); }, "m.agm: key 'grasps[1].name' is 257 bytes long");
  p = GoodPayload();
  p["views"][0]["left_image"] = std::string(5000, 'p');
  ExpectError([&] { DecodePayload(p); },
              "key 'views[0].left_image' is 5000 bytes long, at most 4096");

  // The same limit on the writer side (Model::Validate), without quoting the name.
  Model model = MakeModel(5, false);
  model.name = std::string(300, 'n');
  ExpectError([&] { model.Validate(); }, "model: name: is 300 bytes long, at most 256");
  // A long valid name and many observations validate in linear time.
  model = MakeModel(2000, false);
  model.name = std::string(256, 'n');
  EXPECT_NO_THROW(model.Validate());
}

TEST(ModelHardening, ADuplicateMapKeyIsRefused) {
  // CBOR allows a key twice in a map; a DOM would keep one silently. Add "name" a second time.
  std::vector<uint8_t> cbor = json::to_cbor(GoodPayload());
  ASSERT_GE(cbor[0], 0xA0);
  ASSERT_LT(cbor[0], 0xB7);  // A map of fewer than 23 entries: the count is in the first byte.
  ++cbor[0];
  for (const uint8_t b : json::to_cbor(json("name"))) cbor.push_back(b);
  for (const uint8_t b : json::to_cbor(json("second"))) cbor.push_back(b);
  try {
    DecodeModel(Seal(cbor), "m.agm");
    ADD_FAILURE() << "a duplicate key was accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "m.agm: malformed payload: a map holds the key \"name\" twice");
  }
}

TEST(ModelHardening, CountsAreBoundedByThePayloadSize) {
  json p = GoodPayload();
  p["points"]["count"] = 1000000000;
  ExpectError([&] { DecodePayload(p); }, "key 'points.count' is 1000000000 but the ");
  p = GoodPayload();
  p["observations"]["count"] = 4000000000u;
  ExpectError([&] { DecodePayload(p); }, "key 'observations.count' is 4000000000 but the ");
}

TEST(ModelHardening, InvalidUtf8IsRefusedOnReadAndWrite) {
  json p = GoodPayload();
  p["name"] =
      "\xff"
      "box";
  ExpectError([&] { DecodePayload(p); },
              "m.agm: key 'name' is not valid UTF-8 (byte 0xff at offset 0)");
  p = GoodPayload();
  p["grasps"][1]["name"] = "si\xc3";
  ExpectError([&] { DecodePayload(p); },
              "m.agm: key 'grasps[1].name' is not valid UTF-8 (byte 0xc3 at offset 2)");
  p = GoodPayload();
  p["statistics"]["note"] = "\xed\xa0\x80";  // A UTF-16 surrogate.
  ExpectError([&] { DecodePayload(p); }, "m.agm: key 'statistics.note' is not valid UTF-8");
  p = GoodPayload();
  p["build_options"]["k\xfe"] = 1;
  ExpectError([&] { DecodePayload(p); }, "key 'build_options.k\\xfe' (a key) is not valid UTF-8");
  // What is read can be exported as JSON.
  p = GoodPayload();
  p["name"] = "caf\xc3\xa9";
  EXPECT_NO_THROW(ModelToJson(DecodePayload(p)).dump());

  const std::string dir = ModelIoDir("bad_utf8");
  Model model = MakeModel(5, false);
  model.grasps[0].name = "\xc0\xaf";  // Overlong '/'.
  ExpectError([&] { WriteModel(model, dir + "/m.agm"); },
              "m.agm: cannot write: model 'drill': grasps[0].name: is not valid UTF-8");
  EXPECT_FALSE(fs::exists(dir + "/m.agm"));
  ExpectError([&] { model.grasps[0].Validate(); }, "grasp name: is not valid UTF-8");
}

TEST(ModelHardening, ControlCharactersInNamesAreRefused) {
  json p = GoodPayload();
  p["name"] = "\x1b[31mred";
  ExpectError([&] { DecodePayload(p); },
              "m.agm: model: name: contains control character U+001B at offset 0");
  p = GoodPayload();
  p["grasps"][0]["name"] = "top\r\nFAKE";
  ExpectError([&] { DecodePayload(p); },
              "model 'drill': grasps[0].name: contains control character U+000D at offset 3");
  p = GoodPayload();
  p["views"][2]["name"] = "bell\x07";
  ExpectError([&] { DecodePayload(p); }, "views[2].name: contains control character U+0007");
  p = GoodPayload();
  p["provenance"]["capture_path"] =
      "/data/\xc2\x9b"
      "2J";  // C1 CSI.
  ExpectError([&] { DecodePayload(p); },
              "provenance.capture_path: contains control character U+009B at offset 6");
  Grasp g;
  g.name = "a\x7f";
  ExpectError([&] { g.Validate(); }, "grasp name: contains control character U+007F");
}

TEST(ModelHardening, EscapeControlMakesTextSafeToPrint) {
  EXPECT_EQ(EscapeControl("plain caf\xc3\xa9 \xe2\x9c\x93"), "plain caf\xc3\xa9 \xe2\x9c\x93");
  EXPECT_EQ(EscapeControl("\x1b[2J\a\r\n"), "\\x1b[2J\\x07\\x0d\\x0a");
  EXPECT_EQ(EscapeControl("x\xc2\x9b"
                          "y\x7f"),
            "x\\u009by\\x7f");
  EXPECT_EQ(EscapeControl("\xff\xc3"), "\\xff\\xc3");
  EXPECT_EQ(ForMessage(std::string(100, 'a'), 4), "aaaa...");
  EXPECT_EQ(TextProblem("ok", 2), "");
  EXPECT_EQ(TextProblem("abc", 2), "is 3 bytes long, at most 2");
  EXPECT_EQ(Utf8Problem("\xf4\x90\x80\x80"), "is not valid UTF-8 (byte 0xf4 at offset 0)");
}

TEST(ModelHardening, DescriptorsMustMatchTheFeatureType) {
  Model model = MakeModel(5, false);  // ORB, 32 bytes.
  EXPECT_NO_THROW(model.Validate());
  model.descriptors = model.descriptors.colRange(0, 16).clone();
  ExpectError([&] { model.Validate(); },
              "model 'drill': descriptors: 16 uint8 values per row, but 'orb' descriptors are 32 "
              "uint8 values");
  model = MakeModel(5, true);  // SIFT, 128 floats.
  model.features.descriptor = "orb";
  ExpectError([&] { model.Validate(); }, "128 float32 values per row, but 'orb' descriptors are");
  model.features.descriptor = "surf";
  ExpectError([&] { model.Validate(); }, "'surf' descriptors are 64 float32 values");
  model.features.descriptor = "my_plugin";  // Unknown names are not checked.
  EXPECT_NO_THROW(model.Validate());

  json p = GoodPayload();
  p["features"]["descriptor"] = "brisk";
  ExpectError([&] { DecodePayload(p); }, "m.agm: model 'drill': descriptors: 32 uint8 values");
  p = GoodPayload();
  p["descriptors"]["type"] = "float32";
  p["descriptors"]["cols"] = 8;  // 8 floats = the same 32 bytes (zeros: finite).
  p["descriptors"]["data"] =
      json::binary(std::vector<uint8_t>(p["descriptors"]["data"].get_binary().size(), 0));
  ExpectError([&] { DecodePayload(p); }, "8 float32 values per row, but 'orb' descriptors are 32");

  DescriptorShape shape{};
  ASSERT_TRUE(ExpectedDescriptor("akaze", &shape));
  EXPECT_EQ(shape.depth, CV_8U);
  EXPECT_EQ(shape.cols, 61);
  ASSERT_TRUE(ExpectedDescriptor("daisy", &shape));
  EXPECT_EQ(shape.cols, 200);
}

TEST(ModelHardening, ImplausibleValuesAreRefused) {
  json p = GoodPayload();
  p["camera"]["baseline_m"] = 0.0;
  ExpectError(
      [&] { DecodePayload(p); },
      "m.agm: model 'drill': camera.baseline_m: 0 m, expected more than 0 and less than 10");
  p["camera"]["baseline_m"] = 12.0;
  ExpectError([&] { DecodePayload(p); }, "camera.baseline_m: 12 m");
  p = GoodPayload();
  p["camera"]["width"] = 2147483647;
  ExpectError([&] { DecodePayload(p); },
              "m.agm: key 'camera.width' is 2147483647, outside [0, 65536]");
  p = GoodPayload();
  p["calibration"]["left"]["height"] = 70000;
  ExpectError([&] { DecodePayload(p); }, "key 'calibration.left.height' is 70000, outside");
  p = GoodPayload();
  std::vector<uint8_t> xyz = p["points"]["xyz_in_object"].get_binary();
  const float far = 3e38f;
  std::memcpy(&xyz[12 * 2 + 8], &far, 4);  // Point 2, z (little-endian hosts).
  p["points"]["xyz_in_object"] = json::binary(xyz);
  ExpectError([&] { DecodePayload(p); },
              "model 'drill': point 2: 3e+38 m from the object origin, at most 100 m");
  p = GoodPayload();
  p["grasps"][1]["name"] = "top";
  ExpectError([&] { DecodePayload(p); },
              "m.agm: model 'drill': grasps[1].name: 'top' is used by an earlier grasp");
  p = GoodPayload();
  const json grasp = p["grasps"][0];
  p["grasps"] = json::array();
  for (int i = 0; i < 10001; ++i) p["grasps"].push_back(grasp);
  ExpectError([&] { DecodePayload(p); }, "m.agm: key 'grasps' has 10001 grasps, at most 10000");

  // The writer refuses the same.
  Model model = MakeModel(5, false);
  model.camera.baseline_m = 0;
  ExpectError([&] { EncodeModel(model); }, "camera.baseline_m: 0 m");
  model = MakeModel(5, false);
  model.camera.height = 100000;
  ExpectError([&] { EncodeModel(model); }, "camera: size 1280x100000 is larger than 65536");
  model = MakeModel(5, false);
  model.grasps.resize(Model::kMaxGrasps + 1, model.grasps[0]);
  ExpectError([&] { EncodeModel(model); }, "grasps: 10001 grasps, at most 10000");
}

TEST(Grasp, ObjectFromGraspIsTheGripperFrame) {
  Grasp g;
  g.position_in_object = {0.1, 0.2, 0.3};
  g.approach_in_object = {0, 0, -1};
  g.closing_in_object = {1, 0, 0};
  const Eigen::Matrix4d T = g.ObjectFromGrasp();
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  EXPECT_TRUE(R.col(0).isApprox(Eigen::Vector3d(1, 0, 0)));   // x = closing
  EXPECT_TRUE(R.col(1).isApprox(Eigen::Vector3d(0, -1, 0)));  // y = z cross x
  EXPECT_TRUE(R.col(2).isApprox(Eigen::Vector3d(0, 0, -1)));  // z = approach
  EXPECT_TRUE(T.col(3).head<3>().isApprox(g.position_in_object));
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  // The gripper's own approach axis maps to the object-frame approach axis.
  EXPECT_TRUE((T * Eigen::Vector4d(0, 0, 1, 0)).head<3>().isApprox(g.approach_in_object));
}

TEST(Encoding, Crc32AndBase64KnownVectors) {
  EXPECT_EQ(Crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(Crc32("", 0), 0u);
  EXPECT_EQ(Base64Encode("", 0), "");
  EXPECT_EQ(Base64Encode("f", 1), "Zg==");
  EXPECT_EQ(Base64Encode("fo", 2), "Zm8=");
  EXPECT_EQ(Base64Encode("foobar", 6), "Zm9vYmFy");
  EXPECT_EQ(Base64Decode("Zm9vYg=="), "foob");
  EXPECT_EQ(Base64Decode("Zm9vYmE="), "fooba");
  EXPECT_THROW(Base64Decode("Zm9"), Error);
  EXPECT_THROW(Base64Decode("Zm9*"), Error);
}

TEST(ModelExport, PlyHoldsEveryPointAndColour) {
  const Model model = MakeModel(25, false);
  const std::string path = ModelIoDir("ply") + "/drill.ply";
  ExportModelPly(model, path);
  const std::string bytes = ReadBytes(path);
  const std::string end = "end_header\n";
  const size_t header_end = bytes.find(end);
  ASSERT_NE(header_end, std::string::npos);
  const std::string header = bytes.substr(0, header_end);
  EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(header.find("element vertex 25\n"), std::string::npos);
  EXPECT_NE(header.find("property float x\nproperty float y\nproperty float z\n"
                        "property uchar red\nproperty uchar green\nproperty uchar blue\n"),
            std::string::npos);
  const size_t data = header_end + end.size();
  ASSERT_EQ(bytes.size(), data + 25 * 15);
  for (size_t i = 0; i < 25; ++i) {
    float xyz[3];
    std::memcpy(xyz, bytes.data() + data + 15 * i, 12);
    EXPECT_EQ(Eigen::Vector3f(xyz[0], xyz[1], xyz[2]), model.points_in_object[i]);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(static_cast<uint8_t>(bytes[data + 15 * i + 12 + k]), model.colors[i][k]);
    }
  }
}

TEST(ModelExport, JsonHoldsEverything) {
  const Model model = MakeModel(12, false);
  const std::string path = ModelIoDir("json") + "/drill.json";
  ExportModelJson(model, path);
  const json j = json::parse(ReadBytes(path));
  EXPECT_EQ(j.at("name"), "drill");
  EXPECT_EQ(j.at("points_in_object").size(), 12u);
  EXPECT_EQ(j.at("points_in_object")[3][1].get<float>(), model.points_in_object[3].y());
  EXPECT_EQ(j.at("colors")[4][2], model.colors[4][2]);
  EXPECT_EQ(j.at("descriptors").at("rows"), 18);
  EXPECT_EQ(j.at("descriptors").at("cols"), 32);
  const std::string blob = Base64Decode(j.at("descriptors").at("data_base64"));
  ASSERT_EQ(blob.size(), 18u * 32u);
  EXPECT_EQ(std::memcmp(blob.data(), model.descriptors.data, blob.size()), 0);
  EXPECT_EQ(j.at("descriptors").at("point").get<std::vector<uint32_t>>(), model.descriptor_point);
  EXPECT_EQ(j.at("grasps")[0].at("quality"), 0.75);
  EXPECT_EQ(j.at("views").size(), 3u);
  EXPECT_EQ(j.at("views")[2].at("cam_from_object").size(), 12u);
  EXPECT_EQ(j.at("observations").size(), 36u);
  EXPECT_EQ(j.at("calibration").at("left").at("distortion").size(), 5u);
  EXPECT_EQ(j.at("statistics"), model.statistics);
  EXPECT_EQ(j.at("provenance").at("created_utc"), model.created_utc);
}

// ---------------------------------------------------------------------------------------------
// COLMAP export of a synthetic rig with known poses and distortion.

struct ParsedCamera {
  std::string model;
  int width = 0, height = 0;
  std::vector<double> params;
};
struct ParsedImage {
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
  int camera_id = 0;
  std::string name;
  std::vector<std::pair<Eigen::Vector2d, long>> points2d;
};
struct ParsedPoint {
  Eigen::Vector3d xyz;
  std::array<int, 3> rgb;
  double error = 0;
  std::vector<std::pair<int, int>> track;
};

std::vector<std::string> DataLines(const std::string& path, std::string* header = nullptr) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  bool in_header = true;
  while (std::getline(in, line)) {
    if (in_header && !line.empty() && line[0] == '#') {
      if (header) *header += line + "\n";
      continue;
    }
    in_header = false;
    lines.push_back(line);
  }
  return lines;
}

// COLMAP's OPENCV camera model, written out here independently of OpenCV.
Eigen::Vector2d ColmapProject(const ParsedCamera& c, const Eigen::Vector3d& p_cam) {
  const double x = p_cam.x() / p_cam.z(), y = p_cam.y() / p_cam.z();
  const double k1 = c.params[4], k2 = c.params[5], p1 = c.params[6], p2 = c.params[7];
  const double r2 = x * x + y * y;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2;
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {c.params[0] * xd + c.params[2], c.params[1] * yd + c.params[3]};
}

TEST(ModelExport, ColmapReprojectsIntoTheOriginalImages) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const cv::Size size(640, 480);
  const cv::Matx33d K1(700, 0, 318, 0, 702, 243, 0, 0, 1), K2(690, 0, 325, 0, 688, 236, 0, 0, 1);
  const std::vector<double> D1 = {-0.12, 0.03, 0.0008, -0.0005}, D2 = {-0.1, 0.02, -0.0004, 0.0006};
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(0.01, -0.03, 0.008), R);
  const cv::Vec3d T(-0.12, 0.003, 0.002);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K1, D1, K2, D2, size, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0);

  Model m;
  m.name = "synthetic";
  m.calibration.left = {size.width, size.height, K1(0, 0), K1(1, 1), K1(0, 2), K1(1, 2), D1};
  m.calibration.right = {size.width, size.height, K2(0, 0), K2(1, 1), K2(0, 2), K2(1, 2), D2};
  m.calibration.right_from_left_R = R;
  m.calibration.right_from_left_t = T;
  m.calibration.source = "synthetic";
  m.camera = {size.width,          size.height,         P1.at<double>(0, 0),
              P1.at<double>(0, 2), P1.at<double>(1, 2), -P2.at<double>(0, 3) / P2.at<double>(0, 0)};
  Eigen::Matrix3d R1e, R2e, Re;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      R1e(r, c) = R1.at<double>(r, c);
      R2e(r, c) = R2.at<double>(r, c);
      Re(r, c) = R(r, c);
    }
  }
  m.left_rect_from_left_R = R1e;
  m.right_rect_from_right_R = R2e;
  const Eigen::Vector3d Te(T[0], T[1], T[2]);

  const int num_points = 60, num_views = 4;
  for (int i = 0; i < num_points; ++i) {
    m.points_in_object.emplace_back(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
    m.colors.push_back({static_cast<uint8_t>(i), 100, 200});
    m.observation_counts.push_back(0);
  }
  m.bbox_min_in_object = Eigen::Vector3d::Constant(-0.1);
  m.bbox_max_in_object = Eigen::Vector3d::Constant(0.1);

  // Ground truth: poses of the original left camera, and the expected pixels in the original
  // (distorted) images.
  std::vector<Eigen::Matrix4d> left_from_object(num_views);
  std::map<std::pair<int, int>, Eigen::Vector2d> expected;  // (image id, point id) -> COLMAP px.
  for (int v = 0; v < num_views; ++v) {
    Eigen::Matrix4d T_lo = Eigen::Matrix4d::Identity();
    T_lo.topLeftCorner<3, 3>() = RandomRotation(&rng, 0.5);
    T_lo.topRightCorner<3, 1>() = Eigen::Vector3d(0.05 * u(rng), 0.05 * u(rng), 0.6);
    left_from_object[v] = T_lo;
    ModelingView view;
    view.name = "00000" + std::to_string(v) + ".png";
    view.left_image = "left/" + view.name;
    view.right_image = "right/" + view.name;
    view.left_rect_from_object = Eigen::Matrix4d::Identity();
    view.left_rect_from_object.topLeftCorner<3, 3>() = R1e * T_lo.topLeftCorner<3, 3>();
    view.left_rect_from_object.topRightCorner<3, 1>() = R1e * T_lo.topRightCorner<3, 1>();
    m.views.push_back(view);
    for (int i = 0; i < num_points; ++i) {
      if ((i + v) % 5 == 0) continue;  // Not every point in every view.
      const Eigen::Vector3d p_left =
          T_lo.topLeftCorner<3, 3>() * m.points_in_object[i].cast<double>() +
          T_lo.topRightCorner<3, 1>();
      const Eigen::Vector3d p_right = Re * p_left + Te;
      for (int c = 0; c < 2; ++c) {
        const Eigen::Vector3d p_orig = c == 0 ? p_left : p_right;
        const Eigen::Vector3d p_rect = (c == 0 ? R1e : R2e) * p_orig;
        Observation o;
        o.point = i;
        o.view = v;
        o.camera = c;
        o.x = static_cast<float>(m.camera.f * p_rect.x() / p_rect.z() + m.camera.cx);
        o.y = static_cast<float>(m.camera.f * p_rect.y() / p_rect.z() + m.camera.cy);
        m.observations.push_back(o);
        ++m.observation_counts[i];
        std::vector<cv::Point2d> px;
        cv::projectPoints(std::vector<cv::Point3d>{{p_orig.x(), p_orig.y(), p_orig.z()}},
                          cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), c == 0 ? K1 : K2,
                          c == 0 ? D1 : D2, px);
        expected[{2 * v + c + 1, i + 1}] = Eigen::Vector2d(px[0].x + 0.5, px[0].y + 0.5);
      }
    }
  }
  std::shuffle(m.observations.begin(), m.observations.end(), rng);  // Output must not care.
  ASSERT_NO_THROW(m.Validate());

  const std::string dir = ModelIoDir("colmap") + "/sparse";
  ExportModelColmap(m, dir);

  // cameras.txt
  std::string header;
  std::map<int, ParsedCamera> cameras;
  for (const std::string& line : DataLines(dir + "/cameras.txt", &header)) {
    std::istringstream s(line);
    int id;
    ParsedCamera c;
    s >> id >> c.model >> c.width >> c.height;
    double v;
    while (s >> v) c.params.push_back(v);
    cameras[id] = c;
  }
  EXPECT_NE(header.find("# Number of cameras: 2"), std::string::npos);
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_EQ(cameras[1].model, "OPENCV");
  ASSERT_EQ(cameras[1].params.size(), 8u);
  EXPECT_EQ(cameras[1].width, 640);
  EXPECT_DOUBLE_EQ(cameras[1].params[0], 700);
  EXPECT_DOUBLE_EQ(cameras[1].params[2], 318.5);  // COLMAP pixel convention.
  EXPECT_DOUBLE_EQ(cameras[2].params[3], 236.5);
  EXPECT_DOUBLE_EQ(cameras[2].params[7], 0.0006);

  // images.txt
  header.clear();
  const std::vector<std::string> image_lines = DataLines(dir + "/images.txt", &header);
  EXPECT_NE(header.find("#   POINTS2D[] as (X, Y, POINT3D_ID)"), std::string::npos);
  ASSERT_EQ(image_lines.size(), 2u * 2 * num_views);
  std::map<int, ParsedImage> images;
  for (size_t k = 0; k < image_lines.size(); k += 2) {
    std::istringstream s(image_lines[k]);
    int id;
    ParsedImage img;
    s >> id >> img.q.w() >> img.q.x() >> img.q.y() >> img.q.z() >> img.t.x() >> img.t.y() >>
        img.t.z() >> img.camera_id >> img.name;
    std::istringstream p(image_lines[k + 1]);
    double x, y;
    long point_id;
    while (p >> x >> y >> point_id) img.points2d.push_back({{x, y}, point_id});
    images[id] = img;
  }
  ASSERT_EQ(images.size(), 2u * num_views);
  int prev_id = 0;
  for (const auto& [id, img] : images) EXPECT_EQ(id, ++prev_id);  // IDs 1..2V in order.

  size_t num_2d = 0;
  double max_gt_error = 0, max_reprojection = 0, max_pose_error = 0;
  for (int v = 0; v < num_views; ++v) {
    for (int c = 0; c < 2; ++c) {
      const int id = 2 * v + c + 1;
      const ParsedImage& img = images[id];
      EXPECT_EQ(img.camera_id, c + 1);
      EXPECT_EQ(img.name, (c == 0 ? m.views[v].left_image : m.views[v].right_image));
      Eigen::Matrix4d truth = left_from_object[v];
      if (c == 1) {
        Eigen::Matrix4d right_from_left = Eigen::Matrix4d::Identity();
        right_from_left.topLeftCorner<3, 3>() = Re;
        right_from_left.topRightCorner<3, 1>() = Te;
        truth = right_from_left * truth;
      }
      const Eigen::Matrix3d R_written = img.q.normalized().toRotationMatrix();
      max_pose_error = std::max(max_pose_error, (R_written - truth.topLeftCorner<3, 3>()).norm());
      max_pose_error = std::max(max_pose_error, (img.t - truth.topRightCorner<3, 1>()).norm());
      long prev_point = 0;
      for (const auto& [xy, point_id] : img.points2d) {
        EXPECT_GT(point_id, prev_point);  // Sorted by point.
        prev_point = point_id;
        ++num_2d;
        max_gt_error = std::max(max_gt_error, (xy - expected.at({id, int(point_id)})).norm());
        const Eigen::Vector3d p_cam =
            R_written * m.points_in_object[point_id - 1].cast<double>() + img.t;
        max_reprojection =
            std::max(max_reprojection, (ColmapProject(cameras[c + 1], p_cam) - xy).norm());
      }
    }
  }
  std::cout << "COLMAP export: " << num_2d << " 2D points, max error vs ground truth "
            << max_gt_error << " px, max reprojection " << max_reprojection
            << " px, max pose error " << max_pose_error << "\n";
  EXPECT_EQ(num_2d, expected.size());
  EXPECT_LT(max_gt_error, 1e-3);
  EXPECT_LT(max_reprojection, 1e-3);
  EXPECT_LT(max_pose_error, 1e-9);

  // points3D.txt: tracks point at the 2D points that name the point.
  const std::vector<std::string> point_lines = DataLines(dir + "/points3D.txt");
  ASSERT_EQ(point_lines.size(), static_cast<size_t>(num_points));
  for (size_t k = 0; k < point_lines.size(); ++k) {
    std::istringstream s(point_lines[k]);
    int id;
    ParsedPoint p;
    s >> id >> p.xyz.x() >> p.xyz.y() >> p.xyz.z() >> p.rgb[0] >> p.rgb[1] >> p.rgb[2] >> p.error;
    int image_id, idx;
    while (s >> image_id >> idx) p.track.push_back({image_id, idx});
    EXPECT_EQ(id, static_cast<int>(k) + 1);
    EXPECT_LT((p.xyz - m.points_in_object[k].cast<double>()).norm(), 1e-8);
    EXPECT_EQ(p.rgb[0], static_cast<int>(k));
    EXPECT_LT(p.error, 1e-3);
    EXPECT_EQ(p.track.size(), m.observation_counts[k]);
    for (const auto& [image_id, idx] : p.track) {
      ASSERT_TRUE(images.count(image_id));
      ASSERT_LT(static_cast<size_t>(idx), images[image_id].points2d.size());
      EXPECT_EQ(images[image_id].points2d[idx].second, id);
    }
  }

  // The one COLMAP reader gets back exactly what the export converted (17 significant digits).
  const ColmapReconstruction converted = ModelToColmapReconstruction(m);
  const ColmapReconstruction read = ReadColmapModelText(dir);
  ASSERT_EQ(read.cameras.size(), converted.cameras.size());
  for (const auto& [id, c] : converted.cameras) EXPECT_EQ(read.cameras.at(id).params, c.params);
  ASSERT_EQ(read.images.size(), converted.images.size());
  for (const auto& [id, im] : converted.images) {
    const ColmapImage& back = read.images.at(id);
    EXPECT_EQ(back.cam_from_world_q.coeffs(), im.cam_from_world_q.coeffs()) << id;
    EXPECT_EQ(back.cam_from_world_t, im.cam_from_world_t) << id;
    EXPECT_EQ(back.points2D, im.points2D) << id;
    EXPECT_EQ(back.point3D_ids, im.point3D_ids) << id;
  }
  ASSERT_EQ(read.points.size(), converted.points.size());
  for (const auto& [id, p] : converted.points) {
    EXPECT_EQ(read.points.at(id).xyz, p.xyz) << id;
    EXPECT_EQ(read.points.at(id).error, p.error) << id;
    EXPECT_EQ(read.points.at(id).track, p.track) << id;
  }

  // Deterministic: the same model gives the same files.
  const std::string again = ModelIoDir("colmap_again");
  ExportModelColmap(m, again);
  for (const char* file : {"cameras.txt", "images.txt", "points3D.txt"}) {
    EXPECT_EQ(ReadBytes(dir + "/" + file), ReadBytes(again + "/" + file)) << file;
  }
}

TEST(ModelExport, ColmapNeedsACalibration) {
  Model model;
  model.name = "bare";
  ExpectError([&] { ExportModelColmap(model, ModelIoDir("colmap_bare")); },
              "model 'bare': no capture calibration");
}

}  // namespace
}  // namespace aerograsp
