// Internal to aerograsp_io (not installed): the model's parts as JSON values, written the same
// way into the `.agm` payload (io/model_io.cc) and the JSON export and summary
// (io/model_export.cc), so the two cannot drift apart.
#pragma once

#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "io/cbor.h"
#include "io/matrix.h"
#include "io/model.h"

namespace aerograsp {

nlohmann::json Vec(const Eigen::Vector3d& v);
// All entries, row by row.
nlohmann::json RowMajor(const Eigen::MatrixXd& m);

nlohmann::json CameraIntrinsicsToJson(const CameraIntrinsics& c);
nlohmann::json GraspToJson(const Grasp& g);
nlohmann::json ViewToJson(const ModelingView& v);
// The capture's stereo calibration: both cameras and right_from_left.
nlohmann::json CalibrationToJson(const Model& m);
nlohmann::json CameraToJson(const PinholeCamera& c);

// "uint8" or "float32" (an empty matrix counts as uint8).
std::string DescriptorTypeName(const cv::Mat& d);
// Descriptor rows as one contiguous little-endian blob.
Binary DescriptorBlob(const cv::Mat& d);

}  // namespace aerograsp
