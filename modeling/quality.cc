#include "modeling/quality.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "io/numeric.h"
#include "io/options.h"

namespace aerograsp {
namespace {

constexpr double kDeg = M_PI / 180.0;

}  // namespace

bool QualityOptions::Check(std::string* error) const { return CheckRegistered(*this, error); }

void QualityOptions::Register(OptionRegistry* r) {
  r->Add("quality.min_view_spread_deg", &min_view_spread_deg,
         "Refuse a model whose views all lie within this angle of their mean (a straight "
         "approach), deg")
      .Range(0, 90);
  r->Add("quality.max_scale_spread_percent", &max_scale_spread_percent,
         "Refuse a model whose frames disagree on the stereo scale by more than this, %")
      .Range(0.01, 100);
  r->Add("quality.max_extent_m", &max_extent_m, "Largest plausible object, m").Range(0.01, 100);
  r->Add("quality.min_orbit_azimuth_deg", &min_orbit_azimuth_deg,
         "Without a support plane, the views must cover this much azimuth around the object, deg")
      .Range(0, 360);
  r->Add("quality.allow_partial", &allow_partial,
         "Save a model that fails a quality check, flagged partial, instead of refusing it");
}

BuildQuality AssessModel(const Model& model, double reprojection_rms_px,
                         const std::vector<double>& frame_scales, const std::string& up_source,
                         const QualityOptions& options) {
  BuildQuality q;
  q.up_source = up_source;
  q.views = static_cast<int>(model.views.size());
  q.points = static_cast<int>(model.points_in_object.size());
  q.reprojection_rms_px = reprojection_rms_px;
  q.extent_m = model.bbox_max_in_object - model.bbox_min_in_object;
  q.views_per_cell.assign(BuildQuality::kAzimuthBins * BuildQuality::kElevationBins, 0);
  q.points_per_cell.assign(q.views_per_cell.size(), 0);
  const Eigen::Vector3d centre = 0.5 * (model.bbox_max_in_object + model.bbox_min_in_object);

  // Viewing directions (object centre -> camera centre) in the object frame.
  std::vector<Eigen::Vector3d> dirs;
  std::vector<int> cell_of_view;
  std::vector<double> azimuths;
  for (const ModelingView& v : model.views) {
    const Eigen::Matrix3d R = v.left_rect_from_object.topLeftCorner<3, 3>();
    const Eigen::Vector3d cam_centre =
        -R.transpose() * v.left_rect_from_object.topRightCorner<3, 1>();
    Eigen::Vector3d d = cam_centre - centre;
    if (d.norm() < 1e-9) d = Eigen::Vector3d::UnitZ();
    d.normalize();
    dirs.push_back(d);
    const double az = std::atan2(d.y(), d.x());
    const double el = std::asin(std::clamp(d.z(), -1.0, 1.0));
    azimuths.push_back(az);
    const int a = std::clamp(
        static_cast<int>(std::floor((az + M_PI) / (2 * M_PI) * BuildQuality::kAzimuthBins)), 0,
        BuildQuality::kAzimuthBins - 1);
    const int e = std::clamp(
        static_cast<int>(std::floor((el + M_PI / 2) / M_PI * BuildQuality::kElevationBins)), 0,
        BuildQuality::kElevationBins - 1);
    cell_of_view.push_back(e * BuildQuality::kAzimuthBins + a);
    ++q.views_per_cell[static_cast<size_t>(cell_of_view.back())];
  }
  if (!dirs.empty()) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& d : dirs) mean += d;
    mean = mean.norm() > 1e-9 ? Eigen::Vector3d(mean.normalized()) : Eigen::Vector3d(dirs[0]);
    double el_min = 90, el_max = -90;
    for (const auto& d : dirs) {
      q.view_spread_deg =
          std::max(q.view_spread_deg, std::acos(std::clamp(d.dot(mean), -1.0, 1.0)) / kDeg);
      const double el = std::asin(std::clamp(d.z(), -1.0, 1.0)) / kDeg;
      el_min = std::min(el_min, el);
      el_max = std::max(el_max, el);
    }
    q.elevation_min_deg = el_min;
    q.elevation_max_deg = el_max;
    // Azimuth span: 360 minus the largest gap between sorted azimuths.
    std::sort(azimuths.begin(), azimuths.end());
    double gap = 2 * M_PI - (azimuths.back() - azimuths.front());
    for (size_t k = 1; k < azimuths.size(); ++k) gap = std::max(gap, azimuths[k] - azimuths[k - 1]);
    q.azimuth_span_deg = (2 * M_PI - gap) / kDeg;
  }
  // Points per cell: distinct points observed from the views of each cell.
  std::vector<std::set<uint32_t>> seen(q.views_per_cell.size());
  for (const Observation& o : model.observations) {
    if (o.view < cell_of_view.size())
      seen[static_cast<size_t>(cell_of_view[o.view])].insert(o.point);
  }
  double covered = 0;
  for (int e = 0; e < BuildQuality::kElevationBins; ++e) {
    const double lo = -M_PI / 2 + e * M_PI / BuildQuality::kElevationBins;
    const double hi = lo + M_PI / BuildQuality::kElevationBins;
    const double cell_fraction = (std::sin(hi) - std::sin(lo)) / 2 / BuildQuality::kAzimuthBins;
    for (int a = 0; a < BuildQuality::kAzimuthBins; ++a) {
      const size_t c = static_cast<size_t>(e * BuildQuality::kAzimuthBins + a);
      q.points_per_cell[c] = static_cast<int>(seen[c].size());
      if (q.views_per_cell[c] > 0) covered += cell_fraction;
    }
  }
  q.sphere_fraction = covered;
  // Scale agreement: robust standard deviation (1.4826 MAD) of the frames' scales.
  q.scale_frames = static_cast<int>(frame_scales.size());
  if (frame_scales.size() >= 2) {
    const double m = Median(frame_scales);
    std::vector<double> dev;
    for (double s : frame_scales) dev.push_back(std::abs(s - m));
    q.scale_spread_percent = 100.0 * 1.4826 * Median(dev) / std::max(1e-12, m);
  }
  if (!model.point_sigma_m.empty()) {
    const std::vector<double> sigma(model.point_sigma_m.begin(), model.point_sigma_m.end());
    q.point_sigma_median_m = Median(sigma);
    q.point_sigma_p95_m = Percentile(sigma, 95);
  }

  if (q.views >= 2 && q.view_spread_deg < options.min_view_spread_deg) {
    q.problems.push_back("the views barely turn around the object: all " + std::to_string(q.views) +
                         " lie within " + Fixed(q.view_spread_deg, 1) +
                         " deg of one direction (need " + Fixed(options.min_view_spread_deg, 0) +
                         "; a straight approach or a still object cannot give a 3D model: orbit it "
                         "or turn it)");
  }
  if (q.views >= 2 && q.view_spread_deg >= options.min_view_spread_deg &&
      up_source == "camera orbit" && q.azimuth_span_deg < options.min_orbit_azimuth_deg) {
    q.problems.push_back("the views cover only " + Fixed(q.azimuth_span_deg, 0) +
                         " deg of azimuth around the object (need " +
                         Fixed(options.min_orbit_azimuth_deg, 0) +
                         " without a support plane): its up direction and where it ends cannot be "
                         "told from the background (a straight approach? an object turned before "
                         "a still rig: --scene.mode moving-object)");
  }
  if (q.scale_frames >= 2 && q.scale_spread_percent > options.max_scale_spread_percent) {
    q.problems.push_back(
        "the frames disagree on the metric scale by " + Fixed(q.scale_spread_percent, 1) +
        " % (at most " + Fixed(options.max_scale_spread_percent, 1) +
        " %): the poses follow more than one rigid motion (the room and the object?)");
  }
  if (q.extent_m.maxCoeff() > options.max_extent_m) {
    q.problems.push_back("the model is " + Fixed(1000 * q.extent_m.maxCoeff(), 0) +
                         " mm across (at most " + Fixed(1000 * options.max_extent_m, 0) +
                         " mm): it holds the room, not only the object; set a crop box or masks");
  }
  return q;
}

