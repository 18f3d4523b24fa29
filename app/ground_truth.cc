// gt.json reader (see ground_truth.h).
#include "app/ground_truth.h"

#include <fstream>

#include <nlohmann/json.hpp>

#include "io/error.h"

namespace aerograsp {

GroundTruth ReadGroundTruth(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the ground truth");
  return ParseGroundTruth(in, path);
}

GroundTruth ParseGroundTruth(std::istream& in, const std::string& source) {
  nlohmann::json j;
  try {
    in >> j;
    GroundTruth gt;
    const auto& object = j.at("object");
    const double height = object.contains("size_m") ? object.at("size_m").at(2).get<double>()
                                                    : object.at("height_m").get<double>();
    gt.centre_in_object = Eigen::Vector3d(0, 0, 0.5 * height);
    for (const auto& f : j.at("frames")) {
      GroundTruth::Frame frame;
      frame.present = f.at("object_present").get<bool>();
      frame.occluded = f.value("occluded", false);
      const auto& T = f.at("T_left_from_object");
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) frame.left_from_object(r, c) = T.at(r).at(c).get<double>();
      gt.frames[f.at("name").get<std::string>()] = frame;
    }
    return gt;
  } catch (const nlohmann::json::exception& e) {
    throw Error(source + ": not a ground-truth file (" + e.what() + ")");
  }
}

}  // namespace aerograsp
