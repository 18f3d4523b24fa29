// Human-readable rendering of a build summary (the JSON that BuildModel returns).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace aerograsp {

std::string FormatBuildSummary(const nlohmann::json& summary);

}  // namespace aerograsp
