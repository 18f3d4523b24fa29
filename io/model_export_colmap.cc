// The COLMAP export: model -> ColmapReconstruction (original cameras) -> WriteColmapModelText.
#include <algorithm>
#include <array>
#include <filesystem>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "io/error.h"
#include "io/model_export.h"
#include "io/model_fields.h"

namespace aerograsp {
namespace {

// COLMAP's pixel convention puts the top-left pixel centre at (0.5, 0.5), OpenCV's at (0, 0).
constexpr double kColmapPixelShift = 0.5;

// A capture camera as OPENCV (fx fy cx cy k1 k2 p1 p2), or FULL_OPENCV when k3..k6 are set.
ColmapCamera OriginalCamera(const CameraIntrinsics& cam, uint32_t id, const char* side) {
  std::vector<double> d = cam.distortion;
  d.resize(std::max<size_t>(d.size(), 8), 0.0);
  for (size_t k = 8; k < d.size(); ++k) {
    if (d[k] != 0) {
      throw Error(std::string(side) + " camera: distortion coefficient " + std::to_string(k) +
                  " (thin prism/tilt) has no COLMAP camera model");
    }
  }
  const bool full = d[4] != 0 || d[5] != 0 || d[6] != 0 || d[7] != 0;
  ColmapCamera c;
  c.id = id;
  c.model_id = static_cast<int>(full ? ColmapCameraModel::kFullOpenCv : ColmapCameraModel::kOpenCv);
  c.width = cam.width;
  c.height = cam.height;
  c.params = {cam.fx, cam.fy, cam.cx + kColmapPixelShift, cam.cy + kColmapPixelShift};
  for (int k = 0; k < (full ? 8 : 4); ++k) c.params.push_back(d[static_cast<size_t>(k)]);
  return c;
}

// Poses of the original cameras, per view: [left, right].
std::vector<std::array<Eigen::Matrix4d, 2>> OriginalCamFromObject(const Model& model) {
  const StereoCalibration& calib = model.calibration;
  Eigen::Matrix4d left_from_left_rect = Eigen::Matrix4d::Identity();
  left_from_left_rect.topLeftCorner<3, 3>() = model.left_rect_from_left_R.transpose();
  Eigen::Matrix4d right_from_left = Eigen::Matrix4d::Identity();
  right_from_left.topLeftCorner<3, 3>() = ToEigen(calib.right_from_left_R);
  right_from_left.topRightCorner<3, 1>() = Eigen::Vector3d(
      calib.right_from_left_t[0], calib.right_from_left_t[1], calib.right_from_left_t[2]);
  std::vector<std::array<Eigen::Matrix4d, 2>> out(model.views.size());
  for (size_t v = 0; v < model.views.size(); ++v) {
    out[v][0] = left_from_left_rect * model.views[v].left_rect_from_object;
    out[v][1] = right_from_left * out[v][0];
  }
  return out;
}

// Each observation in its original distorted image (OpenCV pixels): rectified pixel -> ray in
// the rectified camera -> original camera -> distorted original pixel.
std::vector<cv::Point2d> OriginalPixels(const Model& model,
                                        const std::array<const CameraIntrinsics*, 2>& intrinsics) {
  const size_t num_obs = model.observations.size();
  std::vector<cv::Point2d> original(num_obs);
  for (int c = 0; c < 2; ++c) {
    const Eigen::Matrix3d orig_from_rect =
        (c == 0 ? model.left_rect_from_left_R : model.right_rect_from_right_R).transpose();
    std::vector<cv::Point3d> rays;
    std::vector<size_t> index;
    for (size_t i = 0; i < num_obs; ++i) {
      const Observation& o = model.observations[i];
      if (o.camera != c) continue;
      const Eigen::Vector3d ray_rect((o.x - model.camera.cx) / model.camera.f,
                                     (o.y - model.camera.cy) / model.camera.f, 1.0);
      const Eigen::Vector3d ray = orig_from_rect * ray_rect;
      if (ray.z() <= 0) {
        throw Error("observation " + std::to_string(i) +
                    ": the rectified ray points behind the original camera");
      }
      rays.emplace_back(ray.x(), ray.y(), ray.z());
      index.push_back(i);
    }
    if (rays.empty()) continue;
    std::vector<cv::Point2d> pixels;
    cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), intrinsics[c]->K(),
                      intrinsics[c]->DistortionMat(), pixels);
    for (size_t k = 0; k < index.size(); ++k) original[index[k]] = pixels[k];
  }
  return original;
}

