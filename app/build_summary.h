// Human-readable rendering of a build summary (the JSON that BuildModel returns).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace aerograsp {

std::string FormatBuildSummary(const nlohmann::json& summary);
// The quality report (modeling/quality.h) as three "quality ..." lines.
std::string QualityText(const nlohmann::json& quality);

}  // namespace aerograsp
