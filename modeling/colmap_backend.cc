#include "modeling/colmap_backend.h"

#include "io/error.h"
#include "io/options.h"

namespace aerograsp {

bool ColmapOptions::Check(std::string* error) const {
  if (program.empty()) {
    if (error) *error = "colmap.program must not be empty";
    return false;
  }
  return true;
}

void ColmapOptions::Register(OptionRegistry* r) {
  r->Add("colmap.program", &program, "The colmap program (name on PATH or path)");
  r->Add("colmap.workspace", &workspace, "COLMAP workspace to keep (empty = temporary)");
}

BundleReport AdjustWithColmap(const Capture&, const RectifiedStereo&,
                              const std::vector<FrameFeatures>&, const std::vector<Track>&,
                              const std::vector<int>&, const ColmapOptions&, BundleProblem*,
                              nlohmann::json*, Progress*) {
  throw Error("the COLMAP backend is not available in this build yet (use --backend ceres)");
}

}  // namespace aerograsp