nlohmann::json BuildQuality::ToJson() const {
  return {{"views", views},
          {"points", points},
          {"view_spread_deg", view_spread_deg},
          {"azimuth_span_deg", azimuth_span_deg},
          {"elevation_deg", {elevation_min_deg, elevation_max_deg}},
          {"sphere_fraction", sphere_fraction},
          {"coverage",
           {{"azimuth_bins", kAzimuthBins},
            {"elevation_bins", kElevationBins},
            {"views", views_per_cell},
            {"points", points_per_cell}}},
          {"reprojection_rms_px", reprojection_rms_px},
          {"scale_spread_percent", scale_spread_percent},
          {"scale_frames", scale_frames},
          {"point_sigma_mm",
           {{"median", 1000 * point_sigma_median_m}, {"p95", 1000 * point_sigma_p95_m}}},
          {"extent_mm", {1000 * extent_m.x(), 1000 * extent_m.y(), 1000 * extent_m.z()}},
          {"up_from", up_source},
          {"problems", problems},
          {"partial", partial}};
}

BuildQuality BuildQuality::FromJson(const nlohmann::json& j) {
  BuildQuality q;
  if (!j.is_object()) return q;
  q.views = j.value("views", 0);
  q.points = j.value("points", 0);
  q.view_spread_deg = j.value("view_spread_deg", 0.0);
  q.azimuth_span_deg = j.value("azimuth_span_deg", 0.0);
  if (j.contains("elevation_deg") && j["elevation_deg"].is_array() &&
      j["elevation_deg"].size() == 2) {
    q.elevation_min_deg = j["elevation_deg"][0].get<double>();
    q.elevation_max_deg = j["elevation_deg"][1].get<double>();
  }
  q.sphere_fraction = j.value("sphere_fraction", 0.0);
  if (j.contains("coverage") && j["coverage"].is_object()) {
    q.views_per_cell = j["coverage"].value("views", std::vector<int>());
    q.points_per_cell = j["coverage"].value("points", std::vector<int>());
  }
  q.reprojection_rms_px = j.value("reprojection_rms_px", 0.0);
  q.scale_spread_percent = j.value("scale_spread_percent", 0.0);
  q.scale_frames = j.value("scale_frames", 0);
  if (j.contains("point_sigma_mm") && j["point_sigma_mm"].is_object()) {
    q.point_sigma_median_m = j["point_sigma_mm"].value("median", 0.0) / 1000.0;
    q.point_sigma_p95_m = j["point_sigma_mm"].value("p95", 0.0) / 1000.0;
  }
  if (j.contains("extent_mm") && j["extent_mm"].is_array() && j["extent_mm"].size() == 3) {
    q.extent_m = Eigen::Vector3d(j["extent_mm"][0].get<double>(), j["extent_mm"][1].get<double>(),
                                 j["extent_mm"][2].get<double>()) /
                 1000.0;
  }
  q.up_source = j.value("up_from", std::string());
  q.problems = j.value("problems", std::vector<std::string>());
  q.partial = j.value("partial", false);
  return q;
}

