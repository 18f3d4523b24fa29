// Test tool: writes the ground-truth model of modeling/runtime/test_model_fixture.h to a file.
//   runtime_write_truth_model OUT.agm [WIDTH HEIGHT FRAMES_PER_ORBIT [FEATURE_TYPE [MAX_DESC]]]
// MAX_DESC: most descriptors kept per point (0 = every one; the detector tests use 0).
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "io/model_io.h"
#include "modeling/runtime/test_model_fixture.h"

int main(int argc, char** argv) {
  if (argc != 2 && argc != 5 && argc != 6 && argc != 7) {
    std::fprintf(stderr, "usage: %s OUT.agm [WIDTH HEIGHT FRAMES_PER_ORBIT [TYPE [MAX_DESC]]]\n",
                 argv[0]);
    return 2;
  }
  try {
    aerograsp::TruthModelOptions o;
    if (argc >= 5) {
      o.width = std::atoi(argv[2]);
      o.height = std::atoi(argv[3]);
      o.frames = std::atoi(argv[4]);
    }
    if (argc >= 6) o.feature_type = argv[5];
    if (argc == 7) o.max_descriptors_per_point = std::atoi(argv[6]);
    const aerograsp::Model model = aerograsp::BuildTruthModel(o);
    aerograsp::WriteModel(model, argv[1]);
    std::printf("%s: %zu points, %d descriptors\n", argv[1], model.num_points(),
                model.descriptors.rows);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
