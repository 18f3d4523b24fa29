#include "app/build_summary.h"

#include "modeling/quality.h"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace aerograsp {
namespace {

double Num(const nlohmann::json& j, const char* a, const char* b = nullptr) {
  const nlohmann::json* v = j.contains(a) ? &j.at(a) : nullptr;
  if (v && b) v = v->contains(b) ? &v->at(b) : nullptr;
  return v && v->is_number() ? v->get<double>() : 0.0;
}

}  // namespace

std::string QualityText(const nlohmann::json& quality) {
  return BuildQuality::FromJson(quality).Summary("quality ", 9);
}

std::string FormatBuildSummary(const nlohmann::json& s) {
  char buf[4096];
  std::string out;
  std::snprintf(
      buf, sizeof(buf),
      "frames          %.0f used of %.0f, %.0f registered\n"
      "features/frame  %.0f left, %.0f right; stable stereo %.0f per frame (%.0f total)\n"
      "pairs           %.0f verified of %.0f tried (%.0f sequential, %.0f loop closure)\n"
      "tracks          %.0f kept (k = %.0f; %.0f shorter, %.0f inconsistent)\n"
      "bundle (%s)  rms %.3f px -> %.3f px, %.0f iterations, %.0f outlier obs removed\n",
      Num(s, "frames_used"), Num(s, "frames_total"), Num(s, "frames_registered"),
      Num(s, "features_per_frame", "left"), Num(s, "features_per_frame", "right"),
      Num(s, "stable_features", "per_frame"), Num(s, "stable_features", "total"),
      Num(s, "pairs", "verified"), Num(s, "pairs", "tried"), Num(s, "pairs", "sequential"),
      Num(s, "pairs", "loop"), Num(s, "tracks", "kept"), Num(s, "tracks", "k"),
      Num(s, "tracks", "shorter_than_k"), Num(s, "tracks", "inconsistent"),
      (s.contains("backend") && s["backend"].value("name", "") == "colmap"
           ? std::string("colmap")
           : s.value("bundle_adjustment", nlohmann::json::object()).value("mode", ""))
          .c_str(),
      Num(s, "bundle_adjustment", "rms_before_px"), Num(s, "bundle_adjustment", "rms_after_px"),
      Num(s, "bundle_adjustment", "iterations"),
      Num(s, "bundle_adjustment", "removed_observations"));
  out += buf;
  const auto& scale = s.value("scale", nlohmann::json::object());
  std::snprintf(
      buf, sizeof(buf),
      "scale           stereo rig %s, SVD fit %.5f (frame %s, score %.2f mm)\n"
      "segmentation    %.0f of %.0f points kept (up from %s)\n"
      "model           %.0f points, %.0f descriptors, bbox %.1f x %.1f x %.1f mm\n",
      scale.contains("stereo_rig") && scale["stereo_rig"].is_number() ? "1 (metric)" : "n/a",
      Num(s, "scale", "svd_fit"), scale.value("svd_fit_frame", "").c_str(),
      Num(s, "scale", "svd_fit_score_mm"), Num(s, "segmentation", "points_kept"),
      Num(s, "segmentation", "points_before"),
      s.value("segmentation", nlohmann::json::object()).value("up_from", "").c_str(),
      Num(s, "points"), Num(s, "descriptors"),
      s.contains("bbox_mm") ? s["bbox_mm"][0].get<double>() : 0.0,
      s.contains("bbox_mm") ? s["bbox_mm"][1].get<double>() : 0.0,
      s.contains("bbox_mm") ? s["bbox_mm"][2].get<double>() : 0.0);
  out += buf;
  if (s.contains("scene") && s["scene"].is_object()) {
    std::snprintf(buf, sizeof(buf), "scene           %s (%s; %.0f %% of the features static)\n",
                  s["scene"].value("kind", "").c_str(), s["scene"].value("decided", "").c_str(),
                  100 * Num(s, "scene", "static_fraction"));
    out += buf;
  }
  if (s.contains("quality")) out += QualityText(s["quality"]) + "\n";
  out += "time            ";
  if (s.contains("time_s") && s["time_s"].is_object()) {
    // In pipeline order (JSON objects keep their keys sorted), unknown stages before the total.
    static const char* kOrder[] = {"keyframes",    "features", "scene",
                                   "matching",     "tracks",   "bundle_adjustment",
                                   "segmentation", "model",    "quality"};
    std::vector<std::string> names;
    for (const char* n : kOrder) {
      if (s["time_s"].contains(n)) names.push_back(n);
    }
    for (auto it = s["time_s"].begin(); it != s["time_s"].end(); ++it) {
      if (std::find(names.begin(), names.end(), it.key()) == names.end() && it.key() != "total") {
        names.push_back(it.key());
      }
    }
    if (s["time_s"].contains("total")) names.push_back("total");
    for (const std::string& n : names) {
      if (!s["time_s"][n].is_number()) continue;
      std::snprintf(buf, sizeof(buf), "%s %.2fs  ", n.c_str(), s["time_s"][n].get<double>());
      out += buf;
    }
  }
  out += "\n";
  return out;
}

}  // namespace aerograsp