std::string BuildQuality::Summary(const std::string& prefix, int label_width) const {
  auto label = [&](const std::string& name) {
    const int pad = std::max(1, label_width - static_cast<int>(name.size()));
    return prefix + name + std::string(static_cast<size_t>(pad), ' ');
  };
  std::ostringstream s;
  s << label("coverage") << views << " views, " << Fixed(100 * sphere_fraction, 0)
    << " % of the sphere of directions, azimuth span " << Fixed(azimuth_span_deg, 0)
    << " deg, elevation " << Fixed(elevation_min_deg, 0) << " to " << Fixed(elevation_max_deg, 0)
    << " deg, spread " << Fixed(view_spread_deg, 1) << " deg\n";
  s << label("errors") << "reprojection RMS " << Fixed(reprojection_rms_px, 2)
    << " px, frame scales agree to " << Fixed(scale_spread_percent, 2) << " % (" << scale_frames
    << " frames), extent " << Fixed(1000 * extent_m.x(), 0) << " x "
    << Fixed(1000 * extent_m.y(), 0) << " x " << Fixed(1000 * extent_m.z(), 0) << " mm\n";
  if (point_sigma_median_m > 0) {
    s << label("sigma") << "points " << Fixed(1000 * point_sigma_median_m, 2) << " mm median, "
      << Fixed(1000 * point_sigma_p95_m, 2) << " mm at 95 % (position standard deviation)\n";
  }
  s << label("verdict");
  if (problems.empty()) {
    s << "ok";
  } else {
    s << (partial ? "PARTIAL model: " : "refused: ");
    for (size_t k = 0; k < problems.size(); ++k) s << (k ? "; " : "") << problems[k];
  }
  return s.str();
}

}  // namespace aerograsp