// Per point, the sum over its track of the distance (px) between its 2D point and the point
// projected with image `img`'s camera and pose.
std::vector<double> TrackErrorSums(const Model& model,
                                   const std::array<const CameraIntrinsics*, 2>& intrinsics,
                                   const std::vector<std::array<Eigen::Matrix4d, 2>>& poses,
                                   const std::vector<std::vector<size_t>>& image_obs,
                                   const std::vector<cv::Point2d>& original) {
  std::vector<double> error(model.num_points(), 0.0);
  for (size_t img = 0; img < image_obs.size(); ++img) {
    if (image_obs[img].empty()) continue;
    const int c = static_cast<int>(img % 2);
    const Eigen::Matrix4d& T = poses[img / 2][static_cast<size_t>(c)];
    std::vector<cv::Point3d> points_in_cam;
    for (size_t i : image_obs[img]) {
      const Eigen::Vector3d p =
          T.topLeftCorner<3, 3>() *
              model.points_in_object[model.observations[i].point].cast<double>() +
          T.topRightCorner<3, 1>();
      points_in_cam.emplace_back(p.x(), p.y(), p.z());
    }
    std::vector<cv::Point2d> projected;
    cv::projectPoints(points_in_cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), intrinsics[c]->K(),
                      intrinsics[c]->DistortionMat(), projected);
    for (size_t k = 0; k < image_obs[img].size(); ++k) {
      const size_t i = image_obs[img][k];
      error[model.observations[i].point] += cv::norm(projected[k] - original[i]);
    }
  }
  return error;
}

}  // namespace

ColmapReconstruction ModelToColmapReconstruction(const Model& model) {
  const StereoCalibration& calib = model.calibration;
  if (calib.left.width <= 0 || calib.right.width <= 0) {
    throw Error("model '" + model.name + "': no capture calibration, cannot export COLMAP cameras");
  }
  if (model.camera.f <= 0) {
    throw Error("model '" + model.name + "': no modeling camera, cannot export COLMAP");
  }
  const std::array<const CameraIntrinsics*, 2> intrinsics = {&calib.left, &calib.right};
  ColmapReconstruction rec;
  rec.cameras[1] = OriginalCamera(calib.left, 1, "left");
  rec.cameras[2] = OriginalCamera(calib.right, 2, "right");
  const std::vector<std::array<Eigen::Matrix4d, 2>> poses = OriginalCamFromObject(model);
  const std::vector<cv::Point2d> original = OriginalPixels(model, intrinsics);

  // Images 2v+1 (left) and 2v+2 (right), their observations sorted by point.
  const size_t num_images = 2 * model.views.size();
  std::vector<std::vector<size_t>> image_obs(num_images);
  for (size_t i = 0; i < model.observations.size(); ++i) {
    const Observation& o = model.observations[i];
    image_obs[2 * o.view + o.camera].push_back(i);
  }
  for (size_t img = 0; img < num_images; ++img) {
    std::vector<size_t>& list = image_obs[img];
    std::stable_sort(list.begin(), list.end(), [&](size_t a, size_t b) {
      return model.observations[a].point < model.observations[b].point;
    });
    const size_t v = img / 2;
    const int c = static_cast<int>(img % 2);
    const ModelingView& view = model.views[v];
    ColmapImage im;
    im.id = static_cast<uint32_t>(img + 1);
    im.camera_id = static_cast<uint32_t>(c + 1);
    im.name = c == 0 ? view.left_image : view.right_image;
    if (im.name.empty()) {
      im.name = std::string(c == 0 ? "left/" : "right/") +
                (view.name.empty() ? std::to_string(v) : view.name);
    }
    im.SetCamFromWorld(Eigen::Isometry3d(poses[v][static_cast<size_t>(c)]));
    for (size_t i : list) {
      im.points2D.emplace_back(original[i].x + kColmapPixelShift,
                               original[i].y + kColmapPixelShift);
      im.point3D_ids.push_back(static_cast<int64_t>(model.observations[i].point) + 1);
    }
    rec.images[im.id] = std::move(im);
  }

  // Points with their tracks (by image, then 2D point) and mean reprojection errors.
  const std::vector<double> error_sum =
      TrackErrorSums(model, intrinsics, poses, image_obs, original);
  for (size_t p = 0; p < model.num_points(); ++p) {
    ColmapPoint3D& pt = rec.points[p + 1];
    pt.id = p + 1;
    pt.xyz = model.points_in_object[p].cast<double>();
    pt.rgb = model.colors[p];
  }
  for (size_t img = 0; img < num_images; ++img) {
    for (size_t k = 0; k < image_obs[img].size(); ++k) {
      const uint32_t point = model.observations[image_obs[img][k]].point;
      rec.points[point + 1].track.emplace_back(static_cast<uint32_t>(img + 1),
                                               static_cast<uint32_t>(k));
    }
  }
  for (auto& [id, pt] : rec.points) {
    pt.error = pt.track.empty() ? 0.0 : error_sum[id - 1] / pt.track.size();
  }
  return rec;
}

void ExportModelColmap(const Model& model, const std::string& dir) {
  if (model.calibration.left.width > 0 && model.calibration.right.width > 0 && model.camera.f > 0) {
    // The folder is made (or refused) before the cameras and pixels are converted.
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec || !std::filesystem::is_directory(dir)) {
      throw Error(dir + ": cannot create the COLMAP output folder");
    }
  }
  WriteColmapModelText(ModelToColmapReconstruction(model), dir);
}

}  // namespace aerograsp
