// `aerograsp bench <what>`: reproducible benchmarks printed as Markdown tables (and CSV/JSON).
// Each benchmark is its own bench_<what>.cc registering a sub-subcommand here.
#include "app/command.h"

namespace aerograsp {

void RegisterBenchDetectCommand(CLI::App& bench, RunFunction* run);
void RegisterBenchPnpCommand(CLI::App& bench, RunFunction* run);
void RegisterBenchFeaturesCommand(CLI::App& bench, RunFunction* run);
void RegisterBenchBuildCommand(CLI::App& bench, RunFunction* run);
void RegisterBenchRenderCommand(CLI::App& bench, RunFunction* run);

void RegisterBenchCommand(CLI::App& app, RunFunction* run) {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks, printed as Markdown tables");
  bench->require_subcommand(1);
  RegisterBenchDetectCommand(*bench, run);
  RegisterBenchPnpCommand(*bench, run);
  RegisterBenchFeaturesCommand(*bench, run);
  RegisterBenchBuildCommand(*bench, run);
  RegisterBenchRenderCommand(*bench, run);
}

}  // namespace aerograsp
